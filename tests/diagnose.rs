//! The diagnostic chain on bags simulated by rigsim (the paper's claims), and bad input.
//! Seeds 7001..7004 were not used when the verdict thresholds were set.

mod common;
use rigsim::bag::{BagWriter, QosProfile};
use rigsim::diag::Verdict;
use rigsim::diag::pipeline::diagnose;
use rigsim::msgs::{AccelBlock, RigState};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The bags of this file, shared by its tests (simulated once per run).
fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| common::shared_dir("diagnose"))
}

fn simulate(name: &str, args: &[&str]) -> PathBuf {
    common::simulate(&dir().join(format!("{name}.mcap")), args)
}

/// The four bags of one seed (5 s each), simulated once for all tests.
fn bags() -> &'static [PathBuf; 4] {
    static B: OnceLock<[PathBuf; 4]> = OnceLock::new();
    B.get_or_init(|| {
        let kinds = [
            "none",
            "inner-localized",
            "outer-localized",
            "inner-extended",
        ];
        let handles: Vec<_> = kinds
            .iter()
            .map(|k| {
                let k = k.to_string();
                std::thread::spawn(move || {
                    simulate(
                        &format!("seed7001-{k}"),
                        &["--seconds", "5", "--seed", "7001", "--fault", &k],
                    )
                })
            })
            .collect();
        let v: Vec<PathBuf> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        [v[0].clone(), v[1].clone(), v[2].clone(), v[3].clone()]
    })
}

fn out(name: &str) -> PathBuf {
    dir().join(name)
}

#[test]
fn verdicts_are_right_for_seeds_not_tuned_on() {
    let b = bags();
    for (bag, want) in b.iter().zip(Verdict::ALL.map(Verdict::as_str)) {
        let s = diagnose(bag, None, &out(&format!("v-{want}")), |_| {}).unwrap();
        assert_eq!(s.verdict.as_str(), want, "{}: {}", bag.display(), s.reason);
        // summary.json carries the verdict at the top level
        let j: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out(&format!("v-{want}")).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(j["verdict"], want);
        assert_eq!(
            j["recorded_fault"],
            if want == "good" { "none" } else { want }
        );
    }
    // a second seed for the two faults that are hardest to tell apart
    for (kind, seed) in [("inner-extended", "7004"), ("inner-localized", "7003")] {
        let p = simulate(
            &format!("seed{seed}-{kind}"),
            &["--seconds", "5", "--seed", seed, "--fault", kind],
        );
        let s = diagnose(&p, None, &out(&format!("v2-{kind}")), |_| {}).unwrap();
        assert_eq!(s.verdict.as_str(), kind, "{}", s.reason);
    }
}

#[test]
fn the_papers_claims_hold_on_simulated_bags() {
    let b = bags();
    let good = &b[0];
    let loc = diagnose(&b[1], Some(good), &out("claims-loc"), |_| {}).unwrap();
    let ext = diagnose(&b[3], Some(good), &out("claims-ext"), |_| {}).unwrap();
    let (li, ei) = (
        loc.indicators.as_ref().expect("analysed"),
        ext.indicators.as_ref().expect("analysed"),
    );
    // the DRS residual is impulsive for the localized fault, not for the extended one
    // (mean kurtosis over 10 ms windows; Gaussian = 3)
    assert!(
        li.residual_local_kurtosis > 4.5,
        "localized {}",
        li.residual_local_kurtosis
    );
    assert!(
        ei.residual_local_kurtosis < 3.5,
        "extended {}",
        ei.residual_local_kurtosis
    );
    // the localized residual's envelope shows BPFI with shaft-speed sidebands
    assert!(
        li.ses_ratio_bpfi > 8.0 && li.ses_ratio_bpfi_sidebands > 4.0,
        "{li:?}"
    );
    // at alpha = shaft speed the residual rises clearly above the good bearing's: broadly
    // for the localized fault, mainly below 5 kHz for the extended one
    let lc = loc.comparison_with_baseline.as_ref().unwrap();
    let ec = ext.comparison_with_baseline.as_ref().unwrap();
    assert!(
        lc.residual_shaft_below_5khz_db > 6.0 && lc.residual_shaft_above_5khz_db > 6.0,
        "{lc:?}"
    );
    assert!(ec.residual_shaft_below_5khz_db > 6.0, "{ec:?}");
    assert!(
        ec.residual_shaft_below_5khz_db > ec.residual_shaft_above_5khz_db + 6.0,
        "{ec:?}"
    );
    // at alpha = 0 the raw extended signal differs little from the good one: within 1.5 dB
    // above 5 kHz (where the localized fault raises it by many dB) and, below 5 kHz, by less
    // than 6 dB and less than half of what its residual gains at alpha = shaft speed
    // (measured: +3 dB raw at alpha = 0 against +9 dB residual at alpha = shaft speed)
    assert!(ec.raw_alpha0_above_5khz_db.abs() < 1.5, "{ec:?}");
    assert!(ec.raw_alpha0_below_5khz_db < 6.0, "{ec:?}");
    assert!(
        ec.raw_alpha0_below_5khz_db < 0.5 * ec.residual_shaft_below_5khz_db,
        "{ec:?}"
    );
    assert!(lc.raw_alpha0_above_5khz_db > 6.0, "{lc:?}");
    // the figures were drawn
    for f in [
        "separation.png",
        "scf_map.png",
        "slices.png",
        "envelope.png",
        "kurtogram.png",
    ] {
        let p = out("claims-ext").join(f);
        let meta = std::fs::metadata(&p)
            .unwrap_or_else(|_| panic!("{} missing; warnings {:?}", p.display(), ext.warnings));
        assert!(meta.len() > 5_000, "{f} is {} bytes", meta.len());
    }
}

