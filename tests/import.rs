//! `rigsim import`: a measured recording in, diagnosed as a simulated one is; bad input is
//! an error that names the problem, with nothing left at `--out`.

mod common;

use common::{rigsim, run_ok, temp_dir};
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// A one-bearing bench with a 9-ball bearing whose BPFO is 3.5848 shaft orders (CWRU's 6205).
const MACHINE: &str = r#"
name = "test bench"
speed_range_hz = [10.0, 40.0]
[[shaft]]
name = "motor"
speed_ratio = 1.0
[[bearing]]
name = "de"
shaft = "motor"
balls = 9
ball_diameter_m = 7.94e-3
pitch_diameter_m = 39.04e-3
[[sensor]]
name = "de"
bearing = "de"
channel_contains = ["acc"]
"#;

const FS: f64 = 12_000.0;
const SHAFT_HZ: f64 = 25.0;

/// 8 s of the outer spall at 12 kHz (see [`outer_spall_at`]).
fn outer_spall() -> (Vec<f64>, Vec<f64>) {
    outer_spall_at(FS)
}

/// 8 s of an outer-race spall at `fs`: impacts at BPFO ringing a 3 kHz resonance (damping
/// ratio 0.05), 1 % jitter of their spacing as a slipping ball's, in Gaussian-like noise;
/// and a tacho square wave at the shaft speed.
fn outer_spall_at(fs: f64) -> (Vec<f64>, Vec<f64>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = (8.0 * fs) as usize;
    let mut x: Vec<f64> = (0..n)
        .map(|_| (0..4).map(|_| rng.random_range(-0.05..0.05)).sum())
        .collect();
    let bpfo = 3.5848 * SHAFT_HZ;
    let (f0, zeta) = (3_000.0, 0.05);
    let mut t = 0.01;
    while t < n as f64 / fs {
        let k0 = (t * fs) as usize;
        let end = (k0 + (fs / 60.0) as usize).min(n);
        for (k, v) in x.iter_mut().enumerate().take(end).skip(k0) {
            let tau = k as f64 / fs - t;
            if tau >= 0.0 {
                *v += (-zeta * TAU * f0 * tau).exp() * (TAU * f0 * tau).sin();
            }
        }
        t += (1.0 + 0.01 * rng.random_range(-1.0..1.0)) / bpfo;
    }
    let tacho = (0..n)
        .map(|k| {
            if (k as f64 / fs * SHAFT_HZ).fract() < 0.5 {
                5.0
            } else {
                0.0
            }
        })
        .collect();
    (x, tacho)
}

fn write_csv(path: &Path, cols: &[(&str, &[f64])]) {
    let mut s = cols.iter().map(|c| c.0).collect::<Vec<_>>().join(",") + "\n";
    for k in 0..cols[0].1.len() {
        let row: Vec<String> = cols.iter().map(|c| format!("{}", c.1[k])).collect();
        s += &row.join(",");
        s.push('\n');
    }
    std::fs::write(path, s).unwrap_or_else(|e| panic!("{e}"));
}

struct Case {
    _dir: tempfile::TempDir,
    root: PathBuf,
    machine: PathBuf,
}

fn case(tag: &str) -> Case {
    let dir = temp_dir(tag);
    let root = dir.path().to_path_buf();
    let machine = root.join("machine.toml");
    std::fs::write(&machine, MACHINE).unwrap_or_else(|e| panic!("{e}"));
    Case {
        _dir: dir,
        root,
        machine,
    }
}

fn import_cmd(c: &Case, input: &Path, out: &Path) -> std::process::Command {
    let mut cmd = rigsim();
    cmd.arg("import")
        .arg(input)
        .arg("--out")
        .arg(out)
        .arg("--machine")
        .arg(&c.machine);
    cmd
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap_or_else(|e| panic!("{e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"))
}

