//! Is a stretch of signal fit to be diagnosed? Non-finite samples, a stuck sensor and a
//! clipped one are found here, by sample index, before any analysis: data the analysis cannot
//! trust gets the verdict `invalid-data`, never `good`.

/// A run of identical samples this long (10 ms) is a stuck sensor: a live accelerometer's
/// noise alone moves it by many ADC codes within a sample.
pub const STUCK_S: f64 = 0.01;

/// A signal that sits at its extreme magnitude for two consecutive samples this many times
/// (and in at least this fraction of its samples) is clipped: a continuous-amplitude signal
/// reaches its maximum once, and even a pure tone whose f32 samples repeat its peak value
/// never holds it from one sample to the next; a rail holds it as long as the signal is
/// beyond it.
pub const CLIPPED_MIN_COUNT: usize = 10;
pub const CLIPPED_MIN_FRACTION: f64 = 1e-4;

/// The largest magnitude an accelerometer's signal can have, m/s²: 100,000 g, a shock
/// sensor's range; beyond it the numbers are not an acceleration.
pub const MAX_PLAUSIBLE_M_S2: f64 = 1e6;
/// The smallest rms, m/s²: a nano-g, below any accelerometer's noise floor (denormal or
/// zero-scaled data lands here).
pub const MIN_PLAUSIBLE_RMS_M_S2: f64 = 1e-9;
/// A stretch of at least this many samples that takes at most [`FEW_VALUES`] distinct
/// values is a digital or railed signal (a square wave, an alternating +-1), not a sensor's.
pub const FEW_VALUES_MIN_SAMPLES: usize = 1000;
pub const FEW_VALUES: usize = 4;

/// What is wrong with a stretch, with the stream index of where.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    NonFinite {
        count: usize,
        first_index: u64,
    },
    Stuck {
        from_index: u64,
        samples: usize,
        value: f64,
    },
    Clipped {
        level: f64,
        count: usize,
    },
    Implausible {
        what: String,
    },
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::NonFinite { count, first_index } => write!(
                f,
                "{count} non-finite samples (NaN or inf), the first at sample {first_index}"
            ),
            Problem::Stuck {
                from_index,
                samples,
                value,
            } => write!(
                f,
                "the sensor is stuck at {value} for {samples} samples from sample {from_index}"
            ),
            Problem::Clipped { level, count } => write!(
                f,
                "the signal is clipped: {count} times it holds its extreme magnitude {level} \
                 for two samples"
            ),
            Problem::Implausible { what } => write!(f, "not an accelerometer's signal: {what}"),
        }
    }
}

