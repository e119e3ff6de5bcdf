//! `rigsim diagnose`: the paper's procedure on a bag (and an optional baseline bag), with
//! `summary.json` (top-level `verdict`), `summary.txt` and the figures written to a folder.

use super::findings::{ChannelAnalysis, Finding, Masked, localize, masked};
use super::input::{self, InputError};
use super::{Analysis, Signal};
use super::{Analyzer, Comparison, Indicators, Thresholds, Verdict, compare, min_samples};
use crate::bag::Recording;
use crate::bag::read::{ReadLimits, read_recording_with};
use crate::dsp::{DspError, Plans};
use crate::machine::Machine;
use crate::msgs::AccelBlock;
use crate::report::{
    DrawResult, Envelope, Family, KurtogramView, Slices, plot_envelope, plot_kurtogram,
    plot_scf_map, plot_separation, plot_slices,
};

fn slices(a: &Analysis) -> Slices<'_> {
    Slices {
        raw_alpha0: &a.raw_alpha0,
        raw_shaft: &a.raw_shaft,
        residual_alpha0: &a.residual_alpha0,
        residual_shaft: &a.residual_shaft,
    }
}
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Serialize)]
pub struct BearingFrequencies {
    pub shaft_hz: f64,
    pub ftf_hz: f64,
    pub bpfo_hz: f64,
    pub bpfi_hz: f64,
    pub bsf_hz: f64,
}

/// One accelerometer's diagnosis.
#[derive(Debug, Serialize)]
pub struct SensorSummary {
    pub name: String,
    pub topic: String,
    /// the machine's bearing under the sensor (`bearing0` .. `bearing3` on the UNSW rig);
    /// None off every bearing (the casing, a base plate) or when the recording does not say
    pub location: Option<String>,
    pub verdict: Verdict,
    /// how sure its verdict is; None when its data could not be analysed
    pub confidence: Option<super::Confidence>,
    pub reason: String,
    /// None when its data could not be analysed
    pub indicators: Option<Indicators>,
}

#[derive(Debug, Serialize)]
pub struct Summary {
    /// the most severe finding's (good without findings; invalid-data when the data of
    /// every analysed sensor could not be analysed)
    pub verdict: Verdict,
    /// how sure the verdict is, on the sensor that decides it
    pub confidence: Option<super::Confidence>,
    pub reason: String,
    /// every component found faulty, most severe first; empty for a good rig
    pub findings: Vec<Finding>,
    /// the gears no sensor could check because a bearing fault it found fills the shaft's
    /// synchronous average (a tooth fault there would not show); empty when every gear was
    /// checked
    pub masked: Vec<Masked>,
    pub bag: String,
    /// the sensor of the figures, the indicators and the baseline comparison below
    pub sensor: String,
    /// every analysed sensor
    pub sensors: Vec<SensorSummary>,
    pub baseline: Option<String>,
    /// the machine the recording was read for (its description's name)
    pub machine: String,
    /// the bearing the first sensor is read for
    pub bearing: String,
    /// the machine's gear pair; null for a machine without gears, which gets no gear
    /// checks (its gears are not passed as good: it has none)
    pub gears: Option<super::GearTeeth>,
    /// the fault the recording says it holds (simulated runs), for checking
    pub recorded_fault: Option<String>,
    /// the rate of the analysed samples: the recording's, or on the angle-domain path the
    /// samples per revolution times the mean speed (so Hz read as orders x mean speed)
    pub sample_rate_hz: f64,
    pub analysed_samples: usize,
    pub first_sample_index: u64,
    /// the shaft speed the tacho measured and the path taken (stationary or angle-domain)
    pub speed: super::speed::SpeedReport,
    /// the bearing's fault frequencies as shaft orders (what the angle domain sees)
    pub bearing_orders: crate::rig::BearingOrders,
    pub bearing_frequencies: BearingFrequencies,
    /// None when the data could not be analysed (verdict `invalid-data`)
    pub indicators: Option<Indicators>,
    pub thresholds: Thresholds,
    pub comparison_with_baseline: Option<Comparison>,
    pub warnings: Vec<String>,
    pub figures: Vec<String>,
}

