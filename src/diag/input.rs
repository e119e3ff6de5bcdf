//! From a recording (decoded bag) to an analysable [`Signal`]: continuity, rates, the shaft
//! speed and the bearing geometry, with every problem named.

use super::Signal;
use super::quality::{Problem, assess};
use super::speed::{Prepared, SpeedReport, SpeedSource};
use crate::bag::Recording;
use crate::config::RigConfig;
use crate::machine::{Machine, MachineError};
use crate::msgs::AccelBlock;

#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error(
        "{what} has no rigsim_msgs/msg/AccelBlock messages (topics: {topics}); record the simulator's accel topic"
    )]
    NoAccel { what: String, topics: String },
    #[error(
        "{what}: the longest gap-free stretch has {have} samples, the analysis needs {need}; {gaps}"
    )]
    TooShort {
        what: String,
        have: usize,
        need: usize,
        gaps: String,
    },
    #[error(
        "{what}: block at sample {index} has sample rate {found} Hz, the stream started at {expected} Hz"
    )]
    RateChange {
        what: String,
        index: u64,
        found: f64,
        expected: f64,
    },
    #[error(
        "{what}: no shaft speed: fewer than three tacho pulses inside the analysed stretch (the \
         speed is measured from the tacho, as on a real rig); record the tacho topic, or give \
         the speed with --speed-hz"
    )]
    NoSpeed { what: String },
    #[error(
        "{what}: its state's machine description cannot be used ({source}); give one with --machine FILE"
    )]
    Machine { what: String, source: MachineError },
    #[error(
        "{what}: its state's config_toml is not a complete rigsim configuration ({message}) and it carries no machine description; give the machine with --machine FILE"
    )]
    PartialConfig { what: String, message: String },
    #[error(
        "{what}: the shaft speed {speed_hz:.3} Hz ({by}) is outside the machine's speed range {lo}-{hi} Hz; check the tacho's pulses per revolution or the declared speed, or the machine's speed_range_hz"
    )]
    SpeedOutOfRange {
        what: String,
        speed_hz: f64,
        by: &'static str,
        lo: f64,
        hi: f64,
    },
    #[error(
        "{what}: the analysed stretch holds {revolutions:.2} shaft revolutions at {speed_hz:.3} Hz; at least 3 are needed (a longer recording, or check the tacho)"
    )]
    TooFewRevolutions {
        what: String,
        revolutions: f64,
        speed_hz: f64,
    },
    #[error(
        "{what}: block at sample {index} says its sample rate is {found} Hz; an accelerometer's is 1000 to 1000000 Hz"
    )]
    SampleRate {
        what: String,
        index: u64,
        found: f64,
    },
    #[error(
        "{what}: the tacho block at sample {index} says 0 pulses per revolution; a tacho gives at least 1"
    )]
    PulsesPerRev { what: String, index: u64 },
    #[error("{what} cannot serve as a baseline: {problem}")]
    InvalidBaseline {
        what: String,
        problem: super::quality::Problem,
    },
    #[error(
        "baseline {field} {baseline:.3} differs from the bag's {bag:.3}; compare recordings of one operating point"
    )]
    Mismatch {
        field: &'static str,
        bag: f64,
        baseline: f64,
    },
}

/// The machine a recording was made on, and what else its state declares.
#[derive(Debug, Clone)]
pub struct MachineContext {
    pub machine: Machine,
    /// the speed an imported recording declared (never a simulator's set point: that is
    /// ground truth, and the speed of a simulated run is measured from its tacho)
    pub declared_speed_hz: Option<f64>,
    /// where the description came from, when that needs saying
    pub warning: Option<String>,
}

pub use crate::msgs::IMPORT_CAUSE;

/// The speed an imported recording's state declares (None for a simulator's, whose
/// set point is ground truth, not a measurement).
pub fn declared_speed_hz(st: &crate::msgs::RigState) -> Option<f64> {
    (st.cause == IMPORT_CAUSE && st.shaft_speed_hz.is_finite() && st.shaft_speed_hz > 0.0)
        .then_some(st.shaft_speed_hz)
}