/// A bag of synthetic blocks (first index, length, rate), with a 10 Hz tacho unless
/// `with_tacho` is false.
fn write_bag(path: &Path, blocks: &[(u64, usize, f64)], with_state: bool) {
    write_bag_with(path, blocks, with_state, true)
}

fn write_bag_with(path: &Path, blocks: &[(u64, usize, f64)], with_state: bool, with_tacho: bool) {
    write_bag_tacho(path, blocks, with_state, with_tacho.then_some((1, None)));
}

/// A bag of `blocks`; `tacho`: its pulses per revolution and pulse spacing in samples
/// (None: a pulse per revolution at 10 Hz).
fn write_bag_tacho(
    path: &Path,
    blocks: &[(u64, usize, f64)],
    with_state: bool,
    tacho: Option<(u32, Option<f64>)>,
) {
    let mut w = BagWriter::create(path, true).unwrap();
    let ca = w
        .add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10))
        .unwrap();
    let ct = w
        .add_topic::<rigsim::msgs::TachoBlock>("/rig/tacho", QosProfile::stream(10))
        .unwrap();
    if with_state {
        let cs = w
            .add_topic::<RigState>("/rig/state", QosProfile::latched())
            .unwrap();
        let st = rigsim::stream::rig_state(&rigsim::config::RigConfig::default(), 0);
        w.write(cs, 0, 0, &st).unwrap();
    }
    for &(first, n, fs) in blocks {
        let t = (first as f64 / fs * 1e9) as u64;
        let m = AccelBlock {
            first_sample_index: first,
            sample_rate_hz: fs,
            unit: "m/s^2".into(),
            samples: (0..n)
                .map(|i| ((first as usize + i) as f32 * 0.37).sin())
                .collect(),
            ..Default::default()
        };
        w.write(ca, t, t, &m).unwrap();
        if let Some((pulses_per_rev, spacing)) = tacho {
            let rev = spacing.unwrap_or(fs / 10.0);
            let k0 = (first as f64 / rev).ceil() as u64;
            let tacho = rigsim::msgs::TachoBlock {
                first_sample_index: first,
                sample_rate_hz: fs,
                pulses_per_rev,
                pulse_sample_positions: (k0..)
                    .map(|k| k as f64 * rev)
                    .take_while(|&p| p < (first + n as u64) as f64)
                    .collect(),
                ..Default::default()
            };
            w.write(ct, t, t, &tacho).unwrap();
        }
    }
    w.finish().unwrap();
}