impl Summary {
    pub fn text(&self) -> String {
        let mut s = format!(
            "verdict: {}{}\n  {}\nbag: {}\nmachine: {} (bearing {})\n",
            self.verdict,
            self.confidence.map_or(String::new(), |c| format!(
                " ({} confidence, margin {:.2})",
                c.level, c.margin
            )),
            self.reason,
            self.bag,
            self.machine,
            self.bearing
        );
        if self.gears.is_none() {
            s += "gears: none on this machine, so no gear checks\n";
        }
        for f in &self.findings {
            s += &format!(
                "finding: {} {} (sensor {})\n",
                f.component, f.fault, f.sensor
            );
            if f.fault.is_bearing() {
                s += &format!("  spall size: {}\n", f.size.describe());
            }
        }
        for m in &self.masked {
            s += &format!(
                "not checked: {} (sensor {}): {}\n",
                m.component, m.sensor, m.reason
            );
        }
        if self.sensors.len() > 1 {
            for c in &self.sensors {
                s += &format!("sensor {}: {} - {}\n", c.name, c.verdict, c.reason);
            }
        }
        if let Some(b) = &self.baseline {
            s += &format!("baseline: {b}\n");
        }
        let sp = &self.speed;
        s += &format!(
            "speed ({}) {:.3} Hz mean, {:.3}-{:.3} Hz; {} path\n",
            sp.source.as_str(),
            sp.mean_hz,
            sp.min_hz,
            sp.max_hz,
            match sp.path {
                super::speed::SpeedPath::Stationary => "stationary",
                super::speed::SpeedPath::AngleDomain => "angle-domain (resampled to shaft angle)",
            }
        );
        let f = &self.bearing_frequencies;
        s += &format!(
            "shaft {:.2} Hz, BPFI {:.2} Hz, BPFO {:.2} Hz, BSF {:.2} Hz, FTF {:.2} Hz\n",
            f.shaft_hz, f.bpfi_hz, f.bpfo_hz, f.bsf_hz, f.ftf_hz
        );
        if let Some(i) = &self.indicators {
            let [lines, rest] = envelope_note(i);
            s += &format!("{lines}; {rest}\n");
        }
        if let Some(c) = &self.comparison_with_baseline {
            s += &format!(
                "vs baseline (dB, <5 kHz / >5 kHz): raw a=0 {:+.1}/{:+.1}, raw a=shaft {:+.1}/{:+.1}, residual a=0 {:+.1}/{:+.1}, residual a=shaft {:+.1}/{:+.1}\n",
                c.raw_alpha0_below_5khz_db,
                c.raw_alpha0_above_5khz_db,
                c.raw_shaft_below_5khz_db,
                c.raw_shaft_above_5khz_db,
                c.residual_alpha0_below_5khz_db,
                c.residual_alpha0_above_5khz_db,
                c.residual_shaft_below_5khz_db,
                c.residual_shaft_above_5khz_db
            );
        }
        for w in &self.warnings {
            s += &format!("warning: {w}\n");
        }
        s
    }
}

/// What the verdict read in the envelope and the residual, as summary.txt and the
/// envelope figure say it: the band and its lines, then the impulsiveness and coherence.
fn envelope_note(i: &Indicators) -> [String; 2] {
    [
        format!(
            "envelope (band {:.0}-{:.0} Hz): BPFI {:.1}x, BPFO {:.1}x, 2xBSF {:.1}x median",
            i.envelope_band_hz[0],
            i.envelope_band_hz[1],
            i.ses_ratio_bpfi,
            i.ses_ratio_bpfo,
            i.ses_ratio_2bsf
        ),
        format!(
            "residual kurtosis {:.2} (10 ms windows); shaft-speed coherence 0.5-5 kHz {:.3} ({:.1}x floor)",
            i.residual_local_kurtosis, i.coherence_at_shaft, i.coherence_ratio
        ),
    ]
}

