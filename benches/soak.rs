//! Soak: `sim --record` and `diag` at real time for an hour (RIGSIM_SOAK_SECONDS to change),
//! in a private loopback-only network namespace. Prints both processes' resident memory
//! every RIGSIM_SOAK_EVERY seconds (default 60), then the late blocks, the drift at the end
//! and the alarms. Memory must stay flat, no block late on a quiet machine, drift < 1 ms.
//!
//! Run: `cargo bench --bench soak` (not part of the tests: it takes an hour)

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn rss_kb(pid: &str) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let seconds = env_f64("RIGSIM_SOAK_SECONDS", 3600.0);
    let every = env_f64("RIGSIM_SOAK_EVERY", 60.0).max(1.0);
    let bin = env!("CARGO_BIN_EXE_rigsim");
    let dir = std::env::temp_dir().join(format!("rigsim-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let f = |n: &str| dir.join(n).display().to_string();
    let script = format!(
        "{bin} diag --idle-timeout 5 > {dj} 2> {de} & echo $! > {dp}; \
         {bin} sim --seconds {seconds} --record {bag} --fault inner-extended --set fault.onset_s={onset} 2> {se} & \
         echo $! > {sp}; wait",
        dj = f("diag.jsonl"),
        de = f("diag.err"),
        dp = f("diag.pid"),
        bag = f("soak.mcap"),
        se = f("sim.err"),
        sp = f("sim.pid"),
        onset = seconds / 2.0,
    );
    let netns = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/netns");
    let mut child = Command::new(netns)
        .args(["sh", "-c", &script])
        .stdin(Stdio::null())
        .spawn()
        .expect("scripts/netns");
    let pid = |n: &str| -> String {
        for _ in 0..100 {
            if let Ok(s) = std::fs::read_to_string(dir.join(n))
                && !s.trim().is_empty()
            {
                return s.trim().to_string();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        String::new()
    };
    let (sim, diag) = (pid("sim.pid"), pid("diag.pid"));
    println!("soak: sim + diag at real time for {seconds} s (RSS every {every} s)");
    println!("  t [s]   sim RSS [MB]   diag RSS [MB]");
    let t0 = Instant::now();
    let mut next = 0.0;
    while child.try_wait().ok().flatten().is_none() {
        let t = t0.elapsed().as_secs_f64();
        if t >= next {
            let mb = |p: &str| {
                rss_kb(p).map_or("-".to_string(), |k| format!("{:.1}", k as f64 / 1024.0))
            };
            println!("  {t:6.0}   {:>12}   {:>13}", mb(&sim), mb(&diag));
            next += every;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let read = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    for l in read("sim.err")
        .lines()
        .filter(|l| l.contains("late") || l.contains("cpu"))
    {
        println!("  {l}");
    }
    let alarms = read("diag.jsonl")
        .lines()
        .filter(|l| l.contains("\"event\":\"alarm\""))
        .count();
    println!(
        "  alarms: {alarms} (a fault appears at {:.0} s)",
        seconds / 2.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