fn diag_err(bag: &Path, baseline: Option<&Path>) -> String {
    match diagnose(bag, baseline, &out("bad"), |_| {}) {
        Ok(s) => panic!("expected an error, got verdict {}", s.verdict),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_run_up_is_compared_with_a_run_up_baseline() {
    // both resampled to shaft angle: their rates (samples per revolution x the measured
    // mean speed) agree only to rounding, and must be taken as one operating point
    let profile = "rig.speed_profile_hz=[[0,6],[6,14]]";
    let bag = simulate(
        "runup-inner",
        &[
            "--seconds",
            "6",
            "--seed",
            "7005",
            "--fault",
            "inner-localized",
            "--set",
            profile,
        ],
    );
    let base = simulate(
        "runup-good",
        &[
            "--seconds",
            "6",
            "--seed",
            "7006",
            "--fault",
            "none",
            "--set",
            profile,
        ],
    );
    let s = diagnose(&bag, Some(&base), &out("runup-compared"), |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.verdict, Verdict::InnerLocalized, "{}", s.reason);
    let c = s
        .comparison_with_baseline
        .as_ref()
        .unwrap_or_else(|| panic!("no comparison"));
    // the spall's impacts ring the 15 kHz resonance: at alpha = shaft speed its residual
    // rises clearly above the good rig's there, by the 6 dB the stationary bags are held to
    // (a tuning seed's run-up: +21 dB)
    assert!(c.residual_shaft_above_5khz_db > 6.0, "{c:?}");
}

#[test]
fn bad_input_gets_a_clear_error_or_a_reported_partial_result() {
    // no accel topic
    let p = dir().join("noaccel.mcap");
    write_bag(&p, &[], true);
    let e = diag_err(&p, None);
    assert!(
        e.contains("no rigsim_msgs/msg/AccelBlock") && e.contains("/rig/state"),
        "{e}"
    );

    // too short: 1 s
    let p = dir().join("short.mcap");
    let blocks: Vec<(u64, usize, f64)> = (0..10).map(|i| (i * 4800, 4800, 48_000.0)).collect();
    write_bag(&p, &blocks, true);
    let e = diag_err(&p, None);
    assert!(e.contains("48000 samples") && e.contains("needs"), "{e}");

    // a gap: 3 s, a missing block, 3 s -> analysed partially, reported
    let p = dir().join("gap.mcap");
    let mut blocks: Vec<(u64, usize, f64)> = (0..30).map(|i| (i * 4800, 4800, 48_000.0)).collect();
    blocks.extend((31..61).map(|i| (i * 4800, 4800, 48_000.0)));
    write_bag(&p, &blocks, true);
    let s = diagnose(&p, None, &out("gap"), |_| {}).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("gap of 4800 samples before sample 148800")),
        "{:?}",
        s.warnings
    );
    assert_eq!(s.analysed_samples, 30 * 4800);
    // without a tacho there is no speed (a state message's speed is never used)
    let p = dir().join("notacho.mcap");
    write_bag_with(&p, &blocks, true, false);
    let e = diag_err(&p, None);
    assert!(e.contains("no shaft speed") && e.contains("tacho"), "{e}");
    // a gap that leaves no stretch long enough is an error naming the gap
    let p = dir().join("gaps.mcap");
    let blocks: Vec<(u64, usize, f64)> = (0..60)
        .filter(|i| i % 15 != 14)
        .map(|i| (i * 4800, 4800, 48_000.0))
        .collect();
    write_bag(&p, &blocks, true);
    let e = diag_err(&p, None);
    assert!(e.contains("gap of 4800 samples"), "{e}");

    // a sample-rate change inside the stream
    let p = dir().join("rate.mcap");
    let mut blocks: Vec<(u64, usize, f64)> = (0..30).map(|i| (i * 4800, 4800, 48_000.0)).collect();
    blocks.push((30 * 4800, 4800, 44_100.0));
    write_bag(&p, &blocks, true);
    let e = diag_err(&p, None);
    assert!(e.contains("44100") && e.contains("48000"), "{e}");

    // a baseline at another shaft speed
    let b = bags();
    let other = simulate(
        "speed12",
        &["--seconds", "3", "--set", "rig.shaft_speed_hz=12"],
    );
    let e = diag_err(&b[0], Some(&other));
    assert!(
        e.contains("shaft speed") && e.contains("12") && e.contains("10"),
        "{e}"
    );

    // a truncated bag: cut the file; what can be read is analysed and the cut is reported
    let full = std::fs::read(&b[3]).unwrap();
    let p = dir().join("truncated.mcap");
    std::fs::write(&p, &full[..full.len() * 3 / 4]).unwrap();
    let s = diagnose(&p, None, &out("trunc"), |_| {}).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.contains("ends early")),
        "{:?}",
        s.warnings
    );
    assert!(s.analysed_samples >= 2 * 48_000 && s.analysed_samples < 5 * 48_000);
    // cut so short that nothing useful remains: an error, no panic
    std::fs::write(&p, &full[..full.len() / 20]).unwrap();
    let e = diag_err(&p, None);
    assert!(e.contains("truncated.mcap"), "{e}");
}