/// Writes the JSON and the text summary into `dir`, each whole or not at all (written
/// beside, then renamed): a killed run never leaves half a verdict.
pub fn write_summary(dir: &Path, s: &Summary) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let json = serde_json::to_string_pretty(s).map_err(std::io::Error::other)?;
    for (name, text) in [("summary.txt", s.text()), ("summary.json", json + "\n")] {
        let staged = crate::bag::staging_path(&dir.join(name));
        if let Err(e) =
            std::fs::write(&staged, text).and_then(|()| std::fs::rename(&staged, dir.join(name)))
        {
            let _ = std::fs::remove_file(&staged);
            return Err(e);
        }
    }
    Ok(())
}

/// Removes an earlier run's summary from `dir` before this run writes its figures there:
/// a run killed before its own summary then leaves none, never a stale verdict beside new
/// figures.
fn clear_summary(dir: &Path) {
    for name in ["summary.json", "summary.txt"] {
        let _ = std::fs::remove_file(dir.join(name));
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    #[error(transparent)]
    Bag(#[from] crate::bag::BagError),
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("analysis of {what}: {source}")]
    Dsp {
        what: String,
        source: crate::dsp::DspError,
    },
    #[error("cannot write the report into {dir}: {source}")]
    Write { dir: String, source: std::io::Error },
    #[error("{what} has no sensor named {sensor:?}; its sensors: {sensors}")]
    NoSensor {
        what: String,
        sensor: String,
        sensors: String,
    },
}

/// `diagnose` reads at most this much accel of a bag: its memory is bounded whatever the
/// bag's length (30 s at 48 kHz: 5.8 MB of samples; the paper analyses seconds).
pub const MAX_DIAGNOSE_S: f64 = 30.0;
const LIMITS: ReadLimits = ReadLimits {
    max_accel_s: Some(MAX_DIAGNOSE_S),
};

/// A sensor's topic and its name and place from the recorded configuration.
struct Channel<'a> {
    name: String,
    topic: String,
    /// the bearing under it (None: the casing, a base plate, or unknown)
    location: Option<String>,
    blocks: &'a [AccelBlock],
}

/// The recording's accelerometers, the first sensor's (`<ns>/accel`) first, named and
/// placed by the machine's sensors (channel k is its sensor k).
fn channels<'a>(rec: &'a Recording, machine: &Machine) -> Vec<Channel<'a>> {
    let specs: Vec<(String, Option<String>)> = machine
        .sensors
        .iter()
        .map(|s| {
            let at = s.bearing.clone();
            (s.name.clone(), at)
        })
        .collect();
    let topic = rec.accel_topic.clone().unwrap_or_else(|| "accel".into());
    let first = specs.first();
    let mut out = vec![Channel {
        name: first.map_or_else(
            || topic.rsplit('/').next().unwrap_or("accel").to_string(),
            |s| s.0.clone(),
        ),
        topic,
        location: first.and_then(|s| s.1.clone()),
        blocks: &rec.accel,
    }];
    for (topic, blocks) in &rec.other_accel {
        let name = topic.rsplit('/').next().unwrap_or(topic).to_string();
        let spec = specs.iter().skip(1).find(|s| s.0 == name);
        out.push(Channel {
            name,
            topic: topic.clone(),
            location: spec.and_then(|s| s.1.clone()),
            blocks,
        });
    }
    out
}

/// What `diagnose` analyses.
#[derive(Debug, Clone, Default)]
pub struct DiagnoseOptions {
    /// only this sensor (its name, e.g. `bearing1`); None: every sensor of the recording
    pub sensor: Option<String>,
    /// the machine (`--machine`), instead of the one the recording's state describes
    pub machine: Option<Machine>,
    /// the shaft speed (`--speed-hz`), instead of the tacho's or the declared one
    pub speed_hz: Option<f64>,
}

/// The offline procedure on a bag (and optional baseline bag): writes summary.json,
/// summary.txt and the figures into `out`, and returns the summary. `progress` is told
/// each stage. Every sensor is analysed.
pub fn diagnose(
    bag: &Path,
    baseline: Option<&Path>,
    out: &Path,
    progress: impl FnMut(&str),
) -> Result<Summary, DiagnoseError> {
    diagnose_with(bag, baseline, out, &DiagnoseOptions::default(), progress)
}

