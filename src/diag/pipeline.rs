//! `rigsim diagnose`: the paper's procedure on a bag (and an optional baseline bag), with
//! `summary.json` (top-level `verdict`), `summary.txt` and the figures written to a folder.

use super::Analysis;
use super::input::{self, InputError};
use super::{Analyzer, Comparison, Indicators, Thresholds, Verdict, compare, min_samples};
use crate::bag::read::{ReadLimits, read_recording_with};
use crate::report::{
    DrawResult, Envelope, Slices, plot_envelope, plot_kurtogram, plot_scf_map, plot_separation,
    plot_slices,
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

#[derive(Debug, Serialize)]
pub struct Summary {
    pub verdict: Verdict,
    pub reason: String,
    pub bag: String,
    pub baseline: Option<String>,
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
            "verdict: {}\n  {}\nbag: {}\n",
            self.verdict, self.reason, self.bag
        );
        if let Some(b) = &self.baseline {
            s += &format!("baseline: {b}\n");
        }
        let sp = &self.speed;
        s += &format!(
            "speed (tacho) {:.3} Hz mean, {:.3}-{:.3} Hz; {} path\n",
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
            s += &format!(
                "envelope (band {:.0}-{:.0} Hz): BPFI {:.1}x, BPFO {:.1}x, 2xBSF {:.1}x median; residual kurtosis {:.2} (10 ms windows); shaft-speed coherence 0.5-5 kHz {:.3} ({:.1}x floor)\n",
                i.envelope_band_hz[0],
                i.envelope_band_hz[1],
                i.ses_ratio_bpfi,
                i.ses_ratio_bpfo,
                i.ses_ratio_2bsf,
                i.residual_local_kurtosis,
                i.coherence_at_shaft,
                i.coherence_ratio
            );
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

/// Writes the JSON and the text summary into `dir`.
pub fn write_summary(dir: &Path, s: &Summary) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let json = serde_json::to_string_pretty(s).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("summary.json"), json + "\n")?;
    std::fs::write(dir.join("summary.txt"), s.text())?;
    Ok(())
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
}

/// `diagnose` reads at most this much accel of a bag: its memory is bounded whatever the
/// bag's length (30 s at 48 kHz: 5.8 MB of samples; the paper analyses seconds).
pub const MAX_DIAGNOSE_S: f64 = 30.0;
const LIMITS: ReadLimits = ReadLimits {
    max_accel_s: Some(MAX_DIAGNOSE_S),
};

/// The summary of data that cannot be diagnosed: verdict `invalid-data`, no figures.
fn invalid(
    bag: &Path,
    baseline: Option<&Path>,
    out: &Path,
    asm: &input::Assembled,
    problem: &super::quality::Problem,
    warnings: Vec<String>,
) -> Result<Summary, DiagnoseError> {
    let o = asm.signal.geometry.orders().at(asm.signal.shaft_speed_hz);
    let summary = Summary {
        verdict: Verdict::InvalidData,
        reason: format!("the data cannot be diagnosed: {problem}"),
        bag: bag.display().to_string(),
        baseline: baseline.map(|p| p.display().to_string()),
        recorded_fault: asm.truth.clone(),
        sample_rate_hz: asm.signal.sample_rate_hz,
        analysed_samples: 0,
        first_sample_index: asm.first_sample_index,
        speed: asm.speed,
        bearing_orders: asm.signal.geometry.orders(),
        bearing_frequencies: BearingFrequencies {
            shaft_hz: asm.signal.shaft_speed_hz,
            ftf_hz: o.ftf,
            bpfo_hz: o.bpfo,
            bpfi_hz: o.bpfi,
            bsf_hz: o.bsf,
        },
        indicators: None,
        thresholds: Thresholds::default(),
        comparison_with_baseline: None,
        warnings,
        figures: Vec::new(),
    };
    write_summary(out, &summary).map_err(|source| DiagnoseError::Write {
        dir: out.display().to_string(),
        source,
    })?;
    Ok(summary)
}

