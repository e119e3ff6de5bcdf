//! Independent peers: a Python subscriber on Eclipse Cyclone DDS receives every accel block
//! (types written from msgs/), and bags are decoded completely by rosbags and by mcap +
//! mcap-ros2-support from their embedded schemas. The Python environment is installed by
//! scripts/setup (target/py); DDS runs inside a private network namespace.

mod common;
use common::{bin, in_netns, python, root};
use std::path::{Path, PathBuf};
use std::process::Command;

/// This file's scratch folder, shared by its tests.
fn tmp(name: &str) -> PathBuf {
    static D: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    D.get_or_init(|| common::shared_dir("python_peers"))
        .join(name)
}

fn read_bag(bag: &Path) -> serde_json::Value {
    let out = common::run_ok(
        Command::new(python())
            .arg(root().join("tests/py/read_bag.py"))
            .arg(bag),
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("read_bag.py output: {e}"))
}

#[test]
fn cyclone_dds_receives_every_accel_block() {
    let out = tmp("cyclone.json");
    let script = format!(
        "{py} {sub} /rig/accel 14 > {o} & P=$!; {b} sim --seconds 6 --wait-for-subscriber 10; wait $P",
        py = python().display(),
        sub = root().join("tests/py/cyclone_sub.py").display(),
        o = out.display(),
        b = bin(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["count"], 60, "{v}");
    assert_eq!(v["first_indices"][0], 0, "{v}");
    assert_eq!(v["contiguous"], true, "{v}");
    assert_eq!(v["lengths"], serde_json::json!([4800]));
    assert_eq!(v["rates"], serde_json::json!([48000.0]));
    assert_eq!(v["units"], serde_json::json!(["m/s^2"]));
    assert_eq!(v["frames"], serde_json::json!(["bearing1_accel"]));
}

#[test]
fn both_python_readers_decode_bags_from_their_embedded_schemas() {
    // an offline bag
    let bag = tmp("offline.mcap");
    common::simulate(&bag, &["--seconds", "1"]);
    // a bag recorded by the live node and ended by SIGINT
    let live = tmp("live.mcap");
    let script = format!(
        "{b} sim --record {l} --force & S=$!; sleep 3; kill -INT $S; wait $S",
        b = bin(),
        l = live.display()
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    for (b, blocks) in [(&bag, Some(10)), (&live, None)] {
        let v = read_bag(b);
        for reader in ["rosbags", "mcap_ros2"] {
            let accel = &v[reader]["/rig/accel"];
            assert_eq!(accel["type"], "rigsim_msgs/msg/AccelBlock", "{reader}: {v}");
            let n = accel["count"].as_u64().unwrap();
            if let Some(k) = blocks {
                assert_eq!(n, k, "{reader}: {v}");
            }
            assert!(n >= 5, "{reader}: {v}");
            assert_eq!(
                accel["samples"].as_u64().unwrap(),
                n * 4800,
                "{reader}: {v}"
            );
            assert_eq!(
                v[reader]["/rig/tacho"]["count"].as_u64().unwrap(),
                n,
                "{reader}: {v}"
            );
            assert_eq!(v[reader]["/rig/state"]["count"], 1, "{reader}: {v}");
        }
        // the record rosbag2's MCAP storage writes, read back by an independent reader,
        // also from the bag whose writer was interrupted: ROS_DISTRO, and the bag's
        // metadata as rosbag2 serializes it, which says what the readers found
        let m = v["mcap_metadata"].as_array().expect("records");
        assert_eq!(m.len(), 1, "{v}");
        assert_eq!(
            m[0]["file"],
            b.file_name().and_then(|f| f.to_str()).unwrap_or_default()
        );
        assert_eq!(m[0]["name"], "rosbag2");
        assert_eq!(m[0]["metadata"], serde_json::json!({"ROS_DISTRO": "jazzy"}));
        let s = &m[0]["serialized_metadata"];
        assert_eq!(s["storage_identifier"], "mcap", "{v}");
        assert_eq!(s["ros_distro"], "jazzy", "{v}");
        let read = &v["mcap_ros2"];
        let total: u64 = read
            .as_object()
            .expect("topics")
            .values()
            .map(|t| t["count"].as_u64().unwrap_or(0))
            .sum();
        assert_eq!(s["message_count"].as_u64(), Some(total), "{v}");
        for t in s["topics_with_message_count"].as_array().expect("topics") {
            let name = t["topic_metadata"]["name"].as_str().expect("a name");
            assert_eq!(t["message_count"], read[name]["count"], "{name}: {v}");
            assert_eq!(
                t["topic_metadata"]["type"], read[name]["type"],
                "{name}: {v}"
            );
        }
    }
}

#[test]
fn rosout_carries_the_alarm_changes_for_an_independent_peer() {
    let out = tmp("rosout.json");
    let script = format!(
        "{py} {sub} 16 > {o} & P=$!; sleep 2; {b} diag --idle-timeout 3 > /dev/null & D=$!; \
         {b} sim --rate 4 --seconds 16 --fault inner-localized --seed 9501 --wait-for-subscriber 10; \
         wait $D; wait $P",
        py = python().display(),
        sub = root().join("tests/py/cyclone_rosout.py").display(),
        o = out.display(),
        b = bin(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap_or_default())
            .unwrap_or_else(|e| panic!("rosout peer output: {e}"));
    let lines = v.as_array().cloned().unwrap_or_default();
    // [level, node name, message]; WARN is 30 in rcl_interfaces/msg/Log
    assert!(
        lines.iter().any(|l| l[0] == 30
            && l[1] == "rigsim_diag"
            && l[2]
                .as_str()
                .is_some_and(|m| m.starts_with("alarm inner-localized"))),
        "{v}"
    );
}

/// rigsim's RIHS01 hashes against rosbags': of rigsim's own definitions (the same text, an
/// independent implementation of the algorithm) and of the standard types against rosbags'
/// Jazzy store (which also checks that rigsim's copies of those definitions are Jazzy's).
#[test]
fn type_hashes_equal_rosbags_and_jazzy() {
    use rigsim::msgs::*;
    fn entry<T: RosMessage>() -> (String, String, String) {
        let h = T::type_hash().unwrap_or_else(|e| panic!("{e}"));
        (T::TYPE_NAME.to_string(), T::schema_text(), h)
    }
    let ours = [
        entry::<AccelBlock>(),
        entry::<TachoBlock>(),
        entry::<RigState>(),
        entry::<SpectralSlice>(),
        entry::<BearingAlarm>(),
        entry::<DiagnosticArray>(),
        entry::<Clock>(),
    ];
    let schemas: serde_json::Map<String, serde_json::Value> = ours
        .iter()
        .map(|(n, s, _)| (n.clone(), serde_json::Value::String(s.clone())))
        .collect();
    let file = tmp("schemas.json");
    std::fs::write(&file, serde_json::Value::Object(schemas).to_string()).unwrap();
    let out = common::run_ok(
        Command::new(python())
            .arg(root().join("tests/py/type_hashes.py"))
            .arg(&file),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (name, _, h) in &ours {
        assert_eq!(v["from_text"][name], h.as_str(), "{name}");
    }
    for std_type in [
        "diagnostic_msgs/msg/DiagnosticArray",
        "rosgraph_msgs/msg/Clock",
    ] {
        let ours = &ours.iter().find(|(n, _, _)| n == std_type).unwrap().2;
        assert_eq!(v["jazzy"][std_type], ours.as_str(), "{std_type}");
    }
}

fn summary(bag: &Path, baseline: Option<&Path>, out: &Path) -> serde_json::Value {
    let mut c = Command::new(bin());
    c.arg("diagnose").arg(bag).arg("--out").arg(out);
    if let Some(b) = baseline {
        c.arg("--baseline").arg(b);
    }
    common::run_ok(&mut c);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // what names the input or output files; everything else must be equal
    for k in ["bag", "baseline", "figures"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

/// The rosbag2 layouts people have, made by independent tools from a rigsim bag: sqlite3
/// (rosbags-convert), an MCAP folder (rosbags-convert) and a folder split into two MCAP
/// files (rosbags' writer). Each gives the same samples and the same diagnosis.
#[test]
fn rosbag2_folders_and_sqlite3_read_like_the_mcap() {
    let bag = tmp("convert.mcap");
    common::simulate(
        &bag,
        &[
            "--seconds",
            "4",
            "--fault",
            "outer-localized",
            "--seed",
            "61",
        ],
    );
    let convert = |dst: &Path, storage: &str| {
        let _ = std::fs::remove_dir_all(dst);
        common::run_ok(
            Command::new(python().with_file_name("rosbags-convert"))
                .arg("--src")
                .arg(&bag)
                .arg("--dst")
                .arg(dst)
                .args(["--dst-storage", storage]),
        );
    };
    let sqlite = tmp("convert-sqlite3");
    convert(&sqlite, "sqlite3");
    let folder = tmp("convert-mcap");
    convert(&folder, "mcap");
    let split = tmp("convert-split");
    common::run_ok(
        Command::new(python())
            .arg(root().join("tests/py/split_bag.py"))
            .arg(&bag)
            .arg(&split),
    );
    let db3 = std::fs::read_dir(&sqlite)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "db3"))
        .expect("a .db3 in the converted folder");

    let original = rigsim::bag::read_recording(&bag).unwrap();
    let reference = summary(&bag, None, &tmp("convert-d0"));
    assert_eq!(reference["verdict"], "outer-localized", "{reference}");
    for (k, other) in [&sqlite, &db3, &folder, &split].into_iter().enumerate() {
        let rec = rigsim::bag::read_recording(other).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            rec.truncated.is_none(),
            "{}: {:?}",
            other.display(),
            rec.truncated
        );
        assert_eq!(rec.accel, original.accel, "{}", other.display());
        assert_eq!(rec.tacho, original.tacho, "{}", other.display());
        assert_eq!(rec.state, original.state, "{}", other.display());
        let d = summary(other, None, &tmp(&format!("convert-d{}", k + 1)));
        assert_eq!(d, reference, "{}", other.display());
    }
    // a converted bag serves as the baseline, too (the same recording: every dB is 0)
    let with_base = summary(&bag, Some(&sqlite), &tmp("convert-db"));
    let base_mcap = summary(&bag, Some(&bag), &tmp("convert-dm"));
    assert_eq!(with_base, base_mcap);

    // a split file that is missing is named, and what came before it is read
    let files: Vec<PathBuf> = std::fs::read_dir(&split)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    assert_eq!(files.len(), 2);
    let second = files.iter().max().unwrap();
    std::fs::remove_file(second).unwrap();
    let rec = rigsim::bag::read_recording(&split).unwrap();
    let why = rec.truncated.expect("the missing file is reported");
    assert!(why.contains("missing"), "{why}");
    assert!(!rec.accel.is_empty() && rec.accel.len() < original.accel.len());
}

/// `simulate --split-seconds` writes a rosbag2 folder that rosbags opens from its
/// metadata.yaml, holding the same messages as the one-file bag of the same run.
#[test]
fn a_split_folder_is_a_rosbag2_bag_with_the_same_messages() {
    let file = tmp("split-ref.mcap");
    let args = [
        "--seconds",
        "5",
        "--seed",
        "71",
        "--start-time-ns",
        "1000000000000",
    ];
    common::simulate(&file, &args);
    let folder = tmp("split-run");
    let mut split_args = args.to_vec();
    split_args.extend(["--split-seconds", "2"]);
    common::simulate(&folder, &split_args);
    let mcaps: Vec<String> = std::fs::read_dir(&folder)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    // 5 s of messages in files of 2 s
    assert_eq!(mcaps.len(), 3, "{mcaps:?}");
    let (a, b) = (read_bag(&file), read_bag(&folder));
    assert_eq!(a["rosbags"], b["rosbags"], "rosbags: file vs folder");
    assert_eq!(a["mcap_ros2"], b["mcap_ros2"], "mcap: file vs folder");
    assert_eq!(b["rosbags"]["/rig/accel"]["samples"], 5 * 48_000);
    let (ra, rb) = (
        rigsim::bag::read_recording(&file).unwrap(),
        rigsim::bag::read_recording(&folder).unwrap(),
    );
    assert_eq!(ra.accel, rb.accel);
    assert_eq!(ra.tacho, rb.tacho);
    assert_eq!(ra.state, rb.state);
}

/// A recording of two sensors replays on both topics: a Cyclone DDS peer on the second
/// sensor's topic receives every block of it.
#[test]
fn replay_publishes_every_sensors_topic() {
    let bag = tmp("two-sensors.mcap");
    common::simulate(
        &bag,
        &[
            "--seconds",
            "3",
            "--set",
            "sensor=[{name=\"housing0\", location=\"bearing0\", frame_id=\"b0\"}]",
        ],
    );
    let rec = rigsim::bag::read_recording(&bag).unwrap();
    assert_eq!(rec.other_accel.len(), 1, "two sensors in the bag");
    let out = tmp("two-sensors.json");
    let script = format!(
        "{py} {sub} /rig/accel/housing0 12 > {o} & P=$!; \
         {b} replay {bag} --rate 2 --wait-for-subscriber 20; wait $P",
        py = python().display(),
        sub = root().join("tests/py/cyclone_sub.py").display(),
        o = out.display(),
        b = bin(),
        bag = bag.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["count"], 30, "{v}");
    assert_eq!(v["first_indices"][0], 0, "{v}");
    assert_eq!(v["contiguous"], true, "{v}");
    assert_eq!(v["frames"], serde_json::json!(["b0"]));
}

/// Four accelerometers live: `sim` publishes one stream per housing at real time, a Cyclone
/// DDS peer receives every block of all four, and `diag` analyses each sensor (its events
/// and its /diagnostics status under the sensor's name) and names the faulty bearing in its
/// alarm (an inner-race spall on bearing 2; a seed the thresholds were not set on).
#[test]
fn four_sensors_stream_live_and_diag_reports_each() {
    let cfg = tmp("four-live.toml");
    let mut toml = String::from("seed = 7213\n[fault]\nkind = \"inner-localized\"\nbearing = 2\n");
    for b in [0, 2, 3] {
        toml += &format!(
            "\n[[sensor]]\nname = \"bearing{b}\"\nlocation = \"bearing{b}\"\nframe_id = \"bearing{b}_accel\"\n"
        );
    }
    std::fs::write(&cfg, toml).unwrap();
    let (peer, events, rec) = (
        tmp("four-live.json"),
        tmp("four-live.jsonl"),
        tmp("four-live-diag.mcap"),
    );
    let topics = "/rig/accel,/rig/accel/bearing0,/rig/accel/bearing2,/rig/accel/bearing3";
    let script = format!(
        "{py} {sub} {topics} 16 > {p} & P=$!; \
         {b} diag --window 3 --hysteresis 1 --idle-timeout 4 --record {r} --force > {e} & D=$!; \
         {b} sim --config {c} --seconds 8 --wait-for-subscriber 10 --subscribers 2 >/dev/null; \
         wait $P; wait $D",
        py = python().display(),
        sub = root().join("tests/py/cyclone_sub.py").display(),
        p = peer.display(),
        b = bin(),
        r = rec.display(),
        e = events.display(),
        c = cfg.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&peer).unwrap()).unwrap();
    for (topic, frame) in [
        ("/rig/accel", "bearing1_accel"),
        ("/rig/accel/bearing0", "bearing0_accel"),
        ("/rig/accel/bearing2", "bearing2_accel"),
        ("/rig/accel/bearing3", "bearing3_accel"),
    ] {
        let t = &v[topic];
        assert_eq!(t["count"], 80, "{topic}: {t}");
        assert_eq!(t["first_indices"][0], 0, "{topic}: {t}");
        assert_eq!(t["contiguous"], true, "{topic}: {t}");
        assert_eq!(t["frames"], serde_json::json!([frame]), "{topic}: {t}");
    }
    let ev: Vec<serde_json::Value> = std::fs::read_to_string(&events)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    // every sensor analysed, under its name
    for s in ["bearing0", "bearing1", "bearing2", "bearing3"] {
        assert!(
            ev.iter()
                .any(|e| e["event"] == "analysis" && e["sensor"] == s),
            "{s}: {ev:?}"
        );
    }
    // the alarm names the faulty bearing
    let alarm = ev
        .iter()
        .find(|e| e["event"] == "alarm")
        .unwrap_or_else(|| panic!("no alarm: {ev:?}"));
    assert_eq!(alarm["verdict"], "inner-localized", "{alarm}");
    assert_eq!(alarm["component"], "bearing2", "{alarm}");
    // the recording: each sensor's residual on its own topic, and /diagnostics with one
    // status per sensor
    let buf = std::fs::read(&rec).unwrap();
    let mut residual_topics = std::collections::BTreeSet::new();
    let mut statuses = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic.starts_with("/rig/residual") {
            residual_topics.insert(m.channel.topic.clone());
        }
        if m.channel.topic == "/diagnostics" {
            let d: rigsim::msgs::DiagnosticArray = rigsim::msgs::from_cdr(&m.data).unwrap();
            statuses.push(d.status.iter().map(|s| s.name.clone()).collect::<Vec<_>>());
        }
    }
    assert_eq!(
        residual_topics.into_iter().collect::<Vec<_>>(),
        [
            "/rig/residual",
            "/rig/residual/bearing0",
            "/rig/residual/bearing2",
            "/rig/residual/bearing3"
        ]
    );
    let last = statuses.last().unwrap_or_else(|| panic!("no /diagnostics"));
    assert_eq!(
        last,
        &[
            "rigsim_diag: bearing1",
            "rigsim_diag: bearing0",
            "rigsim_diag: bearing2",
            "rigsim_diag: bearing3"
        ]
    );
}

/// Replies at and over the size of one UDP datagram reach an independent DDS implementation,
/// and so does the next one: Cyclone DDS asks the simulator's get_parameters for 1362 names (a
/// 65 KB reply, which with the reply's related sample identity as inline QoS no longer fits
/// one datagram) and 2000 names (96 KB), both sent as DATA_FRAG fragments with that inline QoS. Before the vendored RustDDS fixes
/// (docs/upstream/rustdds-datafrag-inline-qos.md), Cyclone refused every fragment ("invalid
/// parameter list: sentinel missing"), the 65 KB reply outgrew a datagram and was never sent,
/// and no reply came after either.
#[test]
fn cyclone_dds_receives_a_reply_over_one_datagram_and_the_next() {
    let out = tmp("cyclone_param.json");
    let script = format!(
        "{b} sim --seconds 30 >/dev/null 2>&1 & S=$!; {py} {peer} /rig/rigsim_sim 1362,2000 > {o}; \
         kill $S; wait $S",
        py = python().display(),
        peer = root().join("tests/py/cyclone_param.py").display(),
        o = out.display(),
        b = bin(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap_or_default())
            .unwrap_or_else(|e| panic!("cyclone_param.py output: {e}"));
    assert_eq!(
        v["steps"],
        serde_json::json!([
            ["small", 1],
            ["get 1362", 1362],
            ["small after 1362", 1],
            ["get 2000", 2000],
            ["small after 2000", 1]
        ]),
        "{v}"
    );
}
