//! SIGKILL at seeded random moments during `simulate` and `sim --record`: `rigsim bag recover`
//! rebuilds every file into a finished bag that rosbags opens, and the signal lost is within
//! the stated bound (the recorders close a chunk every second of signal). `sim` opens DDS
//! sockets: the suite runs inside the private network namespace (scripts/test).

mod common;
use common::{python, rigsim, run_ok, temp_dir};
use rigsim::bag::read_recording;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Signal a recorder may lose on a crash: the chunk that was being filled (at most one
/// second of signal, 10 blocks) plus the block being written, and 0.1 s of slack for the
/// process start and the kill itself.
const LOSS_BOUND_S: f64 = 1.2;

/// A small deterministic generator for the kill times (seeded: the same trials every run).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Starts `args`, kills it with SIGKILL after `after_s`; returns the kill time (ns).
fn kill_after(args: &[&str], out: &Path, after_s: f64) -> u64 {
    let mut child = rigsim()
        .args(args)
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_secs_f64(after_s));
    let t = now_ns();
    child.kill().unwrap_or_else(|e| panic!("SIGKILL: {e}"));
    let _ = child.wait();
    t
}

/// Recovers `bag` and checks the result: finished, accel contiguous from sample 0, one tacho
/// block per accel block. Returns the recovered bag and the stamp (ns) where its signal ends.
fn recover_and_check(bag: &Path) -> (PathBuf, Option<u64>) {
    let fixed = bag.with_extension("recovered.mcap");
    run_ok(rigsim().args(["bag", "recover"]).arg(bag).arg(&fixed));
    let rec = read_recording(&fixed).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        rec.truncated.is_none(),
        "{}: {:?}",
        fixed.display(),
        rec.truncated
    );
    for (k, a) in rec.accel.iter().enumerate() {
        assert_eq!(a.first_sample_index, k as u64 * 4800, "{}", fixed.display());
    }
    assert_eq!(rec.accel.len(), rec.tacho.len(), "{}", fixed.display());
    let end = rec
        .accel
        .last()
        .map(|a| a.header.stamp.to_nanos() as u64 + 100_000_000);
    (fixed, end)
}

/// rosbags and mcap's seeking reader (independent readers that go through the summary and
/// its indexes) open every file and agree on the message count.
fn rosbags_opens(bags: &[PathBuf]) {
    let script = "import sys\nfrom pathlib import Path\nfrom rosbags.highlevel import AnyReader\n\
                  from mcap.reader import make_reader\n\
                  for p in sys.argv[1:]:\n    with AnyReader([Path(p)]) as r:\n        \
                  n = sum(1 for _ in r.messages())\n    \
                  with open(p, 'rb') as f:\n        rd = make_reader(f)\n        \
                  s = rd.get_summary()\n        m = sum(1 for _ in rd.iter_messages())\n    \
                  assert s is not None and m == n, (p, n, m)\n    print(p, n, m)\n";
    let out = run_ok(Command::new(python()).arg("-c").arg(script).args(bags));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), bags.len(), "{text}");
}

#[test]
fn sigkill_during_simulate_leaves_a_recoverable_bag() {
    let d = temp_dir("kill-sim");
    let mut rng = Lcg(20261214);
    let mut fixed = Vec::new();
    for trial in 0..12 {
        let bag = d.path().join(format!("simulate-{trial}.mcap"));
        kill_after(
            &["simulate", "--seconds", "600", "--force", "--out"],
            &bag,
            rng.uniform(0.3, 2.0),
        );
        fixed.push(recover_and_check(&bag).0);
    }
    rosbags_opens(&fixed);
}

