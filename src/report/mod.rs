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

/// The fault family a finding names, whose lines the envelope figure marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// BPFI, with its shaft-rate sidebands
    Inner,
    /// BPFO
    Outer,
    /// 2xBSF, with its cage-rate sidebands
    Ball,
}

/// The squared envelope spectrum (`ses`, bins of `ses_df_hz`) in its band, and what the
/// verdict read in it.
pub struct Envelope<'a> {
    pub ses: &'a [f64],
    pub ses_df_hz: f64,
    pub band: &'a Band,
    /// the bearing frequencies, Hz
    pub orders: &'a BearingOrders,
    /// the signal was resampled to shaft angle: the axis is in shaft orders
    pub in_orders: bool,
    /// the found fault's family (None: nothing found, every candidate family is marked)
    pub family: Option<Family>,
    /// the figure's sensor and its verdict, e.g. `bearing1: inner-localized`
    pub title: String,
    /// the band and values the verdict used, as summary.txt says them
    pub note: [String; 2],
    /// a line more under the note (the bearing finding's spall size)
    pub size: Option<&'a str>,
}

/// One family of lines to mark: name, colour, its frequency, Hz, how many harmonics, and
/// its sidebands' spacing, Hz, if it has any.
struct Lines {
    name: &'static str,
    colour: RGBColor,
    hz: f64,
    harmonics: u32,
    sideband: Option<(&'static str, f64)>,
}

/// The lines the figure marks: the found family's first four harmonics with their
/// sidebands, or, when nothing was found, the first three of every candidate family.
fn envelope_lines(a: &Envelope, shaft_hz: f64) -> Vec<Lines> {
    let o = a.orders;
    let inner = |harmonics| Lines {
        name: "BPFI",
        colour: RED,
        hz: o.bpfi,
        harmonics,
        sideband: Some(("shaft", shaft_hz)),
    };
    let outer = |harmonics| Lines {
        name: "BPFO",
        colour: RGBColor(0, 150, 0),
        hz: o.bpfo,
        harmonics,
        sideband: None,
    };
    let ball = |harmonics| Lines {
        name: "2xBSF",
        colour: RGBColor(0, 140, 200),
        hz: 2.0 * o.bsf,
        harmonics,
        sideband: Some(("FTF", o.ftf)),
    };
    let shaft = Lines {
        name: "shaft",
        colour: BLACK,
        hz: shaft_hz,
        harmonics: 1,
        sideband: None,
    };
    let mut out = match a.family {
        Some(Family::Inner) => vec![inner(4)],
        Some(Family::Outer) => vec![outer(4)],
        Some(Family::Ball) => vec![ball(4)],
        None => {
            let mut all = vec![outer(3), inner(3), ball(3)];
            for l in &mut all {
                l.sideband = None;
            }
            all
        }
    };
    out.push(shaft);
    // a frequency of zero (or one that is not finite) has no lines to mark
    out.retain(|l| l.hz.is_finite() && l.hz > 0.0);
    out
}

pub fn plot_envelope(path: &Path, a: Envelope, shaft_hz: f64) -> DrawResult {
    let root = BitMapBackend::new(path, (1100, 580)).into_drawing_area();
    root.fill(&WHITE)?;
    let lines = envelope_lines(&a, shaft_hz);
    // the marked harmonics and their sidebands, with room; a speed too low (or not finite)
    // for that to span two bins shows the whole spectrum instead
    let wanted = lines
        .iter()
        .map(|l| (l.harmonics as f64 + 0.5) * l.hz)
        .fold(8.0 * shaft_hz, f64::max);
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
    let (head, body) = root.split_vertically(88);
    let (plot, legend) = body.split_horizontally(880);
    head.draw(&Text::new(
        format!("squared envelope spectrum of the residual, {}", a.title),
        (12, 6),
        ("sans-serif", 20),
    ))?;
    for (k, line) in a.note.iter().map(String::as_str).chain(a.size).enumerate() {
        head.draw(&Text::new(
            line.to_string(),
            (12, 32 + 18 * k as i32),
            ("sans-serif", 14),
        ))?;
    }
    let top = a.ses[1..n].iter().cloned().fold(1e-30, f64::max);
    let mut c = ChartBuilder::on(&plot)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..fmax * sx, 0.0..top * 1.12)?;
    c.configure_mesh()
        .disable_x_mesh()
        .x_desc(x_desc)
        .y_desc("amplitude")
        .draw()?;
    let vline = |f: f64| [(f * sx, 0.0), (f * sx, top * 1.12)];
    for l in &lines {
        for h in 1..=l.harmonics {
            let f = h as f64 * l.hz;
            if f >= fmax {
                break;
            }
            c.draw_series(LineSeries::new(vline(f), l.colour.mix(0.55)))?;
            if let Some((_, d)) = l.sideband.filter(|_| a.family.is_some()) {
                for side in [f - d, f + d] {
                    c.draw_series(DashedLineSeries::new(
                        vline(side),
                        6,
                        4,
                        l.colour.mix(0.35).into(),
                    ))?;
                }
            }
            // only the found family's harmonics are numbered: candidates lie too close
            // together for labels (the Koyo 1205's BPFO and 2xBSF are 3 Hz apart at 10 Hz)
            if a.family.is_some() && l.name != "shaft" {
                c.draw_series([Text::new(
                    format!("{h}x"),
                    (f * sx, top * 1.1),
                    ("sans-serif", 14).into_font().color(&l.colour),
                )])?;
            }
        }
    }
    c.draw_series(LineSeries::new(
        (1..n).map(|k| (k as f64 * a.ses_df_hz * sx, a.ses[k])),
        &BLUE,
    ))?;
    draw_line_legend(&legend, &lines, a.family.is_some())?;
    root.present()?;
    Ok(())
}

