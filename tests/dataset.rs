//! `rigsim dataset`: the same bytes whatever the jobs and the shards, resumable after a
//! kill, damaged items redone, labels equal to the bags' `RigState`, `.npy` equal to MCAP.

mod common;

use common::{python, rigsim, run_ok, temp_dir};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// Eight items, one second each, one of every fault kind with two seeds.
const SPEC: &str = r#"
seconds = 1.0
seed = 7
[base]
"daq.snr_db" = 12.0
[grid]
"fault.kind" = ["none", "inner-localized", "outer-localized", "inner-extended"]
"seed" = [1, 2]
"#;

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    p
}

fn dataset_command(spec: &Path, out: &Path, args: &[&str]) -> Command {
    let mut c = rigsim();
    c.arg("dataset").arg(spec).arg("--out").arg(out).args(args);
    c
}

/// `rigsim dataset`, which must succeed.
fn dataset(spec: &Path, out: &Path, args: &[&str]) -> Output {
    run_ok(&mut dataset_command(spec, out, args))
}

/// `rigsim dataset`, whatever its outcome.
fn dataset_output(spec: &Path, out: &Path, args: &[&str]) -> Output {
    dataset_command(spec, out, args).output().expect("runs")
}

/// Every file of a folder (recursively) by its relative path.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let entries = std::fs::read_dir(d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).map(|r| r.display().to_string());
                let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                out.insert(rel.unwrap_or_default(), bytes);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A folder's files less the shards' own (their manifests, the shard record): what a merged
/// folder shares with a whole run.
fn without_shard_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = contents(dir);
    m.retain(|k, _| (!k.starts_with("manifest.") || k == "manifest.csv") && k != "shards.json");
    m
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn manifest(dir: &Path, name: &str) -> Vec<BTreeMap<String, String>> {
    let p = dir.join(name);
    let mut rd = csv::Reader::from_path(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let header: Vec<String> = rd
        .headers()
        .unwrap_or_else(|e| panic!("{e}"))
        .iter()
        .map(str::to_string)
        .collect();
    rd.records()
        .map(|r| {
            let r = r.unwrap_or_else(|e| panic!("{e}"));
            header
                .iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect()
        })
        .collect()
}

#[test]
fn jobs_and_shards_give_the_same_bytes() {
    let tmp = temp_dir("dataset-same");
    let spec = write_spec(tmp.path(), "spec.toml", SPEC);
    let one = tmp.path().join("one");
    let two = tmp.path().join("two");
    dataset(&spec, &one, &["--jobs", "1"]);
    dataset(&spec, &two, &["--jobs", "2"]);
    let a = contents(&one);
    assert_eq!(
        a.len(),
        8 + 2,
        "8 bags, dataset.json, manifest.csv: {:?}",
        a.keys()
    );
    assert_eq!(a, contents(&two), "--jobs 1 and --jobs 2 differ");
    let rows = manifest(&one, "manifest.csv");
    assert_eq!(rows.len(), 8);
    assert_eq!(rows[7]["axis.fault.kind"], "inner-extended");
    assert_eq!(rows[7]["axis.seed"], "2");

    // three shards, one of them chosen by a Kubernetes index, one by a Slurm array task
    // counted from 1 (--array=1-3: task 2 runs shard 2), merged: the same folder as the
    // whole run
    let sharded = tmp.path().join("sharded");
    dataset(&spec, &sharded, &["--shard", "0/3", "--jobs", "2"]);
    run_ok(
        rigsim()
            .args(["dataset"])
            .arg(&spec)
            .arg("--out")
            .arg(&sharded)
            .args(["--shard-count", "3"])
            .env("JOB_COMPLETION_INDEX", "1"),
    );
    run_ok(
        rigsim()
            .args(["dataset"])
            .arg(&spec)
            .arg("--out")
            .arg(&sharded)
            .env("SLURM_ARRAY_TASK_ID", "2")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "3")
            .env("SLURM_ARRAY_TASK_COUNT", "3"),
    );
    let parts: Vec<String> = contents(&sharded)
        .into_keys()
        .filter(|k| k.starts_with("manifest."))
        .collect();
    assert_eq!(
        parts,
        [
            "manifest.0-of-3.csv",
            "manifest.1-of-3.csv",
            "manifest.2-of-3.csv"
        ]
    );
    let part1 = manifest(&sharded, "manifest.1-of-3.csv");
    let ids: Vec<&str> = part1.iter().map(|r| r["id"].as_str()).collect();
    assert_eq!(ids, [&rows[1]["id"], &rows[4]["id"], &rows[7]["id"]]);
    run_ok(rigsim().args(["dataset", "merge"]).arg(&sharded));
    assert_eq!(
        contents(&sharded)["shards.json"],
        b"{\n  \"count\": 3\n}\n",
        "the shard count is recorded"
    );
    assert_eq!(
        a,
        without_shard_files(&sharded),
        "merged shards differ from the whole run"
    );

    // the scheduler's variables select what --shard selects
    let plan = |envs: &[(&str, &str)], args: &[&str]| -> String {
        let mut c = rigsim();
        c.arg("dataset").arg(&spec).arg("--plan").args(args);
        for (k, v) in envs {
            c.env(k, v);
        }
        text(&run_ok(&mut c).stdout)
    };
    for i in 0..3 {
        let by_flag = plan(&[], &["--shard", &format!("{i}/3")]);
        let k8s = plan(
            &[("JOB_COMPLETION_INDEX", &i.to_string())],
            &["--shard-count", "3"],
        );
        let slurm = plan(
            &[
                ("SLURM_ARRAY_TASK_ID", &i.to_string()),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            &[],
        );
        assert_eq!(by_flag, k8s);
        assert_eq!(by_flag, slurm);
        assert!(by_flag.contains("in shard"), "{by_flag}");
    }
}

#[test]
fn merge_names_missing_and_damaged_items() {
    let tmp = temp_dir("dataset-merge");
    let spec = write_spec(tmp.path(), "spec.toml", SPEC);
    let dir = tmp.path().join("ds");
    dataset(&spec, &dir, &["--shard", "0/2"]);
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("4 planned items are missing") && err.contains("shard 1/2"),
        "{err}"
    );
    dataset(&spec, &dir, &["--shard", "1/2"]);
    // a shard of another count holding the same items is a duplicate, named
    let dup = std::fs::read(dir.join("manifest.0-of-2.csv")).expect("part");
    std::fs::write(dir.join("manifest.0-of-3.csv"), dup).expect("write");
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(err.contains("4 items are in more than one part"), "{err}");
    std::fs::remove_file(dir.join("manifest.0-of-3.csv")).expect("rm");
    // a bag changed after its shard finished is named
    let rows = manifest(&dir, "manifest.1-of-2.csv");
    let victim = dir.join(&rows[0]["file"]);
    let mut b = std::fs::read(&victim).expect("bag");
    let mid = b.len() / 2;
    b[mid] ^= 0x55;
    std::fs::write(&victim, b).expect("write");
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(
        err.contains("1 files are missing or differ") && err.contains(&rows[0]["file"]),
        "{err}"
    );
    // the shard's rerun redoes it, and merge succeeds
    let out = dataset(&spec, &dir, &["--shard", "1/2"]);
    let err = text(&out.stderr);
    assert!(
        err.contains("3 already complete, 1 written (1 redone)"),
        "{err}"
    );
    run_ok(rigsim().args(["dataset", "merge"]).arg(&dir));
    assert_eq!(manifest(&dir, "manifest.csv").len(), 8);
}

