//! The shaft speed the analysis uses, one algorithm for a live stream and a bag: measured
//! from the tacho pulses alone, as on a real rig (a simulator's state message gives the
//! geometry and the ground truth, never the speed). The median pulse spacing is robust to a
//! missed or a doubled pulse; over a stretch, [`SpeedReport`] also says whether the speed
//! varies enough to analyse in the angle domain.

use std::collections::VecDeque;

/// Mean shaft speed, Hz, from tacho pulse positions (fractional sample indices, any order),
/// or None with fewer than three distinct pulses.
pub fn speed_from_pulses(
    positions: &[f64],
    sample_rate_hz: f64,
    pulses_per_rev: u32,
) -> Option<f64> {
    let mut p: Vec<f64> = positions
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    p.sort_by(|a, b| a.total_cmp(b));
    let mut d: Vec<f64> = p
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.len() < 2 {
        return None;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    let v = sample_rate_hz / (d[d.len() / 2] * pulses_per_rev.max(1) as f64);
    (v.is_finite() && v > 0.0).then_some(v)
}

/// How the analysis treats the speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpeedPath {
    /// constant speed: the signal is analysed in time
    Stationary,
    /// varying speed: the signal is resampled to shaft angle first (computed order tracking)
    AngleDomain,
}

/// Beyond this spread of the per-revolution speeds (max / min - 1) the angle-domain path is
/// taken: at 1 % the fault lines of the envelope spectrum (BPFI at 71 Hz for 10 Hz) smear over
/// 0.7 Hz, several lines of a 10 s record.
pub const VARYING_SPEED: f64 = 0.01;

/// Where the analysed speed came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpeedSource {
    /// measured from the tacho pulses
    #[default]
    Tacho,
    /// the speed an imported recording declared (`rigsim import --speed-rpm / --speed-from`)
    Declared,
    /// estimated from the shaft harmonics of the spectrum, inside the machine's speed range
    Estimated,
    /// given on the command line (`--speed-hz`)
    Given,
}

impl SpeedSource {
    pub fn as_str(self) -> &'static str {
        match self {
            SpeedSource::Tacho => "tacho",
            SpeedSource::Declared => "declared",
            SpeedSource::Estimated => "estimated from the spectrum",
            SpeedSource::Given => "given (--speed-hz)",
        }
    }
}

/// The speed a stretch of tacho pulses measures.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpeedReport {
    pub source: SpeedSource,
    /// mean speed over the stretch (revolutions / time), Hz
    pub mean_hz: f64,
    /// slowest and fastest revolution, Hz
    pub min_hz: f64,
    pub max_hz: f64,
    pub path: SpeedPath,
}

impl SpeedReport {
    /// From sorted pulse positions (sample indices): None with fewer than three pulses.
    pub fn measure(pulses: &[f64], sample_rate_hz: f64, pulses_per_rev: u32) -> Option<Self> {
        let ppr = pulses_per_rev.max(1) as usize;
        let median = speed_from_pulses(pulses, sample_rate_hz, pulses_per_rev)?;
        let per_rev: Vec<f64> = pulses
            .iter()
            .step_by(ppr)
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| sample_rate_hz / (w[1] - w[0]))
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        if per_rev.len() < 2 {
            return Some(SpeedReport {
                source: SpeedSource::Tacho,
                mean_hz: median,
                min_hz: median,
                max_hz: median,
                path: SpeedPath::Stationary,
            });
        }
        let (lo, hi) = per_rev
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        // a missed or doubled pulse halves or doubles one revolution's speed: that is a
        // damaged tacho, not a varying speed, so the median-based speed stands
        // (against its neighbours: over a run-up the speed itself may triple)
        let damaged = (0..per_rev.len()).any(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(per_rev.len() - 1));
            let around = 0.5 * (per_rev[a] + per_rev[b]);
            (per_rev[k] / around - 1.0).abs() > 0.3
        });
        let varying = !damaged && hi / lo - 1.0 > VARYING_SPEED;
        let first = pulses[0];
        let last = pulses[(per_rev.len()) * ppr];
        let mean = if damaged {
            median
        } else {
            per_rev.len() as f64 * sample_rate_hz / (last - first)
        };
        Some(SpeedReport {
            source: SpeedSource::Tacho,
            mean_hz: mean,
            min_hz: lo,
            max_hz: hi,
            path: if varying {
                SpeedPath::AngleDomain
            } else {
                SpeedPath::Stationary
            },
        })
    }
}

