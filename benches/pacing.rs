//! Pacing of the simulator node over 60 s at real time, with the diagnostic node listening:
//! p50 / p99 lateness of block publication against its deadline, the drift at the end, the
//! time from the fault's onset to the alarm, and the CPU share of both nodes. Both run inside
//! a private loopback-only network namespace (scripts/netns).
//!
//! Then the Foxglove view (`--foxglove`): the simulator alone at real time without it, with
//! it and no client, and with Foxglove's own client library (the test peer of
//! tests/node, installed by scripts/setup) subscribed to every channel and decoding every
//! message: the simulator's CPU and lateness in each case.
//!
//! Run: `cargo bench --bench pacing` (RIGSIM_PACING_SECONDS to change the 60 s;
//! RIGSIM_PACING_ONLY=foxglove for the Foxglove cases alone)

use std::path::Path;
use std::process::Command;

fn main() {
    let seconds: f64 = std::env::var("RIGSIM_PACING_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let onset = seconds / 3.0;
    let bin = env!("CARGO_BIN_EXE_rigsim");
    if std::env::var("RIGSIM_PACING_ONLY").as_deref() != Ok("foxglove") {
        with_diag(seconds, onset, bin);
    }
    foxglove(seconds, bin);
}

/// The simulator with the Foxglove view: without it, with it and no client, with a client
/// reading every channel.
fn foxglove(seconds: f64, bin: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let modules = root.join("target/node/node_modules");
    let peer = root.join("tests/node/foxglove_peer.cjs");
    let dir = std::env::temp_dir().join(format!("rigsim-pacing-fox-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    println!("the simulator over {seconds} s at real time, one sensor, with the Foxglove view:");
    let cases = [
        ("no --foxglove", String::new(), false),
        ("--foxglove, no client", "--foxglove".to_string(), false),
        ("--foxglove, a client", "--foxglove".to_string(), true),
    ];
    for (name, flag, client) in cases {
        if client && !modules.join("@foxglove/ws-protocol").exists() {
            println!(
                "  {name}: skipped, {} missing (scripts/setup)",
                modules.display()
            );
            continue;
        }
        let (se, pj) = (dir.join("sim.err"), dir.join("peer.json"));
        let peer_cmd = if client {
            format!(
                "NODE_PATH={m} node {p} --seconds {t} > {pj} & P=$!; sleep 1; ",
                m = modules.display(),
                p = peer.display(),
                t = seconds + 30.0,
                pj = pj.display()
            )
        } else {
            String::new()
        };
        let wait = if client { "; wait $P" } else { "" };
        let script = format!(
            "{peer_cmd}{bin} sim --seconds {seconds} {flag} 2> {se}{wait}",
            se = se.display()
        );
        let st = Command::new(root.join("scripts/netns"))
            .args(["sh", "-c", &script])
            .status()
            .expect("scripts/netns");
        let sim = std::fs::read_to_string(&se).unwrap_or_default();
        if !st.success() {
            eprintln!("{name}: the run failed: {sim}");
            std::process::exit(1);
        }
        println!("  {name}:");
        for line in sim
            .lines()
            .filter(|l| l.contains("lateness") || l.contains("cpu"))
        {
            println!("    {line}");
        }
        if client {
            let v: serde_json::Value = std::fs::read_to_string(&pj)
                .ok()
                .and_then(|s| serde_json::from_str(&s).ok())
                .unwrap_or_default();
            let got = v["channels"]["/rig/accel"]["count"].as_u64().unwrap_or(0);
            let points = v["channels"]["/rig/view/accel"]["count"]
                .as_u64()
                .unwrap_or(0);
            println!(
                "    the client received {got} accel blocks and {points} envelope points ({})",
                v["reason"].as_str().unwrap_or("no summary")
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The simulator with the diagnostic node listening.
fn with_diag(seconds: f64, onset: f64, bin: &str) {
    let dir = std::env::temp_dir().join(format!("rigsim-pacing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (dj, de, se) = (
        dir.join("diag.jsonl"),
        dir.join("diag.err"),
        dir.join("sim.err"),
    );
    let script = format!(
        "{bin} diag --idle-timeout 3 > {dj} 2> {de} & D=$!; {bin} sim --seconds {seconds} --fault inner-extended --set fault.onset_s={onset} 2> {se}; wait $D",
        dj = dj.display(),
        de = de.display(),
        se = se.display()
    );
    let netns = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/netns");
    let st = Command::new(netns)
        .args(["sh", "-c", &script])
        .status()
        .expect("scripts/netns");
    if !st.success() {
        eprintln!(
            "the run failed: {}",
            std::fs::read_to_string(&se).unwrap_or_default()
        );
        std::process::exit(1);
    }
    let sim = std::fs::read_to_string(&se).unwrap_or_default();
    let diag = std::fs::read_to_string(&de).unwrap_or_default();
    let alarm = std::fs::read_to_string(&dj)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|e| e["event"] == "alarm")
        .and_then(|e| e["t_s"].as_f64());
    println!("pacing over {seconds} s at real time (extended inner-race fault from {onset:.0} s):");
    for line in sim
        .lines()
        .filter(|l| l.contains("lateness") || l.contains("cpu"))
    {
        println!("  {line}");
    }
    for line in diag.lines().filter(|l| l.contains("cpu")) {
        println!("  {line}");
    }
    match alarm {
        Some(t) => println!(
            "  onset to alarm: {:.1} s (window 5 s, hop 1 s, hysteresis 2)",
            t - onset
        ),
        None => println!("  no alarm was raised"),
    }
}
