//! The command line's own parts (the binary's, not the library's): one module a verb, each
//! with its flags and its wiring over the library; `common` holds the flags verbs share.

pub mod bag;
pub mod common;
pub mod config;
pub mod dataset;
pub mod demo;
pub mod diag;
pub mod diagnose;
pub mod import;
pub mod replay;
pub mod sim;
pub mod simulate;
