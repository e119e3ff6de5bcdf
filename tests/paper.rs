//! The paper's statements of its figures 10 and 11 measured on the default rig
//! (`rigsim::diag::paper`, the measures of docs/calibration.md's record), for the
//! statements the record says hold. The bounds come from tuning seeds 6801-6804; seed
//! 7501 was not used to choose anything. The statements that do not hold on the default rig
//! (below 5 kHz, the maximum near 3 kHz, the presence at 15 kHz) are in the record.

mod common;
use rigsim::config::FaultKind;
use rigsim::diag::paper::{PaperMeasures, simulate_rigs};
use rigsim::dsp::Plans;

/// The statements on 10 s of the default rig's three rigs at `seed`.
fn measured(seed: u64) -> PaperMeasures {
    // the default rig; simulate_rigs sets each of the three rigs' fault
    let cfg = common::config(FaultKind::None, seed);
    let rigs = simulate_rigs(&cfg, 10.0).unwrap_or_else(|e| panic!("{e}"));
    rigs.measure(&mut Plans::new())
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