/// The machine of a recording: `given` (`--machine`), else its state's description, else
/// the one its state's simulator configuration implies; without a state, the UNSW rig is
/// assumed and said so. A state whose description or configuration cannot be used is an
/// error naming why, never a silent default.
pub fn machine_of(
    rec: &Recording,
    what: &str,
    given: Option<&Machine>,
) -> Result<MachineContext, InputError> {
    let declared = rec.state.as_ref().and_then(declared_speed_hz);
    let ctx = |machine, warning| MachineContext {
        machine,
        declared_speed_hz: declared,
        warning,
    };
    if let Some(m) = given {
        return Ok(ctx(m.clone(), None));
    }
    let Some(st) = &rec.state else {
        let cfg = RigConfig::default();
        return Ok(ctx(
            Machine::of_config(&cfg),
            Some(format!(
                "{what}: no rig state; assuming the Koyo 1205 geometry and 32:32 gears (the UNSW rig; give another machine with --machine FILE)"
            )),
        ));
    };
    if !st.machine_toml.is_empty() {
        return Machine::from_toml(&st.machine_toml)
            .map(|m| ctx(m, None))
            .map_err(|source| InputError::Machine {
                what: what.into(),
                source,
            });
    }
    match toml::from_str::<RigConfig>(&st.config_toml) {
        Ok(c) => Ok(ctx(Machine::of_config(&c), None)),
        Err(e) => Err(InputError::PartialConfig {
            what: what.into(),
            message: e.message().to_string(),
        }),
    }
}

/// Revolutions a stretch must hold to be diagnosed.
pub const MIN_REVOLUTIONS: f64 = 3.0;

/// How a stretch's speed is found where no tacho says it.
#[derive(Debug, Clone, Copy, Default)]
pub struct SpeedOptions {
    /// `--speed-hz`: overrides every other source
    pub given_hz: Option<f64>,
}

/// A signal with what was noticed while assembling it.
#[derive(Debug, Clone)]
pub struct Assembled {
    pub signal: Signal,
    /// index of the first sample analysed, in the stream
    pub first_sample_index: u64,
    pub warnings: Vec<String>,
    /// true when the state message said which fault it is (simulated ground truth)
    pub truth: Option<String>,
    /// why the signal cannot be diagnosed (stuck, clipped, non-finite), if it cannot
    pub problem: Option<Problem>,
    /// the speed the tacho measured, and whether the signal was resampled to angle
    pub speed: super::speed::SpeedReport,
}

/// The longest run of finite samples, as [start, end).
fn longest_finite(x: &[f64]) -> (usize, usize) {
    let (mut best, mut start) = ((0, 0), 0);
    for i in 0..=x.len() {
        if i == x.len() || !x[i].is_finite() {
            if i - start > best.1 - best.0 {
                best = (start, i);
            }
            start = i + 1;
        }
    }
    best
}

/// Builds the signal of the first sensor from the longest gap-free run of its blocks.
pub fn assemble(
    rec: &Recording,
    what: &str,
    min_samples_at: impl Fn(f64) -> usize,
) -> Result<Assembled, InputError> {
    let m = machine_of(rec, what, None)?;
    let sensor = m.machine.sensors.first().map(|s| s.name.clone());
    let mut a = assemble_blocks(
        rec,
        &rec.accel,
        what,
        min_samples_at,
        &m,
        sensor.as_deref(),
        SpeedOptions::default(),
    )?;
    a.warnings.extend(m.warning);
    Ok(a)
}