/// `rigsim dataset SPEC --out DIR --jobs 1` in the background, returned once its journal
/// holds `rows` complete items.
fn start_and_wait_for_rows(
    spec: &Path,
    dir: &Path,
    stderr: std::process::Stdio,
    rows: usize,
) -> std::process::Child {
    let child = rigsim()
        .arg("dataset")
        .arg(spec)
        .arg("--out")
        .arg(dir)
        .args(["--jobs", "1"])
        .stderr(stderr)
        .spawn()
        .expect("starts");
    let t0 = Instant::now();
    while journal_rows(dir) < rows && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn journal_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("journal.0-of-1.csv"))
        .map(|t| {
            t.lines()
                .skip(1)
                .filter(|l| l.ends_with(|c: char| c.is_ascii_hexdigit()))
                .count()
        })
        .unwrap_or(0)
}

fn modified(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_killed_run_resumes_to_the_same_bytes_and_a_damaged_item_is_redone() {
    let tmp = temp_dir("dataset-kill");
    // longer items, so the kill lands in the middle of the run
    let spec_text = SPEC.replace("seconds = 1.0", "seconds = 3.0");
    let spec = write_spec(tmp.path(), "spec.toml", &spec_text);
    let reference = tmp.path().join("reference");
    dataset(&spec, &reference, &["--jobs", "2"]);

    let dir = tmp.path().join("killed");
    let mut child = start_and_wait_for_rows(&spec, &dir, std::process::Stdio::null(), 3);
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let complete = journal_rows(&dir);
    assert!((3..8).contains(&complete), "killed after {complete} items");
    let rows = std::fs::read_to_string(dir.join("journal.0-of-1.csv")).expect("journal");
    let done_files: Vec<(PathBuf, std::time::SystemTime)> = rows
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(1))
        .map(|f| (dir.join(f), modified(&dir.join(f))))
        .collect();
    assert_eq!(done_files.len(), complete);

    let out = dataset(&spec, &dir, &["--jobs", "2"]);
    let err = text(&out.stderr);
    assert!(
        err.contains(&format!(
            "{complete} already complete, {} written",
            8 - complete
        )),
        "{err}"
    );
    for (p, t) in &done_files {
        assert_eq!(modified(p), *t, "{} was redone", p.display());
    }
    assert_eq!(
        contents(&reference),
        contents(&dir),
        "the resumed run differs"
    );

    // a damaged bag is found by its hash and redone; the others are not touched
    let rows = manifest(&dir, "manifest.csv");
    let victim = dir.join(&rows[2]["file"]);
    let mut b = std::fs::read(&victim).expect("bag");
    let at = b.len() / 3;
    b[at] ^= 0x01;
    std::fs::write(&victim, b).expect("write");
    let out = dataset(&spec, &dir, &[]);
    let err = text(&out.stderr);
    assert!(
        err.contains("7 already complete, 1 written (1 redone)"),
        "{err}"
    );
    assert_eq!(contents(&reference), contents(&dir));
}

