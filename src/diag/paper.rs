//! The paper's statements of its figures 10 and 11, measured on the analyses of three rigs
//! of one seed: good bearings, a localized and an extended inner-race fault (the record is
//! docs/calibration.md; `examples/paper_figures.rs` prints and draws it).
//!
//! Each figure compares a faulty rig with the good one: the rigs share their seed, so a band
//! a fault does not reach reads 0 dB. [`simulate_rigs`] makes the three rigs of one
//! configuration in process; [`measure`] is pure.

use super::{Analysis, Analyzer, GearTeeth, Signal, Thresholds};
use crate::config::{FaultKind, RigConfig};
use crate::daq::{Daq, DaqError};
use crate::dsp::scf::{db_difference, slice};
use crate::dsp::{DspError, Plans};
use crate::rig::BearingGeometry;

/// What can stop the three rigs: the model's error, or the analysis's.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    #[error("the {fault} rig: {source}")]
    Model {
        fault: &'static str,
        source: DaqError,
    },
    #[error("the {fault} rig's analysis: {source}")]
    Analysis {
        fault: &'static str,
        source: DspError,
    },
}

/// The three rigs of one configuration (its seed and settings): good bearings, a localized
/// and an extended inner-race fault from t = 0, each analysed as `diagnose` does.
pub struct Rigs {
    pub good: Analysis,
    pub localized: Analysis,
    pub extended: Analysis,
    /// the extended rig's signal (its rate, speed and geometry)
    pub signal: Signal,
}

impl Rigs {
    /// The statements measured on these rigs.
    pub fn measure(&self, plans: &mut Plans) -> Result<PaperMeasures, DspError> {
        let s = &self.signal;
        let bpfi = s.orders.at(s.shaft_speed_hz).bpfi;
        measure(
            plans,
            &self.good,
            &self.localized,
            &self.extended,
            s.sample_rate_hz,
            bpfi,
        )
    }
}

/// `seconds` of the first sensor of `cfg`, with `fault.kind` set to each of the three, in
/// process (one thread per rig).
pub fn simulate_rigs(cfg: &RigConfig, seconds: f64) -> Result<Rigs, PaperError> {
    let one = |kind: FaultKind| -> Result<(Analysis, Signal), PaperError> {
        let fault = kind.as_str();
        let model = |source| PaperError::Model { fault, source };
        let mut cfg = cfg.clone();
        cfg.fault.kind = kind;
        let mut daq = Daq::new(&cfg).map_err(model)?;
        let n = (seconds * cfg.daq.sample_rate_hz) as usize;
        let mut x = Vec::with_capacity(n);
        while x.len() < n {
            let b = daq.next_block().map_err(model)?;
            x.extend(b.channels[0].samples.iter().map(|&v| v as f64));
        }
        let signal = Signal {
            samples: x,
            sample_rate_hz: cfg.daq.sample_rate_hz,
            shaft_speed_hz: cfg.rig.shaft_speed_hz,
            band_top_hz: None,
            orders: BearingGeometry::from_config(&cfg.bearing).orders(),
            gears: GearTeeth::of(&cfg),
        };
        let a = Analyzer::new(Thresholds::default())
            .analyse(&signal)
            .map_err(|source| PaperError::Analysis { fault, source })?;
        Ok((a, signal))
    };
    let (good, localized, extended) = std::thread::scope(|s| {
        let g = s.spawn(|| one(FaultKind::None));
        let l = s.spawn(|| one(FaultKind::InnerLocalized));
        let e = one(FaultKind::InnerExtended);
        // a panic in a rig's thread is a bug: it goes on as one
        let join = |h: std::thread::ScopedJoinHandle<
            '_,
            Result<(Analysis, Signal), PaperError>,
        >| { h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)) };
        (join(g), join(l), e)
    });
    let (extended, signal) = extended?;
    Ok(Rigs {
        good: good?.0,
        localized: localized?.0,
        extended,
        signal,
    })
}

/// The bands the statements are about, Hz: 0.2–0.5 / 0.5–2 / 2–5 / 5–12 / 12–20 kHz.
pub const BANDS_HZ: [(f64, f64); 5] = [
    (200.0, 500.0),
    (500.0, 2000.0),
    (2000.0, 5000.0),
    (5000.0, 12000.0),
    (12000.0, 20000.0),
];

/// Bins of the moving mean the maximum and the continuity are read on: about 500 Hz at
/// 48 kHz (single bins would make both noisy).
const SMOOTHING_BINS: usize = 11;

