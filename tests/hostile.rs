//! Bad input as a hostile user gives it: every value outside its rule is refused by name
//! (no panic, no hang), devices and damaged bags are reported, and data that cannot be
//! diagnosed is never called "good". Commands that could open DDS sockets run inside the
//! private network namespace the whole suite runs in (scripts/test).

mod common;
use common::{rigsim, simulate, temp_dir};
use rigsim::bag::{BagWriter, QosProfile, read_recording};
use rigsim::diag::Verdict;
use rigsim::diag::pipeline::diagnose;
use rigsim::msgs::{AccelBlock, RigState, TachoBlock};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// This file's bags, shared by its tests.
fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| common::shared_dir("hostile"))
}

/// 5 s with an inner-race spall (seed 9301, not used for tuning), simulated once.
fn spall_bag() -> &'static PathBuf {
    static B: OnceLock<PathBuf> = OnceLock::new();
    B.get_or_init(|| {
        simulate(
            &dir().join("spall.mcap"),
            &[
                "--seconds",
                "5",
                "--seed",
                "9301",
                "--fault",
                "inner-localized",
            ],
        )
    })
}

/// Runs `cmd` with a time limit; returns (exit code, stderr). A hang fails the test.
fn run_limited(cmd: &mut Command, limit: Duration) -> (i32, String) {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawn: {e}"));
    let t = Instant::now();
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            let mut err = String::new();
            if let Some(mut s) = child.stderr.take() {
                use std::io::Read;
                let _ = s.read_to_string(&mut err);
            }
            return (status.code().unwrap_or(-1), err);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("{cmd:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn values_outside_their_rules_are_refused_by_name_without_a_panic() {
    let bag = dir().join("one.mcap");
    simulate(&bag, &["--seconds", "1"]);
    let b = bag.to_str().unwrap_or_default();
    // (arguments, words the error must contain)
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["sim", "--rate", "1e-20", "--seconds", "1"],
            &["1e-20", "0.001"],
        ),
        (&["sim", "--rate", "1e-300"], &["1e-300", "--rate"]),
        (&["replay", b, "--rate", "1e-300"], &["1e-300", "--rate"]),
        (&["demo", "--rate", "1e-300", "--seconds", "1"], &["1e-300"]),
        (
            &["sim", "--wait-for-subscriber", "1e300"],
            &["1e300", "86400"],
        ),
        (
            &["sim", "--wait-for-subscriber", "5", "--subscribers", "0"],
            &["`0`", "1 to 64"],
        ),
        (&["sim", "--subscribers", "2"], &["--wait-for-subscriber"]),
        (
            &["sim", "--split-seconds", "1", "--seconds", "1"],
            &["--split-seconds", "--record"],
        ),
        // the drive and the timeline
        (
            &[
                "simulate",
                "--set",
                "rig.speed_profile_hz=[[0, 6], [0.001, 60]]",
                "--out",
                "/nonexistent/x",
            ],
            &["rig.speed_profile_hz", "drive.max_motor_torque_nm"],
        ),
        (
            &[
                "simulate",
                "--set",
                "rig.speed_profile_hz=[[0, 6], [1, \"fast\"]]",
                "--out",
                "/nonexistent/x",
            ],
            &["rig.speed_profile_hz"],
        ),
        (
            &[
                "simulate",
                "--set",
                "rig.speed_profile_hz=[[0, 1e308], [1, 6]]",
                "--out",
                "/nonexistent/x",
            ],
            &["1-60 Hz"],
        ),
        (
            &[
                "simulate",
                "--set",
                "event=[{at_s = 1e400, set = {\"fault.kind\" = \"none\"}}]",
                "--out",
                "/nonexistent/x",
            ],
            &["event"],
        ),
        (
            &[
                "simulate",
                "--set",
                "event=[{at_s = 1e300, set = {\"fault.kind\" = \"inner-localized\"}}]",
                "--out",
                "/nonexistent/x",
            ],
            &["event[0].at_s", "1e9"],
        ),
        (
            &[
                "simulate",
                "--set",
                "event=[{at_s = 1, set = {\"daq.sample_rate_hz\" = 1000.0}}]",
                "--out",
                "/nonexistent/x",
            ],
            &["daq.sample_rate_hz", "cannot change"],
        ),
        (
            &[
                "simulate",
                "--split-seconds",
                "0",
                "--out",
                "/nonexistent/x",
            ],
            &["`0`", "seconds"],
        ),
        (
            &["simulate", "--split-mib", "0", "--out", "/nonexistent/x"],
            &["--split-mib", "0"],
        ),
        (
            &["replay", b, "--wait-for-subscriber", "1e300"],
            &["1e300", "86400"],
        ),
        (
            &["diag", "--window", "2", "--hop", "4"],
            &["--hop 4", "--window 2"],
        ),
        (&["diag", "--window", "0"], &["--window 0", "(0, 600]"]),
        (&["diag", "--window=-5"], &["--window -5"]),
        (&["diag", "--window", "NaN"], &["--window NaN"]),
        (&["diag", "--window", "1e9"], &["--window 1000000000"]),
        (&["diag", "--hop", "0"], &["--hop 0"]),
        (&["diag", "--hop=-1"], &["--hop -1"]),
        (&["diag", "--hysteresis", "0"], &["hysteresis"]),
        (
            &["diag", "--analysis-nice", "20"],
            &["--analysis-nice", "20", "0..=19"],
        ),
        (&["diag", "--analysis-nice=-1"], &["--analysis-nice", "-1"]),
        (&["sim", "--seconds", "0"], &["`0`", "seconds"]),
        (&["sim", "--seconds=-5"], &["`-5`"]),
        (&["sim", "--seconds", "NaN"], &["`NaN`"]),
        (&["sim", "--domain-id", "300"], &["300", "232"]),
        (
            &["replay", b, "--start", "100"],
            &["--start 100", "after the end"],
        ),
        (
            &[
                "simulate",
                "--seed",
                "9223372036854775808",
                "--out",
                "/nonexistent/x",
            ],
            &["9223372036854775808", "9223372036854775807"],
        ),
        (
            &[
                "simulate",
                "--set",
                "daq.noise_rms_m_s2=1e39",
                "--out",
                "/nonexistent/x",
            ],
            &["daq.noise_rms_m_s2", "between 0 and 1000000"],
        ),
        (
            &[
                "simulate",
                "--set",
                "daq.warmup_s=0",
                "--out",
                "/nonexistent/x",
            ],
            &["daq.warmup_s", "revolution"],
        ),
    ];
    for (args, words) in cases {
        let (code, err) = run_limited(rigsim().args(*args), Duration::from_secs(30));
        assert!(
            code == 1 || code == 2,
            "{args:?}: exit {code} (a refusal is 1 or 2, a panic 101): {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        for w in *words {
            assert!(err.contains(w), "{args:?}: `{w}` missing in: {err}");
        }
    }
    // a domain id out of range from the environment is refused the same way
    let (code, err) = run_limited(
        rigsim()
            .args(["sim", "--seconds", "1"])
            .env("ROS_DOMAIN_ID", "300"),
        Duration::from_secs(30),
    );
    assert!(
        code == 1 && err.contains("ROS_DOMAIN_ID") && err.contains("300"),
        "{err}"
    );
}

