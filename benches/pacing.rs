//! Pacing of the simulator node over 60 s at real time, with the diagnostic node listening:
//! p50 / p99 lateness of block publication against its deadline, the drift at the end, the
//! time from the fault's onset to the alarm, and the CPU share of both nodes. Both run inside
//! a private loopback-only network namespace (scripts/netns).
//!
//! Run: `cargo bench --bench pacing` (RIGSIM_PACING_SECONDS to change the 60 s)

use std::path::Path;
use std::process::Command;

fn main() {
    let seconds: f64 = std::env::var("RIGSIM_PACING_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let onset = seconds / 3.0;
    let bin = env!("CARGO_BIN_EXE_rigsim");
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