/// [`diagnose`] with options: every sensor, or one. The first analysed sensor is the one
/// of the figures and of the comparison with the baseline (whose first sensor it is
/// compared with); the findings compare them all.
pub fn diagnose_with(
    bag: &Path,
    baseline: Option<&Path>,
    out: &Path,
    opts: &DiagnoseOptions,
    mut progress: impl FnMut(&str),
) -> Result<Summary, DiagnoseError> {
    let th = Thresholds::default();
    progress("reading the bag");
    let rec = read_recording_with(bag, LIMITS)?;
    let what = bag.display().to_string();
    let machine = input::machine_of(&rec, &what, opts.machine.as_ref())?;
    let speed = input::SpeedOptions {
        given_hz: opts.speed_hz,
    };
    let chans = chosen_channels(&rec, &machine.machine, opts.sensor.as_deref(), &what)?;
    let mut warnings: Vec<String> = machine.warning.iter().cloned().collect();
    let assembled = assemble_channels(&rec, &chans, &machine, speed, &what, &mut warnings)?;
    let Some(Some(asm)) = assembled.first() else {
        return Err(DiagnoseError::NoSensor {
            what,
            sensor: opts.sensor.clone().unwrap_or_default(),
            sensors: String::new(),
        });
    };
    let base = match baseline {
        Some(p) => {
            progress("reading the baseline");
            Some(read_baseline(p, asm, &mut warnings)?)
        }
        None => None,
    };
    progress("separating (DRS), spectral correlation, kurtogram, envelope, gear averages");
    let Analysed {
        analyses,
        problems,
        baseline: b,
    } = analyse_channels(th, &chans, &assembled, base.as_ref(), &what)?;
    let compared = compared_channels(&chans, &analyses, &machine.machine);
    let names: Vec<String> = machine
        .machine
        .bearings
        .iter()
        .map(|b| b.name.clone())
        .collect();
    let mut findings = localize(&compared, &names);
    let measured = rec
        .state
        .as_ref()
        .is_some_and(|s| s.cause == input::IMPORT_CAUSE);
    let chan_analyses = (&analyses[..], &assembled[..]);
    size_findings(
        &mut findings,
        &machine.machine,
        &chans,
        chan_analyses,
        measured,
    );
    let masked = masked(&compared, &findings, &th);
    let sensors = sensor_summaries(&chans, &analyses, &problems, &th);
    let (verdict, reason) = rig_verdict(&findings, &masked, compared.is_empty(), &sensors);
    let o_first = asm.signal.orders.at(asm.signal.shaft_speed_hz);
    let confidence = rig_confidence(verdict, &findings, &sensors, &th);
    let mut summary = Summary {
        verdict,
        confidence,
        reason,
        findings,
        masked,
        bag: what.clone(),
        sensor: chans[0].name.clone(),
        sensors,
        baseline: baseline.map(|p| p.display().to_string()),
        machine: machine.machine.name.clone(),
        gears: machine.machine.gears(),
        bearing: machine
            .machine
            .bearings
            .get(machine.machine.sensor_bearing(&chans[0].name))
            .map_or_else(String::new, |b| b.name.clone()),
        recorded_fault: asm.truth.clone(),
        sample_rate_hz: asm.signal.sample_rate_hz,
        analysed_samples: if analyses[0].is_some() {
            asm.signal.samples.len()
        } else {
            0
        },
        first_sample_index: asm.first_sample_index,
        speed: asm.speed,
        bearing_orders: asm.signal.orders,
        bearing_frequencies: BearingFrequencies {
            shaft_hz: asm.signal.shaft_speed_hz,
            ftf_hz: o_first.ftf,
            bpfo_hz: o_first.bpfo,
            bpfi_hz: o_first.bpfi,
            bsf_hz: o_first.bsf,
        },
        indicators: analyses[0].as_ref().map(|a| a.indicators.clone()),
        thresholds: th,
        comparison_with_baseline: None,
        warnings,
        figures: Vec::new(),
    };
    std::fs::create_dir_all(out).map_err(|source| DiagnoseError::Write {
        dir: out.display().to_string(),
        source,
    })?;
    clear_summary(out);
    if let Some(a) = &analyses[0] {
        summary.comparison_with_baseline =
            b.as_ref().map(|b| compare(a, b, asm.signal.sample_rate_hz));
        progress("figures");
        first_sensor_figures(out, &mut summary, asm, a, b.as_ref());
    }
    write_summary(out, &summary).map_err(|source| DiagnoseError::Write {
        dir: out.display().to_string(),
        source,
    })?;
    Ok(summary)
}