/// What the paper says of its figures 10 and 11, measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperMeasures {
    /// Figure 10: the extended fault's residual coherence at α = shaft speed, the mean over
    /// each of [`BANDS_HZ`].
    pub coherence_band_means: [f64; 5],
    /// The same for the good bearing: the estimator's floor.
    pub good_coherence_band_means: [f64; 5],
    /// "The SCF is continuous": where, from 0.2 kHz up, the smoothed coherence first falls
    /// below twice the good bearing's, Hz (NaN if it never does).
    pub continuous_to_hz: f64,
    /// The share of 0.5–5 kHz where the smoothed coherence is above twice the good
    /// bearing's (1 = continuous over the whole band).
    pub continuous_share_500_to_5000_hz: f64,
    /// "Its highest value near 3 kHz": where the smoothed coherence peaks above 0.2 kHz, Hz.
    pub maximum_hz: f64,
    /// "Also showing at 15 kHz": the coherence's mean over 14–16 kHz against the good
    /// bearing's.
    pub at_15_khz_over_good: f64,
    /// "The second and third harmonics … as well as the BPFI … show, but with small
    /// values": the peak coherence of the residual over 0.2–20 kHz at α = Ω, 2Ω, 3Ω, BPFI.
    pub peaks_1x_2x_3x_bpfi: [f64; 4],
    /// Figure 11a: raw α = 0, the median dB against the good bearing over each band.
    pub raw_db_localized: [f64; 5],
    pub raw_db_extended: [f64; 5],
    /// Figure 11b: the residual at α = shaft speed, likewise.
    pub residual_shaft_db_localized: [f64; 5],
    pub residual_shaft_db_extended: [f64; 5],
}

fn band(v: &[f64], df: f64, (lo, hi): (f64, f64)) -> &[f64] {
    let a = ((lo / df) as usize).max(1).min(v.len());
    let b = ((hi / df) as usize).min(v.len()).max(a);
    &v[a..b]
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(f64::NAN)
}

fn smooth(v: &[f64], w: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| mean(&v[i.saturating_sub(w / 2)..(i + w / 2 + 1).min(v.len())]))
        .collect()
}

fn per_band(v: &[f64], df: f64, f: impl Fn(&[f64]) -> f64) -> [f64; 5] {
    BANDS_HZ.map(|b| f(band(v, df, b)))
}

/// The statements measured on `good`, `localized` and `extended`, the analyses of three
/// rigs of one seed at `sample_rate_hz`; `bpfi_hz` is the rig's inner-race ball-pass
/// frequency. The peaks at 2Ω, 3Ω and BPFI are slices of the extended fault's residual
/// made here.
pub fn measure(
    plans: &mut Plans,
    good: &Analysis,
    localized: &Analysis,
    extended: &Analysis,
    sample_rate_hz: f64,
    bpfi_hz: f64,
) -> Result<PaperMeasures, DspError> {
    let coh = &extended.residual_shaft.coherence;
    let floor = &good.residual_shaft.coherence;
    let df = extended.residual_shaft.df_hz;
    let shaft = extended.residual_shaft.alpha_hz;
    let (sm, smf) = (smooth(coh, SMOOTHING_BINS), smooth(floor, SMOOTHING_BINS));
    let from = ((200.0 / df) as usize).min(sm.len());
    let imax = (from..sm.len()).fold(from, |b, i| if sm[i] > sm[b] { i } else { b });
    let continuous_to_hz = (from..sm.len().min(smf.len()))
        .find(|&i| sm[i] < 2.0 * smf[i])
        .map_or(f64::NAN, |i| i as f64 * df);
    let (lo, hi) = (
        (500.0 / df) as usize,
        ((5000.0 / df) as usize).min(sm.len()),
    );
    let above = (lo..hi).filter(|&i| sm[i] >= 2.0 * smf[i]).count();
    let continuous_share_500_to_5000_hz = above as f64 / (hi - lo).max(1) as f64;
    let at_15_khz_over_good =
        mean(band(coh, df, (14_000.0, 16_000.0))) / mean(band(floor, df, (14_000.0, 16_000.0)));
    let nfft = super::slice_nfft(sample_rate_hz);
    let res = &extended.separation.residual[extended.separation.valid_from..];
    let mut peak_at = |alpha: f64| -> Result<f64, DspError> {
        let s = slice(plans, res, sample_rate_hz, alpha, nfft)?;
        Ok(band(&s.coherence, s.df_hz, (200.0, 20_000.0))
            .iter()
            .fold(0.0, |m: f64, &v| m.max(v)))
    };
    let peaks_1x_2x_3x_bpfi = [
        peak_at(shaft)?,
        peak_at(2.0 * shaft)?,
        peak_at(3.0 * shaft)?,
        peak_at(bpfi_hz)?,
    ];
    let db = |a: &Analysis, pick: fn(&Analysis) -> &crate::dsp::scf::Slice| {
        per_band(&db_difference(&pick(a).s, &pick(good).s), df, median)
    };
    Ok(PaperMeasures {
        coherence_band_means: per_band(coh, df, mean),
        good_coherence_band_means: per_band(floor, df, mean),
        continuous_to_hz,
        continuous_share_500_to_5000_hz,
        maximum_hz: imax as f64 * df,
        at_15_khz_over_good,
        peaks_1x_2x_3x_bpfi,
        raw_db_localized: db(localized, |a| &a.raw_alpha0),
        raw_db_extended: db(extended, |a| &a.raw_alpha0),
        residual_shaft_db_localized: db(localized, |a| &a.residual_shaft),
        residual_shaft_db_extended: db(extended, |a| &a.residual_shaft),
    })
}
