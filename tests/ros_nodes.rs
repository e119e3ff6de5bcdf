//! End to end over DDS: `rigsim sim`, `rigsim diag` and `rigsim replay` as separate
//! processes. Every run happens inside its own private loopback-only network namespace
//! (scripts/netns); this test process itself opens no sockets.

mod common;
use common::{bin, in_netns};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The runs are CPU-heavy (2 cores): one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// This file's scratch folder (bags and diag outputs), shared by its tests.
fn tmp(name: &str) -> PathBuf {
    static D: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    D.get_or_init(|| common::shared_dir("ros_nodes")).join(name)
}

fn events(diag_out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(diag_out)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

fn alarms(ev: &[serde_json::Value]) -> Vec<(String, f64)> {
    ev.iter()
        .filter(|e| e["event"] == "alarm")
        .map(|e| {
            (
                e["verdict"].as_str().unwrap_or("").to_string(),
                e["t_s"].as_f64().unwrap_or(-1.0),
            )
        })
        .collect()
}

/// sim (as fast as the diagnostic node takes it) with diag listening; returns diag events.
fn live(tag: &str, sim_args: &str, seconds: f64) -> (Vec<serde_json::Value>, PathBuf, String) {
    let out = tmp(&format!("{tag}.jsonl"));
    let bag = tmp(&format!("{tag}.mcap"));
    let script = format!(
        "{b} diag --idle-timeout 4 > {o} & D=$!; {b} sim --seconds {seconds} --record {bag} --force --wait-for-subscriber 5 {sim_args}; wait $D",
        b = bin(),
        o = out.display(),
        bag = bag.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    (events(&out), bag, err)
}

#[test]
fn good_bearing_raises_no_alarm_and_faults_raise_the_right_one() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // good: 22 s of simulated time, no alarm. The diag analyses the newest window and skips
    // hops while it is behind, so the rate is held where it keeps up with every hop (the
    // simulator alone runs faster than the analysis at `--rate max`).
    let (ev, _, err) = live("good", "--rate 4 --seed 8101", 22.0);
    let analyses = ev.iter().filter(|e| e["event"] == "analysis").count();
    assert!(analyses >= 15, "only {analyses} analyses: {err}");
    assert!(
        alarms(&ev).is_empty(),
        "good bearing raised {:?}",
        alarms(&ev)
    );

    // faults appearing after a healthy start at 8 s
    for kind in ["inner-extended", "inner-localized"] {
        let (ev, bag, err) = live(
            kind,
            &format!("--rate 4 --seed 8102 --fault {kind} --set fault.onset_s=8"),
            22.0,
        );
        let a = alarms(&ev);
        assert!(!a.is_empty(), "{kind}: no alarm; {err}");
        // the first alarm is an inner-race fault after the onset. Windows that straddle a
        // spall's onset hold its impulses over a part only: the first one or two may show
        // the race's shaft-rate cyclostationarity (inner-extended) before the impulsiveness
        // (which window falls where depends on the diag's pace, so either is seen)
        assert!(
            a[0].0.starts_with("inner-") && a[0].1 > 8.0,
            "{kind}: {a:?}"
        );
        assert!(
            a.iter().all(|(v, _)| v.starts_with("inner-")),
            "{kind}: {a:?}"
        );
        let (_, t) = a
            .iter()
            .find(|(v, _)| v == kind)
            .unwrap_or_else(|| panic!("{kind} never alarmed: {a:?}"));
        assert_eq!(a.last().map(|x| x.0.as_str()), Some(kind), "{a:?}");
        let delay = t - 8.0;
        eprintln!("{kind}: alarm {delay:.1} s after the onset");
        // a 5 s window must be mostly faulty and the verdict must repeat once: <= 9 s
        assert!(
            delay > 0.0 && delay <= 9.0,
            "{kind}: alarm {delay} s after the onset"
        );
        // the recording was finished and holds the run
        let rec = rigsim::bag::read_recording(&bag).unwrap();
        assert!(rec.truncated.is_none());
        assert_eq!(rec.accel.len(), 220);

        // replaying the bag drives diag to the same verdict
        if kind == "inner-extended" {
            let out = tmp("replay.jsonl");
            let script = format!(
                "{b} diag --idle-timeout 3 > {o} & D=$!; sleep 0.5; {b} replay {bag} --rate 4; wait $D",
                b = bin(),
                o = out.display(),
                bag = bag.display()
            );
            let (ok, _, err) = in_netns(&script);
            assert!(ok, "{err}");
            let ra = alarms(&events(&out));
            assert_eq!(
                ra.first().map(|x| x.0.as_str()),
                Some(kind),
                "replay: {ra:?} {err}"
            );
        }
    }
}

#[test]
fn a_gap_in_the_stream_is_reported_and_a_late_diag_catches_up() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // a recording with one block missing, replayed
    let src = tmp("gapsrc.mcap");
    common::simulate(
        &src,
        &[
            "--seconds",
            "8",
            "--fault",
            "inner-extended",
            "--seed",
            "8103",
        ],
    );
    let rec = rigsim::bag::read_recording(&src).unwrap();
    let gap = tmp("gap.mcap");
    {
        use rigsim::bag::{BagWriter, QosProfile};
        let mut w = BagWriter::create(&gap, true).unwrap();
        let ca = w
            .add_topic::<rigsim::msgs::AccelBlock>("/rig/accel", QosProfile::stream(10))
            .unwrap();
        let cs = w
            .add_topic::<rigsim::msgs::RigState>("/rig/state", QosProfile::latched())
            .unwrap();
        w.write(cs, 0, 0, rec.state.as_ref().unwrap()).unwrap();
        for (i, a) in rec.accel.iter().enumerate() {
            if i != 40 {
                let t = a.header.stamp.to_nanos() as u64;
                w.write(ca, t, t, a).unwrap();
            }
        }
        w.finish().unwrap();
    }
    let out = tmp("gap.jsonl");
    let script = format!(
        "{b} diag --idle-timeout 3 > {o} & D=$!; sleep 0.5; {b} replay {g} --rate 8; wait $D",
        b = bin(),
        o = out.display(),
        g = gap.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let ev = events(&out);
    let gaps: Vec<_> = ev.iter().filter(|e| e["event"] == "gap").collect();
    assert_eq!(gaps.len(), 1, "{ev:?} {err}");
    assert_eq!(gaps[0]["expected"], 40 * 4800);
    assert_eq!(gaps[0]["got"], 41 * 4800);

    // diag started 3 s after the simulator still analyses and alarms
    let out = tmp("late.jsonl");
    let script = format!(
        "{b} sim --rate 2 --seconds 20 --fault inner-extended --seed 8104 & S=$!; sleep 3; {b} diag --idle-timeout 3 > {o}; wait $S",
        b = bin(),
        o = out.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let a = alarms(&events(&out));
    assert_eq!(
        a.first().map(|x| x.0.as_str()),
        Some("inner-extended"),
        "{a:?} {err}"
    );
}

#[test]
fn sigterm_and_sigint_leave_a_finished_recording() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for sig in ["TERM", "INT"] {
        let bag = tmp(&format!("sig{sig}.mcap"));
        let script = format!(
            "{b} sim --record {bag} --force & S=$!; sleep 3; kill -{sig} $S; wait $S",
            b = bin(),
            bag = bag.display()
        );
        let (ok, _, err) = in_netns(&script);
        assert!(ok, "SIG{sig}: {err}");
        let buf = std::fs::read(&bag).unwrap();
        let summary = mcap::Summary::read(&buf)
            .unwrap()
            .expect("finished bag has a summary");
        assert!(summary.stats.unwrap().message_count >= 5, "SIG{sig}");
        let rec = rigsim::bag::read_recording(&bag).unwrap();
        assert!(rec.truncated.is_none() && rec.state.is_some());
        assert!(err.contains("interrupted"), "{err}");
    }
}

#[test]
fn diag_resyncs_when_the_publisher_restarts() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = tmp("restart.jsonl");
    let script = format!(
        "{b} diag --idle-timeout 4 > {o} & D=$!; {b} sim --rate max --seconds 4 --seed 8105 --wait-for-subscriber 5; {b} sim --rate max --seconds 12 --seed 8106 --fault inner-extended --wait-for-subscriber 5; wait $D",
        b = bin(),
        o = out.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let ev = events(&out);
    let restarts: Vec<_> = ev.iter().filter(|e| e["event"] == "restart").collect();
    assert_eq!(restarts.len(), 1, "{ev:?}");
    assert_eq!(restarts[0]["got"], 0);
    assert_eq!(restarts[0]["expected"], 4 * 48_000);
    // after the restart the new stream is analysed on its own and its fault found
    let a = alarms(&ev);
    assert_eq!(
        a.first().map(|x| x.0.as_str()),
        Some("inner-extended"),
        "{a:?}"
    );
}

#[test]
fn diag_compares_with_a_baseline_bag_or_the_healthy_start() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let good = tmp("baseline-good.mcap");
    common::simulate(&good, &["--seconds", "6", "--seed", "8107"]);
    for (tag, flag) in [
        ("bag", format!("--baseline {}", good.display())),
        ("healthy", "--healthy-seconds 6".into()),
    ] {
        let out = tmp(&format!("cmp-{tag}.jsonl"));
        let script = format!(
            "{b} diag --idle-timeout 4 {flag} > {o} & D=$!; {b} sim --rate max --seconds 16 --seed 8108 --fault inner-extended --set fault.onset_s=8 --wait-for-subscriber 5; wait $D",
            b = bin(),
            o = out.display()
        );
        let (ok, _, err) = in_netns(&script);
        assert!(ok, "{tag}: {err}");
        let ev = events(&out);
        assert!(ev.iter().any(|e| e["event"] == "baseline"), "{tag}: {ev:?}");
        // windows wholly before the onset differ little from the baseline at alpha = shaft,
        // windows after it rise clearly below 5 kHz (the extended fault's signature)
        let db = |e: &serde_json::Value| e["residual_shaft_db"][0].as_f64();
        let before: Vec<f64> = ev
            .iter()
            .filter(|e| e["event"] == "analysis" && e["t_s"].as_f64() <= Some(8.0))
            .filter_map(db)
            .collect();
        let after: Vec<f64> = ev
            .iter()
            .filter(|e| e["event"] == "analysis" && e["t_s"].as_f64() >= Some(14.0))
            .filter_map(db)
            .collect();
        assert!(!before.is_empty() && !after.is_empty(), "{tag}: {ev:?}");
        assert!(
            before.iter().all(|d| d.abs() < 3.0),
            "{tag}: before onset {before:?}"
        );
        assert!(
            after.iter().all(|d| *d > 6.0),
            "{tag}: after onset {after:?}"
        );
        assert_eq!(
            alarms(&ev).first().map(|x| x.0.as_str()),
            Some("inner-extended"),
            "{tag}"
        );
    }
}

