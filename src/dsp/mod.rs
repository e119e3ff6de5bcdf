//! Signal processing, pure: spectra, DRS and TSA separation, envelope analysis, spectral
//! kurtosis and the kurtogram, spectral correlation, statistics, decibels, FIR design and
//! decimation, coloured noise. Every transform takes its FFT plan from a [`Plans`] that the
//! caller prepares once.

pub mod db;
pub mod drs;
pub mod envelope;
pub mod filter;
pub mod gear_metrics;
pub mod kurtogram;
pub mod noise;
pub mod order;
mod plan;
pub mod scf;
pub mod spall_size;
pub mod spectrum;
pub mod stats;
pub mod tsa;
pub mod window;

pub use plan::{Plans, fast_len};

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