/// The synthetic spall through a CSV, with the declared speed and with the tacho channel:
/// both are outer-localized, the speed's source says which path was taken, and the bag's
/// state records what was imported.
#[test]
fn a_csv_recording_is_imported_and_diagnosed_with_its_speed_from_either_source() {
    let c = case("csv");
    let (x, tacho) = outer_spall();
    let g: Vec<f64> = x.iter().map(|v| v / 9.806_65).collect();
    let csv = c.root.join("rec.csv");
    write_csv(&csv, &[("acc_de", &g), ("tacho", &tacho)]);
    for (tag, speed) in [
        ("declared", vec!["--speed-rpm", "1500"]),
        ("tacho", vec!["--tacho-channel", "tacho"]),
    ] {
        let bag = c.root.join(format!("{tag}.mcap"));
        run_ok(
            import_cmd(&c, &csv, &bag)
                .args([
                    "--channel",
                    "acc_de",
                    "--sample-rate-hz",
                    "12000",
                    "--unit",
                    "g",
                ])
                .args(&speed),
        );
        let rec = rigsim::bag::read_recording(&bag).unwrap_or_else(|e| panic!("{e}"));
        let st = rec
            .state
            .as_ref()
            .unwrap_or_else(|| panic!("{tag}: no state"));
        assert_eq!(st.cause, "import");
        assert!(
            st.config_toml.contains("rec.csv") && st.config_toml.contains("sha256"),
            "{}",
            st.config_toml
        );
        assert!(
            st.machine_toml.contains("test bench"),
            "{}",
            st.machine_toml
        );
        assert!(
            st.fault_kind.is_empty(),
            "imported recordings carry no fault label"
        );
        // stored in m/s^2: the g were scaled back to the synthetic signal (f32 rounding)
        let a = &rec.accel[0];
        assert_eq!(a.unit, "m/s^2");
        assert!(
            (a.samples[5] as f64 - x[5]).abs() < 1e-5 * (1.0 + x[5].abs()),
            "{} {}",
            a.samples[5],
            x[5]
        );
        assert_eq!(rec.tacho.is_empty(), tag == "declared");
        let out = c.root.join(format!("d-{tag}"));
        run_ok(rigsim().arg("diagnose").arg(&bag).arg("--out").arg(&out));
        let s = summary(&out);
        assert_eq!(s["verdict"], "outer-localized", "{tag}: {}", s["reason"]);
        assert_eq!(s["speed"]["source"], tag);
        // the tacho's pulses measure 25 Hz to their edges' placement (a sample in 480)
        let hz = s["speed"]["mean_hz"].as_f64().unwrap_or(0.0);
        assert!((hz - SHAFT_HZ).abs() < 0.06, "{tag}: {hz}");
        assert_eq!(s["findings"][0]["component"], "de");
    }
}

/// The synthetic spall through a CSV at a declared 1500 rpm: the bag.
fn imported_spall(c: &Case) -> PathBuf {
    let (x, _) = outer_spall();
    let csv = c.root.join("rec.csv");
    write_csv(&csv, &[("acc_de", &x)]);
    let bag = c.root.join("b.mcap");
    run_ok(import_cmd(c, &csv, &bag).args([
        "--channel",
        "acc_de",
        "--sample-rate-hz",
        "12000",
        "--speed-rpm",
        "1500",
    ]));
    bag
}

/// A declared speed is overridden by --speed-hz, and a recording without any speed
/// estimates it from its shaft harmonics (tested in the library) or says it has none.
#[test]
fn the_speed_can_be_given_on_the_command_line() {
    let c = case("speedhz");
    let bag = imported_spall(&c);
    let out = c.root.join("d");
    run_ok(
        rigsim()
            .arg("diagnose")
            .arg(&bag)
            .arg("--out")
            .arg(&out)
            .args(["--speed-hz", "25.0"]),
    );
    assert_eq!(summary(&out)["speed"]["source"], "given");
}

