//! Real-time factor of the full model at 48 kHz (simulated seconds per wall-clock second,
//! one core), for the good, localized and extended cases.
//!
//! Run: `cargo bench --bench realtime`

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use std::time::Instant;

fn main() {
    let seconds: f64 = std::env::var("RIGSIM_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5.0);
    println!("real-time factor, {seconds} s simulated per case, 48 kHz output, one core");
    for kind in [
        FaultKind::None,
        FaultKind::InnerLocalized,
        FaultKind::OuterLocalized,
        FaultKind::InnerExtended,
    ] {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = kind;
        let t_setup = Instant::now();
        let mut daq = match Daq::new(&cfg) {
            Ok(d) => d,
            Err(e) => {
                eprintln!("{}: {e}", kind.as_str());
                std::process::exit(1);
            }
        };
        let setup = t_setup.elapsed().as_secs_f64();
        let blocks = (seconds * cfg.daq.sample_rate_hz / cfg.daq.block_size as f64).ceil() as usize;
        let t = Instant::now();
        let mut check = 0.0f64;
        for _ in 0..blocks {
            let b = daq.next_block();
            check += b.samples[0] as f64;
        }
        let wall = t.elapsed().as_secs_f64();
        let simulated = (blocks * cfg.daq.block_size) as f64 / cfg.daq.sample_rate_hz;
        println!(
            "{:>16}: {:7.1}x real time  ({simulated:.1} s in {wall:.3} s; setup incl. warm-up {setup:.3} s; substeps {}) [{check:.3e}]",
            kind.as_str(),
            simulated / wall,
            cfg.daq.substeps
        );
    }
}
