//! Reports of a diagnosis: `summary.json` (top-level `verdict`), a short text summary, and PNG
//! figures after the paper's figures 9-11 plus the envelope spectrum and the kurtogram.

use crate::diag::{Analysis, Comparison, Indicators, Thresholds};
use crate::dsp::scf::{ScMap, db_difference};
use plotters::prelude::*;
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
    pub verdict: String,
    pub reason: String,
    pub bag: String,
    pub baseline: Option<String>,
    /// the fault the recording says it holds (simulated runs), for checking
    pub recorded_fault: Option<String>,
    pub sample_rate_hz: f64,
    pub analysed_samples: usize,
    pub first_sample_index: u64,
    pub bearing_frequencies: BearingFrequencies,
    pub indicators: Indicators,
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
        let f = &self.bearing_frequencies;
        s += &format!(
            "shaft {:.2} Hz, BPFI {:.2} Hz, BPFO {:.2} Hz, BSF {:.2} Hz, FTF {:.2} Hz\n",
            f.shaft_hz, f.bpfi_hz, f.bpfo_hz, f.bsf_hz, f.ftf_hz
        );
        let i = &self.indicators;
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

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn db(x: f64) -> f64 {
    10.0 * x.max(1e-30).log10()
}

/// Figure 9: one revolution of the raw signal, the periodic (gear) part and the residual.
pub fn plot_separation(
    path: &Path,
    raw: &[f64],
    a: &Analysis,
    fs: f64,
    shaft_hz: f64,
) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((3, 1));
    let v = a.separation.valid_from;
    let n = ((fs / shaft_hz) as usize).min(raw.len() - v);
    let series: [(&str, &[f64]); 3] = [
        ("raw signal", &raw[v..v + n]),
        (
            "periodic part (gear), DRS",
            &a.separation.periodic[v..v + n],
        ),
        (
            "residual (bearing + noise)",
            &a.separation.residual[v..v + n],
        ),
    ];
    for (area, (title, y)) in rows.iter().zip(series) {
        let m = y.iter().fold(1e-12f64, |m, v| m.max(v.abs()));
        let mut c = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n as f64 / fs * 1000.0, -m..m)?;
        c.configure_mesh()
            .x_desc("time (ms), one revolution")
            .y_desc("m/s^2")
            .draw()?;
        c.draw_series(LineSeries::new(
            y.iter()
                .enumerate()
                .map(|(i, v)| (i as f64 / fs * 1000.0, *v)),
            &BLUE,
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Figure 10: |S(alpha, f)| of the residual in dB, alpha across, f up.
pub fn plot_scf_map(path: &Path, map: &ScMap, title: &str) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let amax = *map.alpha_hz.last().unwrap_or(&1.0);
    let fmax = *map.f_hz.last().unwrap_or(&1.0);
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..amax, 0.0..fmax / 1000.0)?;
    c.configure_mesh()
        .x_desc("cyclic frequency alpha (Hz)")
        .y_desc("frequency f (kHz)")
        .draw()?;
    // each frequency row normalized by its PSD (alpha = 0): a coherence-like map that shows
    // cyclostationarity wherever in f it lives, not only where the PSD is large
    let psd: Vec<f64> = map.s[0].iter().map(|c| c.norm().max(1e-300)).collect();
    let first = map.alpha_hz.iter().position(|a| *a >= 1.0).unwrap_or(1);
    let mut top = 1e-300f64;
    for col in map.s.iter().skip(first) {
        for (v, p) in col.iter().zip(&psd) {
            top = top.max(v.norm() / p);
        }
    }
    let cols = map.alpha_hz.len();
    let step = cols.div_ceil(600).max(1);
    let da = map.alpha_hz.get(1).copied().unwrap_or(1.0) * step as f64;
    let dfk = map.f_hz.get(1).copied().unwrap_or(1.0) / 1000.0;
    let mut rects = Vec::new();
    for a0 in (0..cols).step_by(step) {
        for (i, f) in map.f_hz.iter().enumerate() {
            let v = (a0..(a0 + step).min(cols))
                .map(|a| map.s[a][i].norm() / psd[i])
                .fold(0.0, f64::max);
            let level = ((db(v) - db(top)) / 20.0 + 1.0).clamp(0.0, 1.0); // 20 dB range
            let g = (255.0 * (1.0 - level)) as u8;
            rects.push(Rectangle::new(
                [
                    (map.alpha_hz[a0], f / 1000.0),
                    (map.alpha_hz[a0] + da, f / 1000.0 + dfk),
                ],
                RGBColor(g, g, g).filled(),
            ));
        }
    }
    c.draw_series(rects)?;
    root.present()?;
    Ok(())
}

