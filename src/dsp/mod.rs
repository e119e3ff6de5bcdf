//! Signal processing, pure: spectra, DRS and TSA separation, envelope analysis, spectral
//! kurtosis and the kurtogram, spectral correlation, statistics.

pub mod drs;
pub mod envelope;
pub mod kurtogram;
pub mod scf;
pub mod spectrum;
pub mod stats;
pub mod tsa;

/// Errors of the signal processing, naming the method and the numbers involved.
#[derive(Debug, thiserror::Error)]
pub enum DspError {
    #[error("{method} needs at least {need} samples, the signal has {have}")]
    TooShort {
        method: &'static str,
        need: usize,
        have: usize,
    },
    #[error("bad parameter: {0}")]
    Parameter(String),
}
