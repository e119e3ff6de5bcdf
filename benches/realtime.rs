//! Real-time factor of the full model at 48 kHz (simulated seconds per wall-clock second,
//! one core), for every fault kind at 10 Hz, and for the extended
//! case at both ends of a 6 -> 18 Hz run-up and through it; then the CWRU bench
//! (`configs/cwru-drive-end.toml`, 12 kHz) healthy and with each of its 0.007 in spalls.
//!
//! Run: `cargo bench --bench realtime` (on one core: `taskset -c 1 cargo bench ...`)

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use std::time::Instant;

fn main() {
    let seconds: f64 = std::env::var("RIGSIM_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5.0);
    println!(
        "real-time factor, {seconds} s simulated per case, 48 kHz output (the CWRU bench 12 kHz), one core"
    );
    let ext = FaultKind::InnerExtended;
    let cases: Vec<(String, FaultKind, Vec<[f64; 2]>)> = [
        FaultKind::None,
        FaultKind::InnerLocalized,
        FaultKind::OuterLocalized,
        ext,
        FaultKind::ToothCrack,
        FaultKind::ToothSpall,
    ]
    .into_iter()
    .map(|k| (k.as_str().to_string(), k, vec![]))
    .chain([
        ("extended 6 Hz".to_string(), ext, vec![[0.0, 6.0]]),
        ("extended 18 Hz".to_string(), ext, vec![[0.0, 18.0]]),
        (
            "ext. run-up".to_string(),
            ext,
            vec![[0.0, 6.0], [seconds, 18.0]],
        ),
    ])
    .collect();
    let cwru = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/cwru-drive-end.toml");
    let mut configs: Vec<(String, RigConfig)> = cases
        .into_iter()
        .map(|(name, kind, profile)| {
            let mut cfg = RigConfig::default();
            cfg.fault.kind = kind;
            cfg.rig.speed_profile_hz = profile;
            (name, cfg)
        })
        .collect();
    for kind in [
        "none",
        "inner-localized",
        "outer-localized",
        "ball-localized",
    ] {
        match RigConfig::from_file(&cwru, &[format!("fault.kind=\"{kind}\"")]) {
            Ok(c) => configs.push((format!("CWRU {kind}"), c)),
            Err(e) => {
                eprintln!("{}: {e}", cwru.display());
                std::process::exit(1);
            }
        }
    }
    for (name, cfg) in configs {
        // three repeats: the best shows what the code can do, the median how steady the
        // machine was
        let mut factors = Vec::new();
        let mut setup = 0.0;
        let mut refined = 0.0;
        let mut paired = 0.0;
        let blocks = (seconds * cfg.daq.sample_rate_hz / cfg.daq.block_size as f64).ceil() as usize;
        let simulated = (blocks * cfg.daq.block_size) as f64 / cfg.daq.sample_rate_hz;
        for _ in 0..3 {
            let t_setup = Instant::now();
            let mut daq = match Daq::new(&cfg) {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("{name}: {e}");
                    std::process::exit(1);
                }
            };
            setup = t_setup.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut check = 0.0f64;
            for _ in 0..blocks {
                let b = daq.next_block().expect("finite");
                check += b.channels[0].samples[0] as f64;
            }
            std::hint::black_box(check);
            factors.push(simulated / t.elapsed().as_secs_f64());
            let levels = daq.rig().steps_at_level();
            // level 0 is a pair of steps, level 1 one step, deeper levels its halves: the
            // shares of the steps taken as pairs and of those split
            let steps: f64 = levels
                .iter()
                .enumerate()
                .map(|(l, &c)| c as f64 * 2f64.powi(1 - l as i32))
                .sum();
            paired = 2.0 * levels[0] as f64 / steps;
            refined = 1.0 - (2 * levels[0] + levels[1]) as f64 / steps;
        }
        factors.sort_by(|a, b| a.total_cmp(b));
        println!(
            "{:>20}: best {:5.1}x, median {:5.1}x real time  ({simulated:.1} s per repeat; setup incl. warm-up {setup:.3} s; base steps per sample {}, {:.1} % of them taken in pairs, {:.1} % refined)",
            name,
            factors[2],
            factors[1],
            cfg.daq.substeps,
            100.0 * paired,
            100.0 * refined
        );
    }
}
