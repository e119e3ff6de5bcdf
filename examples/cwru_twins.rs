//! Each CWRU development record beside its simulated twin, by the measures of
//! `rigsim::calibration`: `cargo run --release --example cwru_twins [-- SEED [DIR]]`, DIR
//! the folder of the records (default ../shared/realdata/cwru). Prints one row per record;
//! docs/calibration-cwru.md keeps the record. KEY=VALUE arguments after the seed and the
//! folder are laid over every twin's configuration (the calibration's trials), and
//! `figure=RECORD` draws docs/figures/cwru_twin_RECORD.png: the record beside its twin
//! (waveform, PSD, envelope spectrum). `bands=1` also prints the rms in 1 kHz bands up to
//! the Nyquist frequency, record and twin: where each one's content is. `files=A.mat,B.mat`
//! takes those records of DIR instead of the development ones: any CWRU record, its
//! condition read from its name (`rigsim::calibration::Condition::from_cwru_file_name`) and
//! its measured speed.

use plotters::prelude::*;
use rigsim::calibration::{Condition, Measures, cwru_development, measure};
use rigsim::dsp::Plans;
use std::path::{Path, PathBuf};

fn main() {
    if let Err(e) = real_main() {
        eprintln!("cwru_twins: {e}");
        std::process::exit(1);
    }
}

fn row(m: &Measures) -> String {
    format!(
        "rms {:6.3}  kurt {:5.2}  psd peak {:6.0} Hz  line {}",
        m.rms_m_s2,
        m.kurtosis,
        m.psd_peak_hz,
        m.line_ratio.map_or("   -".into(), |l| format!("{l:6.1}"))
    )
}

