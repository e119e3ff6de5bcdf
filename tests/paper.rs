//! The paper's statements of its figures 10 and 11 measured on the default rig
//! (`rigsim::diag::paper`, the measures of docs/calibration.md's record), for the
//! statements the record says hold. The bounds come from tuning seeds 6801-6804; seed
//! 7501 was not used to choose anything. The statements that do not hold on the default rig
//! (below 5 kHz, the maximum near 3 kHz, the presence at 15 kHz) are in the record.

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use rigsim::diag::paper::{PaperMeasures, measure};
use rigsim::diag::{Analysis, Analyzer, GearTeeth, Signal, Thresholds};
use rigsim::dsp::Plans;
use rigsim::rig::BearingGeometry;

/// 10 s of `kind` at `seed` on the default rig, analysed as `diagnose` does.
fn analysed(kind: FaultKind, seed: u64) -> (Analysis, Signal) {
    let mut cfg = RigConfig {
        seed,
        ..RigConfig::default()
    };
    cfg.fault.kind = kind;
    let mut daq = Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let n = (10.0 * cfg.daq.sample_rate_hz) as usize;
    let mut x = Vec::with_capacity(n);
    while x.len() < n {
        let b = daq.next_block().unwrap_or_else(|e| panic!("{e}"));
        x.extend(b.channels[0].samples.iter().map(|&v| v as f64));
    }
    let signal = Signal {
        samples: x,
        sample_rate_hz: cfg.daq.sample_rate_hz,
        shaft_speed_hz: cfg.rig.shaft_speed_hz,
        band_top_hz: None,
        geometry: BearingGeometry::from_config(&cfg.bearing),
        gears: GearTeeth::of(&cfg),
    };
    let a = Analyzer::new(Thresholds::default())
        .analyse(&signal)
        .unwrap_or_else(|e| panic!("{e}"));
    (a, signal)
}

fn measured(seed: u64) -> PaperMeasures {
    let rigs: Vec<_> = [
        FaultKind::None,
        FaultKind::InnerLocalized,
        FaultKind::InnerExtended,
    ]
    .into_iter()
    .map(|k| std::thread::spawn(move || analysed(k, seed)))
    .collect();
    let mut done: Vec<(Analysis, Signal)> = rigs
        .into_iter()
        .map(|h| {
            h.join()
                .unwrap_or_else(|_| panic!("a rig of seed {seed} failed"))
        })
        .collect();
    let (ext, es) = done.remove(2);
    let (loc, _) = done.remove(1);
    let (good, _) = done.remove(0);
    let bpfi = es.geometry.orders().at(es.shaft_speed_hz).bpfi;
    measure(
        &mut Plans::new(),
        &good,
        &loc,
        &ext,
        es.sample_rate_hz,
        bpfi,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_statements_the_record_says_hold_hold_on_an_unseen_seed() {
    let m = measured(7501);
    let ctx = format!("{m:?}");
    // figure 10: the extended fault's residual is cyclostationary at the shaft speed over
    // 0.5-2 kHz, far above the estimator's floor (tuning: band means 0.50-0.56 against
    // 0.05, 10x)
    let (coh, good) = (m.coherence_band_means, m.good_coherence_band_means);
    assert!(coh[1] > 4.0 * good[1], "{ctx}");
    // "the second and the third harmonics ... as well as the BPFI ... show": each peak
    // stands clear of the floor and below the one at Omega (tuning: 0.66-0.82 against
    // 0.93-0.94; how small the paper's are is not met, see the record)
    let p = m.peaks_1x_2x_3x_bpfi;
    assert!(p[1..].iter().all(|&v| v > 0.1 && v < p[0]), "{ctx}");
    // figure 11a: "a significant dB difference for the localized fault, but not for the
    // extended fault" above 5 kHz (tuning: +10.9-11.1 / +14.7-15.0 dB against 0.01-0.05 dB)
    let (loc, ext) = (m.raw_db_localized, m.raw_db_extended);
    assert!(loc[3] > 6.0 && loc[4] > 6.0, "{ctx}");
    assert!(ext[3].abs() < 1.0 && ext[4].abs() < 1.0, "{ctx}");
}