#[test]
fn devices_and_endless_files_are_refused_at_once() {
    for args in [
        &["bag", "info", "/dev/zero"][..],
        &["diagnose", "/dev/zero", "--out"][..],
        &["config", "--check", "/dev/zero"][..],
    ] {
        let out = temp_dir("dev");
        let mut cmd = rigsim();
        cmd.args(args);
        if args[0] == "diagnose" {
            cmd.arg(out.path());
        }
        // bounded reads: an answer in well under the 20 s that used to end in the OOM killer
        let (code, err) = run_limited(&mut cmd, Duration::from_secs(10));
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
    }
}

#[test]
fn config_check_runs_every_check_a_run_makes() {
    let d = temp_dir("cfg");
    let p = d.path().join("heavy.toml");
    std::fs::write(&p, "[drive]\nflywheel_inertia_kg_m2 = 1e30\n").unwrap_or_default();
    let (code, err) = run_limited(
        rigsim().args(["config", "--check"]).arg(&p),
        Duration::from_secs(60),
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("the model cannot run") && err.contains("modes"),
        "{err}"
    );
}

/// Copies `src` with its accel samples changed by `f` (stream index of each block's first).
fn rewrite(src: &Path, dst: &Path, f: impl Fn(u64, &mut [f32])) {
    let rec = read_recording(src).unwrap_or_else(|e| panic!("{e}"));
    let mut w = BagWriter::create(dst, true).unwrap_or_else(|e| panic!("{e}"));
    let cs = w.add_topic::<RigState>("/rig/state", QosProfile::latched());
    let ca = w.add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10));
    let ct = w.add_topic::<TachoBlock>("/rig/tacho", QosProfile::stream(10));
    let (cs, ca, ct) = match (cs, ca, ct) {
        (Ok(a), Ok(b), Ok(c)) => (a, b, c),
        _ => panic!("topics"),
    };
    if let Some(st) = &rec.state {
        w.write(cs, 0, 0, st).unwrap_or_else(|e| panic!("{e}"));
    }
    for (a, t) in rec.accel.iter().zip(&rec.tacho) {
        let mut a = a.clone();
        f(a.first_sample_index, &mut a.samples);
        let ts = a.header.stamp.to_nanos() as u64;
        w.write(ca, ts, ts, &a).unwrap_or_else(|e| panic!("{e}"));
        w.write(ct, ts, ts, t).unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn data_that_cannot_be_diagnosed_is_never_called_good() {
    let src = spall_bag();
    let out = temp_dir("quality");
    let verdict = |name: &str, f: &dyn Fn(u64, &mut [f32])| {
        let p = dir().join(format!("{name}.mcap"));
        rewrite(src, &p, f);
        diagnose(&p, None, &out.path().join(name), |_| {}).unwrap_or_else(|e| panic!("{e}"))
    };
    // one NaN: it splits the stream like a gap; the longest finite stretch is diagnosed
    let one = verdict("one-nan", &|first, x| {
        if first == 24_000 * 4 {
            x[17] = f32::NAN;
        }
    });
    assert_eq!(one.verdict, Verdict::InnerLocalized, "{}", one.reason);
    assert!(
        one.warnings
            .iter()
            .any(|w| w.contains("non-finite") && w.contains("96017")),
        "{:?}",
        one.warnings
    );
    // NaN and inf every 0.1 s: nothing long enough is left
    for (name, v) in [("nans", f32::NAN), ("infs", f32::INFINITY)] {
        let s = verdict(name, &|_, x| x[100] = v);
        assert_eq!(s.verdict, Verdict::InvalidData, "{name}: {}", s.reason);
        assert!(s.reason.contains("non-finite"), "{}", s.reason);
    }
    let all_inf = verdict("all-inf", &|_, x| x.fill(f32::INFINITY));
    assert_eq!(all_inf.verdict, Verdict::InvalidData);
    // a stuck sensor (a constant from 2 s on) and a clipped one (at 30 % of the peak)
    let stuck = verdict("stuck", &|first, x| {
        if first >= 96_000 {
            x.fill(0.125);
        }
    });
    assert_eq!(stuck.verdict, Verdict::InvalidData, "{}", stuck.reason);
    assert!(stuck.reason.contains("stuck"), "{}", stuck.reason);
    let rec = read_recording(src).unwrap_or_else(|e| panic!("{e}"));
    let peak = rec
        .accel
        .iter()
        .flat_map(|a| a.samples.iter())
        .fold(0.0f32, |m, v| m.max(v.abs()));
    let clipped = verdict("clipped", &move |_, x| {
        x.iter_mut()
            .for_each(|v| *v = v.clamp(-0.3 * peak, 0.3 * peak))
    });
    assert_eq!(clipped.verdict, Verdict::InvalidData, "{}", clipped.reason);
    assert!(clipped.reason.contains("clipped"), "{}", clipped.reason);
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.path().join("clipped/summary.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    assert_eq!(j["verdict"], "invalid-data");
}

#[test]
fn damaged_and_cut_bags_are_reported_never_read_silently() {
    let full = std::fs::read(spall_bag()).unwrap_or_default();
    // one byte flipped inside a compressed chunk: the chunk CRC catches it
    let mut flipped = full.clone();
    let at = flipped.len() * 3 / 4;
    flipped[at] ^= 0x40;
    let p = dir().join("flipped.mcap");
    std::fs::write(&p, &flipped).unwrap_or_default();
    let rec = read_recording(&p).unwrap_or_else(|e| panic!("{e}"));
    let t = rec.truncated.unwrap_or_default();
    assert!(t.contains("CRC"), "{t}");
    let s =
        diagnose(&p, None, &dir().join("flipped-out"), |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        s.warnings.iter().any(|w| w.contains("CRC")),
        "{:?}",
        s.warnings
    );
    // the last 100 bytes cut (the footer): every message is there, the cut is reported
    let p = dir().join("cut.mcap");
    std::fs::write(&p, &full[..full.len() - 100]).unwrap_or_default();
    let rec = read_recording(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rec.accel.len(), 50);
    assert!(rec.truncated.is_some(), "a cut footer must be reported");
}

/// Sends `signal` to `child`; it must exit successfully within `limit`.
fn signal_and_wait(child: &mut std::process::Child, signal: &str, limit: Duration) {
    let t = Instant::now();
    let st = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    assert!(st.is_ok_and(|s| s.success()));
    let status = child.wait().unwrap_or_else(|e| panic!("{e}"));
    assert!(status.success(), "{status:?}");
    assert!(
        t.elapsed() < limit,
        "{signal}: exit after {:?}",
        t.elapsed()
    );
}

#[test]
fn a_slow_paced_run_ends_at_once_on_sigterm_with_a_finished_bag() {
    common::require_private_network();
    let d = temp_dir("slow");
    let bag = d.path().join("slow.mcap");
    // at 1/1000 of real time the next block is due in 100 s
    let mut child = rigsim()
        .args(["sim", "--rate", "0.001", "--seconds", "5", "--record"])
        .arg(&bag)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_millis(2500));
    // the wait wakes on the signal; DDS teardown takes a fraction of a second
    signal_and_wait(&mut child, "-TERM", Duration::from_secs(3));
    let rec = read_recording(&bag).unwrap_or_else(|e| panic!("{e}"));
    assert!(rec.truncated.is_none(), "{:?}", rec.truncated);
    assert!(rec.state.is_some());
    // replay at 1/1000 of the recorded pace: the same
    let mut child = rigsim()
        .args(["replay", "--rate", "0.001"])
        .arg(spall_bag())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_millis(1500));
    signal_and_wait(&mut child, "-INT", Duration::from_secs(3));
}