#[test]
fn sigkill_during_sim_record_loses_at_most_the_bound() {
    common::require_private_network();
    let d = temp_dir("kill-live");
    let mut rng = Lcg(7);
    let mut fixed = Vec::new();
    let mut worst: f64 = 0.0;
    for trial in 0..10 {
        let bag = d.path().join(format!("live-{trial}.mcap"));
        // real-time paced: the stamps are wall-clock time, so the loss is measurable
        let killed = kill_after(&["sim", "--record"], &bag, rng.uniform(1.2, 3.5));
        let (f, end) = recover_and_check(&bag);
        let end = end.unwrap_or_else(|| panic!("trial {trial}: nothing recovered"));
        let lost = (killed as f64 - end as f64) * 1e-9;
        assert!(
            (-0.05..=LOSS_BOUND_S).contains(&lost),
            "trial {trial}: {lost:.3} s lost (bound {LOSS_BOUND_S} s)"
        );
        worst = worst.max(lost);
        fixed.push(f);
    }
    eprintln!("worst loss over 10 SIGKILL trials of sim --record: {worst:.3} s");
    rosbags_opens(&fixed);
}

/// A `--folder` recording killed mid-run has split files and no `metadata.yaml`: `bag
/// recover` rebuilds every file and the folder's metadata, which rigsim and rosbags read,
/// with the signal contiguous from sample 0 across the files.
#[test]
fn sigkill_during_a_split_folder_recording_is_recovered_with_its_metadata() {
    let d = temp_dir("kill-folder");
    let dir = d.path().join("run");
    let mut child = rigsim()
        .args([
            "simulate",
            "--seconds",
            "600",
            "--split-seconds",
            "1",
            "--out",
        ])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    // killed once the third file has begun
    let t = std::time::Instant::now();
    while !dir.join("run_2.mcap").exists() {
        assert!(t.elapsed() < Duration::from_secs(30), "no third split file");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    child.kill().unwrap_or_else(|e| panic!("SIGKILL: {e}"));
    let _ = child.wait();
    assert!(!dir.join("metadata.yaml").exists(), "the writer was killed");
    let before: Vec<(PathBuf, Vec<u8>)> = {
        let mut v: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{e}"))
            .filter_map(|e| e.ok())
            .map(|e| (e.path(), std::fs::read(e.path()).unwrap_or_default()))
            .collect();
        v.sort();
        v
    };
    let fixed = d.path().join("fixed");
    let out = run_ok(rigsim().args(["bag", "recover"]).arg(&dir).arg(&fixed));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.contains("recovered ") && err.contains("no metadata.yaml"),
        "{err}"
    );
    // the input is untouched
    for (p, b) in &before {
        assert_eq!(&std::fs::read(p).unwrap_or_default(), b, "{}", p.display());
    }
    let meta = std::fs::read_to_string(fixed.join("metadata.yaml")).expect("a metadata.yaml");
    assert!(
        meta.contains("fixed_0.mcap") && meta.contains("fixed_2.mcap"),
        "{meta}"
    );
    let rec = read_recording(&fixed).unwrap_or_else(|e| panic!("{e}"));
    assert!(rec.truncated.is_none(), "{:?}", rec.truncated);
    assert!(rec.accel.len() >= 20, "{} blocks", rec.accel.len());
    for (k, a) in rec.accel.iter().enumerate() {
        assert_eq!(a.first_sample_index, k as u64 * 4800);
    }
    assert_eq!(rec.accel.len(), rec.tacho.len());
    // rosbags reads the rebuilt folder through its metadata, with every message
    let script = "import sys\nfrom pathlib import Path\nfrom rosbags.highlevel import AnyReader\n\
                  with AnyReader([Path(sys.argv[1])]) as r:\n    \
                  print(sum(1 for _ in r.messages()))\n";
    let out = run_ok(Command::new(python()).arg("-c").arg(script).arg(&fixed));
    let n: u64 = String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .unwrap_or_else(|e| panic!("{e}"));
    let counted = meta
        .lines()
        .find_map(|l| l.trim().strip_prefix("message_count: "))
        .and_then(|v| v.parse::<u64>().ok());
    assert_eq!(Some(n), counted, "{meta}");
    // again: refused without --force, and never into the input
    let again = rigsim()
        .args(["bag", "recover"])
        .arg(&dir)
        .arg(&fixed)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!again.status.success());
    let into = rigsim()
        .args(["bag", "recover", "--force"])
        .arg(&dir)
        .arg(dir.join("inner"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!into.status.success());
    assert!(!dir.join("inner").exists());
}
