//! The spall-size estimate against the simulated truth: `cargo run --release --example
//! spall_size_sweep [-- [--seconds=S] SEED...]` simulates inner- and outer-race spalls of
//! 0.6-3 mm at 6-20 Hz (48 kHz, 3 s each by default, in process), diagnoses each as `diagnose` does and prints one
//! row per case and the share within 20 % (or 0.1 mm) and inside the interval
//! (docs/spall-size.md keeps the record).

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use rigsim::diag::{Analyzer, GearTeeth, Signal, Thresholds, size};
use rigsim::rig::BearingGeometry;

fn main() {
    if let Err(e) = real_main() {
        eprintln!("spall_size_sweep: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), Box<dyn std::error::Error>> {
    let mut seeds: Vec<u64> = Vec::new();
    let mut seconds = 3.0;
    for a in std::env::args().skip(1) {
        if let Some(v) = a.strip_prefix("--seconds=") {
            seconds = match v.parse::<f64>() {
                Ok(s) if (2.0..=30.0).contains(&s) => s,
                _ => return Err(format!("--seconds `{v}`: a number from 2 to 30").into()),
            };
            continue;
        }
        seeds.push(
            a.parse()
                .map_err(|_| format!("seed `{a}`: a whole number"))?,
        );
    }
    if seeds.is_empty() {
        seeds = vec![3601, 3602];
    }
    let (mut n, mut near, mut inside) = (0, 0, 0);
    println!("seed  kind   shaft_hz width_mm  estimate_mm  interval_mm      error  in");
    for &seed in &seeds {
        for kind in [FaultKind::InnerLocalized, FaultKind::OuterLocalized] {
            for shaft in [6.0, 10.0, 20.0] {
                for width_mm in [0.6, 1.2, 2.0, 3.0] {
                    let mut cfg = RigConfig {
                        seed,
                        ..RigConfig::default()
                    };
                    cfg.fault.kind = kind;
                    cfg.fault.spall_width_m = width_mm * 1e-3;
                    cfg.rig.shaft_speed_hz = shaft;
                    let s = estimate(&cfg, seconds)?;
                    n += 1;
                    let truth = width_mm * 1e-3;
                    let row = match (s.size_m, s.size_interval_m) {
                        (Some(w), Some([lo, hi])) => {
                            let ok = (w - truth).abs() <= (0.2 * truth).max(1e-4);
                            let holds = lo <= truth && truth <= hi;
                            near += ok as usize;
                            inside += holds as usize;
                            format!(
                                "{:>8.3} {:>6.3}-{:<6.3} {:>+7.1} %  {}{}",
                                w * 1e3,
                                lo * 1e3,
                                hi * 1e3,
                                100.0 * (w - truth) / truth,
                                if holds { "yes" } else { "NO" },
                                if ok { "" } else { " (outside 20 %)" }
                            )
                        }
                        _ => format!("none: {}", s.reason.unwrap_or_default()),
                    };
                    println!(
                        "{seed:<5} {:<6} {shaft:>8.0} {width_mm:>8.1}  {row}",
                        if kind == FaultKind::InnerLocalized {
                            "inner"
                        } else {
                            "outer"
                        }
                    );
                }
            }
        }
    }
    println!("{n} cases: {near} within 20 % (or 0.1 mm), {inside} with the truth in the interval");
    Ok(())
}

/// The size estimate of `seconds` of the first sensor of `cfg`, as `diagnose` makes it.
fn estimate(cfg: &RigConfig, seconds: f64) -> Result<size::SpallSize, Box<dyn std::error::Error>> {
    let fs = cfg.daq.sample_rate_hz;
    let x = Daq::new(cfg)?.first_sensor_samples(seconds)?;
    let geom = BearingGeometry::from_config(&cfg.bearing);
    let signal = Signal {
        samples: x,
        sample_rate_hz: fs,
        shaft_speed_hz: cfg.rig.shaft_speed_hz,
        band_top_hz: None,
        orders: geom.orders(),
        gears: GearTeeth::of(cfg),
    };
    let mut analyzer = Analyzer::new(Thresholds::default());
    let a = analyzer.analyse(&signal)?;
    let res = &a.separation.residual[a.separation.valid_from..];
    Ok(size::estimate(
        analyzer.plans(),
        res,
        fs,
        cfg.rig.shaft_speed_hz,
        a.verdict,
        Some(&geom),
    ))
}