/// The marked lines' names and frequencies beside the plot, never over the data.
fn draw_line_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lines: &[Lines],
    sidebands: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut y = 20;
    for l in lines {
        area.draw(&PathElement::new(
            vec![(6, y + 8), (30, y + 8)],
            l.colour.stroke_width(2),
        ))?;
        let harmonics = if l.harmonics > 1 {
            format!(" (1-{}x)", l.harmonics)
        } else {
            String::new()
        };
        area.draw(&Text::new(
            format!("{} {:.2} Hz{harmonics}", l.name, l.hz),
            (36, y),
            ("sans-serif", 14).into_font().color(&l.colour),
        ))?;
        y += 22;
        if let Some((name, d)) = l.sideband.filter(|_| sidebands) {
            area.draw(&Text::new(
                format!("  dashed: +/- {name} {d:.2} Hz"),
                (36, y),
                ("sans-serif", 13).into_font().color(&l.colour),
            ))?;
            y += 22;
        }
    }
    Ok(())
}

/// The kurtogram's cells that count: inside the anti-alias passband (above it the filter's
/// roll-off, where a few large impacts out-kurtose everything) and off DC (where the shaft
/// and gear content sits). The analysis picks its envelope bands among the same cells.
pub struct KurtogramView<'a> {
    pub kurtogram: &'a Kurtogram,
    pub sample_rate_hz: f64,
    /// the top of the passband, Hz
    pub passband_hz: f64,
    /// the band the envelope (and so the verdict) was read in, Hz
    pub envelope_band_hz: [f64; 2],
}

