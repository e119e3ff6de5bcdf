//! Speed of the diagnostic chain on 10 s of 48 kHz signal, one core:
//! DRS plus the alpha = 0 and alpha = shaft-speed slices (real-time factor), the full
//! Fast SC map (window 256, alpha up to 500 Hz), and the live node's whole analysis of a 5 s
//! window with an analyzer prepared once (as the node runs it) and with a fresh one.
//!
//! Run: `cargo bench --bench dsp`

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use rigsim::dsp::Plans;
use rigsim::dsp::drs::{DrsParams, drs};
use rigsim::dsp::scf::{fast_sc, slice};
use std::time::Instant;

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..n {
        let t = Instant::now();
        std::hint::black_box(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let mut cfg = RigConfig::default();
    cfg.fault.kind = FaultKind::InnerExtended;
    let fs = cfg.daq.sample_rate_hz;
    let mut daq = Daq::new(&cfg).expect("defaults are valid");
    let mut x = Vec::new();
    while x.len() < (10.0 * fs) as usize {
        x.extend(
            daq.next_block().expect("finite").channels[0]
                .samples
                .iter()
                .map(|&v| v as f64),
        );
    }
    let seconds = x.len() as f64 / fs;
    let nfft = rigsim::diag::slice_nfft(fs);
    // plans prepared once, reused by every repeat (the way the analyzer runs)
    let mut plans = Plans::new();
    let p = &mut plans;
    let chain = best_of(5, || {
        let s = drs(p, &x, &DrsParams::for_rate(fs)).expect("long enough");
        let r = &s.residual[s.valid_from..];
        (
            slice(p, r, fs, 0.0, nfft).expect("ok"),
            slice(p, r, fs, 10.0, nfft).expect("ok"),
        )
    });
    let drs_only = best_of(5, || {
        drs(p, &x, &DrsParams::for_rate(fs)).expect("long enough")
    });
    let map = best_of(5, || fast_sc(p, &x, fs, 256, 500.0).expect("ok"));
    let window = rigsim::diag::Signal {
        samples: x[..(5.0 * fs) as usize].to_vec(),
        sample_rate_hz: fs,
        shaft_speed_hz: cfg.rig.shaft_speed_hz,
        band_top_hz: None,
        orders: rigsim::rig::BearingGeometry::from_config(&cfg.bearing).orders(),
        gears: rigsim::diag::GearTeeth::of(&cfg),
    };
    let th = rigsim::diag::Thresholds::default();
    let mut prepared = rigsim::diag::Analyzer::new(th);
    let reused = best_of(5, || prepared.analyse(&window).expect("ok"));
    let fresh = best_of(5, || {
        rigsim::diag::Analyzer::new(th)
            .analyse(&window)
            .expect("ok")
    });
    println!("diagnostic chain on {seconds:.1} s of {fs} Hz signal, one core, best of 5:");
    println!(
        "  DRS + slices at alpha = 0 and alpha = 10 Hz: {:.3} s = {:.0}x real time (DRS alone {:.3} s)",
        chain,
        seconds / chain,
        drs_only
    );
    println!(
        "  Fast SC map, window 256, alpha <= 500 Hz:    {:.3} s",
        map
    );
    println!(
        "  live analysis of a 5 s window: {:.3} s prepared once, {:.3} s with fresh plans",
        reused, fresh
    );
}
