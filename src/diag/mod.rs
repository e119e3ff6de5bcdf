//! The paper's diagnostic procedure on a stretch of signal, pure: DRS separation, spectral
//! correlation at alpha = 0 and alpha = shaft speed, envelope analysis in the kurtogram's
//! band, and a verdict from self-normalized indicators (plus dB comparisons with a baseline).
//!
//! The parts, each pure and tested on its own: [`input`] (a bag's blocks into a signal),
//! [`assembler`] (a live stream's blocks into windows), [`speed`] (the shaft speed, one
//! algorithm for both), [`Analyzer`] (the procedure, prepared once and run every window),
//! [`Monitor`] (verdicts into an alarm with hysteresis), [`findings`] (the channels compared:
//! which component is failing), [`paper`] (the paper's statements of its figures 10 and 11
//! measured); [`pipeline`] runs the offline
//! `diagnose` on a bag and writes its report. A new indicator goes into [`Indicators`] and
//! [`analyzer`]; a new verdict into [`Verdict`] and [`decide`].

use crate::dsp::drs::Separation;
pub use crate::dsp::gear_metrics::GearIndicators;
use crate::dsp::kurtogram::Band;
use crate::dsp::scf::Slice;
use crate::rig::BearingOrders;
use serde::Serialize;

pub mod analyzer;
pub mod assembler;
pub mod findings;
pub mod input;
pub mod live;
pub mod live_rig;
pub mod monitor;
pub mod paper;
pub mod pipeline;
pub mod quality;
pub mod size;
pub mod size_trend;
pub mod speed;
mod verdict;

pub use analyzer::{
    Analyzer, compare, confidence, decide, decide_gear, masked_gears, min_samples, slice_nfft,
};
pub use monitor::{AlarmState, Hysteresis, Monitor};
pub use verdict::{FaultClass, Verdict};

/// A stretch of one accelerometer channel with what the analysis needs to know of the rig.
#[derive(Debug, Clone)]
pub struct Signal {
    pub samples: Vec<f64>,
    pub sample_rate_hz: f64,
    pub shaft_speed_hz: f64,
    /// the watched bearing's defect orders, as multiples of `shaft_speed_hz` (the reference
    /// shaft's; a bearing on another shaft has its shaft's ratio applied)
    pub orders: BearingOrders,
    /// the gears' teeth (the tacho's shaft carries the pinion); None without gears (the
    /// bearing bench): no gear indicators
    pub gears: Option<GearTeeth>,
    /// the highest frequency, Hz at `sample_rate_hz`, that carries the sensor throughout:
    /// None for a recording analysed in time (the anti-alias passband); on the angle path,
    /// the passband at the fastest revolution (above it the orders hold signal only while
    /// the shaft turns slowly)
    pub band_top_hz: Option<f64>,
}

pub use crate::machine::GearTeeth;

/// Thresholds of the verdict (defaults set on simulated runs whose seeds the tests do not use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// SES peak at BPFI or BPFO over the SES median, for a localized fault.
    pub ses_ratio: f64,
    /// Mean 10 ms kurtosis of the residual above which it counts as impulsive.
    pub impulsive_kurtosis: f64,
    /// Mean cyclic coherence of the residual at alpha = shaft speed over its value at
    /// non-harmonic alphas, for an extended fault...
    pub coherence_ratio: f64,
    /// ... with the residual's power modulated once per revolution: its whole kurtosis at
    /// least this much above its mean 10 ms kurtosis (Gaussian noise switched on and off
    /// with duty d has kurtosis 3 / d, and each 10 ms of it stays near 3). The paper's
    /// mechanism does that (the rough patch turns through the load zone): 2.9-4.1 above on
    /// simulated extended faults (tuning seeds 9101-9102). A healthy real machine is
    /// cyclostationary at its shaft speed too (unbalance, misalignment, the motor) but its
    /// residual stays Gaussian over the revolution: 0.2 above on CWRU's healthy record 97,
    /// 0.6-0.8 on two records the published benchmark cannot diagnose. A ball spall, whose
    /// impacts come and go with the cage, is bursty by the same measure.
    pub modulation_kurtosis: f64,
    /// Cyclic coherence ratio beyond which a residual without any fault's signature is
    /// still `abnormal` (twice the extended fault's)
    pub abnormal_coherence_ratio: f64,
    /// FM4 of a shaft's synchronous average above which a tooth has a local fault. Set
    /// between the two populations of the tuning runs (3, 5, 6 and 10 s records, seeds
    /// 6611-6748): every average without a tooth fault (good rigs at constant speed,
    /// through a run-up and a load step, every bearing fault, the unfaulty shaft of a
    /// 32:40 pair) stayed at or below 5.6 (mean 3.4); the default 2 mm crack at or above
    /// 7.4 in 3 s records, 9.2 in 5 s and 10.2 in 10 s (median 15). A 1 mm crack
    /// (2.7-7.9) is mostly below it...
    pub gear_fm4: f64,
    /// ... or, beside an inner-race finding on the channel, this: the inner race turns
    /// with the shaft, so its fault leaves a shaft-synchronous trace that a tooth's event
    /// must clearly exceed (the largest seen is 5.5, with a 200 N m load; set when it was
    /// 8.5, and kept: a crack beside a bearing fault reads about 3, so a lower value would
    /// find no more cracks, only risk more false ones)
    pub gear_fm4_beside_inner_race: f64,
    /// ... when the event repeats: the correlation of the even and the odd revolutions'
    /// difference signals. A tooth's event repeats (0.7-1.0 on the tuning runs from a 1 mm
    /// crack up); what is left of an inner-race spall's impacts, whose strength the shaft's
    /// angle modulates, reached 0.4 there
    pub gear_repeatability: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            ses_ratio: 8.0,
            impulsive_kurtosis: 4.0,
            coherence_ratio: 2.5,
            modulation_kurtosis: 1.5,
            abnormal_coherence_ratio: 5.0,
            gear_fm4: 6.5,
            gear_fm4_beside_inner_race: 15.0,
            gear_repeatability: 0.6,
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
    /// a ball spall strikes both races once per ball revolution: twice the ball spin
    pub ses_ratio_2bsf: f64,
    /// the mean of 2 x BSF - FTF and 2 x BSF + FTF: the ball's load changes as the cage
    /// carries it through the load zone
    pub ses_ratio_2bsf_sidebands: f64,
    /// the cage's line (FTF)
    pub ses_ratio_ftf: f64,
    /// false where 2 x BSF falls within the lines' tolerance of an inner-race sideband
    /// (BPFI +- 1 or 2 shaft orders) or a BPFO harmonic (1-3): a race spall then raises it
    /// too (the Koyo 1205's 2 x BSF is 5.17 orders, its BPFI - 2 x shaft 5.12)
    pub ball_line_distinct: bool,
    pub ses_ratio_shaft: f64,
    pub coherence_at_shaft: f64,
    pub coherence_floor: f64,
    pub coherence_ratio: f64,
    pub envelope_band_hz: [f64; 2],
    pub envelope_band_kurtosis: f64,
    /// the gear indicators of the input shaft's synchronous average: the pinion's (and the
    /// gear's too when both shafts turn at one speed); None without gears
    pub pinion: Option<GearIndicators>,
    /// those of the output shaft's average, the gear's; None when it is the input shaft's
    pub gear: Option<GearIndicators>,
}