fn real_main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map_or(Ok(9301), |s| s.parse())?;
    let dir = args.get(1).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/realdata/cwru"),
        PathBuf::from,
    );
    let figure: Option<u32> = args
        .iter()
        .find_map(|a| a.strip_prefix("figure="))
        .map(|r| r.parse())
        .transpose()?;
    let bands = args.iter().any(|a| a == "bands=1");
    let conditions = match args.iter().find_map(|a| a.strip_prefix("files=")) {
        Some(list) => list
            .split(',')
            .map(Condition::from_cwru_file_name)
            .collect::<Result<Vec<_>, _>>()?,
        None => cwru_development(),
    };
    let extra: Vec<String> = args
        .iter()
        .skip(2)
        .filter(|a| !a.starts_with("figure=") && !a.starts_with("files=") && *a != "bands=1")
        .cloned()
        .collect();
    let mut plans = Plans::new();
    for c in conditions {
        let table =
            rigsim::import::formats::read(&dir.join(&c.file), rigsim::import::MAX_INPUT_BYTES)?;
        let Some((channel, rpm)) = c.variables(table.channel_names()) else {
            return Err(format!(
                "{}: no channel _{}_time of its own record among {:?}",
                c.file,
                c.end,
                table.channel_names()
            )
            .into());
        };
        let c = c.clone().at_rpm(table.scalar(&rpm));
        let Some(real) = table.channel(&channel) else {
            return Err(format!("{}: no channel {channel}", c.file).into());
        };
        let real: Vec<f64> = real
            .iter()
            .map(|v| v * rigsim::import::STANDARD_GRAVITY_M_S2)
            .collect();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let (sim, cfg) = rigsim::calibration::twin_signal(&c, seed, 10.0, root, &extra)?;
        let orders = rigsim::rig::BearingGeometry::from_config(&cfg.bearing).orders();
        let f = c.fault_hz(&orders);
        let mr = measure(&mut plans, &real, c.sample_rate_hz, f);
        let ms = measure(&mut plans, &sim, c.sample_rate_hz, f);
        println!("{:>4} {:16} real {}", c.record, c.fault, row(&mr));
        println!("{:>4} {:16} twin {}", "", "", row(&ms));
        if bands {
            for (name, x) in [("real", &real), ("twin", &sim)] {
                println!(
                    "{:>21} {name} kHz bands rms {}",
                    "",
                    band_rms(&mut plans, x, c.sample_rate_hz)
                );
            }
        }
        if figure == Some(c.record) {
            let path = root.join(format!("docs/figures/cwru_twin_{}.png", c.record));
            draw(&path, &c, &real, &sim, f, &mut plans)?;
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// The rms in each 1 kHz band from 0 to fs/2, m/s², from the Welch PSD.
fn band_rms(plans: &mut Plans, x: &[f64], fs: f64) -> String {
    let nfft = ((fs / 12_000.0 * 512.0) as usize).next_power_of_two();
    let psd = rigsim::dsp::spectrum::welch_psd(plans, x, fs, nfft);
    let df = fs / nfft as f64;
    (0..(fs / 2000.0) as usize)
        .map(|b| {
            let p: f64 = psd
                .iter()
                .enumerate()
                .filter(|(k, _)| ((*k as f64 * df) / 1000.0) as usize == b)
                .map(|(_, v)| v * df)
                .sum();
            format!("{:.2}", p.sqrt())
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Record (blue) and twin (red): 0.1 s of waveform each, their PSDs in dB, and their
/// envelope spectra up to 500 Hz with the fault's line marked.
fn draw(
    path: &Path,
    c: &rigsim::calibration::Condition,
    real: &[f64],
    sim: &[f64],
    fault_hz: Option<f64>,
    plans: &mut Plans,
) -> Result<(), Box<dyn std::error::Error>> {
    let fs = c.sample_rate_hz;
    let root = BitMapBackend::new(path, (1100, 1100)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((3, 1));
    let title = format!(
        "CWRU record {} ({}, {:.3} mm, {} rpm, {} Hz): record (blue) and its simulated twin (red)",
        c.record,
        c.fault,
        c.size_m * 1e3,
        c.rpm,
        fs
    );
    let n = (0.1 * fs) as usize;
    let peak = real[..n]
        .iter()
        .chain(&sim[..n])
        .fold(0.0f64, |a, v| a.max(v.abs()));
    {
        let top = rows[0].split_evenly((1, 2));
        for (area, x, colour, name) in [
            (&top[0], real, &BLUE, "record"),
            (&top[1], sim, &RED, "twin"),
        ] {
            let mut ch = ChartBuilder::on(area)
                .caption(format!("{name}: waveform, m/s^2"), ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(45)
                .build_cartesian_2d(0.0..100.0, -peak..peak)?;
            ch.configure_mesh().x_desc("ms").draw()?;
            ch.draw_series(LineSeries::new(
                x[..n]
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| (k as f64 / fs * 1e3, v)),
                colour,
            ))?;
        }
    }
    let nfft = ((fs / 12_000.0 * 512.0) as usize).next_power_of_two();
    let psd = |x: &[f64], p: &mut Plans| -> Vec<f64> {
        rigsim::dsp::spectrum::welch_psd(p, x, fs, nfft)
            .iter()
            .map(|v| 10.0 * (v.max(1e-30)).log10())
            .collect()
    };
    let (pr, ps) = (psd(real, plans), psd(sim, plans));
    let lo = pr
        .iter()
        .chain(&ps)
        .skip(1)
        .cloned()
        .fold(f64::INFINITY, f64::min)
        .max(-120.0);
    let hi = pr
        .iter()
        .chain(&ps)
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max)
        + 3.0;
    {
        let mut ch = ChartBuilder::on(&rows[1])
            .caption(
                format!("{title}; PSD, dB re 1 (m/s^2)^2/Hz"),
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..fs / 2000.0, lo..hi)?;
        ch.configure_mesh().x_desc("kHz").draw()?;
        let df = fs / nfft as f64 / 1000.0;
        for (p, colour) in [(&pr, &BLUE), (&ps, &RED)] {
            ch.draw_series(LineSeries::new(
                p.iter().enumerate().map(|(k, &v)| (k as f64 * df, v)),
                colour,
            ))?;
        }
    }
    {
        let band = (rigsim::calibration::ENVELOPE_BAND_LOW_HZ, 0.45 * fs);
        let env = |x: &[f64], p: &mut Plans| -> Vec<f64> {
            let s =
                rigsim::dsp::envelope::banded_squared_envelope_spectrum(p, x, fs, band.0, band.1);
            let top = s
                .iter()
                .take((500.0 / (fs / x.len() as f64)) as usize)
                .skip(2)
                .cloned()
                .fold(0.0f64, f64::max);
            s.iter().map(|v| v / top.max(1e-30)).collect()
        };
        let (er, es) = (env(real, plans), env(sim, plans));
        let mut ch = ChartBuilder::on(&rows[2])
            .caption("squared envelope spectrum (1 kHz - 0.45 fs), each over its largest line below 500 Hz; grey: the fault's line", ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..500.0, 0.0..1.05)?;
        ch.configure_mesh().x_desc("Hz").draw()?;
        if let Some(f) = fault_hz {
            ch.draw_series(LineSeries::new([(f, 0.0), (f, 1.05)], BLACK.mix(0.3)))?;
        }
        for (e, x, colour) in [(&er, real, &BLUE), (&es, sim, &RED)] {
            let df = fs / x.len() as f64;
            ch.draw_series(LineSeries::new(
                e.iter()
                    .enumerate()
                    .skip(1)
                    .take_while(|(k, _)| (*k as f64) * df <= 500.0)
                    .map(|(k, &v)| (k as f64 * df, v)),
                colour,
            ))?;
        }
    }
    root.present()?;
    Ok(())
}