/// The analysed channels as the comparison across sensors takes them.
fn compared_channels<'a>(
    chans: &'a [Channel<'_>],
    analyses: &'a [Option<Analysis>],
    machine: &Machine,
) -> Vec<ChannelAnalysis<'a>> {
    chans
        .iter()
        .zip(analyses)
        .filter_map(|(c, a)| {
            a.as_ref().map(|analysis| ChannelAnalysis {
                sensor: &c.name,
                bearing: c.location.as_deref().and_then(|b| machine.bearing_index(b)),
                findings: &analysis.findings,
                indicators: &analysis.indicators,
                masked: &analysis.gear_masked,
            })
        })
        .collect()
}

/// Each finding's spall size, from the residual of its sensor (a gear's finding gets
/// none; a `measured` recording's is withheld).
fn size_findings(
    findings: &mut [Finding],
    machine: &Machine,
    chans: &[Channel<'_>],
    (analyses, assembled): (&[Option<Analysis>], &[Option<input::Assembled>]),
    measured: bool,
) {
    use super::size::{SpallSize, estimate, geometry_of};
    let mut plans = Plans::new();
    for f in findings.iter_mut() {
        let residual = chans
            .iter()
            .position(|c| c.name == f.sensor)
            .and_then(|k| Some((analyses[k].as_ref()?, &assembled[k].as_ref()?.signal)));
        let size = if !f.fault.is_bearing() {
            SpallSize::unresolved("a tooth fault: no bearing spall to size")
        } else if let Some((a, sig)) = residual {
            let k = machine
                .bearing_index(&f.component)
                .unwrap_or_else(|| machine.sensor_bearing(&f.sensor));
            let g = geometry_of(machine, k);
            let shaft = sig.shaft_speed_hz * g.as_ref().map_or(1.0, |g| g.1);
            let geom = g.as_ref().map(|g| &g.0);
            let res = &a.separation.residual[a.separation.valid_from..];
            estimate(&mut plans, res, sig.sample_rate_hz, shaft, f.fault, geom)
        } else {
            SpallSize::unresolved("its sensor's analysis is not at hand")
        };
        f.size = size.withheld_if_measured(measured);
    }
}

/// The first sensor's figures into `out`, listed in the summary (a figure that cannot be
/// drawn is a warning); the envelope's carries the sensor's verdict and its spall's size.
fn first_sensor_figures(
    out: &Path,
    summary: &mut Summary,
    asm: &input::Assembled,
    a: &Analysis,
    b: Option<&Analysis>,
) {
    let mut warnings = std::mem::take(&mut summary.warnings);
    let first = summary.sensors.first().map(|c| (c.name.clone(), c.verdict));
    let size = summary
        .findings
        .iter()
        .find(|f| f.sensor == summary.sensor && f.fault.is_bearing())
        .map(|f| format!("spall {}", f.size.describe()));
    summary.figures = figures(out, asm, a, b, first, size.as_deref(), &mut warnings);
    summary.warnings = warnings;
}

/// The recording's channels, or only the one `sensor` names (an error naming the others
/// if it has none of that name).
fn chosen_channels<'a>(
    rec: &'a Recording,
    machine: &Machine,
    sensor: Option<&str>,
    what: &str,
) -> Result<Vec<Channel<'a>>, DiagnoseError> {
    let mut chans = channels(rec, machine);
    if let Some(want) = sensor {
        let names: Vec<String> = chans.iter().map(|c| c.name.clone()).collect();
        chans.retain(|c| c.name == want);
        if chans.is_empty() {
            return Err(DiagnoseError::NoSensor {
                what: what.to_string(),
                sensor: want.to_string(),
                sensors: names.join(", "),
            });
        }
    }
    Ok(chans)
}

