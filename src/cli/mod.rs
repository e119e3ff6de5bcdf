//! The command line's own parts (the binary's, not the library's).

pub mod dataset;
pub mod import;