fn import_err(c: &Case, input: &Path, args: &[&str]) -> String {
    let out = c.root.join("out.mcap");
    let o = import_cmd(c, input, &out)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!o.status.success(), "{input:?} {args:?} was accepted");
    assert!(!out.exists(), "{input:?} {args:?} left {}", out.display());
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn bad_recordings_are_refused_with_the_problem_named_and_nothing_written() {
    let c = case("bad");
    let (x, _) = outer_spall();
    let short: Vec<f64> = x[..2000].to_vec();
    let csv = c.root.join("ok.csv");
    write_csv(&csv, &[("acc_de", &short), ("acc_fe", &short)]);
    let base = ["--sample-rate-hz", "12000", "--speed-rpm", "1500"];
    let with = |extra: &[&str]| -> Vec<String> {
        extra
            .iter()
            .chain(base.iter())
            .map(|s| s.to_string())
            .collect()
    };
    let words = |s: &str| -> Vec<String> { s.split_whitespace().map(String::from).collect() };
    let run = |input: &Path, args: Vec<String>| {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        import_err(&c, input, &a)
    };
    // the recording itself as --out, even with --force (and through a hard link): refused,
    // the recording untouched
    let before = std::fs::read(&csv).unwrap_or_default();
    let link = c.root.join("link.csv");
    std::fs::hard_link(&csv, &link).unwrap_or_else(|e| panic!("{e}"));
    for out in [&csv, &link] {
        let o = import_cmd(&c, &csv, out)
            .args(["--channel", "acc_de=de", "--force"])
            .args(base)
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains("is the input"), "{e}");
        assert_eq!(std::fs::read(&csv).unwrap_or_default(), before, "{e}");
    }
    // a wrong channel name lists the file's channels
    let e = run(&csv, with(&["--channel", "acc_xx"]));
    assert!(e.contains("acc_xx") && e.contains("acc_de, acc_fe"), "{e}");
    // a channel no sensor of the machine takes (both match `acc`): it says so
    let e = run(&csv, with(&["--channel", "acc_de", "--channel", "acc_fe"]));
    assert!(e.contains("sensor") && e.contains("de"), "{e}");
    // an empty file
    let empty = c.root.join("empty.csv");
    std::fs::write(&empty, "").unwrap_or_else(|e| panic!("{e}"));
    let e = run(&empty, with(&["--channel", "acc_de"]));
    assert!(e.to_lowercase().contains("empty"), "{e}");
    // NaN samples
    let nan = c.root.join("nan.csv");
    std::fs::write(&nan, "acc_de\n1.0\nNaN\n2.0\n").unwrap_or_else(|e| panic!("{e}"));
    let e = run(&nan, with(&["--channel", "acc_de"]));
    assert!(
        e.contains("acc_de") && e.to_lowercase().contains("finite"),
        "{e}"
    );
    // text in a number column names the row and the column
    let text = c.root.join("text.csv");
    std::fs::write(&text, "acc_de\n1.0\nabc\n").unwrap_or_else(|e| panic!("{e}"));
    let e = run(&text, with(&["--channel", "acc_de"]));
    assert!(
        e.contains("abc") && e.contains("acc_de") && e.contains('3'),
        "{e}"
    );
    // rows of different lengths
    let ragged = c.root.join("ragged.csv");
    std::fs::write(&ragged, "acc_de,b\n1.0,2.0\n3.0\n").unwrap_or_else(|e| panic!("{e}"));
    let e = run(&ragged, with(&["--channel", "acc_de"]));
    assert!(e.contains("ragged.csv"), "{e}");
    // a v7.3 (HDF5) MAT file
    let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .".to_vec();
    v73.resize(116, b' ');
    v73.extend_from_slice(&[0; 8]);
    v73.extend_from_slice(&[0x00, 0x02, b'I', b'M']);
    v73.resize(512, 0);
    v73.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    v73.resize(2048, 0);
    let mat = c.root.join("v73.mat");
    std::fs::write(&mat, &v73).unwrap_or_else(|e| panic!("{e}"));
    let e = run(&mat, with(&["--channel", "acc_de"]));
    assert!(e.contains("7.3"), "{e}");
    // a 24-bit WAV
    let wav = c.root.join("w24.wav");
    {
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 12_000,
            bits_per_sample: 24,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(&wav, spec).unwrap_or_else(|e| panic!("{e}"));
        for k in 0..1000 {
            w.write_sample(k * 100).unwrap_or_else(|e| panic!("{e}"));
        }
        w.finalize().unwrap_or_else(|e| panic!("{e}"));
    }
    let e = run(&wav, words("--channel ch0=de --speed-rpm 1500"));
    assert!(e.contains("24"), "{e}");
    // no sample rate for a CSV; a speed outside the machine's range; a rate out of range
    let e = run(&csv, words("--channel acc_de --speed-rpm 1500"));
    assert!(e.contains("--sample-rate-hz"), "{e}");
    let e = run(
        &csv,
        words("--channel acc_de --sample-rate-hz 12000 --speed-rpm 6000"),
    );
    assert!(e.contains("6000") && e.contains("speed_range_hz"), "{e}");
    let e = run(
        &csv,
        words("--channel acc_de --sample-rate-hz -5 --speed-rpm 1500"),
    );
    assert!(e.contains("-5"), "{e}");
    // a tacho channel without pulses
    let flat = c.root.join("flat.csv");
    write_csv(
        &flat,
        &[("acc_de", &short), ("tacho", &vec![1.0; short.len()])],
    );
    let e = run(
        &flat,
        words("--channel acc_de --sample-rate-hz 12000 --tacho-channel tacho"),
    );
    assert!(e.contains("tacho") && e.contains("flat"), "{e}");
    // a partial machine description names the missing field
    std::fs::write(&c.machine, MACHINE.replace("balls = 9\n", ""))
        .unwrap_or_else(|e| panic!("{e}"));
    let e = run(&csv, with(&["--channel", "acc_de"]));
    assert!(e.contains("balls"), "{e}");
}