/// The kurtogram: levels down, bands across, log spectral kurtosis as colour, the cells at
/// DC and in the roll-off left out (grey), the envelope's band outlined.
pub fn plot_kurtogram(path: &Path, v: KurtogramView) -> DrawResult {
    let root = BitMapBackend::new(path, (1100, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = &v.kurtogram.rows;
    let counts = |b: &Band| b.f_low_hz > 0.0 && b.f_high_hz <= v.passband_hz + 1e-9;
    let best = rows
        .iter()
        .flatten()
        .filter(|b| counts(b))
        .copied()
        .fold(None::<Band>, |m, b| match m {
            Some(m) if m.kurtosis >= b.kurtosis => Some(m),
            _ => Some(b),
        });
    // log(1 + SK): a few impulsive cells no longer wash the rest out to white
    let shade = |sk: f64| (1.0 + sk.max(0.0)).ln();
    let top = best.map_or(1.0, |b| shade(b.kurtosis)).max(1e-9);
    let (head, body) = root.split_vertically(64);
    let (plot, bar) = body.split_horizontally(980);
    let [lo, hi] = v.envelope_band_hz;
    head.draw(&Text::new(
        "kurtogram of the residual (colour: ln(1 + SK); grey: left out, at DC and in the anti-alias roll-off)",
        (12, 6),
        ("sans-serif", 18),
    ))?;
    head.draw(&Text::new(
        match best {
            Some(b) => format!(
                "most impulsive cell {:.0}-{:.0} Hz (level {:.1}, SK {:.2}); envelope read in {lo:.0}-{hi:.0} Hz (outlined)",
                b.f_low_hz, b.f_high_hz, b.level, b.kurtosis
            ),
            None => format!("no cell inside the passband; envelope read in {lo:.0}-{hi:.0} Hz"),
        },
        (12, 34),
        ("sans-serif", 14),
    ))?;
    let levels: Vec<f64> = rows
        .iter()
        .map(|r| r.first().map_or(0.0, |b| b.level))
        .collect();
    let mut c = ChartBuilder::on(&plot)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        // rows centred on whole numbers, so each level's label sits on its row
        .build_cartesian_2d(
            0.0..v.sample_rate_hz / 2000.0,
            rows.len() as f64 - 0.5..-0.5,
        )?;
    c.configure_mesh()
        .disable_mesh()
        .x_desc("frequency (kHz)")
        .y_desc("level")
        .y_labels(rows.len() + 1)
        .y_label_formatter(&|y| {
            let r = y.round();
            if (y - r).abs() > 1e-6 || r < 0.0 {
                return String::new();
            }
            levels
                .get(r as usize)
                .map_or(String::new(), |l| format!("{l:.1}"))
        })
        .draw()?;
    let mut cells = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        for b in row {
            let corners = [
                (b.f_low_hz / 1000.0, r as f64 - 0.5),
                (b.f_high_hz / 1000.0, r as f64 + 0.5),
            ];
            let fill = if counts(b) {
                heat(shade(b.kurtosis) / top)
            } else {
                RGBColor(185, 185, 185)
            };
            cells.push(Rectangle::new(corners, fill.filled()));
        }
    }
    c.draw_series(cells)?;
    c.draw_series([Rectangle::new(
        [(lo / 1000.0, -0.5), (hi / 1000.0, rows.len() as f64 - 0.5)],
        BLUE.stroke_width(3),
    )])?;
    draw_colour_bar(&bar, top)?;
    root.present()?;
    Ok(())
}

/// White through yellow and red to dark red, for t in [0, 1].
fn heat(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (255.0, 255.0, 255.0),
        (255.0, 220.0, 60.0),
        (230.0, 40.0, 20.0),
        (100.0, 0.0, 0.0),
    ];
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour scale beside the kurtogram, labelled in SK.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    top: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (y0, y1) = (20, 480);
    let steps = 46;
    for k in 0..steps {
        let t = 1.0 - k as f64 / steps as f64;
        let ya = y0 + (y1 - y0) * k / steps;
        let yb = y0 + (y1 - y0) * (k + 1) / steps;
        area.draw(&Rectangle::new([(10, ya), (34, yb)], heat(t).filled()))?;
    }
    for k in 0..=4 {
        let t = 1.0 - k as f64 / 4.0;
        let sk = (t * top).exp() - 1.0;
        area.draw(&Text::new(
            format!("{sk:.1}"),
            (38, y0 + (y1 - y0) * k / 4 - 6),
            ("sans-serif", 12),
        ))?;
    }
    area.draw(&Text::new("SK", (12, y1 + 8), ("sans-serif", 13)))?;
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
                family: [None, Some(Family::Inner)][(shaft_hz == 0.0) as usize],
                title: "sensor bearing1: good".into(),
                note: ["envelope".into(), "residual".into()],
                size: Some("spall not resolved: a test"),
            };
            let p = d.path().join("ses.png");
            let r = plot_envelope(&p, a, shaft_hz);
            assert!(r.is_ok(), "{shaft_hz}: {r:?}");
            assert!(p.is_file(), "{shaft_hz}: no figure");
        }
    }
}
