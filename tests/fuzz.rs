//! Mutated input, thousands of cases, seeded and bounded: the config parser, the CDR decoder
//! and the bag reader never panic; they return a value or an error that names the input.

mod common;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use rigsim::config::{DEFAULT_TOML, RigConfig};
use rigsim::msgs::{AccelBlock, RigState, TachoBlock, from_cdr, to_cdr};

/// A deterministic runner (same cases every run) of `cases` cases.
fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        proptest::test_runner::TestRng::deterministic_rng(
            proptest::test_runner::RngAlgorithm::ChaCha,
        ),
    )
}

/// Mutations of `base`: flipped, replaced, inserted and removed bytes, and a cut.
fn mutated(base: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let n = base.len().max(1);
    (
        prop::collection::vec((0..n, any::<u8>(), 0u8..4), 1..8),
        0..=n,
    )
        .prop_map(move |(edits, cut)| {
            let mut v = base.clone();
            for (at, byte, kind) in edits {
                let at = at.min(v.len().saturating_sub(1));
                match kind {
                    0 if !v.is_empty() => v[at] ^= byte | 1,
                    1 if !v.is_empty() => v[at] = byte,
                    2 => v.insert(at.min(v.len()), byte),
                    _ if !v.is_empty() => {
                        v.remove(at);
                    }
                    _ => {}
                }
            }
            if cut < v.len() && cut % 3 == 0 {
                v.truncate(cut);
            }
            v
        })
}