/// A 96 kHz recording through NumPy: the band choice and the indicators hold at the top
/// of the 10-100 kHz range, and the sensor is mapped by the machine's `channel_contains`.
#[test]
fn a_96_khz_npy_recording_is_diagnosed() {
    let c = case("npy96");
    let fs = 96_000.0;
    let (x, _) = outer_spall_at(fs);
    let npy = c.root.join("acc_de.npy");
    {
        use npyz::WriterBuilder;
        let f = std::fs::File::create(&npy).unwrap_or_else(|e| panic!("{e}"));
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .writer(std::io::BufWriter::new(f))
            .begin_1d()
            .unwrap_or_else(|e| panic!("{e}"));
        w.extend(x.iter().copied())
            .unwrap_or_else(|e| panic!("{e}"));
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }
    let bag = c.root.join("b.mcap");
    run_ok(import_cmd(&c, &npy, &bag).args([
        "--channel",
        "acc_de",
        "--sample-rate-hz",
        "96000",
        "--speed-rpm",
        "1500",
    ]));
    let out = c.root.join("d");
    run_ok(rigsim().arg("diagnose").arg(&bag).arg("--out").arg(&out));
    let s = summary(&out);
    assert_eq!(s["verdict"], "outer-localized", "{}", s["reason"]);
    assert_eq!(s["sample_rate_hz"], 96_000.0);
}

/// `replay` drives the live `diag` with an imported bag: without a tacho the node takes
/// the declared speed from the state and analyses windows.
#[test]
fn an_imported_bag_replays_into_the_live_diagnosis() {
    common::require_private_network();
    let c = case("replay");
    let bag = imported_spall(&c);
    let out = c.root.join("diag.jsonl");
    let script = format!(
        "{b} diag --idle-timeout 3 > {o} & D=$!; sleep 0.5; {b} replay {bag} --rate 4; wait $D",
        b = common::bin(),
        o = out.display(),
        bag = bag.display()
    );
    let (ok, _, err) = common::in_netns(&script);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&out).unwrap_or_default();
    let analyses: Vec<serde_json::Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|e| e["event"] == "analysis")
        .collect();
    assert!(!analyses.is_empty(), "no analysis: {text}\n{err}");
    assert!(
        text.contains("outer-localized"),
        "the live diagnosis missed the spall: {text}"
    );
}