/// Figure 11: the four slice comparisons (dB against the baseline), or, without a baseline,
/// the four slice levels in dB.
pub fn plot_slices(path: &Path, a: &Analysis, base: Option<&Analysis>) -> DrawResult {
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 2));
    let items = [
        ("raw, alpha = 0", &a.raw_alpha0, base.map(|b| &b.raw_alpha0)),
        (
            "raw, alpha = shaft speed",
            &a.raw_shaft,
            base.map(|b| &b.raw_shaft),
        ),
        (
            "residual, alpha = 0",
            &a.residual_alpha0,
            base.map(|b| &b.residual_alpha0),
        ),
        (
            "residual, alpha = shaft speed",
            &a.residual_shaft,
            base.map(|b| &b.residual_shaft),
        ),
    ];
    for (area, (title, s, b)) in panels.iter().zip(items) {
        let y: Vec<f64> = match b {
            Some(b) => db_difference(&s.s, &b.s),
            None => s.s.iter().map(|c| db(c.norm())).collect(),
        };
        let (lo, hi) = y
            .iter()
            .skip(1)
            .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
        let (lo, hi) = if lo < hi {
            (lo - 1.0, hi + 1.0)
        } else {
            (-1.0, 1.0)
        };
        let fmax = s.df_hz * (s.s.len() - 1) as f64 / 1000.0;
        let mut c = ChartBuilder::on(area)
            .caption(
                format!(
                    "{title}{}",
                    if b.is_some() {
                        ": faulty / baseline"
                    } else {
                        ""
                    }
                ),
                ("sans-serif", 18),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..fmax, lo..hi)?;
        c.configure_mesh()
            .x_desc("frequency (kHz)")
            .y_desc(if b.is_some() {
                "dB difference"
            } else {
                "dB re 1 (m/s^2)^2/Hz"
            })
            .draw()?;
        c.draw_series(LineSeries::new(
            y.iter()
                .enumerate()
                .skip(1)
                .map(|(k, v)| (k as f64 * s.df_hz / 1000.0, *v)),
            &BLUE,
        ))?;
    }
    root.present()?;
    Ok(())
}

/// The squared envelope spectrum of the residual with the bearing frequencies marked.
pub fn plot_envelope(path: &Path, a: &Analysis, shaft_hz: f64) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let fmax = 4.0 * a.orders.bpfi.max(shaft_hz * 8.0);
    let n = ((fmax / a.ses_df_hz) as usize).min(a.ses.len());
    let top = a.ses[1..n].iter().cloned().fold(1e-30, f64::max);
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!(
                "squared envelope spectrum of the residual, band {:.0}-{:.0} Hz",
                a.envelope_band.f_low_hz, a.envelope_band.f_high_hz
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..fmax, 0.0..top * 1.1)?;
    c.configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc("amplitude")
        .draw()?;
    let o = &a.orders;
    for (f, col, name) in [
        (shaft_hz, BLACK, "shaft"),
        (o.ftf, MAGENTA, "FTF"),
        (o.bpfo, GREEN, "BPFO"),
        (o.bpfi, RED, "BPFI"),
        (2.0 * o.bsf, CYAN, "2xBSF"),
    ] {
        let mut h = 1.0;
        while h * f < fmax {
            c.draw_series(LineSeries::new(
                [(h * f, 0.0), (h * f, top * 1.1)],
                col.mix(0.4),
            ))?;
            h += 1.0;
        }
        c.draw_series([Text::new(
            name.to_string(),
            (f, top * 1.05),
            ("sans-serif", 14).into_font().color(&col),
        )])?;
    }
    c.draw_series(LineSeries::new(
        (1..n).map(|k| (k as f64 * a.ses_df_hz, a.ses[k])),
        &BLUE,
    ))?;
    root.present()?;
    Ok(())
}