/// The first problem of `x` (stream index of `x[0]` is `first_index`), or None.
pub fn assess(x: &[f64], first_index: u64, sample_rate_hz: f64) -> Option<Problem> {
    let bad: Vec<usize> = x
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_finite())
        .map(|(i, _)| i)
        .collect();
    if let Some(&i) = bad.first() {
        return Some(Problem::NonFinite {
            count: bad.len(),
            first_index: first_index + i as u64,
        });
    }
    let stuck = ((STUCK_S * sample_rate_hz) as usize).max(2);
    let mut run_start = 0;
    for i in 1..=x.len() {
        if i == x.len() || x[i] != x[run_start] {
            if i - run_start >= stuck {
                return Some(Problem::Stuck {
                    from_index: first_index + run_start as u64,
                    samples: i - run_start,
                    value: x[run_start],
                });
            }
            run_start = i;
        }
    }
    let top = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if top > MAX_PLAUSIBLE_M_S2 {
        return Some(Problem::Implausible {
            what: format!(
                "its magnitude reaches {top:e} m/s^2, beyond an accelerometer's {MAX_PLAUSIBLE_M_S2:e} (100,000 g); check the unit and the scale"
            ),
        });
    }
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    if !x.is_empty() && rms < MIN_PLAUSIBLE_RMS_M_S2 {
        return Some(Problem::Implausible {
            what: format!(
                "its rms is {rms:e} m/s^2, below any accelerometer's noise floor ({MIN_PLAUSIBLE_RMS_M_S2:e}); check the unit and the scale"
            ),
        });
    }
    if x.len() >= FEW_VALUES_MIN_SAMPLES {
        let mut values: Vec<f64> = Vec::with_capacity(FEW_VALUES + 1);
        for &v in x {
            if !values.contains(&v) {
                values.push(v);
                if values.len() > FEW_VALUES {
                    break;
                }
            }
        }
        if values.len() <= FEW_VALUES {
            return Some(Problem::Implausible {
                what: format!(
                    "{} samples take only {} distinct values ({values:?}): a digital or railed signal",
                    x.len(),
                    values.len()
                ),
            });
        }
    }
    let count = x
        .windows(2)
        .filter(|w| w[0].abs() == top && w[1] == w[0])
        .count();
    if top > 0.0
        && count >= CLIPPED_MIN_COUNT
        && count as f64 >= CLIPPED_MIN_FRACTION * x.len() as f64
    {
        return Some(Problem::Clipped { level: top, count });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(n: usize) -> Vec<f64> {
        // a deterministic, aperiodic test signal
        (0..n)
            .map(|i| ((i as f64) * 0.7).sin() + ((i as f64) * 1.3).cos() * 0.5)
            .collect()
    }

    #[test]
    fn a_live_signal_passes_and_each_fault_is_named_where_it_is() {
        let x = noise(48_000);
        assert_eq!(assess(&x, 0, 48_000.0), None);
        let mut nan = x.clone();
        nan[1234] = f64::NAN;
        nan[2000] = f64::INFINITY;
        assert_eq!(
            assess(&nan, 100, 48_000.0),
            Some(Problem::NonFinite {
                count: 2,
                first_index: 1334
            })
        );
        let mut stuck = x.clone();
        stuck[10_000..10_480].iter_mut().for_each(|v| *v = 0.25);
        assert!(matches!(
            assess(&stuck, 0, 48_000.0),
            Some(Problem::Stuck {
                from_index: 10_000,
                samples: 480,
                ..
            })
        ));
        // shorter than 10 ms of identical samples is not stuck
        let mut short = x.clone();
        short[5..400].iter_mut().for_each(|v| *v = 0.25);
        assert_eq!(assess(&short, 0, 48_000.0), None);
        // implausible: 1e30 m/s^2, denormal samples, an alternating +-1
        let mut huge = x.clone();
        huge[7] = 1e30;
        assert!(matches!(
            assess(&huge, 0, 48_000.0),
            Some(Problem::Implausible { .. })
        ));
        let tiny: Vec<f64> = x.iter().map(|v| v * 1e-310).collect();
        assert!(matches!(
            assess(&tiny, 0, 48_000.0),
            Some(Problem::Implausible { .. })
        ));
        let alternating: Vec<f64> = (0..48_000)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        match assess(&alternating, 0, 48_000.0) {
            Some(p @ Problem::Implausible { .. }) => {
                assert!(p.to_string().contains("2 distinct"), "{p}")
            }
            other => panic!("{other:?}"),
        }
        let clipped: Vec<f64> = x.iter().map(|v| v.clamp(-1.2, 1.2)).collect();
        // a pure tone in f32 repeats its peak value, but never on consecutive samples
        let tone: Vec<f64> = (0..144_000)
            .map(|i| (i as f32 * 0.37).sin() as f64)
            .collect();
        assert_eq!(assess(&tone, 0, 48_000.0), None);
        assert!(matches!(
            assess(&clipped, 0, 48_000.0),
            Some(Problem::Clipped { .. })
        ));
        assert!(matches!(
            assess(&vec![0.0; 1000], 0, 48_000.0),
            Some(Problem::Stuck { samples: 1000, .. })
        ));
    }
}
