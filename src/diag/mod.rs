//! The paper's diagnostic procedure on a stretch of signal, pure: DRS separation, spectral
//! correlation at alpha = 0 and alpha = shaft speed, envelope analysis in the kurtogram's
//! band, and a verdict from self-normalized indicators (plus dB comparisons with a baseline).
//!
//! The parts, each pure and tested on its own: [`input`] (a bag's blocks into a signal),
//! [`assembler`] (a live stream's blocks into windows), [`speed`] (the shaft speed, one
//! algorithm for both), [`Analyzer`] (the procedure, prepared once and run every window),
//! [`Monitor`] (verdicts into an alarm with hysteresis); [`pipeline`] runs the offline
//! `diagnose` on a bag and writes its report. A new indicator goes into [`Indicators`] and
//! [`analyzer`]; a new verdict into [`Verdict`] and [`decide`].

use crate::dsp::drs::Separation;
use crate::dsp::kurtogram::Band;
use crate::dsp::scf::Slice;
use crate::rig::{BearingGeometry, BearingOrders};
use serde::Serialize;

pub mod analyzer;
pub mod assembler;
pub mod input;
pub mod live;
pub mod monitor;
pub mod pipeline;
pub mod quality;
pub mod speed;
mod verdict;

pub use analyzer::{Analyzer, compare, decide, min_samples, slice_nfft};
pub use monitor::{AlarmState, Hysteresis, Monitor};
pub use verdict::{FaultClass, Verdict};

/// A stretch of one accelerometer channel with what the analysis needs to know of the rig.
#[derive(Debug, Clone)]
pub struct Signal {
    pub samples: Vec<f64>,
    pub sample_rate_hz: f64,
    pub shaft_speed_hz: f64,
    pub geometry: BearingGeometry,
}

/// Thresholds of the verdict (defaults set on simulated runs whose seeds the tests do not use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// SES peak at BPFI or BPFO over the SES median, for a localized fault.
    pub ses_ratio: f64,
    /// Mean 10 ms kurtosis of the residual above which it counts as impulsive.
    pub impulsive_kurtosis: f64,
    /// Mean cyclic coherence of the residual at alpha = shaft speed over its value at
    /// non-harmonic alphas, for an extended fault.
    pub coherence_ratio: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            ses_ratio: 8.0,
            impulsive_kurtosis: 4.0,
            coherence_ratio: 2.5,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Indicators {
    /// mean kurtosis of the residual over 10 ms windows (3 for Gaussian)
    pub residual_local_kurtosis: f64,
    /// kurtosis of the whole residual
    pub residual_kurtosis: f64,
    pub ses_ratio_bpfi: f64,
    pub ses_ratio_bpfi_sidebands: f64,
    pub ses_ratio_bpfo: f64,
    pub ses_ratio_2bsf: f64,
    pub ses_ratio_shaft: f64,
    pub coherence_at_shaft: f64,
    pub coherence_floor: f64,
    pub coherence_ratio: f64,
    pub envelope_band_hz: [f64; 2],
    pub envelope_band_kurtosis: f64,
}

/// dB comparison with a baseline, averaged over bands (the numbers behind figure 11).
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub raw_alpha0_below_5khz_db: f64,
    pub raw_alpha0_above_5khz_db: f64,
    pub raw_shaft_below_5khz_db: f64,
    pub raw_shaft_above_5khz_db: f64,
    pub residual_alpha0_below_5khz_db: f64,
    pub residual_alpha0_above_5khz_db: f64,
    pub residual_shaft_below_5khz_db: f64,
    pub residual_shaft_above_5khz_db: f64,
}

/// Everything the analysis produced (curves for the figures, numbers for the summary).
#[derive(Debug, Clone)]
pub struct Analysis {
    pub verdict: Verdict,
    pub reason: String,
    pub indicators: Indicators,
    pub orders: BearingOrders,
    pub separation: Separation,
    pub raw_alpha0: Slice,
    pub raw_shaft: Slice,
    pub residual_alpha0: Slice,
    pub residual_shaft: Slice,
    pub ses: Vec<f64>,
    pub ses_df_hz: f64,
    pub kurtogram: crate::dsp::kurtogram::Kurtogram,
    pub envelope_band: Band,
}