#[cfg(test)]
impl Indicators {
    /// A good bearing's indicators without gear averages, for the decisions' tests to
    /// change one field at a time.
    pub(crate) fn quiet() -> Self {
        Indicators {
            residual_local_kurtosis: 3.0,
            residual_kurtosis: 3.0,
            ses_ratio_bpfi: 1.0,
            ses_ratio_bpfi_sidebands: 1.0,
            ses_ratio_bpfo: 1.0,
            ses_ratio_2bsf: 1.0,
            ses_ratio_2bsf_sidebands: 1.0,
            ses_ratio_ftf: 1.0,
            ball_line_distinct: true,
            ses_ratio_shaft: 1.0,
            coherence_at_shaft: 0.03,
            coherence_floor: 0.03,
            coherence_ratio: 1.0,
            envelope_band_hz: [8000.0, 16000.0],
            envelope_band_kurtosis: 3.0,
            pinion: None,
            gear: None,
        }
    }

    /// The same with an input-shaft average of this FM4 and repeatability.
    pub(crate) fn with_pinion(fm4: f64, repeatability: f64) -> Self {
        Indicators {
            pinion: Some(GearIndicators {
                fm4,
                na4: 3.0,
                ser: 0.1,
                event_angle_deg: 0.0,
                repeatability,
                revolutions: 100,
            }),
            ..Indicators::quiet()
        }
    }
}

/// How sure a verdict is: how far its deciding indicator stands past its threshold (for
/// `good`, how far the closest fault's stays below; for a rule of two conditions, the
/// weaker one's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Confidence {
    /// `high` (a margin of 2 or more), `medium` (1.3 or more) or `low`; `abnormal` and
    /// invalid data are always `low`: they name no fault
    pub level: &'static str,
    pub margin: f64,
}

impl Confidence {
    pub fn of_margin(margin: f64) -> Self {
        Confidence {
            level: if margin >= 2.0 {
                "high"
            } else if margin >= 1.3 {
                "medium"
            } else {
                "low"
            },
            margin,
        }
    }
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

/// What a finding is about, as far as one channel can tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    /// a bearing: which one, only a comparison of the channels can say
    Bearing,
    Pinion,
    Gear,
    /// a tooth of one of the two gears of a pair whose shafts turn at one speed: the
    /// synchronous averages of both are the same, so vibration cannot tell which
    PinionOrGear,
}

impl Component {
    /// The name in `summary.json` (`bearing` until a channel's bearing names it).
    pub fn as_str(self) -> &'static str {
        match self {
            Component::Bearing => "bearing",
            Component::Pinion => "pinion",
            Component::Gear => "gear",
            Component::PinionOrGear => "pinion-or-gear",
        }
    }
}

/// One fault one channel's analysis found.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFinding {
    pub fault: Verdict,
    pub component: Component,
    pub reason: String,
}

/// A gear a channel could not check: a bearing fault it found fills the shaft's
/// synchronous average, so a tooth fault there would not show (see
/// [`masked_gears`](analyzer::masked_gears)).
#[derive(Debug, Clone, PartialEq)]
pub struct MaskedGear {
    pub component: Component,
    pub reason: String,
}

impl std::fmt::Display for MaskedGear {
    /// As the verdict's reason and /diagnostics say it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} not checked: {}",
            self.component.as_str(),
            self.reason
        )
    }
}

/// Everything the analysis produced (curves for the figures, numbers for the summary).
#[derive(Debug, Clone)]
pub struct Analysis {
    /// the most severe finding's verdict (good without findings)
    pub verdict: Verdict,
    pub reason: String,
    /// every fault found: a bearing's and a gear tooth's may be found together
    pub findings: Vec<LocalFinding>,
    /// the gears this channel could not check beside its bearing finding
    pub gear_masked: Vec<MaskedGear>,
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
