//! The figures of a diagnosis, after the paper's figures 9-11 plus the envelope spectrum and
//! the kurtogram (PNG), from plain analysis results. The procedure that draws them is
//! `diag::pipeline`.

use crate::dsp::drs::Separation;
use crate::dsp::kurtogram::{Band, Kurtogram};
use crate::dsp::scf::{ScMap, Slice, db_difference};
use crate::rig::BearingOrders;
use plotters::prelude::*;
use std::path::Path;

pub type DrawResult = Result<(), Box<dyn std::error::Error>>;

use crate::dsp::db::power_db as db;

/// Figure 9: one revolution of the raw signal, the periodic (gear) part and the residual.
pub fn plot_separation(
    path: &Path,
    raw: &[f64],
    sep: &Separation,
    fs: f64,
    shaft_hz: f64,
) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((3, 1));
    let v = sep.valid_from;
    let n = ((fs / shaft_hz) as usize).min(raw.len() - v);
    let series: [(&str, &[f64]); 3] = [
        ("raw signal", &raw[v..v + n]),
        ("periodic part (gear), DRS", &sep.periodic[v..v + n]),
        ("residual (bearing + noise)", &sep.residual[v..v + n]),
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
/// The four slices of figure 11, in its order.
#[derive(Debug, Clone, Copy)]
pub struct Slices<'a> {
    pub raw_alpha0: &'a Slice,
    pub raw_shaft: &'a Slice,
    pub residual_alpha0: &'a Slice,
    pub residual_shaft: &'a Slice,
}

pub fn plot_slices(path: &Path, a: Slices, base: Option<Slices>) -> DrawResult {
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 2));
    let items = [
        ("raw, alpha = 0", a.raw_alpha0, base.map(|b| b.raw_alpha0)),
        (
            "raw, alpha = shaft speed",
            a.raw_shaft,
            base.map(|b| b.raw_shaft),
        ),
        (
            "residual, alpha = 0",
            a.residual_alpha0,
            base.map(|b| b.residual_alpha0),
        ),
        (
            "residual, alpha = shaft speed",
            a.residual_shaft,
            base.map(|b| b.residual_shaft),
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
/// The squared envelope spectrum (`ses`, bins of `ses_df_hz`) in its band.
pub struct Envelope<'a> {
    pub ses: &'a [f64],
    pub ses_df_hz: f64,
    pub band: &'a Band,
    /// the bearing frequencies, Hz
    pub orders: &'a BearingOrders,
    /// the signal was resampled to shaft angle: the axis is in shaft orders
    pub in_orders: bool,
    /// a line added to the caption (the bearing finding's spall size)
    pub note: Option<&'a str>,
}

pub fn plot_envelope(path: &Path, a: Envelope, shaft_hz: f64) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    // four times the highest bearing frequency; a speed too low (or not finite) for that to
    // span two bins shows the whole spectrum instead
    let wanted = 4.0 * a.orders.bpfi.max(shaft_hz * 8.0);
    let whole = a.ses_df_hz * a.ses.len() as f64;
    let (fmax, n) = if a.ses_df_hz > 0.0 && wanted.is_finite() && wanted >= 2.0 * a.ses_df_hz {
        (wanted, ((wanted / a.ses_df_hz) as usize).min(a.ses.len()))
    } else {
        (whole, a.ses.len())
    };
    if n < 2 || !(fmax.is_finite() && fmax > 0.0) {
        // nothing to draw: an empty figure, not a panic
        root.present()?;
        return Ok(());
    }
    // in the angle domain a frequency at the mean speed is an order times that speed
    let (sx, x_desc) = if a.in_orders && shaft_hz > 0.0 {
        (1.0 / shaft_hz, "shaft order (resampled to shaft angle)")
    } else {
        (1.0, "frequency (Hz)")
    };
    let top = a.ses[1..n].iter().cloned().fold(1e-30, f64::max);
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!(
                "squared envelope spectrum of the residual, band {:.0}-{:.0} Hz{}",
                a.band.f_low_hz,
                a.band.f_high_hz,
                a.note.map_or(String::new(), |n| format!("; {n}"))
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..fmax * sx, 0.0..top * 1.1)?;
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc("amplitude")
        .draw()?;
    let o = a.orders;
    for (f, col, name) in [
        (shaft_hz, BLACK, "shaft"),
        (o.ftf, MAGENTA, "FTF"),
        (o.bpfo, GREEN, "BPFO"),
        (o.bpfi, RED, "BPFI"),
        (2.0 * o.bsf, CYAN, "2xBSF"),
    ] {
        // a frequency of zero (or one that is not finite) has no harmonics to mark, and a
        // tiny one is marked at most 200 times
        if !(f.is_finite() && f > 0.0) {
            continue;
        }
        let mut h = 1.0;
        while h * f < fmax && h <= 200.0 {
            c.draw_series(LineSeries::new(
                [(h * f * sx, 0.0), (h * f * sx, top * 1.1)],
                col.mix(0.4),
            ))?;
            h += 1.0;
        }
        c.draw_series([Text::new(
            name.to_string(),
            (f * sx, top * 1.05),
            ("sans-serif", 14).into_font().color(&col),
        )])?;
    }
    c.draw_series(LineSeries::new(
        (1..n).map(|k| (k as f64 * a.ses_df_hz * sx, a.ses[k])),
        &BLUE,
    ))?;
    root.present()?;
    Ok(())
}

/// The kurtogram: levels down, bands across, spectral kurtosis as grey level.
pub fn plot_kurtogram(path: &Path, kg: &Kurtogram, fs: f64) -> DrawResult {
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = &kg.rows;
    let kmax = kg.best.kurtosis.max(1e-9);
    let b = kg.best;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_at_a_speed_below_one_bin_draws_without_a_panic() {
        let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let ses: Vec<f64> = (0..4096).map(|k| 1.0 / (1.0 + k as f64)).collect();
        let band = Band {
            level: 1.0,
            index: 0,
            f_low_hz: 1000.0,
            f_high_hz: 3000.0,
            kurtosis: 1.0,
        };
        // a tacho of 2000 pulses per revolution read as one: the shaft at 1/2000 of its speed
        for shaft_hz in [0.01, 0.0, 1e-300, f64::NAN, f64::INFINITY] {
            let orders = BearingOrders {
                ftf: 0.4 * shaft_hz,
                bpfo: 3.6 * shaft_hz,
                bpfi: 5.4 * shaft_hz,
                bsf: 2.3 * shaft_hz,
            };
            let a = Envelope {
                ses: &ses,
                ses_df_hz: 1.0,
                band: &band,
                orders: &orders,
                in_orders: true,
                note: Some("spall not resolved: a test"),
            };
            let p = d.path().join("ses.png");
            let r = plot_envelope(&p, a, shaft_hz);
            assert!(r.is_ok(), "{shaft_hz}: {r:?}");
            assert!(p.is_file(), "{shaft_hz}: no figure");
        }
    }
}
