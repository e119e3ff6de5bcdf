//! The paper's diagnostic procedure on a stretch of signal, pure: DRS separation, spectral
//! correlation at alpha = 0 and alpha = shaft speed, envelope analysis in the kurtogram's
//! band, and a verdict from self-normalized indicators (plus dB comparisons with a baseline).

use crate::dsp::DspError;
use crate::dsp::drs::{DrsParams, Separation, drs};
use crate::dsp::envelope::{bandpass_fft, squared_envelope_spectrum};
use crate::dsp::kurtogram::{Band, kurtogram};
use crate::dsp::scf::{Slice, db_difference, slice};
use crate::dsp::stats::kurtosis;
use crate::rig::{BearingGeometry, BearingOrders};
use serde::Serialize;

pub mod input;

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

/// The verdict strings of `summary.json`.
pub const VERDICTS: [&str; 4] = [
    "good",
    "inner-localized",
    "outer-localized",
    "inner-extended",
];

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
    pub verdict: &'static str,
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

/// Slice resolution: 1024 bins at 48 kHz (47 Hz), enough averages in a few seconds.
pub fn slice_nfft(fs: f64) -> usize {
    ((fs / 48_000.0 * 1024.0) as usize)
        .next_power_of_two()
        .max(64)
}

/// Shortest signal the procedure accepts: DRS's need, and at least 2 s for the envelope.
pub fn min_samples(fs: f64) -> usize {
    DrsParams::for_rate(fs).min_len().max((2.0 * fs) as usize)
}

fn ses_ratio(ses: &[f64], df: f64, f: f64, tol_frac: f64) -> f64 {
    let tol = (f * tol_frac).max(2.0 * df);
    let lo = ((f - tol) / df).floor().max(1.0) as usize;
    let hi = (((f + tol) / df).ceil() as usize).min(ses.len() - 1);
    if lo > hi {
        return 0.0;
    }
    let peak = ses[lo..=hi].iter().cloned().fold(0.0, f64::max);
    let top = ((500.0 / df) as usize).min(ses.len());
    let mut v = ses[1.min(top)..top].to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let med = v.get(v.len() / 2).cloned().unwrap_or(0.0);
    if med > 0.0 { peak / med } else { 0.0 }
}

fn local_kurtosis(x: &[f64], w: usize) -> f64 {
    let k: Vec<f64> = x.chunks_exact(w).map(kurtosis).collect();
    if k.is_empty() {
        return kurtosis(x);
    }
    k.iter().sum::<f64>() / k.len() as f64
}

fn band_mean_coherence(s: &Slice, lo: f64, hi: f64) -> f64 {
    let a = (lo / s.df_hz) as usize;
    let b = ((hi / s.df_hz) as usize).min(s.coherence.len());
    s.coherence[a..b].iter().sum::<f64>() / (b - a).max(1) as f64
}

fn band_mean_db(d: &[f64], df: f64, lo: f64, hi: f64) -> f64 {
    let a = ((lo / df) as usize).max(1);
    let b = ((hi / df) as usize).min(d.len());
    d[a..b].iter().sum::<f64>() / (b - a).max(1) as f64
}

/// Runs the procedure on `sig`.
pub fn analyse(sig: &Signal, th: &Thresholds) -> Result<Analysis, DspError> {
    let fs = sig.sample_rate_hz;
    let need = min_samples(fs);
    if sig.samples.len() < need {
        return Err(DspError::TooShort {
            method: "the diagnosis (DRS and envelope analysis)",
            need,
            have: sig.samples.len(),
        });
    }
    let sep = drs(&sig.samples, &DrsParams::for_rate(fs))?;
    let v = sep.valid_from;
    let raw = &sig.samples[v..];
    let res = &sep.residual[v..];
    let nfft = slice_nfft(fs);
    let shaft = sig.shaft_speed_hz;
    let raw_alpha0 = slice(raw, fs, 0.0, nfft)?;
    let raw_shaft = slice(raw, fs, shaft, nfft)?;
    let residual_alpha0 = slice(res, fs, 0.0, nfft)?;
    let residual_shaft = slice(res, fs, shaft, nfft)?;
    // the estimator floor: cyclic coherence at alphas that are no harmonic of the shaft nor
    // a bearing frequency (irrational multiples of the shaft speed). Both are averaged over
    // 0.5-5 kHz, where an extended fault's cyclostationarity lies (the paper's figure 11d);
    // the band above only dilutes it.
    let (lo, hi) = (500.0, 5000.0f64.min(0.45 * fs));
    let coh = band_mean_coherence(&residual_shaft, lo, hi);
    let mut floor = 0.0;
    for m in [0.618_034, std::f64::consts::SQRT_2, std::f64::consts::E] {
        floor += band_mean_coherence(&slice(res, fs, shaft * m, nfft)?, lo, hi) / 3.0;
    }
    let kg = kurtogram(res, fs, 6)?;
    let orders = sig.geometry.orders().at(shaft);
    // envelope band: the kurtogram's, unless it finds nothing impulsive (then the band
    // above the gear-dominated range)
    // (wide enough to carry BPFI with its sidebands)
    let band =
        if kg.best.kurtosis > 0.5 && kg.best.f_high_hz - kg.best.f_low_hz >= 4.0 * orders.bpfi {
            kg.best
        } else {
            Band {
                level: 0.0,
                index: 0,
                f_low_hz: 5_000.0f64.min(0.2 * fs),
                f_high_hz: 0.46 * fs,
                kurtosis: 0.0,
            }
        };
    let ses = squared_envelope_spectrum(&bandpass_fft(res, fs, band.f_low_hz, band.f_high_hz));
    let df = fs / res.len() as f64;
    let tol = 0.015; // slip smears the lines by 1-2 %
    let bpfi = ses_ratio(&ses, df, orders.bpfi, tol);
    let side = 0.5
        * (ses_ratio(&ses, df, orders.bpfi - shaft, tol)
            + ses_ratio(&ses, df, orders.bpfi + shaft, tol));
    let bpfo = ses_ratio(&ses, df, orders.bpfo, tol);
    let bsf2 = ses_ratio(&ses, df, 2.0 * orders.bsf, tol);
    let sh = ses_ratio(&ses, df, shaft, 0.005);
    let lk = local_kurtosis(res, (0.01 * fs) as usize);
    let ind = Indicators {
        residual_local_kurtosis: lk,
        residual_kurtosis: kurtosis(res),
        ses_ratio_bpfi: bpfi,
        ses_ratio_bpfi_sidebands: side,
        ses_ratio_bpfo: bpfo,
        ses_ratio_2bsf: bsf2,
        ses_ratio_shaft: sh,
        coherence_at_shaft: coh,
        coherence_floor: floor,
        coherence_ratio: if floor > 0.0 { coh / floor } else { 0.0 },
        envelope_band_hz: [band.f_low_hz, band.f_high_hz],
        envelope_band_kurtosis: band.kurtosis,
    };
    let (verdict, reason) = decide(&ind, th);
    Ok(Analysis {
        verdict,
        reason,
        indicators: ind,
        orders,
        separation: sep,
        raw_alpha0,
        raw_shaft,
        residual_alpha0,
        residual_shaft,
        ses,
        ses_df_hz: df,
        kurtogram: kg,
        envelope_band: band,
    })
}

