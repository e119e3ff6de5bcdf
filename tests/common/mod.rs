//! What the test files share: the binary, temporary folders that clean up, simulating a
//! bag, the private network namespace, the Python peers, and signal helpers.
#![allow(dead_code)]

pub mod dynamic;

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The rigsim binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_rigsim")
}

pub fn rigsim() -> Command {
    Command::new(bin())
}

/// A temporary folder, removed when dropped.
pub fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rigsim-{tag}-"))
        .tempdir()
        .unwrap_or_else(|e| panic!("cannot create a temporary folder: {e}"))
}

/// A folder for data several tests of one file share, under the build's scratch folder
/// (emptied when a run first asks for it, so runs do not pile up files). Call it once per
/// test binary (behind a `OnceLock`).
pub fn shared_dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(tag);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs a command and asserts that it succeeded, with its stderr in the message.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        text(&out.stderr)
    );
    out
}

/// `rigsim simulate --force --out BAG ARGS...`; returns the bag.
pub fn simulate(bag: &Path, args: &[&str]) -> PathBuf {
    run_ok(
        rigsim()
            .args(["simulate", "--force", "--out"])
            .arg(bag)
            .args(args),
    );
    bag.to_path_buf()
}

/// Runs a shell script inside a fresh private network namespace with only loopback
/// (scripts/netns); returns (status ok, stdout, stderr).
pub fn in_netns(script: &str) -> (bool, String, String) {
    let out = Command::new(root().join("scripts/netns"))
        .args(["sh", "-c", script])
        .output()
        .unwrap_or_else(|e| panic!("scripts/netns: {e}"));
    (out.status.success(), text(&out.stdout), text(&out.stderr))
}

/// Refuses to go on outside a private network namespace: a test that starts a DDS node
/// itself (not through [`in_netns`]) must see no network interface but loopback.
pub fn require_private_network() {
    // /proc/net/dev lists the interfaces of this process's network namespace
    let ifaces: Vec<String> = std::fs::read_to_string("/proc/net/dev")
        .unwrap_or_default()
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(|i| i.trim().to_string())
        .collect();
    assert!(
        ifaces.iter().all(|i| i == "lo"),
        "this test opens DDS sockets: run it inside scripts/netns (scripts/test does); interfaces here: {ifaces:?}"
    );
}

/// The Python of the independent peers (installed by scripts/setup).
pub fn python() -> PathBuf {
    let p = root().join("target/py/bin/python");
    assert!(
        p.exists(),
        "{} missing: run scripts/setup (scripts/test does)",
        p.display()
    );
    p
}

pub fn config(kind: FaultKind, seed: u64) -> RigConfig {
    let mut c = RigConfig::default();
    c.fault.kind = kind;
    c.seed = seed;
    c
}

/// (noisy, clean) signals of the first sensor over `seconds` of simulation.
pub fn signal(cfg: &RigConfig, seconds: f64) -> (Vec<f64>, Vec<f64>) {
    let mut d = Daq::new(cfg).unwrap_or_else(|e| panic!("{e}"));
    let n = (seconds * cfg.daq.sample_rate_hz) as usize;
    let (mut x, mut c) = (Vec::with_capacity(n), Vec::with_capacity(n));
    while x.len() < n {
        let b = d.next_block().unwrap_or_else(|e| panic!("{e}"));
        x.extend(b.channels[0].samples.iter().map(|&v| v as f64));
        c.extend(b.channels[0].clean.iter().map(|&v| v as f64));
    }
    x.truncate(n);
    c.truncate(n);
    (x, c)
}

pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    s[s.len() / 2]
}

/// Largest squared-envelope-spectrum value within +-tol Hz of f, over the median level of
/// the 1..500 Hz range. The SES of n samples at fs has bins of fs / n Hz.
pub fn ses_peak_ratio(ses: &[f64], fs: f64, n: usize, f: f64, tol: f64) -> f64 {
    let df = fs / n as f64;
    let lo = ((f - tol) / df).floor().max(1.0) as usize;
    let hi = ((f + tol) / df).ceil() as usize;
    let peak = ses[lo..=hi].iter().cloned().fold(0.0, f64::max);
    let med = median(&ses[(1.0 / df) as usize..(500.0 / df) as usize]);
    peak / med
}

/// Mean kurtosis over windows of `w` samples: insensitive to slow power modulation, high
/// for impulses.
pub fn local_kurtosis(x: &[f64], w: usize) -> f64 {
    let k: Vec<f64> = x
        .chunks_exact(w)
        .map(rigsim::dsp::stats::kurtosis)
        .collect();
    k.iter().sum::<f64>() / k.len() as f64
}