#[test]
fn the_demo_never_overwrites_a_recording() {
    common::require_private_network();
    let d = temp_dir("demo");
    let bags = d.path().join("bags");
    std::fs::create_dir_all(&bags).unwrap_or_default();
    std::fs::write(bags.join("demo.mcap"), b"precious").unwrap_or_default();
    let (code, err) = run_limited(
        rigsim()
            .args(["demo", "--seconds", "1", "--rate", "4"])
            .current_dir(d.path()),
        Duration::from_secs(60),
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(bags.join("demo.mcap")).unwrap_or_default(),
        b"precious"
    );
    let rec = read_recording(&bags.join("demo-2.mcap")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rec.accel.len(), 10, "{err}");
}

/// A copy of `src` with byte `at` xor-ed with `x`.
fn flipped(src: &Path, dst: &Path, at: usize, x: u8) {
    let mut b = std::fs::read(src).unwrap_or_default();
    b[at] ^= x;
    std::fs::write(dst, &b).unwrap_or_default();
}

#[test]
fn bag_recover_survives_the_flips_that_aborted_it() {
    let d = temp_dir("recover-flips");
    let src = simulate(
        &d.path().join("seed7.mcap"),
        &[
            "--seconds",
            "3",
            "--seed",
            "7",
            "--fault",
            "inner-localized",
            "--start-time-ns",
            "1700000000000000000",
        ],
    );
    let (bad, out) = (d.path().join("flip.mcap"), d.path().join("r.mcap"));
    let len = std::fs::metadata(&src).map_or(0, |m| m.len() as usize);
    // one byte in 60 places across the file (a fifth of such flips aborted the recovery in
    // the chunk decompression, with a huge allocation)
    let mut damaged = 0;
    for k in 0..60 {
        let at = 100 + k * (len - 200) / 60;
        flipped(&src, &bad, at, 0xff);
        let (code, err) = run_limited(
            rigsim()
                .args(["bag", "recover", "--force"])
                .arg(&bad)
                .arg(&out),
            Duration::from_secs(20),
        );
        // an abort (SIGABRT) has no exit code, a panic exits 101
        assert!(code == 0 || code == 1, "byte {at}: exit {code}: {err}");
        assert!(!err.contains("panicked"), "byte {at}: {err}");
        if code == 0 {
            let rec = read_recording(&out).unwrap_or_else(|e| panic!("byte {at}: {e}"));
            assert!(rec.truncated.is_none(), "byte {at}: {:?}", rec.truncated);
            if err.contains("damaged chunk") {
                damaged += 1;
                assert!(!err.contains("was complete"), "byte {at}: {err}");
            }
        }
    }
    assert!(damaged > 10, "{damaged} flips found a damaged chunk");
}