/// The decision: a localized fault is impulsive and shows its ball-pass frequency in the
/// envelope; an extended fault is not impulsive but its residual is cyclostationary at the
/// shaft speed; otherwise the bearing is good.
pub fn decide(i: &Indicators, th: &Thresholds) -> (&'static str, String) {
    let impulsive = i.residual_local_kurtosis >= th.impulsive_kurtosis;
    if impulsive && (i.ses_ratio_bpfi >= th.ses_ratio || i.ses_ratio_bpfo >= th.ses_ratio) {
        if i.ses_ratio_bpfi >= i.ses_ratio_bpfo {
            return (
                "inner-localized",
                format!(
                    "impulsive residual (kurtosis {:.1}) with BPFI {:.1}x the envelope median (sidebands {:.1}x)",
                    i.residual_local_kurtosis, i.ses_ratio_bpfi, i.ses_ratio_bpfi_sidebands
                ),
            );
        }
        return (
            "outer-localized",
            format!(
                "impulsive residual (kurtosis {:.1}) with BPFO {:.1}x the envelope median",
                i.residual_local_kurtosis, i.ses_ratio_bpfo
            ),
        );
    }
    if i.coherence_ratio >= th.coherence_ratio {
        return (
            "inner-extended",
            format!(
                "residual cyclostationary at the shaft speed (coherence {:.3}, {:.1}x its floor) without impulses (kurtosis {:.1})",
                i.coherence_at_shaft, i.coherence_ratio, i.residual_local_kurtosis
            ),
        );
    }
    (
        "good",
        format!(
            "no bearing signature: BPFI {:.1}x, BPFO {:.1}x, shaft-speed coherence {:.1}x its floor, kurtosis {:.1}",
            i.ses_ratio_bpfi, i.ses_ratio_bpfo, i.coherence_ratio, i.residual_local_kurtosis
        ),
    )
}

/// dB differences of the four slices against a baseline analysis.
pub fn compare(a: &Analysis, base: &Analysis, fs: f64) -> Comparison {
    let df = a.raw_alpha0.df_hz;
    let d = |x: &Slice, y: &Slice| db_difference(&x.s, &y.s);
    let (r0, rs, e0, es) = (
        d(&a.raw_alpha0, &base.raw_alpha0),
        d(&a.raw_shaft, &base.raw_shaft),
        d(&a.residual_alpha0, &base.residual_alpha0),
        d(&a.residual_shaft, &base.residual_shaft),
    );
    let top = 0.46 * fs;
    Comparison {
        raw_alpha0_below_5khz_db: band_mean_db(&r0, df, 100.0, 5000.0),
        raw_alpha0_above_5khz_db: band_mean_db(&r0, df, 5000.0, top),
        raw_shaft_below_5khz_db: band_mean_db(&rs, df, 100.0, 5000.0),
        raw_shaft_above_5khz_db: band_mean_db(&rs, df, 5000.0, top),
        residual_alpha0_below_5khz_db: band_mean_db(&e0, df, 100.0, 5000.0),
        residual_alpha0_above_5khz_db: band_mean_db(&e0, df, 5000.0, top),
        residual_shaft_below_5khz_db: band_mean_db(&es, df, 100.0, 5000.0),
        residual_shaft_above_5khz_db: band_mean_db(&es, df, 5000.0, top),
    }
}