#[test]
fn mutated_configs_parse_or_fail_with_a_named_error() {
    let mut r = runner(3000);
    let result = r.run(&mutated(DEFAULT_TOML.as_bytes().to_vec()), |bytes| {
        let text = String::from_utf8_lossy(&bytes);
        match RigConfig::from_layers(Some(("fuzz.toml", &text)), &[]) {
            Ok(cfg) => prop_assert!(cfg.validate().is_ok()),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
        Ok(())
    });
    assert!(result.is_ok(), "{result:?}");
}

#[test]
fn mutated_cdr_payloads_decode_or_fail_without_a_panic() {
    let accel = to_cdr(&AccelBlock {
        first_sample_index: 4800,
        sample_rate_hz: 48_000.0,
        unit: "m/s^2".into(),
        samples: vec![1.0, -2.0, 3.5, 0.25],
        ..Default::default()
    })
    .unwrap_or_default();
    let state = to_cdr(&rigsim::stream::rig_state(&RigConfig::default(), 5)).unwrap_or_default();
    let tacho = to_cdr(&TachoBlock {
        pulse_sample_positions: vec![12.5, 4812.5],
        ..Default::default()
    })
    .unwrap_or_default();
    for (name, base) in [("accel", accel), ("state", state), ("tacho", tacho)] {
        let mut r = runner(3000);
        let result = r.run(&mutated(base), |bytes| {
            // each decode either gives a message or an error naming the type
            match name {
                "accel" => {
                    if let Err(e) = from_cdr::<AccelBlock>(&bytes) {
                        prop_assert!(!e.to_string().is_empty());
                    }
                }
                "state" => {
                    if let Err(e) = from_cdr::<RigState>(&bytes) {
                        prop_assert!(!e.to_string().is_empty());
                    }
                }
                _ => {
                    if let Err(e) = from_cdr::<TachoBlock>(&bytes) {
                        prop_assert!(!e.to_string().is_empty());
                    }
                }
            }
            Ok(())
        });
        assert!(result.is_ok(), "{name}: {result:?}");
    }
}

#[test]
fn mutated_bags_are_read_to_their_damage_without_a_panic() {
    let d = common::temp_dir("fuzzbag");
    let src = d.path().join("small.mcap");
    // a small bag: 0.3 s, 3 chunks
    common::simulate(&src, &["--seconds", "0.3", "--set", "daq.block_size=1600"]);
    let base = std::fs::read(&src).unwrap_or_default();
    let full = rigsim::bag::read_recording(&src).unwrap_or_else(|e| panic!("{e}"));
    let p = d.path().join("mutated.mcap");
    let mut r = runner(1500);
    let result = r.run(&mutated(base), |bytes| {
        std::fs::write(&p, &bytes).map_err(|e| TestCaseError::fail(e.to_string()))?;
        match rigsim::bag::read_recording(&p) {
            // what is read is never more than the bag held
            Ok(rec) => prop_assert!(rec.accel.len() <= full.accel.len() + 1),
            Err(e) => prop_assert!(e.to_string().contains("mutated.mcap"), "{e}"),
        }
        Ok(())
    });
    assert!(result.is_ok(), "{result:?}");
}

#[test]
fn bag_recover_survives_random_flips_and_cuts() {
    let d = common::temp_dir("fuzzrecover");
    let src = d.path().join("small.mcap");
    // 0.5 s in 5 chunks
    common::simulate(
        &src,
        &[
            "--seconds",
            "0.5",
            "--set",
            "daq.block_size=2400",
            "--start-time-ns",
            "1700000000000000000",
        ],
    );
    let base = std::fs::read(&src).unwrap_or_default();
    let (p, out) = (d.path().join("bad.mcap"), d.path().join("out.mcap"));
    let all = rigsim::bag::recover::recover(&src, &out, true, &rigsim::stop::Stop::new())
        .unwrap_or_else(|e| panic!("{e}"))
        .messages;
    assert_eq!(all, 21, "state, 10 accel and 10 tacho blocks");
    let n = base.len();
    // 1000 single-byte flips and 100 cuts, each recovered; an abort ends the test binary
    let flips = (0..n, 1u8..=255).prop_map(|(at, x)| (Some((at, x)), None));
    let cuts = (0..n).prop_map(|cut| (None, Some(cut)));
    for (cases, strategy) in [(1000, flips.boxed()), (100, cuts.boxed())] {
        let mut r = runner(cases);
        let result = r.run(&strategy, |(flip, cut)| {
            let mut v = base.clone();
            if let Some((at, x)) = flip {
                v[at] ^= x;
            }
            if let Some(cut) = cut {
                v.truncate(cut);
            }
            std::fs::write(&p, &v).map_err(|e| TestCaseError::fail(e.to_string()))?;
            match rigsim::bag::recover::recover(&p, &out, true, &rigsim::stop::Stop::new()) {
                Ok(got) => {
                    // what was recovered is a finished bag
                    let rec = rigsim::bag::read_recording(&out)
                        .map_err(|e| TestCaseError::fail(e.to_string()))?;
                    prop_assert!(rec.truncated.is_none(), "{:?}", rec.truncated);
                    // complete only if every message is there (a flip in the summary,
                    // which recovery rebuilds, loses nothing)
                    prop_assert!(
                        !got.lossless() || got.messages == all,
                        "a lossy input is never complete: {got:?}"
                    );
                }
                Err(e) => prop_assert!(e.to_string().contains("bad.mcap"), "{e}"),
            }
            Ok(())
        });
        assert!(result.is_ok(), "{result:?}");
    }
}

#[test]
fn mutated_metadata_yaml_is_read_or_refused_by_name() {
    let base = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
                relative_file_paths:\n    - b_0.mcap\n  duration:\n    nanoseconds: 5\n  \
                topics_with_message_count:\n    - topic_metadata:\n        name: &n /rig/accel\n        \
                type: rigsim_msgs/msg/AccelBlock\n      message_count: 50\n    - alias: *n\n  \
                compression_format: ''\n  compression_mode: ''\n";
    let dir = std::path::Path::new("/bags/b");
    let mut r = runner(3000);
    let result = r.run(&mutated(base.as_bytes().to_vec()), |bytes| {
        let text = String::from_utf8_lossy(&bytes);
        let t = std::time::Instant::now();
        match rigsim::bag::source::folder_metadata(dir, &text) {
            Ok(m) => prop_assert!(!m.files.is_empty()),
            Err(e) => prop_assert!(e.to_string().contains("metadata.yaml"), "{e}"),
        }
        prop_assert!(t.elapsed() < std::time::Duration::from_secs(1));
        Ok(())
    });
    assert!(result.is_ok(), "{result:?}");
}