/// Builds the signal of one sensor's `accel` blocks (the recording's tacho and state give
/// the speed and the rig) from their longest gap-free run.
///
/// The sensor (`sensor`, a name of the machine's) says which bearing the signal is read
/// for. The speed: `speed.given_hz`, else the tacho, else the declared speed of an
/// imported recording, else (an imported recording that declared none) the spectrum's
/// shaft harmonics; it must lie in the machine's speed range.
pub fn assemble_blocks(
    rec: &Recording,
    accel: &[AccelBlock],
    what: &str,
    min_samples_at: impl Fn(f64) -> usize,
    machine: &MachineContext,
    sensor: Option<&str>,
    speed: SpeedOptions,
) -> Result<Assembled, InputError> {
    let mut warnings = Vec::new();
    let (blocks, fs) = ordered_blocks(rec, accel, what, &mut warnings)?;
    let need = min_samples_at(fs);
    let (samples, first_index) = longest_run(blocks, fs, what, need, &mut warnings)?;
    let (samples, first_index, problem) =
        finite_stretch(samples, first_index, fs, need, what, &mut warnings);
    if let Some(c) = rec.capped {
        warnings.push(format!(
            "{what}: longer than {c} s; the first {c} s were read (the analysis holds at most that)"
        ));
    }
    let m = &machine.machine;
    let bearing = sensor.map_or(0, |n| m.sensor_bearing(n));
    let orders = m.bearing_orders(bearing);
    let (pulses, ppr) = tacho_pulses(rec, first_index, samples.len(), what)?;
    let p = prepare_speed(
        rec,
        machine,
        samples,
        &pulses,
        fs,
        ppr,
        speed,
        what,
        &mut warnings,
    )?;
    check_speed(&p, m, what, &mut warnings)?;
    Ok(Assembled {
        signal: Signal {
            samples: p.samples,
            sample_rate_hz: p.sample_rate_hz,
            shaft_speed_hz: p.shaft_speed_hz,
            band_top_hz: p.band_top_hz,
            orders,
            gears: m.gears(),
        },
        first_sample_index: first_index,
        warnings,
        truth: rec.state.as_ref().map(|s| s.fault_kind.clone()),
        problem,
        speed: p.report,
    })
}