#[test]
fn recover_and_info_refuse_what_is_not_a_bag() {
    let d = temp_dir("notbag");
    let p = d.path().join("notes.mcap");
    std::fs::write(&p, "these are notes, not a recording\n".repeat(20)).unwrap_or_default();
    let out = d.path().join("r.mcap");
    let (code, err) = run_limited(
        rigsim().args(["bag", "recover"]).arg(&p).arg(&out),
        Duration::from_secs(10),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not an MCAP file"), "{err}");
    assert!(!out.exists(), "nothing is created for a non-bag");
    let (code, err) = run_limited(
        rigsim().args(["bag", "info"]).arg(&p),
        Duration::from_secs(10),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not an MCAP file"), "{err}");
}

#[test]
fn recover_never_writes_over_its_input_by_a_hard_link() {
    let d = temp_dir("hardlink");
    let src = d.path().join("in.mcap");
    std::fs::copy(spall_bag(), &src).unwrap_or_default();
    let before = std::fs::read(&src).unwrap_or_default();
    let link = d.path().join("link.mcap");
    std::fs::hard_link(&src, &link).unwrap_or_else(|e| panic!("{e}"));
    let (code, err) = run_limited(
        rigsim()
            .args(["bag", "recover", "--force"])
            .arg(&src)
            .arg(&link),
        Duration::from_secs(20),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the same file"), "{err}");
    assert_eq!(
        std::fs::read(&src).unwrap_or_default(),
        before,
        "input intact"
    );
}

#[test]
fn a_tacho_of_many_pulses_per_revolution_never_panics_the_figures() {
    let src = spall_bag();
    let rec = read_recording(src).unwrap_or_else(|e| panic!("{e}"));
    for ppr in [1000u32, 5000] {
        let p = dir().join(format!("ppr{ppr}.mcap"));
        let mut w = BagWriter::create(&p, true).unwrap_or_else(|e| panic!("{e}"));
        let cs = w.add_topic::<RigState>("/rig/state", QosProfile::latched());
        let ca = w.add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10));
        let ct = w.add_topic::<TachoBlock>("/rig/tacho", QosProfile::stream(10));
        let (cs, ca, ct) = match (cs, ca, ct) {
            (Ok(a), Ok(b), Ok(c)) => (a, b, c),
            _ => panic!("topics"),
        };
        if let Some(st) = &rec.state {
            w.write(cs, 0, 0, st).unwrap_or_else(|e| panic!("{e}"));
        }
        for (a, t) in rec.accel.iter().zip(&rec.tacho) {
            let mut t = t.clone();
            t.pulses_per_rev = ppr;
            let ts = a.header.stamp.to_nanos() as u64;
            w.write(ca, ts, ts, a).unwrap_or_else(|e| panic!("{e}"));
            w.write(ct, ts, ts, &t).unwrap_or_else(|e| panic!("{e}"));
        }
        w.finish().unwrap_or_else(|e| panic!("{e}"));
        // a verdict or a refusal, never a panic in the plotting
        let (code, err) = run_limited(
            rigsim()
                .arg("diagnose")
                .arg(&p)
                .arg("--out")
                .arg(dir().join(format!("ppr{ppr}-out"))),
            Duration::from_secs(60),
        );
        assert!(code == 0 || code == 1, "{ppr}: {code} {err}");
        assert!(!err.contains("panicked"), "{ppr}: {err}");
    }
}

#[test]
fn an_alias_bomb_in_metadata_yaml_is_refused_at_once() {
    let d = temp_dir("yamlbomb");
    let bag = d.path().join("b");
    std::fs::create_dir_all(&bag).unwrap_or_default();
    let mut text = String::from("a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n");
    for k in 1..=9 {
        let refs = vec![format!("*a{}", k - 1); 9].join(", ");
        text += &format!("a{k}: &a{k} [{refs}]\n");
    }
    text += "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
             relative_file_paths:\n    - b_0.mcap\n  compression_format: ''\n  \
             compression_mode: ''\n  bomb: *a9\n";
    std::fs::write(bag.join("metadata.yaml"), text).unwrap_or_default();
    std::fs::copy(spall_bag(), bag.join("b_0.mcap")).unwrap_or_default();
    for verb in ["info", "diagnose"] {
        let mut cmd = rigsim();
        if verb == "info" {
            cmd.args(["bag", "info"]).arg(&bag);
        } else {
            cmd.arg("diagnose")
                .arg(&bag)
                .arg("--out")
                .arg(d.path().join("out"));
        }
        let (code, err) = run_limited(&mut cmd, Duration::from_secs(10));
        assert_eq!(code, 1, "{verb}: {err}");
        assert!(
            err.contains("metadata.yaml") && err.contains("aliases expanded"),
            "{verb}: {err}"
        );
    }
}

/// Sends SIGINT to `child` after `after`; returns how long it took to exit, and its stderr.
fn interrupt(mut child: std::process::Child, after: Duration) -> (Duration, i32, String) {
    std::thread::sleep(after);
    let t = Instant::now();
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    assert!(st.is_ok_and(|s| s.success()));
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            let mut err = String::new();
            if let Some(mut s) = child.stderr.take() {
                use std::io::Read;
                let _ = s.read_to_string(&mut err);
            }
            return (t.elapsed(), status.code().unwrap_or(-1), err);
        }
        if t.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("still running 20 s after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// `rigsim simulate --seconds 1 ARGS --out OUT`, sent SIGINT after `after`: it must exit
/// within a second, with code 1; returns its stderr.
fn simulate_interrupted(args: &[&std::ffi::OsStr], out: &Path, after: Duration) -> String {
    let child = rigsim()
        .args(["simulate", "--seconds", "1"])
        .args(args)
        .arg("--out")
        .arg(out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let (took, code, err) = interrupt(child, after);
    assert!(
        took < Duration::from_secs(1),
        "exit {took:?} after SIGINT: {err}"
    );
    assert_eq!(code, 1, "{err}");
    err
}

#[test]
fn sigint_ends_a_long_warm_up_at_once() {
    let d = temp_dir("warmup");
    let args = ["--set", "daq.warmup_s=60", "--set", "daq.substeps=8"].map(std::ffi::OsStr::new);
    let err = simulate_interrupted(&args, &d.path().join("w.mcap"), Duration::from_millis(1500));
    assert!(err.contains("warm-up"), "{err}");
    // and a sample rate beyond a DAQ's range is refused by its rule
    let (code, err) = run_limited(
        rigsim().args([
            "simulate",
            "--set",
            "daq.sample_rate_hz=1e9",
            "--out",
            "/nonexistent/x",
        ]),
        Duration::from_secs(10),
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("daq.sample_rate_hz") && err.contains("200000"),
        "{err}"
    );
}

#[test]
fn sigint_ends_the_planning_of_a_large_dataset() {
    let d = temp_dir("plan");
    let spec = d.path().join("big.toml");
    // 100 x 100 x 10 = 100 000 items: planning takes many seconds
    let list = |n: usize, f: &dyn Fn(usize) -> String| (0..n).map(f).collect::<Vec<_>>().join(", ");
    std::fs::write(
        &spec,
        format!(
            "seconds = 1.0\n[grid]\nseed = [{}]\n\"rig.shaft_speed_hz\" = [{}]\n\
             \"rig.load_torque_nm\" = [{}]\n",
            list(100, &|k| k.to_string()),
            list(100, &|k| format!("{}", 5.0 + k as f64 * 0.1)),
            list(10, &|k| format!("{}", k as f64)),
        ),
    )
    .unwrap_or_default();
    for plan_only in [true, false] {
        let mut cmd = rigsim();
        cmd.arg("dataset").arg(&spec);
        if plan_only {
            cmd.arg("--plan");
        } else {
            cmd.arg("--out").arg(d.path().join("ds"));
        }
        let child = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{e}"));
        let (took, code, err) = interrupt(child, Duration::from_millis(700));
        assert!(
            took < Duration::from_secs(1),
            "--plan {plan_only}: {took:?}: {err}"
        );
        assert_eq!(code, 1, "--plan {plan_only}: {err}");
        assert!(err.contains("interrupted while planning"), "{err}");
    }
    assert!(!d.path().join("ds").exists(), "nothing written");
}

#[test]
fn the_messages_of_a_chunk_that_fails_its_crc_are_never_analysed() {
    // the spall bag rewritten with uncompressed chunks of 0.1 s; the samples of a middle
    // chunk then get impulses: its records still decode, its CRC fails
    let rec = read_recording(spall_bag()).unwrap_or_else(|e| panic!("{e}"));
    let p = dir().join("crc-impulses.mcap");
    {
        let f = std::fs::File::create(&p).unwrap_or_else(|e| panic!("{e}"));
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .chunk_size(None)
            .create(std::io::BufWriter::new(f))
            .unwrap_or_else(|e| panic!("{e}"));
        let schema = |id: u16, name: &str| {
            Some(std::sync::Arc::new(mcap::Schema {
                id,
                name: name.into(),
                encoding: "ros2msg".into(),
                data: std::borrow::Cow::Owned(Vec::new()),
            }))
        };
        let channel = |id: u16, topic: &str, ty: &str| {
            std::sync::Arc::new(mcap::Channel {
                id,
                topic: topic.into(),
                schema: schema(id, ty),
                message_encoding: "cdr".into(),
                metadata: Default::default(),
            })
        };
        let (ca, ct) = (
            channel(1, "/rig/accel", "rigsim_msgs/msg/AccelBlock"),
            channel(2, "/rig/tacho", "rigsim_msgs/msg/TachoBlock"),
        );
        let msg =
            |ch: &std::sync::Arc<mcap::Channel<'static>>, t: u64, data: Vec<u8>| mcap::Message {
                channel: ch.clone(),
                sequence: 0,
                log_time: t,
                publish_time: t,
                data: std::borrow::Cow::Owned(data),
            };
        for (a, t) in rec.accel.iter().zip(&rec.tacho) {
            let ts = a.header.stamp.to_nanos() as u64;
            let da = rigsim::msgs::to_cdr(a).unwrap_or_default();
            let dt = rigsim::msgs::to_cdr(t).unwrap_or_default();
            w.write(&msg(&ca, ts, da)).unwrap_or_else(|e| panic!("{e}"));
            w.write(&msg(&ct, ts, dt)).unwrap_or_else(|e| panic!("{e}"));
            w.flush().unwrap_or_else(|e| panic!("{e}"));
        }
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }
    let good = read_recording(&p).unwrap_or_else(|e| panic!("{e}"));
    assert!(good.truncated.is_none(), "{:?}", good.truncated);
    assert_eq!(good.accel.len(), rec.accel.len());
    // block 20's samples get large impulses, in place (same length, the records decode)
    let mut bytes = std::fs::read(&p).unwrap_or_default();
    let block = rigsim::msgs::to_cdr(&rec.accel[20]).unwrap_or_default();
    let at = bytes
        .windows(64)
        .position(|w| w == &block[block.len() - 64..])
        .unwrap_or_else(|| panic!("block 20 not found"));
    for k in (0..2000).step_by(200) {
        bytes[at + 60 - 4 * k..at + 64 - 4 * k].copy_from_slice(&5000f32.to_le_bytes());
    }
    std::fs::write(&p, &bytes).unwrap_or_default();
    let bad = read_recording(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bad.accel.len(), rec.accel.len() - 1, "block 20 dropped");
    assert!(
        bad.accel
            .iter()
            .all(|a| a.samples.iter().all(|v| v.abs() < 4000.0)),
        "no impulse reached the analysis"
    );
    let t = bad.truncated.unwrap_or_default();
    assert!(
        t.contains("1 damaged chunk") && t.contains("2 messages dropped"),
        "{t}"
    );
}

#[test]
fn the_messages_name_the_real_problem() {
    let d = temp_dir("messages");
    let spec = d.path().join("s.toml");
    std::fs::write(&spec, "seconds = 0.1\n[grid]\nseed = [1, 2]\n").unwrap_or_default();
    // --out naming a file
    let file = d.path().join("afile");
    std::fs::write(&file, "x").unwrap_or_default();
    let (code, err) = run_limited(
        rigsim().arg("dataset").arg(&spec).arg("--out").arg(&file),
        Duration::from_secs(20),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("is not a folder"), "{err}");
    // merge of a dataset written whole
    let ds = d.path().join("ds");
    let (code, err) = run_limited(
        rigsim()
            .arg("dataset")
            .arg(&spec)
            .args(["--jobs", "1", "--out"])
            .arg(&ds),
        Duration::from_secs(60),
    );
    assert_eq!(code, 0, "{err}");
    let (code, err) = run_limited(
        rigsim().args(["dataset", "merge"]).arg(&ds),
        Duration::from_secs(20),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not in shards"), "{err}");
    // a number for a fault kind, and a second line in one --set
    for (set, want) in [
        ("fault.kind=3", "`3` is not a fault kind"),
        ("seed=3\nrig.shaft_speed_hz=1000", "pass --set again"),
    ] {
        let (code, err) = run_limited(
            rigsim()
                .args(["simulate", "--seconds", "0.1", "--set", set, "--out"])
                .arg(d.path().join("x.mcap")),
            Duration::from_secs(20),
        );
        assert_eq!(code, 1, "{set:?}: {err}");
        assert!(err.contains(want), "{set:?}: {err}");
        assert!(!d.path().join("x.mcap").exists(), "{set:?}");
    }
}

#[test]
fn a_folder_bag_names_what_is_wrong_with_its_parts() {
    let d = temp_dir("folderparts");
    let meta = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
                relative_file_paths:\n    - b_0.mcap\n    - b_1.mcap\n  \
                compression_format: ''\n  compression_mode: ''\n";
    // a metadata.yaml that is a folder
    let a = d.path().join("a");
    std::fs::create_dir_all(a.join("metadata.yaml")).unwrap_or_default();
    let (code, err) = run_limited(
        rigsim().args(["bag", "info"]).arg(&a),
        Duration::from_secs(10),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("is not a regular file"), "{err}");
    // a listed file that is a pipe
    let b = d.path().join("b");
    std::fs::create_dir_all(&b).unwrap_or_default();
    std::fs::write(b.join("metadata.yaml"), meta).unwrap_or_default();
    std::fs::copy(spall_bag(), b.join("b_0.mcap")).unwrap_or_default();
    let st = Command::new("mkfifo").arg(b.join("b_1.mcap")).status();
    assert!(st.is_ok_and(|s| s.success()));
    let rec = read_recording(&b).unwrap_or_else(|e| panic!("{e}"));
    let t = rec.truncated.unwrap_or_default();
    assert!(
        t.contains("b_1.mcap") && t.contains("not a regular file"),
        "{t}"
    );
    assert_eq!(rec.accel.len(), 50, "the first file is read");
}

#[test]
fn a_db3_with_a_hot_journal_says_so() {
    let d = temp_dir("hotjournal");
    let db = d.path().join("hot.db3");
    // a writer that dies inside a transaction whose pages were already written
    let script = format!(
        "import os, sqlite3\n\
         c = sqlite3.connect({db:?})\n\
         c.execute('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, \
         serialization_format TEXT, offered_qos_profiles TEXT)')\n\
         c.execute('CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, \
         timestamp INTEGER, data BLOB)')\n\
         [c.execute('INSERT INTO messages VALUES(?, 1, ?, ?)', (k, k, b'x' * 4000)) for k in range(200)]\n\
         c.commit()\n\
         c.execute('PRAGMA cache_size=1')\n\
         c.execute('BEGIN')\n\
         [c.execute('INSERT INTO messages VALUES(?, 1, ?, ?)', (k, k, b'y' * 4000)) for k in range(200, 400)]\n\
         os._exit(0)\n",
        db = db.display().to_string()
    );
    let st = Command::new(common::python())
        .args(["-c", &script])
        .status();
    assert!(st.is_ok_and(|s| s.success()));
    assert!(
        d.path().join("hot.db3-journal").is_file(),
        "no hot journal made"
    );
    let (code, err) = run_limited(
        rigsim().args(["bag", "info"]).arg(&db),
        Duration::from_secs(10),
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("hot journal") && err.contains("roll it back"),
        "{err}"
    );
}

/// A bag of `blocks` blocks of the spall bag with a sample rate of 0 on both topics.
fn rate0_bag(p: &Path, blocks: usize) {
    let rec = read_recording(spall_bag()).unwrap_or_else(|e| panic!("{e}"));
    let mut w = BagWriter::create(p, true).unwrap_or_else(|e| panic!("{e}"));
    let ca = w.add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10));
    let ct = w.add_topic::<TachoBlock>("/rig/tacho", QosProfile::stream(10));
    let (ca, ct) = match (ca, ct) {
        (Ok(a), Ok(b)) => (a, b),
        _ => panic!("topics"),
    };
    for (a, t) in rec.accel.iter().zip(&rec.tacho).take(blocks) {
        let (mut a, mut t) = (a.clone(), t.clone());
        a.sample_rate_hz = 0.0;
        t.sample_rate_hz = 0.0;
        let ts = a.header.stamp.to_nanos() as u64;
        w.write(ca, ts, ts, &a).unwrap_or_else(|e| panic!("{e}"));
        w.write(ct, ts, ts, &t).unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn live_diag_says_it_drops_blocks_of_an_impossible_sample_rate() {
    common::require_private_network();
    let d = temp_dir("rate0");
    let p = d.path().join("rate0.mcap");
    rate0_bag(&p, 20);
    let mut diag = rigsim()
        // a domain of its own: the other live tests of this file publish normal blocks
        .args(["diag", "--idle-timeout", "2", "--domain-id", "71"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let (code, err) = run_limited(
        rigsim().arg("replay").arg(&p).args([
            "--rate",
            "max",
            "--wait-for-subscriber",
            "10",
            "--domain-id",
            "71",
        ]),
        Duration::from_secs(30),
    );
    assert_eq!(code, 0, "replay: {err}");
    let t = Instant::now();
    while diag.try_wait().ok().flatten().is_none() {
        assert!(t.elapsed() < Duration::from_secs(20), "diag still running");
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut err = String::new();
    if let Some(mut s) = diag.stderr.take() {
        use std::io::Read;
        let _ = s.read_to_string(&mut err);
    }
    assert!(
        err.contains("blocks on accel are dropped") && err.contains("sample_rate_hz = 0"),
        "{err}"
    );
    assert!(err.contains("tacho are dropped"), "{err}");
}

/// `diag --seconds 1` on a live stream of nothing but dropped blocks ends about a second
/// after the first of them, and says why, instead of running for as long as they come.
#[test]
fn live_diag_seconds_ends_on_a_stream_of_dropped_blocks() {
    common::require_private_network();
    let d = temp_dir("rate0-seconds");
    let p = d.path().join("rate0.mcap");
    rate0_bag(&p, 20);
    let mut diag = rigsim()
        // a domain of its own, as above
        .args([
            "diag",
            "--seconds",
            "1",
            "--idle-timeout",
            "60",
            "--domain-id",
            "72",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    // blocks for as long as the test runs, at their recorded pace (a rate of 0 once made
    // replay wait forever for a block's end): the bag again and again
    let mut replay = rigsim()
        .arg("replay")
        .arg(&p)
        .args(["--loop", "--wait-for-subscriber", "10"])
        .args(["--domain-id", "72"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let t = Instant::now();
    let status = loop {
        if let Ok(Some(s)) = diag.try_wait() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(20) {
            let _ = diag.kill();
            let _ = replay.kill();
            let _ = replay.wait();
            let mut err = String::new();
            if let Some(mut s) = diag.stderr.take() {
                use std::io::Read;
                let _ = s.read_to_string(&mut err);
            }
            panic!("diag --seconds 1 still running after 20 s of dropped blocks: {err}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = replay.kill();
    let _ = replay.wait();
    let mut err = String::new();
    if let Some(mut s) = diag.stderr.take() {
        use std::io::Read;
        let _ = s.read_to_string(&mut err);
    }
    assert!(!status.success(), "{err}");
    assert!(
        err.contains("are dropped") && err.contains("not one could be analysed"),
        "{err}"
    );
}

/// The names in `d`, sorted (a staged output is a hidden `.NAME.PID.partial`).
fn names_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// When a command is sent SIGINT: after a time, or once it has staged an output in a
/// folder (a hidden `.partial` there: it is writing).
enum When<'a> {
    After(Duration),
    Staging(&'a Path),
}

/// Spawns `cmd` and sends SIGINT `when`: it must be gone within a second.
fn interrupted_within_a_second(cmd: &mut Command, when: When, what: &str) -> (i32, String) {
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    let after = match when {
        When::After(d) => d,
        When::Staging(dir) => {
            let t = Instant::now();
            while !names_in(dir).iter().any(|n| n.ends_with(".partial")) {
                assert!(
                    t.elapsed() < Duration::from_secs(30),
                    "{what}: staged nothing in {}",
                    dir.display()
                );
                std::thread::sleep(Duration::from_millis(1));
            }
            Duration::ZERO
        }
    };
    let (took, code, err) = interrupt(child, after);
    assert!(took < Duration::from_secs(1), "{what}: {took:?}: {err}");
    (code, err)
}

/// SIGINT in every phase of the batch verbs (recovering, reading and checking an import,
/// warming a model up, analysing): each ends within a second, and leaves either its whole
/// output or none of it, never a part under the output's name, nor a stale verdict.
#[test]
fn sigint_ends_every_batch_verb_at_once_and_leaves_no_partial_output() {
    let d = temp_dir("sigint-sweep");
    // a bag of 400 000 small blocks in 1 MB chunks: its recovery takes seconds
    let big = d.path().join("in").join("big.mcap");
    std::fs::create_dir_all(d.path().join("in")).unwrap_or_else(|e| panic!("{e}"));
    {
        let mut w = BagWriter::create(&big, false).unwrap_or_else(|e| panic!("{e}"));
        let ch = w
            .add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10))
            .unwrap_or_else(|e| panic!("{e}"));
        for k in 0..400_000u64 {
            let m = AccelBlock {
                first_sample_index: 16 * k,
                sample_rate_hz: 48_000.0,
                unit: "m/s^2".into(),
                samples: (0..16).map(|i| ((k * 16 + i) % 97) as f32).collect(),
                ..Default::default()
            };
            w.write(ch, k, k, &m).unwrap_or_else(|e| panic!("{e}"));
        }
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }
    let out = d.path().join("out");
    std::fs::create_dir_all(&out).unwrap_or_else(|e| panic!("{e}"));

    // bag recover: stopped while copying, nothing written; an existing output kept
    for force in [false, true] {
        let target = out.join("r.mcap");
        if force {
            std::fs::write(&target, b"the earlier output").unwrap_or_else(|e| panic!("{e}"));
        }
        let mut cmd = rigsim();
        cmd.args(["bag", "recover"]).arg(&big).arg(&target);
        if force {
            cmd.arg("--force");
        }
        let (code, err) = interrupted_within_a_second(&mut cmd, When::Staging(&out), "bag recover");
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("interrupted: nothing written"), "{err}");
        let left = names_in(&out);
        if force {
            assert_eq!(left, vec!["r.mcap".to_string()], "{err}");
            assert_eq!(
                std::fs::read(&target).unwrap_or_default(),
                b"the earlier output"
            );
            std::fs::remove_file(&target).unwrap_or_else(|e| panic!("{e}"));
        } else {
            assert!(left.is_empty(), "{left:?}: {err}");
        }
    }

    // import: stopped while it reads a large CSV (8 million rows, 76 MB), and while it
    // writes: nothing written
    let csv = d.path().join("in").join("rec.csv");
    {
        use std::io::Write;
        let f = std::fs::File::create(&csv).unwrap_or_else(|e| panic!("{e}"));
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "acc_de").unwrap_or_else(|e| panic!("{e}"));
        for k in 0..8_000_000u64 {
            writeln!(w, "{:.6}", ((k % 1000) as f64 - 500.0) * 1e-3)
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    let machine = common::root().join("machines/cwru-drive-end.toml");
    let bag = out.join("imported.mcap");
    for when in [When::After(Duration::from_millis(300)), When::Staging(&out)] {
        let (code, err) = interrupted_within_a_second(
            rigsim()
                .arg("import")
                .arg(&csv)
                .arg("--out")
                .arg(&bag)
                .arg("--machine")
                .arg(&machine)
                .args(["--channel", "acc_de=drive_end", "--sample-rate-hz", "12000"])
                .args(["--speed-rpm", "1797"]),
            when,
            "import",
        );
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("interrupted: nothing written"), "{err}");
        assert!(names_in(&out).is_empty(), "{:?}: {err}", names_in(&out));
    }

    // folders: recover a folder into one that holds an earlier recovery, with --force, and
    // import into a folder; stopped while they write, each leaves what was there
    let infolder = d.path().join("in").join("split");
    std::fs::create_dir_all(&infolder).unwrap_or_else(|e| panic!("{e}"));
    for k in 0..2 {
        std::fs::copy(&big, infolder.join(format!("split_{k}.mcap")))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let outf = d.path().join("outf");
    let rf = outf.join("rf");
    let (code, err) = run_limited(
        rigsim().args(["bag", "recover"]).arg(&infolder).arg(&rf),
        Duration::from_secs(60),
    );
    assert_eq!(code, 0, "{err}");
    let earlier = |p: &Path| -> Vec<(String, Vec<u8>)> {
        names_in(p)
            .into_iter()
            .map(|n| {
                let bytes = std::fs::read(p.join(&n)).unwrap_or_default();
                (n, bytes)
            })
            .collect()
    };
    let before = earlier(&rf);
    assert!(before.iter().any(|(n, _)| n == "metadata.yaml"), "{err}");
    let (code, err) = interrupted_within_a_second(
        rigsim()
            .args(["bag", "recover", "--force"])
            .arg(&infolder)
            .arg(&rf),
        When::Staging(&outf),
        "bag recover of a folder",
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("interrupted: nothing written"), "{err}");
    assert!(
        earlier(&rf) == before,
        "the earlier recovery was touched: {err}"
    );
    assert_eq!(names_in(&outf), vec!["rf".to_string()], "{err}");
    let (code, err) = interrupted_within_a_second(
        rigsim()
            .arg("import")
            .arg(&csv)
            .arg("--folder")
            .arg("--out")
            .arg(outf.join("imported"))
            .arg("--machine")
            .arg(&machine)
            .args(["--channel", "acc_de=drive_end", "--sample-rate-hz", "12000"])
            .args(["--speed-rpm", "1797"]),
        When::Staging(&outf),
        "import --folder",
    );
    assert_eq!(code, 1, "{err}");
    assert_eq!(names_in(&outf), vec!["rf".to_string()], "{err}");

    // config --check: stopped in a 60 s warm-up (the signal's own end: nothing to write)
    let cfg = d.path().join("in").join("warm.toml");
    std::fs::write(&cfg, "[daq]\nwarmup_s = 60.0\nsubsteps = 8\n")
        .unwrap_or_else(|e| panic!("{e}"));
    let (code, err) = interrupted_within_a_second(
        rigsim().args(["config", "--check"]).arg(&cfg),
        When::After(Duration::from_millis(700)),
        "config --check",
    );
    assert_ne!(code, 0, "an unfinished check is no success: {err}");

    // diagnose: stopped while it reads or analyses, the earlier run's summary stays alone
    // (nothing of the new run written); stopped while it writes, no summary at all (never
    // a stale verdict beside the new figures, never half a file); else the new one, whole
    let report = out.join("report");
    std::fs::create_dir_all(&report).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(report.join("summary.json"), "{\"verdict\": \"stale\"}")
        .unwrap_or_else(|e| panic!("{e}"));
    let (code, err) = interrupted_within_a_second(
        rigsim()
            .arg("diagnose")
            .arg(spall_bag())
            .arg("--out")
            .arg(&report),
        When::After(Duration::from_millis(150)),
        "diagnose",
    );
    let json = std::fs::read_to_string(report.join("summary.json")).unwrap_or_default();
    let files = names_in(&report);
    if json.contains("stale") {
        assert_ne!(code, 0, "{err}");
        assert_eq!(files, vec!["summary.json".to_string()], "{err}");
    } else if !json.is_empty() {
        let v: serde_json::Value =
            serde_json::from_str(&json).unwrap_or_else(|e| panic!("half a summary ({e}): {err}"));
        assert!(v.get("verdict").is_some(), "{json}");
    }
    assert!(files.iter().all(|f| !f.ends_with(".partial")), "{files:?}");
}