/// Each channel's signal. The first sensor decides whether the bag can be read at all (its
/// errors are the bag's); a further sensor that cannot be assembled is reported, not fatal.
fn assemble_channels(
    rec: &Recording,
    chans: &[Channel<'_>],
    machine: &input::MachineContext,
    speed: input::SpeedOptions,
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<Option<input::Assembled>>, DiagnoseError> {
    let mut assembled = Vec::with_capacity(chans.len());
    for (k, c) in chans.iter().enumerate() {
        let label = if chans.len() > 1 || k > 0 {
            format!("{what} ({})", c.name)
        } else {
            what.to_string()
        };
        match input::assemble_blocks(
            rec,
            c.blocks,
            &label,
            min_samples,
            machine,
            Some(&c.name),
            speed,
        ) {
            Ok(a) => {
                warnings.extend(a.warnings.iter().cloned());
                assembled.push(Some(a));
            }
            Err(e) if k == 0 => return Err(e.into()),
            Err(e) => {
                warnings.push(format!("sensor {} not analysed: {e}", c.name));
                assembled.push(None);
            }
        }
    }
    Ok(assembled)
}

/// The baseline bag's signal, diagnosable and at the same operating point as `asm`.
fn read_baseline(
    p: &Path,
    asm: &input::Assembled,
    warnings: &mut Vec<String>,
) -> Result<input::Assembled, DiagnoseError> {
    let r = read_recording_with(p, LIMITS)?;
    let b = input::assemble(&r, &p.display().to_string(), min_samples)?;
    if let Some(problem) = b.problem {
        return Err(InputError::InvalidBaseline {
            what: p.display().to_string(),
            problem,
        }
        .into());
    }
    input::check_baseline(&asm.signal, &b.signal)?;
    warnings.extend(b.warnings.iter().cloned());
    Ok(b)
}

/// Every channel's analysis (None with the reason in `problems` where its data cannot be
/// diagnosed), and the baseline's when the first channel has one.
struct Analysed {
    analyses: Vec<Option<Analysis>>,
    problems: Vec<Option<String>>,
    baseline: Option<Analysis>,
}

/// Every analysable sensor, then the baseline (compared only if the first sensor is
/// analysed), two at a time where the machine has the cores.
fn analyse_channels(
    th: Thresholds,
    chans: &[Channel<'_>],
    assembled: &[Option<input::Assembled>],
    base: Option<&input::Assembled>,
    what: &str,
) -> Result<Analysed, DiagnoseError> {
    let mut jobs: Vec<&Signal> = Vec::new();
    let mut problems: Vec<Option<String>> = Vec::with_capacity(chans.len());
    for a in assembled {
        match a {
            Some(a) if a.problem.is_none() => {
                jobs.push(&a.signal);
                problems.push(None);
            }
            Some(a) => problems.push(a.problem.as_ref().map(|p| p.to_string())),
            None => problems.push(Some("its stream could not be assembled".into())),
        }
    }
    let first_analysed = problems.first().is_some_and(|p| p.is_none());
    let with_base = base.filter(|_| first_analysed);
    if let Some(b) = with_base {
        jobs.push(&b.signal);
    }
    let mut results = analyse_all(th, &jobs).into_iter();
    let mut analyses: Vec<Option<Analysis>> = Vec::with_capacity(chans.len());
    for (c, p) in chans.iter().zip(&problems) {
        if p.is_some() {
            analyses.push(None);
            continue;
        }
        let label = format!("{what} ({})", c.name);
        let r = results.next().unwrap_or_else(|| Err(lost(&label)));
        analyses.push(Some(r.map_err(|source| DiagnoseError::Dsp {
            what: label,
            source,
        })?));
    }
    let b = match with_base {
        Some(_) => Some(
            results
                .next()
                .unwrap_or_else(|| Err(lost("the baseline")))
                .map_err(|source| DiagnoseError::Dsp {
                    what: "the baseline".into(),
                    source,
                })?,
        ),
        None => None,
    };
    Ok(Analysed {
        analyses,
        problems,
        baseline: b,
    })
}

/// Every sensor's own verdict, confidence, reason and indicators.
fn sensor_summaries(
    chans: &[Channel<'_>],
    analyses: &[Option<Analysis>],
    problems: &[Option<String>],
    th: &Thresholds,
) -> Vec<SensorSummary> {
    chans
        .iter()
        .zip(analyses)
        .zip(problems)
        .map(|((c, a), p)| SensorSummary {
            name: c.name.clone(),
            topic: c.topic.clone(),
            location: c.location.clone(),
            verdict: a.as_ref().map_or(Verdict::InvalidData, |a| a.verdict),
            confidence: a
                .as_ref()
                .map(|a| super::confidence(a.verdict, &a.indicators, th)),
            reason: match (a, p) {
                (Some(a), _) => a.reason.clone(),
                (None, p) => format!(
                    "the data cannot be diagnosed: {}",
                    p.clone().unwrap_or_default()
                ),
            },
            indicators: a.as_ref().map(|a| a.indicators.clone()),
        })
        .collect()
}

/// The recording's verdict and reason: the most severe finding's, the others and the
/// masked gears after it; without findings invalid data (nothing analysed), an abnormal
/// sensor's, or good.
fn rig_verdict(
    findings: &[Finding],
    masked: &[Masked],
    nothing_analysed: bool,
    sensors: &[SensorSummary],
) -> (Verdict, String) {
    match findings.first() {
        Some(f) => {
            let mut r = format!(
                "{} on {} (sensor {}): {}",
                f.fault, f.component, f.sensor, f.reason
            );
            for g in &findings[1..] {
                r += &format!(
                    "; also {} on {} (sensor {})",
                    g.fault, g.component, g.sensor
                );
            }
            for m in masked {
                r += &format!("; {m}");
            }
            (f.fault, r)
        }
        None if nothing_analysed => (Verdict::InvalidData, sensors[0].reason.clone()),
        None => match sensors.iter().find(|c| c.verdict == Verdict::Abnormal) {
            Some(c) => (
                Verdict::Abnormal,
                format!("sensor {}: {}", c.name, c.reason),
            ),
            None => (Verdict::Good, sensors[0].reason.clone()),
        },
    }
}

/// How sure: the deciding sensor's confidence in the recording's verdict.
fn rig_confidence(
    verdict: Verdict,
    findings: &[Finding],
    sensors: &[SensorSummary],
    th: &Thresholds,
) -> Option<super::Confidence> {
    let decider = findings.first().map(|f| f.sensor.clone()).or_else(|| {
        sensors
            .iter()
            .find(|c| c.verdict == verdict)
            .map(|c| c.name.clone())
    });
    decider.and_then(|name| {
        let i = sensors
            .iter()
            .find(|c| c.name == name)?
            .indicators
            .as_ref()?;
        Some(super::confidence(verdict, i, th))
    })
}

/// At most this many analyses run at once: each holds a few hundred MB for a 30 s bag.
const PARALLEL_ANALYSES: usize = 2;

/// Analyses each signal, in order, on up to [`PARALLEL_ANALYSES`] threads (each with its
/// own prepared plans; an analysis depends on its signal only, so the results are the same
/// on one thread or several).
fn analyse_all(th: Thresholds, signals: &[&Signal]) -> Vec<Result<Analysis, DspError>> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(PARALLEL_ANALYSES)
        .min(signals.len());
    if workers <= 1 {
        let mut analyzer = Analyzer::new(th);
        return signals.iter().map(|s| analyzer.analyse(s)).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut out: Vec<Option<Result<Analysis, DspError>>> =
        (0..signals.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut analyzer = Analyzer::new(th);
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(s) = signals.get(i) else { break };
                        done.push((i, analyzer.analyse(s)));
                    }
                    done
                })
            })
            .collect();
        for h in handles {
            // a worker that panicked leaves its signals unanswered: `lost` below
            if let Ok(done) = h.join() {
                for (i, r) in done {
                    out[i] = Some(r);
                }
            }
        }
    });
    out.into_iter()
        .map(|r| r.unwrap_or_else(|| Err(lost("a signal"))))
        .collect()
}