/// The blocks in stream order and their sample rate, which must be an accelerometer's.
fn ordered_blocks<'a>(
    rec: &Recording,
    accel: &'a [AccelBlock],
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<(Vec<&'a AccelBlock>, f64), InputError> {
    if accel.is_empty() {
        return Err(InputError::NoAccel {
            what: what.into(),
            topics: rec
                .topics
                .iter()
                .map(|(t, ty, _)| format!("{t} [{ty}]"))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    if let Some(t) = &rec.truncated {
        warnings.push(format!(
            "{what} ends early or is damaged ({t}); analysed what could be read"
        ));
    }
    let mut blocks: Vec<&AccelBlock> = accel.iter().collect();
    let in_order = blocks
        .windows(2)
        .all(|w| w[0].first_sample_index <= w[1].first_sample_index);
    if !in_order {
        warnings.push(format!(
            "{what}: accel blocks were out of order; sorted by first_sample_index"
        ));
        blocks.sort_by_key(|b| b.first_sample_index);
    }
    let fs = blocks[0].sample_rate_hz;
    let (lo, hi) = crate::msgs::SAMPLE_RATE_RANGE_HZ;
    if !(fs >= lo && fs <= hi) {
        return Err(InputError::SampleRate {
            what: what.into(),
            index: blocks[0].first_sample_index,
            found: fs,
        });
    }
    Ok((blocks, fs))
}

/// The samples of the longest gap-free run of blocks (duplicates dropped), and the stream
/// index of its first sample; at least `need` samples.
fn longest_run(
    blocks: Vec<&AccelBlock>,
    fs: f64,
    what: &str,
    need: usize,
    warnings: &mut Vec<String>,
) -> Result<(Vec<f64>, u64), InputError> {
    let mut runs: Vec<(usize, usize)> = Vec::new(); // [start, end) indices into blocks
    let mut gaps = Vec::new();
    let mut start = 0;
    let mut dup = 0;
    let mut kept: Vec<&AccelBlock> = Vec::new();
    for b in blocks {
        if b.sample_rate_hz != fs {
            return Err(InputError::RateChange {
                what: what.into(),
                index: b.first_sample_index,
                found: b.sample_rate_hz,
                expected: fs,
            });
        }
        if let Some(prev) = kept.last() {
            let expect = prev.first_sample_index + prev.samples.len() as u64;
            if b.first_sample_index < expect {
                dup += 1;
                continue;
            }
            if b.first_sample_index > expect {
                gaps.push(format!(
                    "gap of {} samples before sample {}",
                    b.first_sample_index - expect,
                    b.first_sample_index
                ));
                runs.push((start, kept.len()));
                start = kept.len();
            }
        }
        kept.push(b);
    }
    runs.push((start, kept.len()));
    if dup > 0 {
        warnings.push(format!(
            "{what}: {dup} duplicate or overlapping accel blocks ignored"
        ));
    }
    let len = |r: &(usize, usize)| {
        kept[r.0..r.1]
            .iter()
            .map(|b| b.samples.len())
            .sum::<usize>()
    };
    let best = runs
        .iter()
        .max_by_key(|r| len(r))
        .copied()
        .unwrap_or((0, 0));
    let have = len(&best);
    if have < need {
        return Err(InputError::TooShort {
            what: what.into(),
            have,
            need,
            gaps: if gaps.is_empty() {
                "no gaps".into()
            } else {
                gaps.join("; ")
            },
        });
    }
    if !gaps.is_empty() {
        warnings.push(format!(
            "{what}: {}; analysed the longest gap-free stretch ({have} samples from sample {})",
            gaps.join("; "),
            kept[best.0].first_sample_index
        ));
    }
    let samples = kept[best.0..best.1]
        .iter()
        .flat_map(|b| b.samples.iter().map(|&v| v as f64))
        .collect();
    Ok((samples, kept[best.0].first_sample_index))
}

/// Non-finite samples split the stream like gaps (the longest finite stretch is kept when
/// it is long enough); a stuck or clipped sensor cannot be diagnosed at all: the problem.
fn finite_stretch(
    mut samples: Vec<f64>,
    mut first_index: u64,
    fs: f64,
    need: usize,
    what: &str,
    warnings: &mut Vec<String>,
) -> (Vec<f64>, u64, Option<Problem>) {
    let mut problem = assess(&samples, first_index, fs);
    if let Some(p @ Problem::NonFinite { .. }) = &problem {
        let (a, b) = longest_finite(&samples);
        if b - a >= need {
            warnings.push(format!(
                "{what}: {p}; analysed the longest finite stretch ({} samples from sample {})",
                b - a,
                first_index + a as u64
            ));
            samples = samples[a..b].to_vec();
            first_index += a as u64;
            problem = assess(&samples, first_index, fs);
        }
    }
    (samples, first_index, problem)
}

/// The tacho's pulses inside the stretch, relative to its first sample, and its pulses per
/// revolution: the speed comes from the tacho alone, as on a real rig.
fn tacho_pulses(
    rec: &Recording,
    first_index: u64,
    len: usize,
    what: &str,
) -> Result<(Vec<f64>, u32), InputError> {
    let ppr = match rec.tacho.first() {
        None => 1,
        Some(t) if t.pulses_per_rev == 0 => {
            return Err(InputError::PulsesPerRev {
                what: what.into(),
                index: t.first_sample_index,
            });
        }
        Some(t) => t.pulses_per_rev,
    };
    let end = first_index as f64 + len as f64;
    let mut pulses: Vec<f64> = rec
        .tacho
        .iter()
        .flat_map(|t| t.pulse_sample_positions.iter().copied())
        .filter(|p| p.is_finite() && *p >= first_index as f64 && *p < end)
        .map(|p| p - first_index as f64)
        .collect();
    pulses.sort_by(f64::total_cmp);
    pulses.dedup();
    Ok((pulses, ppr))
}

/// The signal at its speed: `--speed-hz`, else the tacho's (resampled to angle where the
/// speed varies), else the declared speed, else for an import the spectrum's estimate.
#[allow(clippy::too_many_arguments)]
fn prepare_speed(
    rec: &Recording,
    machine: &MachineContext,
    samples: Vec<f64>,
    pulses: &[f64],
    fs: f64,
    ppr: u32,
    speed: SpeedOptions,
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<Prepared, InputError> {
    let m = &machine.machine;
    let resampler = crate::dsp::order::OrderResampler::new();
    let constant = |samples, hz, source| Prepared {
        samples,
        sample_rate_hz: fs,
        shaft_speed_hz: hz,
        band_top_hz: None,
        report: SpeedReport::constant(hz, source),
        fallback: None,
    };
    if let Some(hz) = speed.given_hz {
        return Ok(constant(samples, hz, SpeedSource::Given));
    }
    let samples = match super::speed::prepare(samples, pulses, fs, ppr, &resampler) {
        Ok(p) => return Ok(p),
        Err(samples) => samples,
    };
    if let Some(hz) = machine.declared_speed_hz {
        return Ok(constant(samples, hz, SpeedSource::Declared));
    }
    let imported = rec.state.as_ref().is_some_and(|s| s.cause == IMPORT_CAUSE);
    if !imported {
        return Err(InputError::NoSpeed { what: what.into() });
    }
    let mut plans = crate::dsp::Plans::new();
    let Some(hz) = super::speed::estimate_from_spectrum(&mut plans, &samples, fs, m.speed_range_hz)
    else {
        return Err(InputError::NoSpeed { what: what.into() });
    };
    warnings.push(format!(
        "{what}: no tacho and no declared speed: the speed {hz:.2} Hz was estimated from the spectrum's shaft harmonics inside {}-{} Hz; give --speed-hz if it is wrong",
        m.speed_range_hz[0], m.speed_range_hz[1]
    ));
    Ok(constant(samples, hz, SpeedSource::Estimated))
}

/// A few revolutions at least (the shaft-rate statistics and the ball passes' lines need
/// them, and a stretch shorter than that is a tacho read wrong), at a speed inside the
/// machine's range.
fn check_speed(
    p: &Prepared,
    m: &Machine,
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<(), InputError> {
    let revolutions = p.samples.len() as f64 * p.report.mean_hz / p.sample_rate_hz;
    if revolutions < MIN_REVOLUTIONS {
        return Err(InputError::TooFewRevolutions {
            what: what.into(),
            revolutions,
            speed_hz: p.report.mean_hz,
        });
    }
    let [lo, hi] = m.speed_range_hz;
    if !(p.report.mean_hz >= lo && p.report.mean_hz <= hi) {
        return Err(InputError::SpeedOutOfRange {
            what: what.into(),
            speed_hz: p.report.mean_hz,
            by: p.report.source.as_str(),
            lo,
            hi,
        });
    }
    if let Some(why) = &p.fallback {
        warnings.push(format!(
            "{what}: the speed varies ({:.2}-{:.2} Hz) but the signal could not be resampled \
             to shaft angle ({why}); analysed in time at the mean speed",
            p.report.min_hz, p.report.max_hz
        ));
    }
    Ok(())
}

/// Checks that a baseline was recorded at the same operating point.
pub fn check_baseline(bag: &Signal, base: &Signal) -> Result<(), InputError> {
    // on the angle path the rate is samples per revolution x the measured mean speed, which
    // two runs of one profile share only to rounding; a thousandth keeps the slices' bins
    // within a thousandth of one frequency
    if (bag.sample_rate_hz - base.sample_rate_hz).abs() > 1e-3 * bag.sample_rate_hz {
        return Err(InputError::Mismatch {
            field: "sample rate (Hz)",
            bag: bag.sample_rate_hz,
            baseline: base.sample_rate_hz,
        });
    }
    if (bag.shaft_speed_hz - base.shaft_speed_hz).abs() > 0.01 * bag.shaft_speed_hz {
        return Err(InputError::Mismatch {
            field: "shaft speed (Hz)",
            bag: bag.shaft_speed_hz,
            baseline: base.shaft_speed_hz,
        });
    }
    Ok(())
}