#[test]
fn ctrl_c_stops_cleanly_and_another_spec_is_refused() {
    let tmp = temp_dir("dataset-int");
    let spec_text = SPEC.replace("seconds = 1.0", "seconds = 3.0");
    let spec = write_spec(tmp.path(), "spec.toml", &spec_text);
    let dir = tmp.path().join("ds");
    let child = start_and_wait_for_rows(&spec, &dir, std::process::Stdio::piped(), 1);
    let pid = child.id().to_string();
    run_ok(Command::new("kill").args(["-INT", &pid]));
    let out = child.wait_with_output().expect("ends");
    let err = text(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("interrupted:") && err.contains("run the same command again"),
        "{err}"
    );
    let left: Vec<String> = contents(&dir)
        .into_keys()
        .filter(|k| k.contains(".partial"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(!dir.join("manifest.csv").exists());

    // another spec in the same folder is refused, and --force makes it anew
    let other = write_spec(tmp.path(), "other.toml", &SPEC.replace("[1, 2]", "[3]"));
    let out = dataset_output(&other, &dir, &[]);
    let err = text(&out.stderr);
    assert!(
        !out.status.success() && err.contains("holds another dataset"),
        "{err}"
    );
    dataset(&other, &dir, &["--force"]);
    let files = contents(&dir);
    assert_eq!(files.len(), 4 + 2, "{:?}", files.keys());
    // a folder that is no dataset is refused too
    let foreign = tmp.path().join("foreign");
    std::fs::create_dir_all(&foreign).expect("mkdir");
    std::fs::write(foreign.join("notes.txt"), "mine").expect("write");
    let out = dataset_output(&other, &foreign, &[]);
    assert!(text(&out.stderr).contains("holds no dataset.json"));
}

#[test]
fn labels_equal_the_rig_state_and_npy_equals_mcap() {
    let tmp = temp_dir("dataset-labels");
    // a second sensor and a late onset, so both show in the labels and the arrays
    let spec_text = format!(
        "{SPEC}\"fault.onset_s\" = [0.25]\n\
         [[base.sensor]]\nname = \"housing0\"\nlocation = \"bearing0\"\nframe_id = \"b0\"\n"
    );
    let spec = write_spec(tmp.path(), "spec.toml", &spec_text);
    let mcap = tmp.path().join("mcap");
    let npy = tmp.path().join("npy");
    dataset(&spec, &mcap, &[]);
    dataset(&spec, &npy, &["--format", "npy"]);
    let rows = manifest(&mcap, "manifest.csv");
    assert_eq!(rows.len(), 8);
    for r in &rows {
        let rec = rigsim::bag::read::read_recording(&mcap.join(&r["file"]))
            .unwrap_or_else(|e| panic!("{e}"));
        let s = rec.state.expect("a state message");
        let num = |k: &str| -> f64 { r[k].parse().unwrap_or_else(|_| panic!("{k}: {}", r[k])) };
        assert_eq!(r["fault_kind"], s.fault_kind);
        assert_eq!(num("fault_bearing"), s.fault_bearing as f64);
        // the manifest prints the shortest text that reads back to the same f64: exact
        assert_eq!(num("fault_size_m"), s.fault_size_m);
        assert_eq!(num("fault_depth_m"), s.fault_depth_m);
        assert_eq!(num("fault_roughness_rms_m"), s.fault_roughness_rms_m);
        assert_eq!(num("fault_onset_s"), s.fault_onset_s);
        assert_eq!(num("shaft_speed_hz"), s.shaft_speed_hz);
        assert_eq!(num("load_torque_nm"), s.load_torque_nm);
        assert_eq!(num("seed"), s.seed as f64);
        assert_eq!(
            r["config_sha256"],
            rigsim::dataset::spec::sha256_hex(s.config_toml.as_bytes())
        );
        let fs = rec.accel[0].sample_rate_hz;
        assert_eq!(num("sample_rate_hz"), fs);
        let n: usize = rec.accel.iter().map(|b| b.samples.len()).sum();
        assert_eq!(num("sample_count"), n as f64);
        assert_eq!(r["sensors"], "bearing1 housing0");
        if s.fault_kind == "none" {
            assert_eq!(r["fault_component"], "none");
            assert_eq!(r["fault_onset_sample_index"], "");
        } else {
            assert_eq!(r["fault_component"], format!("bearing{}", s.fault_bearing));
            assert_eq!(
                num("fault_onset_sample_index"),
                (s.fault_onset_s * fs).ceil()
            );
        }
    }
    let npy_rows = manifest(&npy, "manifest.csv");
    for (a, b) in rows.iter().zip(&npy_rows) {
        assert_eq!(a["id"], b["id"]);
        assert_eq!(b["file"], format!("{}/meta.json", a["id"]));
    }
    let out = run_ok(
        Command::new(python())
            .arg(common::root().join("tests/py/check_npy.py"))
            .arg(&npy)
            .arg(&mcap),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["problems"], serde_json::json!([]), "{v}");
    assert_eq!(v["items"], 8);
    // two sensors and the tacho per item
    assert_eq!(v["arrays"], 24);
}

#[test]
fn invalid_items_are_named_before_anything_runs() {
    let tmp = temp_dir("dataset-bad");
    let spec = write_spec(
        tmp.path(),
        "spec.toml",
        "[grid]\n\"fault.kind\" = [\"none\", \"outer\"]\n\"fault.bearing\" = [1, 9]\n",
    );
    let dir = tmp.path().join("ds");
    let out = dataset_output(&spec, &dir, &[]);
    let err = text(&out.stderr);
    assert!(!out.status.success());
    // axes in key order: fault.bearing, then fault.kind (the last varies fastest)
    assert!(
        err.contains("items 1 (fault.bearing=1, fault.kind=\"outer\"), 3 (fault.bearing=9"),
        "{err}"
    );
    assert!(
        err.contains("item 2 (fault.bearing=9, fault.kind=\"none\")"),
        "{err}"
    );
    assert!(!dir.exists(), "nothing may be written");

    // bad flags and scheduler variables: a clear error, nothing written
    let good = write_spec(tmp.path(), "good.toml", SPEC);
    type Case<'a> = (&'a [&'a str], &'a [(&'a str, &'a str)], &'a str);
    let cases: [Case; 7] = [
        (&["--shard", "3/3"], &[], "0 <= I < N"),
        (&["--shard", "x"], &[], "expected I/N"),
        (&[], &[("JOB_COMPLETION_INDEX", "1")], "--shard-count"),
        (
            &["--shard-count", "4"],
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
                ("SLURM_ARRAY_TASK_COUNT", "8"),
            ],
            "would run one shard",
        ),
        (
            &[],
            &[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_MIN", "2"),
                ("SLURM_ARRAY_TASK_MAX", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "1"),
            ],
            "array of one task",
        ),
        (
            &["--shard-count", "2"],
            &[("JOB_COMPLETION_INDEX", "2")],
            "does not exist",
        ),
        (&["--jobs", "0"], &[], "--jobs"),
    ];
    for (args, envs, want) in cases {
        let mut c = rigsim();
        c.arg("dataset")
            .arg(&good)
            .arg("--out")
            .arg(&dir)
            .args(args);
        for (k, v) in envs {
            c.env(k, v);
        }
        let out = c.output().expect("runs");
        let err = text(&out.stderr);
        assert!(
            !out.status.success() && err.contains(want),
            "{args:?} {envs:?}: {err}"
        );
        assert!(!dir.exists(), "{args:?}: nothing may be written");
    }
    let out = rigsim()
        .arg("dataset")
        .arg(tmp.path().join("missing.toml"))
        .arg("--plan")
        .output()
        .expect("runs");
    assert!(text(&out.stderr).contains("cannot read the dataset spec"));
}

#[test]
fn an_item_that_fails_while_running_is_named_by_its_values_and_the_rest_are_kept() {
    // a valid config whose statics fail: a 100 um clearance under 5 N m (the statics'
    // documented range ends at 10 um there)
    let tmp = temp_dir("dataset-fails");
    let spec = write_spec(
        tmp.path(),
        "spec.toml",
        "seconds = 0.2\n[grid]\n\"bearing.clearance_m\" = [0.0, 100e-6]\n\"rig.load_torque_nm\" = [5.0]\n",
    );
    let dir = tmp.path().join("ds");
    let out = dataset_output(&spec, &dir, &["--jobs", "1"]);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("1 items failed")
            && err.contains(
                "(bearing.clearance_m=0.0001, rig.load_torque_nm=5.0): no static equilibrium"
            ),
        "{err}"
    );
    // the good item is on disk and in the journal
    assert_eq!(journal_rows(&dir), 1, "{err}");
}

/// The scheduler variables of Slurm array task `id` of an array of `lo..=hi` holding
/// `count` tasks, as Slurm sets them.
fn slurm_task(id: u32, lo: u32, hi: u32, count: u32) -> Vec<(&'static str, String)> {
    vec![
        ("SLURM_ARRAY_JOB_ID", "77".to_string()),
        ("SLURM_ARRAY_TASK_ID", id.to_string()),
        ("SLURM_ARRAY_TASK_MIN", lo.to_string()),
        ("SLURM_ARRAY_TASK_MAX", hi.to_string()),
        ("SLURM_ARRAY_TASK_COUNT", count.to_string()),
        ("SLURM_ARRAY_TASK_STEP", "1".to_string()),
    ]
}

fn dataset_with_env(spec: &Path, out: &Path, envs: &[(&str, String)], args: &[&str]) -> Output {
    let mut c = dataset_command(spec, out, args);
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("runs")
}

#[test]
fn a_resubmitted_slurm_task_runs_the_shard_it_ran_first() {
    let tmp = temp_dir("dataset-resubmit");
    let spec = write_spec(tmp.path(), "spec.toml", SPEC);
    let reference = tmp.path().join("reference");
    dataset(&spec, &reference, &["--jobs", "1"]);
    // `sbatch --array=1-4`; task 2 never finishes (cancelled before it started)
    let dir = tmp.path().join("ds");
    for id in [1, 3, 4] {
        let out = dataset_with_env(&spec, &dir, &slurm_task(id, 1, 4, 4), &["--jobs", "1"]);
        let err = text(&out.stderr);
        assert!(out.status.success(), "task {id}: {err}");
        let shard = format!("shard {}/4 by SLURM_ARRAY_TASK_ID={id}", id % 4);
        assert!(err.contains(&shard), "task {id}: {err}");
    }
    assert_eq!(
        text(&std::fs::read(dir.join("shards.json")).expect("record")),
        "{\n  \"count\": 4,\n  \"slurm_first_task_id\": 1\n}\n"
    );
    // the merge names the task to resubmit by its ID
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("2 planned items are missing")
            && err.contains("shard 2/4")
            && err.contains("sbatch --array=2`"),
        "{err}"
    );
    // `sbatch --array=2`: Slurm says COUNT=1, MIN=MAX=2; the task runs shard 2 of 4
    let out = dataset_with_env(&spec, &dir, &slurm_task(2, 2, 2, 1), &["--jobs", "1"]);
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("shard 2/4 by SLURM_ARRAY_TASK_ID=2, 4 shards from shards.json")
            && err.contains("2 items: 0 already complete, 2 written"),
        "{err}"
    );
    assert!(
        !dir.join("manifest.csv").exists(),
        "a shard writes no whole manifest"
    );
    // run again, the task finds its shard complete and exits 0 without simulating
    let out = dataset_with_env(&spec, &dir, &slurm_task(2, 2, 2, 1), &["--jobs", "1"]);
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("2 already complete, 0 written"), "{err}");
    run_ok(rigsim().args(["dataset", "merge"]).arg(&dir));
    assert_eq!(contents(&reference), without_shard_files(&dir));

    // another count for the same folder is refused, and writes nothing (an array of 2
    // without --shard-count is taken for a resubmission of tasks 0 and 1 of the 4)
    let before = contents(&dir);
    let out = dataset_with_env(
        &spec,
        &dir,
        &slurm_task(0, 0, 1, 2),
        &["--shard-count", "2"],
    );
    let err = text(&out.stderr);
    assert!(
        !out.status.success() && err.contains("made in 4 shards"),
        "{err}"
    );
    let out = dataset_output(&spec, &dir, &["--shard", "1/3"]);
    assert!(text(&out.stderr).contains("made in 4 shards"));
    assert_eq!(before, contents(&dir), "a refused run changed the folder");
    // a folder of another dataset keeps no say: --force makes the new one with its count
    let other = write_spec(tmp.path(), "other.toml", &SPEC.replace("[1, 2]", "[3]"));
    dataset(&other, &dir, &["--force", "--shard", "0/2"]);
    assert_eq!(
        text(&std::fs::read(dir.join("shards.json")).expect("record")),
        "{\n  \"count\": 2\n}\n"
    );
}