/// Run-ups and load steps on seeds never used for tuning: the speed comes from the tacho
/// alone, the angle-domain path is taken where the speed varies, and the verdict is right for
/// every fault kind; a good bearing gives no false alarm through the ramp.
#[test]
fn verdicts_hold_through_run_ups_and_load_steps() {
    let kinds = [
        "none",
        "inner-localized",
        "outer-localized",
        "inner-extended",
    ];
    let cases: Vec<(String, String, &str)> = kinds
        .iter()
        .flat_map(|k| {
            [
                (
                    format!("ramp-{k}"),
                    "rig.speed_profile_hz=[[0, 6], [10, 18]]".to_string(),
                    *k,
                ),
                (
                    format!("load-{k}"),
                    "rig.load_profile_nm=[[4, 100], [4.2, 200]]".to_string(),
                    *k,
                ),
            ]
        })
        .collect();
    let handles: Vec<_> = cases
        .into_iter()
        .map(|(name, set, kind)| {
            std::thread::spawn(move || {
                let p = simulate(
                    &name,
                    &[
                        "--seconds",
                        "10",
                        "--seed",
                        "7101",
                        "--fault",
                        kind,
                        "--set",
                        &set,
                    ],
                );
                (name, kind, p)
            })
        })
        .collect();
    for h in handles {
        let (name, kind, p) = h.join().unwrap_or_else(|_| panic!("simulation failed"));
        let s = diagnose(&p, None, &out(&name), |_| {}).unwrap_or_else(|e| panic!("{e}"));
        let want = if kind == "none" { "good" } else { kind };
        assert_eq!(s.verdict.as_str(), want, "{name}: {}", s.reason);
        let path = serde_json::to_value(s.speed.path).unwrap_or_default();
        if name.starts_with("ramp") {
            assert_eq!(path, "angle-domain", "{name}");
            // the mean speed of 6 -> 18 Hz over 10 s is 12 Hz; the analysed stretch starts
            // after a few revolutions and ends at the last whole one
            assert!((s.speed.min_hz - 6.0).abs() < 0.5, "{:?}", s.speed);
            assert!((s.speed.max_hz - 18.0).abs() < 0.5, "{:?}", s.speed);
        } else {
            // the load step winds up the couplings (100 N m / 1200 N m/rad): a real, brief
            // change of speed, so either path may be taken; the mean stays at 10 Hz
            assert!((s.speed.mean_hz - 10.0).abs() < 0.05, "{:?}", s.speed);
        }
    }
}

/// The diagnosis needs no RigState: the run-up bag of an inner spall with its state topic
/// removed gets the same verdict (with a warning that the geometry was assumed).
#[test]
fn a_bag_without_its_state_gets_the_same_verdict() {
    let p = simulate(
        "nostate-src",
        &[
            "--seconds",
            "10",
            "--seed",
            "7102",
            "--fault",
            "inner-localized",
            "--set",
            "rig.speed_profile_hz=[[0, 6], [10, 18]]",
        ],
    );
    let rec = rigsim::bag::read_recording(&p).unwrap_or_else(|e| panic!("{e}"));
    let stripped = dir().join("nostate.mcap");
    let mut w = BagWriter::create(&stripped, true).unwrap_or_else(|e| panic!("{e}"));
    let ca = w
        .add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10))
        .unwrap_or_else(|e| panic!("{e}"));
    let ct = w
        .add_topic::<rigsim::msgs::TachoBlock>("/rig/tacho", QosProfile::stream(10))
        .unwrap_or_else(|e| panic!("{e}"));
    for (a, t) in rec.accel.iter().zip(&rec.tacho) {
        let ns = a.header.stamp.to_nanos() as u64;
        w.write(ca, ns, ns, a).unwrap_or_else(|e| panic!("{e}"));
        w.write(ct, ns, ns, t).unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
    let with = diagnose(&p, None, &out("state-kept"), |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let without =
        diagnose(&stripped, None, &out("state-gone"), |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(with.verdict.as_str(), "inner-localized", "{}", with.reason);
    assert_eq!(without.verdict, with.verdict, "{}", without.reason);
    assert_eq!(without.recorded_fault, None);
    assert!(
        without.warnings.iter().any(|w| w.contains("no rig state")),
        "{:?}",
        without.warnings
    );
}

/// Absurd rates and tachos are refused by name before any analysis: a sample rate of 0,
/// below zero, of 1 Hz or 1e-300 Hz; a tacho of 0 pulses per revolution; two pulses per
/// sample (a 96 kHz shaft, outside the rig's 1-60 Hz).
#[test]
fn absurd_rates_and_tachos_are_refused_by_name() {
    for (k, fs) in [0.0, -48_000.0, 1.0, 1e-300].into_iter().enumerate() {
        let p = dir().join(format!("rate{k}.mcap"));
        let blocks: Vec<(u64, usize, f64)> = (0..60).map(|i| (i * 4800, 4800, fs)).collect();
        // no tacho: the rate is refused before the speed is looked for
        write_bag_with(&p, &blocks, true, false);
        let e = diag_err(&p, None);
        assert!(
            e.contains("sample rate") && e.contains("1000 to 1000000"),
            "{fs}: {e}"
        );
    }
    let rec = |pulses_per_rev: u32, spacing: f64| {
        let p = dir().join(format!("tacho{pulses_per_rev}-{spacing}.mcap"));
        let blocks: Vec<(u64, usize, f64)> = (0..60).map(|i| (i * 4800, 4800, 48_000.0)).collect();
        write_bag_tacho(&p, &blocks, false, Some((pulses_per_rev, Some(spacing))));
        p
    };
    let e = diag_err(&rec(0, 4800.0), None);
    assert!(e.contains("0 pulses per revolution"), "{e}");
    let e = diag_err(&rec(1, 0.5), None);
    assert!(e.contains("outside the machine's speed range"), "{e}");
}
