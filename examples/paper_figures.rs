//! The model's figures 10 and 11 beside what the paper says of them, and the paper's
//! statements measured: `cargo run --release --example paper_figures [-- SEED [SECONDS]]`
//! writes docs/figures/paper_10_11.png and prints one table row per statement
//! (docs/calibration.md keeps the record; `rigsim::diag::paper` measures them). After the
//! seed and seconds, `--config FILE` lays a configuration file over the embedded defaults
//! and KEY=VALUE settings over that.
//!
//! Three rigs of the same seed are simulated in process (good bearings, a localized and an
//! extended inner-race fault, from t = 0) and analysed as `diagnose` does; the slices are
//! the residual's and the raw signal's at alpha = 0 and alpha = shaft speed.

use plotters::prelude::*;
use rigsim::config::RigConfig;
use rigsim::dsp::Plans;
use rigsim::dsp::scf::{Slice, db_difference};
use std::path::Path;

fn bands(v: &[f64; 5]) -> String {
    v.map(|x| format!("{x:.2}")).join(" / ")
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("paper_figures: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = match args.first() {
        Some(s) => s
            .parse()
            .map_err(|_| format!("seed `{s}`: a whole number"))?,
        None => 6801,
    };
    let seconds: f64 = match args.get(1) {
        Some(s) => match s.parse::<f64>() {
            Ok(v) if (5.0..=60.0).contains(&v) => v,
            _ => return Err(format!("seconds `{s}`: a number from 5 to 60").into()),
        },
        None => 10.0,
    };
    let mut settings = args.get(2..).unwrap_or_default();
    // a configuration file first (laid over the embedded defaults), then KEY=VALUE settings
    let text;
    let mut file = None;
    if settings.first().map(String::as_str) == Some("--config") {
        let path = settings
            .get(1)
            .ok_or("--config needs a file: --config FILE")?;
        text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
        file = Some((path.as_str(), text.as_str()));
        settings = &settings[2..];
    }
    let mut cfg = RigConfig::from_layers(file, settings)?;
    cfg.seed = seed;
    let rigs = rigsim::diag::paper::simulate_rigs(&cfg, seconds)?;
    let (good, loc, ext) = (&rigs.good, &rigs.localized, &rigs.extended);
    let df = ext.residual_shaft.df_hz;
    let m = rigs.measure(&mut Plans::new())?;

    println!(
        "seed {seed}, {seconds} s; bands {:?} Hz",
        rigsim::diag::paper::BANDS_HZ
    );
    println!("| statement | measured |");
    println!("|---|---|");
    println!(
        "| fig. 10: residual coherence at alpha = shaft speed, band means (extended) | {} (good: {}) |",
        bands(&m.coherence_band_means),
        bands(&m.good_coherence_band_means)
    );
    println!(
        "| fig. 10: continuous (above twice the good bearing's) up to | {:.1} kHz |",
        m.continuous_to_hz / 1000.0
    );
    println!(
        "| fig. 10: continuous over 0.5-5 kHz: share above twice the good bearing's | {:.2} |",
        m.continuous_share_500_to_5000_hz
    );
    println!(
        "| fig. 10: highest near 3 kHz; the maximum (500 Hz smoothing) at | {:.2} kHz |",
        m.maximum_hz / 1000.0
    );
    println!(
        "| fig. 10: also at 15 kHz: 14-16 kHz mean over the good bearing's | {:.1}x |",
        m.at_15_khz_over_good
    );
    let p = m.peaks_1x_2x_3x_bpfi;
    println!(
        "| fig. 10: 2x, 3x shaft and BPFI small; peak coherence at 1x / 2x / 3x / BPFI | {:.2} / {:.2} / {:.2} / {:.2} |",
        p[0], p[1], p[2], p[3]
    );
    for (what, fault, d) in [
        ("11a: raw alpha = 0", "localized", &m.raw_db_localized),
        ("11a: raw alpha = 0", "extended", &m.raw_db_extended),
        (
            "11b: residual alpha = shaft",
            "localized",
            &m.residual_shaft_db_localized,
        ),
        (
            "11b: residual alpha = shaft",
            "extended",
            &m.residual_shaft_db_extended,
        ),
    ] {
        println!(
            "| fig. {what}, median dB against good, {fault} | {} |",
            bands(d)
        );
    }
    let raw0_loc = db_difference(&loc.raw_alpha0.s, &good.raw_alpha0.s);
    let raw0_ext = db_difference(&ext.raw_alpha0.s, &good.raw_alpha0.s);
    let resa_loc = db_difference(&loc.residual_shaft.s, &good.residual_shaft.s);
    let resa_ext = db_difference(&ext.residual_shaft.s, &good.residual_shaft.s);

    let out = Path::new("docs/figures/paper_10_11.png");
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    draw(
        out,
        &ext.residual_shaft,
        &good.residual_shaft,
        [&raw0_loc, &raw0_ext],
        [&resa_loc, &resa_ext],
        df,
    )?;
    eprintln!(
        "paper_figures: wrote {} ({} samples each)",
        out.display(),
        rigs.signal.samples.len()
    );
    Ok(())
}

type Lines<'a> = [&'a Vec<f64>; 2];

fn draw(
    path: &Path,
    ext: &Slice,
    good: &Slice,
    raw0: Lines,
    res_shaft: Lines,
    df: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (1100, 1150)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((3, 1));
    let khz = |i: usize| i as f64 * df / 1000.0;
    // figure 10
    {
        let mut c = ChartBuilder::on(&rows[0])
            .caption(
                "Fig. 10, extended fault: residual coherence at alpha = shaft speed. Paper: \
                 continuous, highest near 3 kHz, also at 15 kHz",
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..24.0, 0.0..1.0)?;
        c.configure_mesh()
            .x_desc("kHz")
            .y_desc("coherence")
            .draw()?;
        for (s, colour, name) in [(ext, &RED, "extended"), (good, &BLUE, "good")] {
            c.draw_series(LineSeries::new(
                s.coherence.iter().enumerate().map(|(i, &v)| (khz(i), v)),
                colour,
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        c.configure_series_labels().border_style(BLACK).draw()?;
    }
    // figure 11: a and b
    for (area, lines, title) in [
        (
            &rows[1],
            raw0,
            "Fig. 11a: raw signal at alpha = 0, dB against the good bearing. Paper: localized \
             clearly up, extended not; below 5 kHz neither clearly",
        ),
        (
            &rows[2],
            res_shaft,
            "Fig. 11b: residual at alpha = shaft speed, dB against the good bearing",
        ),
    ] {
        let mut c = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..24.0, -10.0..40.0)?;
        c.configure_mesh().x_desc("kHz").y_desc("dB").draw()?;
        for (d, colour, name) in [
            (lines[0], &RED, "localized"),
            (lines[1], &GREEN, "extended"),
        ] {
            c.draw_series(LineSeries::new(
                d.iter()
                    .enumerate()
                    .skip(1)
                    .map(|(i, &v)| (khz(i), v.clamp(-10.0, 40.0))),
                colour,
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        c.draw_series(LineSeries::new([(5.0, -10.0), (5.0, 40.0)], BLACK.mix(0.4)))?;
        c.configure_series_labels().border_style(BLACK).draw()?;
    }
    root.present()?;
    Ok(())
}
