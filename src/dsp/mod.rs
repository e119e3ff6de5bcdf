//! Signal processing, pure: spectra, envelope analysis, statistics.

pub mod envelope;
pub mod spectrum;
pub mod stats;