#[test]
fn two_processes_of_one_shard_at_once_make_each_item_once() {
    let tmp = temp_dir("dataset-twice");
    let spec_text = SPEC.replace("seconds = 1.0", "seconds = 2.0");
    let spec = write_spec(tmp.path(), "spec.toml", &spec_text);
    let reference = tmp.path().join("reference");
    dataset(&spec, &reference, &["--jobs", "2"]);
    let dir = tmp.path().join("ds");
    // shard 1 of 2, twice at once (a task resubmitted while its first run still runs)
    let start = || {
        let mut c = dataset_command(&spec, &dir, &["--jobs", "1"]);
        for (k, v) in slurm_task(1, 0, 1, 2) {
            c.env(k, v);
        }
        c.stderr(std::process::Stdio::piped())
            .spawn()
            .expect("starts")
    };
    let (a, b) = (start(), start());
    let outs = [
        a.wait_with_output().expect("ends"),
        b.wait_with_output().expect("ends"),
    ];
    let mut written = 0;
    for o in &outs {
        let err = text(&o.stderr);
        assert!(o.status.success(), "{err}");
        let n: usize = err
            .split(" already complete, ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no summary: {err}"));
        written += n;
    }
    assert_eq!(
        written, 4,
        "the shard's 4 items are made once between the two"
    );
    let leftovers: Vec<String> = contents(&dir)
        .into_keys()
        .filter(|k| k.contains(".partial") || k.ends_with(".lock") || k.starts_with("journal."))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let out = dataset_with_env(&spec, &dir, &slurm_task(0, 0, 1, 2), &["--jobs", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    run_ok(rigsim().args(["dataset", "merge"]).arg(&dir));
    assert_eq!(contents(&reference), without_shard_files(&dir));
}

/// The fenced blocks of docs/cluster.md, as (language, text).
fn cluster_doc_blocks() -> Vec<(String, String)> {
    let p = common::root().join("docs/cluster.md");
    let doc = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut blocks = Vec::new();
    let mut open: Option<(String, String)> = None;
    for line in doc.lines() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(lang)) => open = Some((lang.trim().to_string(), String::new())),
            (Some(_), Some(_)) => blocks.extend(open.take()),
            (Some((_, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    blocks
}

/// The Slurm batch script of docs/cluster.md, as written.
fn slurm_batch_script() -> String {
    cluster_doc_blocks()
        .into_iter()
        .map(|(_, b)| b)
        .find(|b| b.starts_with("#!/bin/sh\n") && b.contains("#SBATCH --array="))
        .expect("docs/cluster.md has a batch script")
}

#[test]
fn the_kubernetes_job_of_the_docs_makes_the_dataset() {
    use yaml_rust2::{Yaml, YamlLoader};
    let yaml = cluster_doc_blocks()
        .into_iter()
        .find(|(lang, _)| lang == "yaml")
        .expect("docs/cluster.md has a manifest")
        .1;
    let docs = YamlLoader::load_from_str(&yaml).expect("the manifest is YAML");
    let job = &docs[0];
    assert_eq!(job["kind"].as_str(), Some("Job"));
    let spec = &job["spec"];
    assert_eq!(spec["completionMode"].as_str(), Some("Indexed"));
    let completions = spec["completions"].as_i64().expect("completions") as usize;
    let pod = &spec["template"]["spec"];
    let container = &pod["containers"][0];
    let command: Vec<String> = container["command"]
        .as_vec()
        .expect("a command")
        .iter()
        .map(|v| v.as_str().expect("strings").to_string())
        .collect();
    let at = |flag: &str| -> usize {
        command
            .iter()
            .position(|a| a == flag)
            .unwrap_or_else(|| panic!("{flag} in {command:?}"))
    };
    assert_eq!(command[0], "rigsim");
    assert_eq!(
        command[at("--shard-count") + 1],
        completions.to_string(),
        "--shard-count must be the job's completions"
    );
    // each mount path becomes a folder here, the spec in the ConfigMap's
    let tmp = temp_dir("dataset-k8s");
    let mounts: Vec<(String, PathBuf)> = container["volumeMounts"]
        .as_vec()
        .expect("mounts")
        .iter()
        .map(|m| {
            let name = m["name"].as_str().expect("name");
            let path = m["mountPath"].as_str().expect("mountPath").to_string();
            (path, tmp.path().join(name))
        })
        .collect();
    let local = |a: &str| -> String {
        for (mount, dir) in &mounts {
            if let Some(rest) = a.strip_prefix(mount.as_str()) {
                return format!("{}{rest}", dir.display());
            }
        }
        a.to_string()
    };
    let args: Vec<String> = command[1..].iter().map(|a| local(a)).collect();
    let spec_path = PathBuf::from(&args[1]);
    std::fs::create_dir_all(spec_path.parent().expect("a folder")).expect("mkdir");
    std::fs::write(&spec_path, SPEC).expect("spec");
    let out_dir = PathBuf::from(&args[at("--out")]);
    std::fs::create_dir_all(out_dir.parent().expect("a folder")).expect("mkdir");
    assert!(matches!(pod["restartPolicy"], Yaml::String(ref s) if s == "Never"));
    // every index, the last one twice (a retried pod), as the Job runs them
    for index in (0..completions).chain([completions - 1]) {
        let out = rigsim()
            .args(&args)
            .env("JOB_COMPLETION_INDEX", index.to_string())
            .output()
            .expect("runs");
        assert!(out.status.success(), "index {index}: {}", text(&out.stderr));
    }
    // an index past the completions is refused
    let out = rigsim()
        .args(&args)
        .env("JOB_COMPLETION_INDEX", completions.to_string())
        .output()
        .expect("runs");
    assert!(!out.status.success() && text(&out.stderr).contains("does not exist"));
    run_ok(rigsim().args(["dataset", "merge"]).arg(&out_dir));
    let reference = tmp.path().join("reference");
    dataset(&spec_path, &reference, &["--jobs", "1"]);
    assert_eq!(contents(&reference), without_shard_files(&out_dir));
}

/// The real-Slurm tier: `scripts/slurm-local` starts a single-node Slurm (installing
/// Debian's slurm-wlm if it can) and runs this test again inside it, where the docs' batch
/// script is submitted. Skipped, saying so, where Slurm is missing and cannot be
/// installed.
#[test]
fn the_docs_batch_script_on_a_real_slurm_survives_a_cancelled_task() {
    const NAME: &str = "the_docs_batch_script_on_a_real_slurm_survives_a_cancelled_task";
    if std::env::var_os("RIGSIM_SLURM_INNER").is_some() {
        return real_slurm_inner();
    }
    let exe = std::env::current_exe().expect("the test binary");
    let t0 = Instant::now();
    let out = Command::new(common::root().join("scripts/slurm-local"))
        .arg(exe)
        .args(["--exact", NAME, "--nocapture", "--test-threads=1"])
        .env("RIGSIM_SLURM_INNER", "1")
        .output()
        .expect("scripts/slurm-local runs");
    let (so, err) = (text(&out.stdout), text(&out.stderr));
    if out.status.code() == Some(77) {
        eprintln!("SKIPPED {NAME}: no Slurm here: {}", err.trim());
        return;
    }
    assert!(out.status.success(), "on the local Slurm:\n{so}\n{err}");
    assert!(
        so.contains("1 passed"),
        "the inner test did not run:\n{so}\n{err}"
    );
    for line in err.lines().filter(|l| l.starts_with("timing:")) {
        eprintln!("{line}");
    }
    eprintln!(
        "timing: the real-Slurm test took {:.1} s, cluster start and stop included",
        t0.elapsed().as_secs_f64()
    );
}

/// A Slurm command, which must succeed; its stdout.
fn slurm(args: &[&str], envs: &[(&str, &std::ffi::OsStr)], cwd: &Path) -> String {
    let mut c = Command::new(args[0]);
    c.args(&args[1..]).current_dir(cwd);
    for (k, v) in envs {
        c.env(k, v);
    }
    text(&run_ok(&mut c).stdout)
}

/// Waits until no task of `job` is queued or running.
fn wait_for_job(job: &str) {
    let t0 = Instant::now();
    loop {
        let out = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%i"])
            .output()
            .expect("squeue");
        if out.status.success() && out.stdout.iter().all(|b| b.is_ascii_whitespace()) {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "job {job} still queued after 300 s: {}",
            text(&out.stdout)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The final state of every task of `job`, by array task ID (`None` for a plain job).
fn job_states(job: &str) -> BTreeMap<Option<u32>, String> {
    let out = text(&run_ok(Command::new("scontrol").args(["-o", "show", "job", job])).stdout);
    out.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let field = |k: &str| {
                l.split_whitespace()
                    .find_map(|w| w.strip_prefix(k))
                    .map(str::to_string)
            };
            let task = field("ArrayTaskId=").and_then(|t| t.parse().ok());
            (task, field("JobState=").unwrap_or_default())
        })
        .collect()
}

fn rows_in(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| {
            t.lines()
                .skip(1)
                .filter(|l| l.ends_with(|c: char| c.is_ascii_hexdigit()))
                .count()
        })
        .unwrap_or(0)
}

fn real_slurm_inner() {
    let tmp = temp_dir("dataset-slurm");
    // items long enough that a cancel lands inside one (about half a second each)
    let spec = write_spec(
        tmp.path(),
        "spec.toml",
        &SPEC.replace("seconds = 1.0", "seconds = 6.0"),
    );
    let script = tmp.path().join("rigsim-dataset.sh");
    let batch = slurm_batch_script();
    assert!(
        batch.contains("--array=1-4"),
        "the test expects 4 tasks from 1:\n{batch}"
    );
    std::fs::write(&script, &batch).expect("script");
    let bin_dir = Path::new(common::bin())
        .parent()
        .expect("the binary's folder");
    let path = std::env::join_paths(std::iter::once(bin_dir.to_path_buf()).chain(
        std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()),
    ))
    .expect("PATH");
    let reference = tmp.path().join("reference");
    dataset(&spec, &reference, &["--jobs", "1"]);
    let t = Instant::now();
    dataset(&spec, &tmp.path().join("jobs2"), &["--jobs", "2"]);
    let jobs2_s = t.elapsed().as_secs_f64();

    let sbatch = |extra: &[&str], out: &Path| -> String {
        let mut args = vec!["sbatch", "--parsable"];
        args.extend_from_slice(extra);
        let s = script.to_string_lossy().into_owned();
        args.push(&s);
        let envs = [
            ("SPEC", spec.as_os_str()),
            ("OUT", out.as_os_str()),
            ("PATH", path.as_os_str()),
        ];
        let id = slurm(&args, &envs, tmp.path());
        id.trim().split(';').next().unwrap_or_default().to_string()
    };
    // the documented merge: a job that runs once the given job has succeeded
    let merge_after = |job: &str, out: &Path| -> String {
        let dep = format!("--dependency=afterok:{job}");
        let args = [
            "sbatch",
            "--parsable",
            &dep,
            "--kill-on-invalid-dep=yes",
            "--job-name=rigsim-merge",
            "--output=%x_%j.out",
            "--wrap",
            "exec rigsim dataset merge \"$OUT\"",
        ];
        let envs = [("OUT", out.as_os_str()), ("PATH", path.as_os_str())];
        let id = slurm(&args, &envs, tmp.path());
        id.trim().split(';').next().unwrap_or_default().to_string()
    };
    let log = |job: &str, task: Option<u32>| -> String {
        let name = match task {
            Some(t) => format!("rigsim-dataset_{job}_{t}.out"),
            None => format!("rigsim-merge_{job}.out"),
        };
        std::fs::read_to_string(tmp.path().join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    };

    // 1. the script as written: four tasks of 2 CPUs, one at a time on the 2-CPU node
    let whole = tmp.path().join("whole");
    let t = Instant::now();
    let job = sbatch(&[], &whole);
    let merge = merge_after(&job, &whole);
    wait_for_job(&job);
    let array_s = t.elapsed().as_secs_f64();
    wait_for_job(&merge);
    let states = job_states(&job);
    assert_eq!(states.len(), 4, "{states:?}");
    assert!(states.values().all(|s| s == "COMPLETED"), "{states:?}");
    for id in 1..=4u32 {
        let l = log(&job, Some(id));
        let want = format!("shard {}/4 by SLURM_ARRAY_TASK_ID={id}", id % 4);
        assert!(
            l.contains(&want) && l.contains("2 written"),
            "task {id}: {l}"
        );
    }
    assert_eq!(
        job_states(&merge)[&None],
        "COMPLETED",
        "{}",
        log(&merge, None)
    );
    assert_eq!(
        contents(&reference),
        without_shard_files(&whole),
        "the array's dataset differs from a --jobs 1 run"
    );

    // 2. one task per CPU (two at once on the node); task 2 runs shard 2 and is cancelled
    // in the middle of its second item, once the first is journaled
    let dir = tmp.path().join("cancelled");
    let job = sbatch(&["--cpus-per-task=1"], &dir);
    let journal = dir.join("journal.2-of-4.csv");
    let t0 = Instant::now();
    while rows_in(&journal) < 1 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "task 2 journaled nothing in 120 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    slurm(&["scancel", &format!("{job}_2")], &[], tmp.path());
    wait_for_job(&job);
    let states = job_states(&job);
    assert_eq!(states[&Some(2)], "CANCELLED", "{states:?}");
    for id in [1, 3, 4] {
        assert_eq!(states[&Some(id)], "COMPLETED", "{states:?}");
    }
    assert!(
        !dir.join("manifest.2-of-4.csv").exists(),
        "task 2 finished its shard before the cancel landed: the items are too short"
    );
    let journaled = rows_in(&journal);
    assert_eq!(journaled, 1, "task 2's journal");
    let l = log(&job, Some(2));
    assert!(l.contains("interrupted: 1 of 2 items complete"), "{l}");
    let partial: Vec<String> = contents(&dir)
        .into_keys()
        .filter(|k| k.contains(".partial") || k.ends_with(".lock"))
        .collect();
    assert!(partial.is_empty(), "the cancelled task left {partial:?}");
    // the merge says what to resubmit
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("resubmit the same batch script as `sbatch --array=2`"),
        "{err}"
    );
    // resubmitted the documented way, then merged after it
    let t = Instant::now();
    let retry = sbatch(&["--cpus-per-task=1", "--array=2"], &dir);
    let merge = merge_after(&retry, &dir);
    wait_for_job(&retry);
    let retry_s = t.elapsed().as_secs_f64();
    wait_for_job(&merge);
    assert_eq!(job_states(&retry)[&Some(2)], "COMPLETED");
    let l = log(&retry, Some(2));
    assert!(
        l.contains("shard 2/4 by SLURM_ARRAY_TASK_ID=2, 4 shards from shards.json")
            && l.contains("2 items: 1 already complete, 1 written"),
        "{l}"
    );
    assert_eq!(
        job_states(&merge)[&None],
        "COMPLETED",
        "{}",
        log(&merge, None)
    );
    assert_eq!(
        contents(&reference),
        without_shard_files(&dir),
        "the resubmitted dataset differs from a --jobs 1 run"
    );
    eprintln!(
        "timing: 8 items of 6 s: the array of 4 (2 CPUs each, submit to last task) {array_s:.1} s, \
         --jobs 2 on the same machine {jobs2_s:.1} s; the resubmitted task {retry_s:.1} s"
    );
}

/// An onset at or past an item's end (1e308 s included) is labelled as no fault, a fault an
/// `[[event]]` switches on is labelled with the event's onset, and `merge` refuses a shard
/// manifest whose labels differ from the plan although every file is intact.
#[test]
fn labels_say_what_the_recording_holds_and_merge_checks_them() {
    let tmp = temp_dir("dataset-onsets");
    let spec = write_spec(
        tmp.path(),
        "spec.toml",
        "seconds = 0.5\nseed = 7\n[base]\n\"fault.kind\" = \"outer-localized\"\n\
         [grid]\n\"fault.onset_s\" = [0.1, 0.5, 2.0, 1e308]\n",
    );
    let dir = tmp.path().join("ds");
    dataset(&spec, &dir, &["--shard", "0/2"]);
    dataset(&spec, &dir, &["--shard", "1/2"]);
    run_ok(rigsim().args(["dataset", "merge"]).arg(&dir));
    let rows = manifest(&dir, "manifest.csv");
    let got: Vec<(&str, &str, &str)> = rows
        .iter()
        .map(|r| {
            (
                r["fault_kind"].as_str(),
                r["fault_component"].as_str(),
                r["fault_onset_sample_index"].as_str(),
            )
        })
        .collect();
    let fs: f64 = rows[0]["sample_rate_hz"].parse().expect("a rate");
    let first = format!("{}", (0.1 * fs).ceil());
    assert_eq!(
        got,
        [
            ("outer-localized", "bearing1", first.as_str()),
            ("none", "none", ""),
            ("none", "none", ""),
            ("none", "none", "")
        ]
    );
    // a shard manifest relabelled by hand: the files are intact, the labels are not the plan's
    let part = dir.join("manifest.1-of-2.csv");
    let t = std::fs::read_to_string(&part).expect("part");
    let t2 = t.replacen(",none,none,", ",inner-localized,bearing1,", 1);
    assert_ne!(t, t2, "a row to relabel");
    std::fs::write(&part, t2).expect("write");
    let out = rigsim()
        .args(["dataset", "merge"])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("1 rows' swept values or labels differ from the plan")
            && err.contains("manifest.1-of-2.csv"),
        "{err}"
    );

    // a fault an event switches on
    let spec = write_spec(
        tmp.path(),
        "event.toml",
        "seconds = 0.5\nseed = 7\n[base]\n\"fault.kind\" = \"none\"\n\
         [[base.event]]\nat_s = 0.2\nset = {\"fault.kind\" = \"inner-extended\"}\n\
         [grid]\nseed = [1]\n",
    );
    let dir = tmp.path().join("ev");
    dataset(&spec, &dir, &[]);
    let r = &manifest(&dir, "manifest.csv")[0];
    assert_eq!(r["fault_kind"], "inner-extended");
    assert_eq!(r["fault_component"], "bearing1");
    assert_eq!(r["fault_onset_s"], "0.2");
    assert_eq!(
        r["fault_onset_sample_index"],
        format!("{}", (0.2 * fs).ceil())
    );
}