/// The kurtogram: levels down, bands across, spectral kurtosis as grey level.
pub fn plot_kurtogram(path: &Path, a: &Analysis, fs: f64) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = &a.kurtogram.rows;
    let kmax = a.kurtogram.best.kurtosis.max(1e-9);
    let b = a.kurtogram.best;
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!(
                "kurtogram of the residual: best band {:.0}-{:.0} Hz, level {:.1}, SK {:.2}",
                b.f_low_hz, b.f_high_hz, b.level, b.kurtosis
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..fs / 2000.0, rows.len() as f64..0.0)?;
    c.configure_mesh()
        .x_desc("frequency (kHz)")
        .y_desc("row (level)")
        .draw()?;
    let mut rects = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        for band in row {
            let g = (255.0 * (1.0 - band.kurtosis / kmax)).clamp(0.0, 255.0) as u8;
            rects.push(Rectangle::new(
                [
                    (band.f_low_hz / 1000.0, r as f64),
                    (band.f_high_hz / 1000.0, r as f64 + 1.0),
                ],
                RGBColor(255, g, g).filled(),
            ));
        }
    }
    c.draw_series(rects)?;
    root.present()?;
    Ok(())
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
    Input(#[from] crate::diag::input::InputError),
    #[error("analysis of {what}: {source}")]
    Dsp {
        what: String,
        source: crate::dsp::DspError,
    },
    #[error("cannot write the report into {dir}: {source}")]
    Write { dir: String, source: std::io::Error },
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
    use crate::diag::{analyse, compare, input, min_samples};
    let th = Thresholds::default();
    progress("reading the bag");
    let rec = crate::bag::read_recording(bag)?;
    let what = bag.display().to_string();
    let asm = input::assemble(&rec, &what, min_samples)?;
    let mut warnings = asm.warnings.clone();
    let base = match baseline {
        Some(p) => {
            progress("reading the baseline");
            let r = crate::bag::read_recording(p)?;
            let b = input::assemble(&r, &p.display().to_string(), min_samples)?;
            input::check_baseline(&asm.signal, &b.signal)?;
            warnings.extend(b.warnings.iter().cloned());
            Some(b)
        }
        None => None,
    };
    progress("separating (DRS), spectral correlation, kurtogram, envelope");
    let a = analyse(&asm.signal, &th).map_err(|source| DiagnoseError::Dsp {
        what: what.clone(),
        source,
    })?;
    let b = match &base {
        Some(b) => Some(
            analyse(&b.signal, &th).map_err(|source| DiagnoseError::Dsp {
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
            &a,
            fs,
            shaft,
        ),
        &mut warnings,
    );
    let v = a.separation.valid_from;
    let res = &a.separation.residual[v..];
    let map_len = res.len().min((10.0 * fs) as usize);
    match crate::dsp::scf::fast_sc(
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
                "spectral correlation of the residual (Fast SC), |S(alpha, f)| / S(0, f), 20 dB grey scale",
            ),
            &mut warnings,
        ),
        Err(e) => warnings.push(format!("figure scf_map.png not drawn: {e}")),
    }
    fig(
        "slices.png",
        plot_slices(&out.join("slices.png"), &a, b.as_ref()),
        &mut warnings,
    );
    fig(
        "envelope.png",
        plot_envelope(&out.join("envelope.png"), &a, shaft),
        &mut warnings,
    );
    fig(
        "kurtogram.png",
        plot_kurtogram(&out.join("kurtogram.png"), &a, fs),
        &mut warnings,
    );
    let o = &a.orders;
    let summary = Summary {
        verdict: a.verdict.to_string(),
        reason: a.reason.clone(),
        bag: what,
        baseline: baseline.map(|p| p.display().to_string()),
        recorded_fault: asm.truth.clone(),
        sample_rate_hz: fs,
        analysed_samples: asm.signal.samples.len(),
        first_sample_index: asm.first_sample_index,
        bearing_frequencies: BearingFrequencies {
            shaft_hz: shaft,
            ftf_hz: o.ftf,
            bpfo_hz: o.bpfo,
            bpfi_hz: o.bpfi,
            bsf_hz: o.bsf,
        },
        indicators: a.indicators.clone(),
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