/// The error of an analysis that did not come back from its thread.
fn lost(what: &str) -> DspError {
    DspError::Parameter(format!("the analysis of {what} stopped unexpectedly"))
}

/// Draws the figures of the first sensor's analysis; returns the names drawn (a figure
/// that cannot be drawn is a warning).
fn figures(
    out: &Path,
    asm: &input::Assembled,
    a: &Analysis,
    b: Option<&Analysis>,
    sensor: Option<(String, Verdict)>,
    size: Option<&str>,
    warnings: &mut Vec<String>,
) -> Vec<String> {
    let fs = asm.signal.sample_rate_hz;
    let shaft = asm.signal.shaft_speed_hz;
    let angle_domain = asm.speed.path == super::speed::SpeedPath::AngleDomain;
    let v = a.separation.valid_from;
    let res = &a.separation.residual[v..];
    let map_len = res.len().min((10.0 * fs) as usize);
    let alpha_max_hz = (a.orders.bpfi + 3.0 * shaft).max(8.0 * shaft);
    // the spectral correlation map on a second thread while the other figures are drawn
    let (map, drawn) = std::thread::scope(|scope| {
        let map = scope.spawn(|| {
            crate::dsp::scf::fast_sc(&mut Plans::new(), &res[..map_len], fs, 256, alpha_max_hz)
        });
        let separation = plot_separation(
            &out.join("separation.png"),
            &asm.signal.samples,
            &a.separation,
            fs,
            shaft,
        );
        let slices_fig = plot_slices(&out.join("slices.png"), slices(a), b.map(slices));
        let (name, verdict) = sensor.unwrap_or_else(|| ("the first sensor".into(), Verdict::Good));
        let family = match verdict {
            Verdict::InnerLocalized | Verdict::InnerExtended => Some(Family::Inner),
            Verdict::OuterLocalized => Some(Family::Outer),
            Verdict::BallLocalized => Some(Family::Ball),
            _ => None,
        };
        let envelope = plot_envelope(
            &out.join("envelope.png"),
            Envelope {
                ses: &a.ses,
                ses_df_hz: a.ses_df_hz,
                band: &a.envelope_band,
                orders: &a.orders,
                in_orders: angle_domain,
                family,
                title: format!("sensor {name}: {verdict}"),
                note: envelope_note(&a.indicators),
                size,
            },
            shaft,
        );
        let kurtogram = plot_kurtogram(
            &out.join("kurtogram.png"),
            KurtogramView {
                kurtogram: &a.kurtogram,
                sample_rate_hz: fs,
                // the cells the analysis chose its bands among (`analyzer::envelope_bands`)
                passband_hz: (crate::daq::ANTI_ALIAS_PASSBAND * fs)
                    .min(asm.signal.band_top_hz.unwrap_or(f64::INFINITY)),
                envelope_band_hz: a.indicators.envelope_band_hz,
            },
        );
        (map.join(), [separation, slices_fig, envelope, kurtogram])
    });
    let map_figure: Result<DrawResult, String> = match map {
        Ok(Ok(map)) => Ok(plot_scf_map(
            &out.join("scf_map.png"),
            &map,
            if angle_domain {
                // resampled to angle: alpha / mean speed is the cyclic order
                "order-frequency spectral correlation of the residual (resampled to shaft angle; \
                 Hz = order x mean speed), |S(alpha, f)| / S(0, f), 20 dB grey scale"
            } else {
                "spectral correlation of the residual (Fast SC), |S(alpha, f)| / S(0, f), 20 dB grey scale"
            },
        )),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("its computation stopped unexpectedly".into()),
    };
    let [separation, slices_fig, envelope, kurtogram] = drawn;
    let map_figure = map_figure.and_then(|r| r.map_err(|e| e.to_string()));
    let mut figures = Vec::new();
    for (name, r) in [
        ("separation.png", separation.map_err(|e| e.to_string())),
        ("scf_map.png", map_figure),
        ("slices.png", slices_fig.map_err(|e| e.to_string())),
        ("envelope.png", envelope.map_err(|e| e.to_string())),
        ("kurtogram.png", kurtogram.map_err(|e| e.to_string())),
    ] {
        match r {
            Ok(()) => figures.push(name.to_string()),
            Err(e) => warnings.push(format!("figure {name} not drawn: {e}")),
        }
    }
    figures
}