#[test]
fn diag_records_what_it_publishes() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = tmp("drec.jsonl");
    let rec = tmp("drec.mcap");
    let script = format!(
        "{b} diag --idle-timeout 4 --record {r} --force > {o} & D=$!; \
         {b} sim --seconds 9 --rate 2 --fault outer-localized --wait-for-subscriber 5 >/dev/null 2>&1; \
         wait $D",
        b = bin(),
        o = out.display(),
        r = rec.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let published = alarms(&events(&out));
    assert!(
        published.iter().any(|(v, _)| v == "outer-localized"),
        "{published:?}"
    );
    // a finished bag with every output topic, decodable by rigsim's reader and mcap's
    let buf = std::fs::read(&rec).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a finished bag");
    let topics: std::collections::BTreeMap<String, u64> = summary
        .channels
        .values()
        .map(|c| {
            let n = summary.stats.as_ref().unwrap().channel_message_counts[&c.id];
            (c.topic.clone(), n)
        })
        .collect();
    for t in [
        "/rig/residual",
        "/rig/sc_slice",
        "/rig/alarm",
        "/diagnostics",
    ] {
        assert!(topics.get(t).is_some_and(|&n| n >= 1), "{t}: {topics:?}");
    }
    // the recorded alarms are the published ones, in order
    let mut recorded = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/rig/alarm" {
            let a: rigsim::msgs::BearingAlarm = rigsim::msgs::from_cdr(&m.data).unwrap();
            if recorded.last() != Some(&a.verdict) {
                recorded.push(a.verdict);
            }
        }
    }
    assert_eq!(
        recorded.last().map(String::as_str),
        Some("outer-localized"),
        "{recorded:?}"
    );
    let rd = rigsim::bag::read_recording(&rec).unwrap();
    assert!(rd.truncated.is_none(), "{:?}", rd.truncated);
    assert!(!rd.accel.is_empty(), "the residual blocks");
}

#[test]
fn sim_records_a_split_rosbag2_folder() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("sim-folder");
    let script = format!(
        "{b} sim --seconds 3 --rate 4 --record {d} --force --split-seconds 1",
        b = bin(),
        d = dir.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    // 3 s of messages, a file a second
    assert_eq!(files.len(), 3, "{files:?}");
    let rec = rigsim::bag::read_recording(&dir).unwrap();
    assert!(rec.truncated.is_none(), "{:?}", rec.truncated);
    assert_eq!(rec.accel.len(), 30);
    assert!(rec.state.is_some());
    let first: Vec<u64> = rec.accel.iter().map(|a| a.first_sample_index).collect();
    assert!(
        first.windows(2).all(|w| w[1] == w[0] + 4800),
        "in order, no gap"
    );
}
