//! Configuration errors, the message definitions, and bags written by `rigsim simulate`.

use rigsim::bag::read_recording;
use rigsim::config::{ConfigError, DEFAULT_TOML, RigConfig};
mod common;
use common::dynamic::{Schema, Value};
use common::{rigsim, run_ok, temp_dir};
use rigsim::msgs::{AccelBlock, RigState, RosMessage, TachoBlock, to_cdr};
use std::process::Command;

fn err(overrides: &[&str]) -> String {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match RigConfig::from_layers(None, &o) {
        Ok(_) => panic!("{overrides:?} should be rejected"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_values_name_the_field_the_value_and_the_rule() {
    let e = err(&["bearing.shaft_stiffness_n_per_m=-7.42e7"]);
    assert!(
        e.contains("bearing.shaft_stiffness_n_per_m")
            && e.contains("-74200000")
            && e.contains("> 0"),
        "{e}"
    );
    let e = err(&["fault.kind=\"inner-localized\"", "fault.spall_width_m=0.05"]);
    assert!(
        e.contains("fault.spall_width_m")
            && e.contains("0.05")
            && e.contains("wider than the race"),
        "{e}"
    );
    let e = err(&["fault.extent_deg=400"]);
    assert!(
        e.contains("fault.extent_deg") && e.contains("400") && e.contains("wider than the race"),
        "{e}"
    );
    let e = err(&["daq.sample_rate_hz=20000"]);
    assert!(
        e.contains("daq.sample_rate_hz") && e.contains("20000") && e.contains("15000"),
        "{e}"
    );
    let e = err(&["bearing.stifness=3"]);
    assert!(e.contains("unknown field `stifness`"), "{e}");
    let e = err(&["fault.kind=\"inner-extnded\""]);
    assert!(
        e.contains("inner-extnded") && e.contains("inner-extended"),
        "{e}"
    );
    let e = err(&["bearing.balls=\"twelve\""]);
    assert!(e.contains("balls") || e.contains("twelve"), "{e}");
    let e = err(&["no_equals_sign"]);
    assert!(e.contains("KEY=VALUE"), "{e}");
}

#[test]
fn a_config_file_is_reported_with_its_name_and_location() {
    let dir = temp_dir("cfgfile");
    let p = dir.path().join("rig.toml");
    std::fs::write(&p, "[fault]\nkind = \"outer\"\n").unwrap();
    let e = RigConfig::from_file(&p, &[]).unwrap_err();
    assert!(matches!(e, ConfigError::Parse { .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("rig.toml") && msg.contains("outer") && msg.contains("fault.kind"),
        "{msg}"
    );
    std::fs::write(&p, "[bearing]\nclearance_m = 5e-6\n").unwrap();
    let c = RigConfig::from_file(&p, &[]).unwrap();
    assert_eq!(c.bearing.clearance_m, 5e-6);
    assert_eq!(
        c.rig.shaft_speed_hz, 10.0,
        "other fields keep their defaults"
    );
    let missing = RigConfig::from_file(&dir.path().join("nope.toml"), &[])
        .unwrap_err()
        .to_string();
    assert!(missing.contains("nope.toml"), "{missing}");
}

/// The .msg files, the Rust structs and the schema text agree: a message encoded from the
/// Rust struct is decoded by a decoder that knows only the schema text, field by field.
#[test]
fn structs_msg_files_and_schemas_agree() {
    let accel = AccelBlock {
        header: rigsim::msgs::Header {
            stamp: rigsim::msgs::Time {
                sec: 1_700_000_000,
                nanosec: 123,
            },
            frame_id: "bearing1_accel".into(),
        },
        first_sample_index: 48_000,
        sample_rate_hz: 48_000.0,
        unit: "m/s^2".into(),
        samples: vec![1.5, -2.25, 3.0],
    };
    let s = Schema::parse(AccelBlock::TYPE_NAME, &AccelBlock::schema_text()).unwrap();
    let names: Vec<String> = s.root_fields().into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        names,
        [
            "header",
            "first_sample_index",
            "sample_rate_hz",
            "unit",
            "samples"
        ]
    );
    let v = s.decode(&to_cdr(&accel).unwrap()).unwrap();
    assert_eq!(v.get("first_sample_index"), Some(&Value::UInt(48_000)));
    assert_eq!(v.get("unit"), Some(&Value::Str("m/s^2".into())));
    assert_eq!(
        v.get("samples"),
        Some(&Value::Array(vec![
            Value::Float(1.5),
            Value::Float(-2.25),
            Value::Float(3.0)
        ]))
    );
    let h = v.get("header").unwrap();
    assert_eq!(
        h.get("frame_id"),
        Some(&Value::Str("bearing1_accel".into()))
    );
    assert_eq!(
        h.get("stamp").unwrap().get("nanosec"),
        Some(&Value::UInt(123))
    );

    let tacho = TachoBlock {
        pulses_per_rev: 1,
        pulse_sample_positions: vec![12.5, 4812.25],
        ..Default::default()
    };
    let s = Schema::parse(TachoBlock::TYPE_NAME, &TachoBlock::schema_text()).unwrap();
    let v = s.decode(&to_cdr(&tacho).unwrap()).unwrap();
    assert_eq!(v.get("pulses_per_rev"), Some(&Value::UInt(1)));
    assert_eq!(
        v.get("pulse_sample_positions"),
        Some(&Value::Array(vec![
            Value::Float(12.5),
            Value::Float(4812.25)
        ]))
    );

    let state = RigState {
        fault_kind: "inner-extended".into(),
        fault_bearing: 2,
        seed: 99,
        config_toml: "seed = 99".into(),
        fault_roughness_rms_m: 1e-5,
        ..Default::default()
    };
    let s = Schema::parse(RigState::TYPE_NAME, &RigState::schema_text()).unwrap();
    let v = s.decode(&to_cdr(&state).unwrap()).unwrap();
    assert_eq!(v.get("fault_bearing"), Some(&Value::UInt(2)));
    assert_eq!(v.get("seed"), Some(&Value::UInt(99)));
    assert_eq!(v.get("fault_roughness_rms_m"), Some(&Value::Float(1e-5)));
    assert_eq!(v.get("config_toml"), Some(&Value::Str("seed = 99".into())));
    // rosbag2 layout of the schema: root text, then each dependency once
    let text = AccelBlock::schema_text();
    assert!(text.contains(&format!("{}\nMSG: std_msgs/Header\n", "=".repeat(80))));
    assert!(text.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"));
    assert_eq!(
        AccelBlock::dds_type_name(),
        "rigsim_msgs::msg::dds_::AccelBlock_"
    );
}

#[test]
fn simulate_writes_a_complete_rosbag2_mcap() {
    let dir = temp_dir("sim");
    let bag = dir.path().join("run.mcap");
    let anchor: u64 = 1_700_000_000_000_000_000;
    run_ok(
        rigsim()
            .args([
                "simulate",
                "--seconds",
                "1",
                "--fault",
                "outer-localized",
                "--seed",
                "3",
            ])
            .args(["--start-time-ns", &anchor.to_string(), "--out"])
            .arg(&bag),
    );

    let buf = std::fs::read(&bag).unwrap();
    let summary = mcap::Summary::read(&buf)
        .unwrap()
        .expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics record");
    assert_eq!(stats.message_count, 21, "1 state + 10 accel + 10 tacho");
    assert!(!summary.chunk_indexes.is_empty());
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let mut topics: Vec<(String, String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (
                c.topic.clone(),
                s.name.clone(),
                s.encoding.clone(),
                c.message_encoding.clone(),
            )
        })
        .collect();
    topics.sort();
    assert_eq!(
        topics,
        [
            (
                "/rig/accel".into(),
                "rigsim_msgs/msg/AccelBlock".into(),
                "ros2msg".into(),
                "cdr".into()
            ),
            (
                "/rig/state".into(),
                "rigsim_msgs/msg/RigState".into(),
                "ros2msg".into(),
                "cdr".into()
            ),
            (
                "/rig/tacho".into(),
                "rigsim_msgs/msg/TachoBlock".into(),
                "ros2msg".into(),
                "cdr".into()
            ),
        ]
    );
    for c in summary.channels.values() {
        let qos = &c.metadata["offered_qos_profiles"];
        assert!(qos.contains("reliability: 1"), "{qos}");
        // the schema stored is the package's text
        let s = c.schema.as_ref().unwrap();
        let (expect, hash) = match s.name.as_str() {
            "rigsim_msgs/msg/AccelBlock" => (AccelBlock::schema_text(), AccelBlock::type_hash()),
            "rigsim_msgs/msg/TachoBlock" => (TachoBlock::schema_text(), TachoBlock::type_hash()),
            _ => (RigState::schema_text(), RigState::type_hash()),
        };
        assert_eq!(String::from_utf8_lossy(&s.data), expect);
        // the type hash where rosbag2 (Jazzy) keeps it; its value is checked against
        // rosbags' in python_peers
        let hash = hash.unwrap_or_else(|e| panic!("{e}"));
        assert!(hash.starts_with("RIHS01_"), "{hash}");
        assert_eq!(c.metadata["topic_type_hash"], hash);
    }

    let rec = read_recording(&bag).unwrap();
    assert!(rec.truncated.is_none());
    assert_eq!(rec.accel.len(), 10);
    let st = rec.state.unwrap();
    assert_eq!(st.fault_kind, "outer-localized");
    assert_eq!(st.seed, 3);
    let cfg: RigConfig = toml::from_str(&st.config_toml).unwrap();
    assert_eq!(cfg.seed, 3);
    for (i, (a, t)) in rec.accel.iter().zip(&rec.tacho).enumerate() {
        let first = i as u64 * 4800;
        assert_eq!(a.first_sample_index, first);
        assert_eq!(t.first_sample_index, first);
        // stamps from the anchor: 100 ms per block exactly
        assert_eq!(
            a.header.stamp.to_nanos() as u64,
            anchor + i as u64 * 100_000_000
        );
        assert_eq!(a.header.stamp, t.header.stamp);
        assert_eq!(a.samples.len(), 4800);
        assert_eq!(a.unit, "m/s^2");
        for p in &t.pulse_sample_positions {
            assert!(*p >= first as f64 && *p < (first + 4800) as f64);
        }
    }
    // every message decodes from its embedded schema alone
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let s = m.channel.schema.as_ref().unwrap();
        let schema = Schema::parse(&s.name, &String::from_utf8_lossy(&s.data)).unwrap();
        schema.decode(&m.data).unwrap();
    }

    // refuses to overwrite without --force, and leaves the old bag intact
    let again = rigsim()
        .args(["simulate", "--seconds", "1", "--out"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(!again.status.success());
    let msg = String::from_utf8_lossy(&again.stderr);
    assert!(
        msg.contains("already exists") && msg.contains("--force"),
        "{msg}"
    );
    assert_eq!(std::fs::read(&bag).unwrap(), buf);
    let forced = rigsim()
        .args(["simulate", "--seconds", "0.2", "--force", "--out"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(forced.status.success());
}

#[test]
fn interrupted_simulation_leaves_a_finished_bag() {
    let dir = temp_dir("sigint");
    let bag = dir.path().join("long.mcap");
    let mut child = rigsim()
        .args(["simulate", "--seconds", "600", "--out"])
        .arg(&bag)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(2500));
    let pid = child.id().to_string();
    let st = Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert!(status.success(), "exit status {status:?}");
    let buf = std::fs::read(&bag).unwrap();
    let summary = mcap::Summary::read(&buf)
        .unwrap()
        .expect("finished: summary present");
    let n = summary.stats.unwrap().message_count;
    assert!(n >= 3, "some blocks were recorded: {n}");
    let rec = read_recording(&bag).unwrap();
    assert!(rec.truncated.is_none());
    assert_eq!(rec.accel.len(), rec.tacho.len());
}

#[test]
fn print_default_is_the_embedded_commented_config() {
    let out = rigsim()
        .args(["config", "--print-default"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text, DEFAULT_TOML);
    assert!(text.contains("# ") && text.contains("_n_per_m"));
    let parsed: RigConfig = toml::from_str(&text).unwrap();
    assert_eq!(parsed, RigConfig::default());
}

/// The `rosbag2` metadata records of an MCAP file, found through its summary's metadata
/// index as rosbag2's MCAP storage finds them.
fn rosbag2_records(path: &std::path::Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let buf = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let summary = mcap::Summary::read(&buf)
        .expect("a readable summary")
        .expect("a summary");
    summary
        .metadata_indexes
        .iter()
        .filter(|i| i.name == "rosbag2")
        .map(|i| mcap::read::metadata(&buf, i).expect("the record").metadata)
        .collect()
}

/// A single MCAP file carries the `rosbag2` metadata record that rosbag2's MCAP storage
/// writes (rosbag2_storage_mcap's `update_metadata`: record `rosbag2`, key
/// `serialized_metadata` with the YAML of the bag's BagMetadata, which Jazzy's reader takes
/// the bag's metadata from, and `ROS_DISTRO`, which earlier releases read): found, parsed,
/// and what it says is what the file holds. A recovered file carries one of its own; a
/// folder's split files carry `ROS_DISTRO` (their folder's metadata.yaml lists the bag).
#[test]
fn single_files_carry_the_rosbag2_metadata_record_and_it_says_what_they_hold() {
    use yaml_rust2::{Yaml, YamlLoader};
    let dir = temp_dir("rosbag2-record");
    let bag = dir.path().join("two.mcap");
    common::simulate(
        &bag,
        &[
            "--seconds",
            "2",
            "--set",
            "sensor=[{name=\"housing0\", location=\"bearing0\", frame_id=\"b0\"}]",
        ],
    );
    let recovered = dir.path().join("recovered.mcap");
    run_ok(rigsim().args(["bag", "recover"]).arg(&bag).arg(&recovered));
    for path in [&bag, &recovered] {
        let records = rosbag2_records(path);
        assert_eq!(records.len(), 1, "one rosbag2 record: {records:?}");
        let r = &records[0];
        assert_eq!(
            r.keys().map(|k| k.as_str()).collect::<Vec<_>>(),
            ["ROS_DISTRO", "serialized_metadata"]
        );
        assert_eq!(r["ROS_DISTRO"], "jazzy");
        let docs = YamlLoader::load_from_str(&r["serialized_metadata"]).expect("YAML");
        let y = &docs[0];
        // what the file holds, read independently of the record
        let buf = std::fs::read(path).expect("the file");
        let mut counts: std::collections::BTreeMap<String, (String, u64)> = Default::default();
        let (mut first, mut last, mut total) = (u64::MAX, 0u64, 0i64);
        let mut channels: std::collections::BTreeMap<String, std::sync::Arc<mcap::Channel>> =
            Default::default();
        for m in mcap::MessageStream::new(&buf).expect("MCAP") {
            let m = m.expect("a message");
            let ty = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            counts.entry(m.channel.topic.clone()).or_insert((ty, 0)).1 += 1;
            channels.insert(m.channel.topic.clone(), m.channel.clone());
            first = first.min(m.log_time);
            last = last.max(m.log_time);
            total += 1;
        }
        assert_eq!(y["version"].as_i64(), Some(8));
        assert_eq!(y["storage_identifier"].as_str(), Some("mcap"));
        assert_eq!(y["ros_distro"].as_str(), Some("jazzy"));
        assert_eq!(y["message_count"].as_i64(), Some(total));
        assert_eq!(
            y["starting_time"]["nanoseconds_since_epoch"].as_i64(),
            Some(first as i64)
        );
        assert_eq!(
            y["duration"]["nanoseconds"].as_i64(),
            Some((last - first) as i64)
        );
        let name = path.file_name().and_then(|n| n.to_str()).expect("a name");
        assert_eq!(
            y["relative_file_paths"],
            Yaml::Array(vec![Yaml::String(name.into())])
        );
        assert_eq!(y["files"][0]["path"].as_str(), Some(name));
        assert_eq!(y["files"][0]["message_count"].as_i64(), Some(total));
        let listed: std::collections::BTreeMap<String, (String, u64)> =
            y["topics_with_message_count"]
                .as_vec()
                .expect("topics")
                .iter()
                .map(|t| {
                    let m = &t["topic_metadata"];
                    let topic = m["name"].as_str().expect("name").to_string();
                    let c = &channels[&topic];
                    assert_eq!(m["serialization_format"].as_str(), Some("cdr"));
                    assert_eq!(
                        m["offered_qos_profiles"].as_str(),
                        c.metadata.get("offered_qos_profiles").map(|s| s.as_str()),
                        "{topic}"
                    );
                    assert_eq!(
                        m["type_description_hash"].as_str(),
                        c.metadata.get("topic_type_hash").map(|s| s.as_str()),
                        "{topic}"
                    );
                    (
                        topic,
                        (
                            m["type"].as_str().expect("type").to_string(),
                            t["message_count"].as_i64().expect("count") as u64,
                        ),
                    )
                })
                .collect();
        assert_eq!(listed, counts, "{}", path.display());
        assert_eq!(listed.len(), 4, "state, two accel topics, tacho");
    }
    // a folder's split files: ROS_DISTRO, as before
    let folder = dir.path().join("folder");
    run_ok(
        rigsim()
            .args([
                "simulate",
                "--seconds",
                "2",
                "--split-seconds",
                "1",
                "--out",
            ])
            .arg(&folder),
    );
    let splits: Vec<_> = std::fs::read_dir(&folder)
        .expect("the folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert!(splits.len() >= 2, "{splits:?}");
    for p in splits {
        let records = rosbag2_records(&p);
        assert_eq!(records.len(), 1, "{}", p.display());
        assert_eq!(
            records[0],
            std::collections::BTreeMap::from([("ROS_DISTRO".to_string(), "jazzy".to_string())])
        );
    }
}

/// `bag info` says what loads the rig: the gearbox's torque, the bearing bench's radial load
/// (its torque setting is not applied there).
#[test]
fn bag_info_gives_the_bench_its_radial_load_and_the_gearbox_its_torque() {
    let dir = temp_dir("info-load");
    for (name, config, want) in [
        ("gearbox.mcap", None, "load 100 N m"),
        (
            "bench.mcap",
            Some(common::root().join("configs/cwru-drive-end.toml")),
            "radial load 50 N",
        ),
    ] {
        let bag = dir.path().join(name);
        let mut sim = rigsim();
        sim.args(["simulate", "--seconds", "0.2", "--out"])
            .arg(&bag);
        if let Some(c) = &config {
            sim.arg("--config").arg(c);
        }
        run_ok(&mut sim);
        let out = run_ok(rigsim().args(["bag", "info"]).arg(&bag));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(want), "{name}: {text}");
    }
}