impl SpeedReport {
    /// A constant speed from elsewhere than a tacho: analysed in time.
    pub fn constant(speed_hz: f64, source: SpeedSource) -> Self {
        SpeedReport {
            source,
            mean_hz: speed_hz,
            min_hz: speed_hz,
            max_hz: speed_hz,
            path: SpeedPath::Stationary,
        }
    }
}

/// Shaft harmonics used by [`estimate_from_spectrum`].
const HARMONICS: usize = 4;

/// The shaft speed a stretch's spectrum shows, inside `range_hz`: the fundamental whose
/// first [`HARMONICS`] lines stand highest over their neighbourhoods (a harmonic sum of log
/// ratios, so one strong line elsewhere cannot win alone). None when no candidate's lines
/// stand out (their mean is under 3x the local median). The resolution is the record's
/// (0.1 Hz for 10 s); a mains line at twice a speed near half the mains frequency can pull
/// the estimate, which is why a declared or measured speed is preferred.
pub fn estimate_from_spectrum(
    plans: &mut crate::dsp::Plans,
    x: &[f64],
    sample_rate_hz: f64,
    range_hz: [f64; 2],
) -> Option<f64> {
    let n = x.len();
    if n < 1024 || !(range_hz[0] > 0.0 && range_hz[1] > range_hz[0]) {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let w = crate::dsp::window::hann(n);
    let mut buf: Vec<f64> = x.iter().zip(&w).map(|(v, w)| (v - mean) * w).collect();
    let fft = plans.real.plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    fft.process(&mut buf, &mut spec).ok()?;
    let mag: Vec<f64> = spec.iter().map(|c| c.norm()).collect();
    let df = sample_rate_hz / n as f64;
    let top = HARMONICS as f64 * range_hz[1] + 25.0 * df;
    if top >= 0.5 * sample_rate_hz {
        return None;
    }
    let score = |f: f64| -> f64 {
        let mut sum = 0.0;
        for h in 1..=HARMONICS {
            let c = (h as f64 * f / df).round() as usize;
            let peak = mag[c.saturating_sub(1)..=(c + 1).min(mag.len() - 1)]
                .iter()
                .cloned()
                .fold(0.0, f64::max);
            let mut around: Vec<f64> = mag[c.saturating_sub(25)..(c + 26).min(mag.len())].to_vec();
            around.sort_by(f64::total_cmp);
            let med = around[around.len() / 2];
            if med > 0.0 && peak > 0.0 {
                sum += (peak / med).ln();
            }
        }
        sum / HARMONICS as f64
    };
    let step = 0.25 * df;
    let count = ((range_hz[1] - range_hz[0]) / step).ceil() as usize;
    let (best, s) = (0..=count)
        .map(|k| range_hz[0] + k as f64 * step)
        .map(|f| (f, score(f)))
        .fold(
            (0.0, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    (s >= 3.0f64.ln()).then_some(best)
}

/// A stretch made ready for the analysis: in time at a steady speed, at uniform shaft
/// angle where the speed varies. One function for `diagnose` and the live windows.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub samples: Vec<f64>,
    /// the recording's rate, or samples per revolution x mean speed on the angle path
    pub sample_rate_hz: f64,
    pub shaft_speed_hz: f64,
    /// [`crate::diag::Signal::band_top_hz`]
    pub band_top_hz: Option<f64>,
    /// what the pulses measured; its path is the one taken
    pub report: SpeedReport,
    /// why a varying speed was analysed in time after all (too few whole revolutions)
    pub fallback: Option<String>,
}

/// `samples` (from sample 0 of the stretch) with the tacho `pulses` inside it (sorted, in
/// samples from the stretch's start). With fewer than three pulses there is no speed: the
/// samples come back unchanged as the error.
pub fn prepare(
    samples: Vec<f64>,
    pulses: &[f64],
    sample_rate_hz: f64,
    pulses_per_rev: u32,
    resampler: &crate::dsp::order::OrderResampler,
) -> Result<Prepared, Vec<f64>> {
    let Some(mut report) = SpeedReport::measure(pulses, sample_rate_hz, pulses_per_rev) else {
        return Err(samples);
    };
    let stationary = |samples, report: SpeedReport, fallback| Prepared {
        samples,
        sample_rate_hz,
        shaft_speed_hz: report.mean_hz,
        band_top_hz: None,
        report,
        fallback,
    };
    if report.path == SpeedPath::Stationary {
        return Ok(stationary(samples, report, None));
    }
    let n_rev = crate::dsp::order::samples_per_rev_for(pulses, pulses_per_rev);
    Ok(
        match resampler.resample(&samples, pulses, pulses_per_rev, n_rev) {
            Ok(a) => {
                let mean = a.mean_speed_hz(sample_rate_hz);
                Prepared {
                    samples: a.samples,
                    sample_rate_hz: n_rev as f64 * mean,
                    shaft_speed_hz: mean,
                    // an order o is o x mean here and o x speed in the recording
                    band_top_hz: Some(
                        crate::daq::ANTI_ALIAS_PASSBAND * sample_rate_hz * mean
                            / report.max_hz.max(mean),
                    ),
                    report,
                    fallback: None,
                }
            }
            Err(e) => {
                report.path = SpeedPath::Stationary;
                stationary(samples, report, Some(e.to_string()))
            }
        },
    )
}

/// The speed of a live stream, from its most recent tacho pulses.
#[derive(Debug, Clone, Default)]
pub struct SpeedEstimator {
    pulses: VecDeque<f64>,
    sample_rate_hz: f64,
    pulses_per_rev: u32,
}

/// Pulses kept for the median: enough to outvote a few missed ones.
const PULSES_KEPT: usize = 64;

impl SpeedEstimator {
    pub fn new() -> Self {
        Self::default()
    }

    /// One tacho block's pulses.
    pub fn push_tacho(&mut self, sample_rate_hz: f64, pulses_per_rev: u32, positions: &[f64]) {
        if sample_rate_hz != self.sample_rate_hz || pulses_per_rev != self.pulses_per_rev {
            self.pulses.clear();
            self.sample_rate_hz = sample_rate_hz;
            self.pulses_per_rev = pulses_per_rev;
        }
        self.pulses.extend(positions.iter().copied());
        while self.pulses.len() > PULSES_KEPT {
            self.pulses.pop_front();
        }
    }

    /// Forgets the pulses (the stream restarted).
    pub fn restart(&mut self) {
        self.pulses.clear();
    }

    /// The shaft speed, Hz, or None while neither the state nor enough pulses have come.
    pub fn shaft_speed_hz(&self) -> Option<f64> {
        let (a, b) = self.pulses.as_slices();
        speed_from_pulses(&[a, b].concat(), self.sample_rate_hz, self.pulses_per_rev)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A machine's harmonics at 29.3 Hz under noise, with a mains line at 60 Hz beside
    /// them: the estimate is within a bin (0.1 Hz at 10 s) of the speed; white noise alone
    /// has no speed.
    #[test]
    fn the_speed_is_estimated_from_the_shaft_harmonics() {
        use rand::{Rng, SeedableRng};
        let fs = 12_000.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise: Vec<f64> = (0..120_000).map(|_| rng.random_range(-1.0..1.0)).collect();
        let x: Vec<f64> = noise
            .iter()
            .enumerate()
            .map(|(k, n)| {
                let t = k as f64 / fs;
                let tau = std::f64::consts::TAU;
                n + 0.08
                    * ((tau * 29.3 * t).sin()
                        + 0.6 * (tau * 58.6 * t).sin()
                        + 0.4 * (tau * 87.9 * t).sin())
                    + 0.2 * (tau * 60.0 * t).sin()
            })
            .collect();
        let mut plans = crate::dsp::Plans::new();
        let f = estimate_from_spectrum(&mut plans, &x, fs, [24.0, 30.5]).unwrap_or(0.0);
        assert!((f - 29.3).abs() <= 0.1, "{f}");
        assert_eq!(
            estimate_from_spectrum(&mut plans, &noise, fs, [24.0, 30.5]),
            None
        );
    }

    #[test]
    fn median_spacing_survives_a_missed_pulse() {
        // 10 Hz at 48 kHz, one pulse per revolution, the fourth pulse missing
        let p: Vec<f64> = [0, 1, 2, 4, 5, 6]
            .iter()
            .map(|&k| 123.25 + 4800.0 * k as f64)
            .collect();
        let v = speed_from_pulses(&p, 48_000.0, 1).unwrap_or(0.0);
        assert!((v - 10.0).abs() < 1e-12, "{v}");
        // two pulses per revolution halve the spacing, not the speed
        let p2: Vec<f64> = (0..6).map(|k| 2400.0 * k as f64).collect();
        let v2 = speed_from_pulses(&p2, 48_000.0, 2).unwrap_or(0.0);
        assert!((v2 - 10.0).abs() < 1e-12, "{v2}");
        assert_eq!(speed_from_pulses(&[0.0, 4800.0], 48_000.0, 1), None);
    }

    #[test]
    fn the_live_speed_comes_from_the_recent_pulses() {
        let mut s = SpeedEstimator::new();
        assert_eq!(s.shaft_speed_hz(), None);
        for k in 0..3 {
            s.push_tacho(48_000.0, 1, &[k as f64 * 4000.0]);
        }
        let v = s.shaft_speed_hz().unwrap_or(0.0);
        assert!((v - 12.0).abs() < 1e-12, "{v}");
        // a new speed replaces the old once its pulses are the majority of those kept
        for k in 3..(3 + PULSES_KEPT) {
            s.push_tacho(48_000.0, 1, &[8_000.0 + (k - 2) as f64 * 4800.0]);
        }
        let v = s.shaft_speed_hz().unwrap_or(0.0);
        assert!((v - 10.0).abs() < 1e-12, "{v}");
        s.restart();
        assert_eq!(s.shaft_speed_hz(), None);
    }

    /// A run-up's revolutions vary: the angle-domain path; a steady tacho: stationary; a
    /// missed pulse is a damaged tacho, not a varying speed.
    #[test]
    fn the_report_tells_a_varying_speed_from_a_missed_pulse() {
        let fs = 48_000.0;
        let ramp: Vec<f64> = (0..100)
            .map(|k: i32| (-6.0 + (36.0 + 2.4 * k as f64).sqrt()) / 1.2 * fs)
            .collect();
        let r = SpeedReport::measure(&ramp, fs, 1).unwrap_or_else(|| panic!("pulses"));
        assert_eq!(r.path, SpeedPath::AngleDomain);
        assert!(r.min_hz > 6.0 && r.max_hz < 17.0, "{r:?}");
        let steady: Vec<f64> = (0..50).map(|k| 7.5 + 4800.0 * k as f64).collect();
        let r = SpeedReport::measure(&steady, fs, 1).unwrap_or_else(|| panic!("pulses"));
        assert_eq!(r.path, SpeedPath::Stationary);
        assert!((r.mean_hz - 10.0).abs() < 1e-9);
        let missed: Vec<f64> = steady
            .iter()
            .copied()
            .filter(|&p| p != 7.5 + 4800.0 * 20.0)
            .collect();
        let r = SpeedReport::measure(&missed, fs, 1).unwrap_or_else(|| panic!("pulses"));
        assert_eq!(r.path, SpeedPath::Stationary);
        assert!((r.mean_hz - 10.0).abs() < 1e-9, "{r:?}");
    }
}