/// The offline procedure on a bag (and optional baseline bag): writes summary.json,
/// summary.txt and the figures into `out`, and returns the summary. `progress` is told
/// each stage.
pub fn diagnose(
    bag: &Path,
    baseline: Option<&Path>,
    out: &Path,
    mut progress: impl FnMut(&str),
) -> Result<Summary, DiagnoseError> {
    let th = Thresholds::default();
    let mut analyzer = Analyzer::new(th);
    progress("reading the bag");
    let rec = read_recording_with(bag, LIMITS)?;
    let what = bag.display().to_string();
    let asm = input::assemble(&rec, &what, min_samples)?;
    let mut warnings = asm.warnings.clone();
    if let Some(p) = &asm.problem {
        return invalid(bag, baseline, out, &asm, p, warnings);
    }
    let base = match baseline {
        Some(p) => {
            progress("reading the baseline");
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
            Some(b)
        }
        None => None,
    };
    progress("separating (DRS), spectral correlation, kurtogram, envelope");
    let a = analyzer
        .analyse(&asm.signal)
        .map_err(|source| DiagnoseError::Dsp {
            what: what.clone(),
            source,
        })?;
    let b = match &base {
        Some(b) => Some(
            analyzer
                .analyse(&b.signal)
                .map_err(|source| DiagnoseError::Dsp {
                    what: "the baseline".into(),
                    source,
                })?,
        ),
        None => None,
    };
    let fs = asm.signal.sample_rate_hz;
    let shaft = asm.signal.shaft_speed_hz;
    let comparison = b.as_ref().map(|b| compare(&a, b, fs));
    std::fs::create_dir_all(out).map_err(|source| DiagnoseError::Write {
        dir: out.display().to_string(),
        source,
    })?;
    progress("figures");
    let mut figures = Vec::new();
    let mut fig = |name: &str, r: DrawResult, warnings: &mut Vec<String>| match r {
        Ok(()) => figures.push(name.to_string()),
        Err(e) => warnings.push(format!("figure {name} not drawn: {e}")),
    };
    fig(
        "separation.png",
        plot_separation(
            &out.join("separation.png"),
            &asm.signal.samples,
            &a.separation,
            fs,
            shaft,
        ),
        &mut warnings,
    );
    let v = a.separation.valid_from;
    let res = &a.separation.residual[v..];
    let map_len = res.len().min((10.0 * fs) as usize);
    match crate::dsp::scf::fast_sc(
        analyzer.plans(),
        &res[..map_len],
        fs,
        256,
        (a.orders.bpfi + 3.0 * shaft).max(8.0 * shaft),
    ) {
        Ok(map) => fig(
            "scf_map.png",
            plot_scf_map(
                &out.join("scf_map.png"),
                &map,
                if asm.speed.path == super::speed::SpeedPath::AngleDomain {
                    // resampled to angle: alpha / mean speed is the cyclic order
                    "order-frequency spectral correlation of the residual (resampled to shaft angle; \
                     Hz = order x mean speed), |S(alpha, f)| / S(0, f), 20 dB grey scale"
                } else {
                    "spectral correlation of the residual (Fast SC), |S(alpha, f)| / S(0, f), 20 dB grey scale"
                },
            ),
            &mut warnings,
        ),
        Err(e) => warnings.push(format!("figure scf_map.png not drawn: {e}")),
    }
    fig(
        "slices.png",
        plot_slices(&out.join("slices.png"), slices(&a), b.as_ref().map(slices)),
        &mut warnings,
    );
    fig(
        "envelope.png",
        plot_envelope(
            &out.join("envelope.png"),
            Envelope {
                ses: &a.ses,
                ses_df_hz: a.ses_df_hz,
                band: &a.envelope_band,
                orders: &a.orders,
                in_orders: asm.speed.path == super::speed::SpeedPath::AngleDomain,
            },
            shaft,
        ),
        &mut warnings,
    );
    fig(
        "kurtogram.png",
        plot_kurtogram(&out.join("kurtogram.png"), &a.kurtogram, fs),
        &mut warnings,
    );
    let o = &a.orders;
    let summary = Summary {
        verdict: a.verdict,
        reason: a.reason.clone(),
        bag: what,
        baseline: baseline.map(|p| p.display().to_string()),
        recorded_fault: asm.truth.clone(),
        sample_rate_hz: fs,
        analysed_samples: asm.signal.samples.len(),
        first_sample_index: asm.first_sample_index,
        speed: asm.speed,
        bearing_orders: asm.signal.geometry.orders(),
        bearing_frequencies: BearingFrequencies {
            shaft_hz: shaft,
            ftf_hz: o.ftf,
            bpfo_hz: o.bpfo,
            bpfi_hz: o.bpfi,
            bsf_hz: o.bsf,
        },
        indicators: Some(a.indicators.clone()),
        thresholds: th,
        comparison_with_baseline: comparison,
        warnings,
        figures,
    };
    write_summary(out, &summary).map_err(|source| DiagnoseError::Write {
        dir: out.display().to_string(),
        source,
    })?;
    Ok(summary)
}
