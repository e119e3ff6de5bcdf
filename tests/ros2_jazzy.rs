//! The real-ROS tier: a stock ROS 2 Jazzy node (rclpy on rmw_fastrtps_cpp, from PyPI's
//! wheels, with msgs/rigsim_msgs built by colcon; scripts/setup makes target/ros) against
//! rigsim's nodes, in private network namespaces.

mod common;
use common::{bin, in_netns, root};
use rigsim::msgs::{AccelBlock, BearingAlarm, RigState, RosMessage, SpectralSlice, TachoBlock};
use serde_json::Value;
use std::path::PathBuf;

fn ros_ready() -> PathBuf {
    let ros = root().join("target/ros");
    assert!(
        ros.join(".ready").exists(),
        "{} missing: run scripts/setup (scripts/test does)",
        ros.display()
    );
    ros
}

fn scratch(name: &str) -> PathBuf {
    static D: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    D.get_or_init(|| common::shared_dir("ros2_jazzy"))
        .join(name)
}

/// `scripts/ros2-env python tests/py/rclpy_peer.py ARGS`, as a shell command.
fn peer(args: &str) -> String {
    py_peer("rclpy_peer.py", args)
}

/// `scripts/ros2-env python tests/py/SCRIPT ARGS`, as a shell command.
fn py_peer(script: &str, args: &str) -> String {
    format!(
        "{env} {py} {peer} {args}",
        env = root().join("scripts/ros2-env").display(),
        py = ros_ready().join("bin/python").display(),
        peer = root().join("tests/py").join(script).display(),
    )
}

/// `/parameter_events` (as the peers record it) announced KEY = VALUE from the simulator.
fn sim_announced(v: &Value, key: &str, value: &str) -> bool {
    v["parameter_events"].as_array().is_some_and(|e| {
        e.iter().any(|x| {
            x["name"] == key
                && x["string"] == value
                && x["node"]
                    .as_str()
                    .is_some_and(|n| n.ends_with("rigsim_sim"))
        })
    })
}

fn read_json(p: &PathBuf) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}: {text}", p.display()))
}

#[test]
fn colcon_hashes_equal_rigsims() {
    // rosidl writes each type's RIHS01 hash beside the built interface
    let share = ros_ready().join("msgs/install/rigsim_msgs/share/rigsim_msgs/msg");
    let ours = [
        ("AccelBlock", AccelBlock::type_hash()),
        ("TachoBlock", TachoBlock::type_hash()),
        ("RigState", RigState::type_hash()),
        ("SpectralSlice", SpectralSlice::type_hash()),
        ("BearingAlarm", BearingAlarm::type_hash()),
    ];
    for (name, h) in ours {
        let v = read_json(&share.join(format!("{name}.json")));
        let theirs = &v["type_hashes"][0]["hash_string"];
        assert_eq!(
            v["type_hashes"][0]["type_name"],
            format!("rigsim_msgs/msg/{name}")
        );
        assert_eq!(
            theirs,
            h.unwrap_or_else(|e| panic!("{e}")).as_str(),
            "{name}"
        );
    }
}

/// The stock types of the endpoints every node has through its client library (rosout,
/// parameter events, clock, the parameter services) hash as Jazzy's own build of them.
#[test]
fn the_nodes_own_endpoint_types_hash_as_jazzys() {
    let ours = rigsim::msgs::stock::endpoint_type_hashes().unwrap_or_else(|e| panic!("{e}"));
    assert!(ours.len() >= 9, "{ours:?}");
    for (name, h) in &ours {
        // pkg/msg/Type -> share/pkg/msg/Type.json (and srv alike), which lists the hash of
        // the type and of every type in it (a service's request and response among them)
        let file = name
            .trim_end_matches("_Request")
            .trim_end_matches("_Response");
        let v = read_json(&ros_ready().join("share").join(format!("{file}.json")));
        let theirs = v["type_hashes"]
            .as_array()
            .and_then(|l| l.iter().find(|e| e["type_name"] == name.as_str()))
            .unwrap_or_else(|| panic!("{file}.json lists no {name}"));
        assert_eq!(theirs["hash_string"], h.as_str(), "{name}");
    }
}

#[test]
fn a_jazzy_node_sees_the_simulator_and_the_diagnosis_as_ros_2_nodes() {
    let out = scratch("live.json");
    // the peer subscribes first and the simulator waits for it, so every block counts;
    // the diagnostic node joins a second later (the simulator waits for the first reader,
    // and RustDDS finds another RustDDS node sooner than Fast DDS finds it)
    let ready = scratch("live.ready");
    let _ = std::fs::remove_file(&ready);
    let script = format!(
        "PEER_READY_FILE={r} {peer} > {o} & P=$!; \
         for i in $(seq 300); do [ -f {r} ] && break; sleep 0.1; done; \
         (sleep 1; exec {b} diag --seconds 8 --idle-timeout 10 >/dev/null 2>&1) & D=$!; \
         {b} sim --seconds 10 --rate 2 --fault inner-localized --wait-for-subscriber 30 >/dev/null 2>&1; \
         wait $P; wait $D",
        b = bin(),
        peer = peer("/rig 100 60 /rig/rigsim_sim"),
        o = out.display(),
        r = ready.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    // every block, in order, stamps exactly anchor + index / rate
    let a = &v["accel"];
    assert_eq!(a["count"], 100, "{v}");
    assert_eq!(a["first"], 0, "{v}");
    assert_eq!(a["gaps"], 0, "{v}");
    assert_eq!(a["lengths"], serde_json::json!([4800]));
    assert_eq!(a["stamp_errors_ns"], 0, "{v}");
    assert_eq!(a["frames"], serde_json::json!(["bearing1_accel"]));
    // one pulse per revolution at 10 Hz
    assert_eq!(v["tacho"]["count"], 100);
    assert_eq!(v["tacho"]["pulses"], 100);
    // joined after a second of stream: the latched state still arrives
    assert_eq!(v["state"]["fault_kind"], "inner-localized", "{v}");
    // the alarm turns to the fault; every alarm's text opens with the verdict of its level
    let alarms = v["alarms"].as_array().expect("alarms");
    assert!(
        alarms
            .iter()
            .any(|x| x["level"] == 2 && x["verdict"] == "inner-localized"),
        "{v}"
    );
    for x in alarms {
        let msg = x["message"].as_str().unwrap();
        // an OK alarm describes the good level (a pending fault comes after it), a fault
        // alarm the fault
        assert_eq!(msg.starts_with("good"), x["level"] == 0, "{x}");
    }
    assert!(v["diagnostics"].as_u64().unwrap() >= 1, "{v}");
    assert!(
        v["rosout"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["name"] == "rigsim_diag"
                && r["msg"].as_str().unwrap().contains("inner-localized")),
        "{v}"
    );
    // the parameter services answer a Jazzy client
    let p = &v["parameters"];
    assert!(
        p["names"]
            .as_array()
            .is_some_and(|n| n.contains(&"use_sim_time".into())),
        "{v}"
    );
    assert_eq!(p["values"]["use_sim_time"]["type"], 1, "a bool: {v}");
    // at --rate 2 the simulator stamps simulated time and publishes /clock: use_sim_time
    assert_eq!(p["values"]["use_sim_time"]["bool"], true);
    // the graph: both nodes, each topic with one type, the QoS the README promises
    let g = &v["graph"];
    let nodes = g["nodes"].as_array().unwrap();
    for n in ["/rig/rigsim_sim", "/rig/rigsim_diag"] {
        assert!(nodes.contains(&n.into()), "{n}: {g}");
    }
    for (t, ty) in [
        ("/rig/accel", "rigsim_msgs/msg/AccelBlock"),
        ("/rig/tacho", "rigsim_msgs/msg/TachoBlock"),
        ("/rig/state", "rigsim_msgs/msg/RigState"),
        ("/rig/alarm", "rigsim_msgs/msg/BearingAlarm"),
        ("/rig/sc_slice", "rigsim_msgs/msg/SpectralSlice"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ("/rosout", "rcl_interfaces/msg/Log"),
        ("/clock", "rosgraph_msgs/msg/Clock"),
    ] {
        assert_eq!(g["topics"][t], serde_json::json!([ty]), "{t}: {g}");
    }
    let ends = |t: &str| g["endpoints"][t].as_array().unwrap().clone();
    // every endpoint belongs to a node: none to `_NODE_NAME_UNKNOWN_` (an endpoint no
    // node's ros_discovery_info lists, as ros2-client's /clock reader was)
    let mut endpoints = 0;
    for (t, list) in g["endpoints"].as_object().expect("endpoints") {
        for e in list.as_array().expect("a list") {
            endpoints += 1;
            assert!(
                e["node"]
                    .as_str()
                    .is_some_and(|n| !n.contains("_NODE_NAME_UNKNOWN_")),
                "{t}: an endpoint of no node: {e}"
            );
        }
    }
    assert!(endpoints >= 20, "{g}");
    // /clock as rclcpp has it: the simulator (use_sim_time true at --rate 2) publishes it
    // and subscribes to it, both as its own; the diagnostic node (use_sim_time false) has
    // no /clock endpoint
    let mut clock: Vec<String> = ends("/clock")
        .iter()
        .map(|e| e["node"].as_str().unwrap_or_default().to_string())
        .collect();
    clock.sort();
    assert_eq!(clock, ["/rig/rigsim_sim", "/rig/rigsim_sim"], "{g}");
    let sim_accel = ends("/rig/accel")
        .into_iter()
        .find(|e| e["node"] == "/rig/rigsim_sim")
        .expect("the simulator's accel writer");
    assert_eq!(sim_accel["reliability"], "RELIABLE");
    let state = ends("/rig/state")
        .into_iter()
        .find(|e| e["node"] == "/rig/rigsim_sim")
        .expect("the state writer");
    assert_eq!(state["durability"], "TRANSIENT_LOCAL");
    // Jazzy's own endpoint for the type announces the hash rigsim computes, and rigsim's
    // endpoints announce it too (not INVALID): writers and readers of both nodes
    let mine = ends("/rig/accel")
        .into_iter()
        .find(|e| e["node"] == "/jazzy_peer")
        .expect("the peer's reader");
    assert_eq!(mine["hash"], AccelBlock::type_hash().unwrap().as_str());
    for (t, hash) in [
        ("/rig/accel", AccelBlock::type_hash()),
        ("/rig/tacho", TachoBlock::type_hash()),
        ("/rig/state", RigState::type_hash()),
        ("/rig/alarm", BearingAlarm::type_hash()),
        ("/rig/sc_slice", SpectralSlice::type_hash()),
    ] {
        let hash = hash.unwrap();
        let ours: Vec<_> = ends(t)
            .into_iter()
            .filter(|e| e["node"] == "/rig/rigsim_sim" || e["node"] == "/rig/rigsim_diag")
            .collect();
        assert!(!ours.is_empty(), "{t}: {g}");
        for e in ours {
            assert_eq!(e["hash"], hash.as_str(), "{t}: {e}");
        }
    }
    // and no endpoint of theirs is INVALID: not the ones the client library makes for
    // itself (rosout, parameter events, clock), nor the parameter services' topics, whose
    // hash is the service's
    let stock = rigsim::msgs::stock::endpoint_type_hashes().unwrap_or_else(|e| panic!("{e}"));
    let is_ours = |e: &Value| {
        e["node"]
            .as_str()
            .is_some_and(|n| n.starts_with("/rig/rigsim"))
    };
    let mut checked = 0;
    for (t, list) in g["endpoints"].as_object().expect("endpoints") {
        for e in list.as_array().unwrap().iter().filter(|e| is_ours(e)) {
            assert!(
                e["hash"].as_str().is_some_and(|h| h.starts_with("RIHS01_")),
                "{t}: {e}"
            );
            if let Some(h) = stock.get(e["type"].as_str().unwrap_or_default()) {
                assert_eq!(e["hash"], h.as_str(), "{t}: {e}");
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 4,
        "rosout and parameter events of both nodes: {g}"
    );
    let services = g["services"].as_object().expect("services");
    assert!(
        services.len() >= 12,
        "six parameter services of each node: {g}"
    );
    for (svc, list) in services {
        let list = list.as_array().unwrap();
        let ours: Vec<_> = list.iter().filter(|e| is_ours(e)).collect();
        // the request reader and the reply writer (a Jazzy client's endpoints may be there
        // too); each announces its message's hash, as the Jazzy client's do
        assert_eq!(ours.len(), 2, "{svc}: {list:?}");
        for e in list {
            // the DDS name, pkg::srv::dds_::Type_Request_ (or _Response_)
            let service = e["type"]
                .as_str()
                .unwrap_or_default()
                .replace("::dds_::", "/")
                .replace("::", "/")
                .trim_end_matches('_')
                .to_string();
            let want = stock.get(&service).unwrap_or_else(|| panic!("{svc}: {e}"));
            assert_eq!(e["hash"], want.as_str(), "{svc}: {e}");
        }
    }
}

#[test]
fn a_jazzy_node_sees_a_replay_like_the_simulator() {
    let bag = scratch("replay.mcap");
    common::simulate(
        &bag,
        &[
            "--seconds",
            "4",
            "--fault",
            "outer-localized",
            "--seed",
            "3",
        ],
    );
    let out = scratch("replay.json");
    let script = format!(
        "{peer} > {o} & P=$!; {b} replay {bag} --rate 2 --wait-for-subscriber 30 >/dev/null 2>&1; wait $P",
        peer = peer("/rig 40 40"),
        o = out.display(),
        b = bin(),
        bag = bag.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    assert_eq!(v["accel"]["count"], 40, "{v}");
    assert_eq!(v["accel"]["first"], 0, "{v}");
    assert_eq!(v["accel"]["gaps"], 0, "{v}");
    assert_eq!(v["accel"]["stamp_errors_ns"], 0, "{v}");
    assert_eq!(v["tacho"]["count"], 40);
    assert_eq!(v["state"]["fault_kind"], "outer-localized", "{v}");
    assert_eq!(v["state"]["seed"], 3);
    assert_eq!(
        v["graph"]["topics"]["/rig/accel"],
        serde_json::json!(["rigsim_msgs/msg/AccelBlock"])
    );
}

#[test]
fn a_jazzy_clock_drives_a_rigsim_node_with_use_sim_time() {
    let out = scratch("clock.json");
    // the clock starts at 1e6 s (January 1970): far from the system clock's 2020s
    let script = format!(
        "{env} {py} {clock} /rig/rigsim_diag 1000000 14 > {o} & P=$!; \
         {b} diag --use-sim-time --seconds 8 --idle-timeout 10 >/dev/null 2>&1 & D=$!; \
         {b} sim --seconds 9 --fault inner-localized --wait-for-subscriber 30 >/dev/null 2>&1; \
         wait $D; wait $P",
        env = root().join("scripts/ros2-env").display(),
        py = ros_ready().join("bin/python").display(),
        clock = root().join("tests/py/rclpy_clock.py").display(),
        o = out.display(),
        b = bin(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    // one type on /clock: rigsim's spinner reads rosgraph_msgs/Clock like every ROS 2 node
    assert_eq!(
        v["clock_types"],
        serde_json::json!(["rosgraph_msgs/msg/Clock"]),
        "{v}"
    );
    assert_eq!(v["use_sim_time"], true, "{v}");
    let (lo, hi) = (
        v["clock_published"][0].as_f64().unwrap(),
        v["clock_published"][1].as_f64().unwrap(),
    );
    let lines = v["rosout"].as_array().expect("rosout");
    let alarm = lines
        .iter()
        .find(|l| {
            l["msg"]
                .as_str()
                .unwrap()
                .starts_with("alarm inner-localized")
        })
        .unwrap_or_else(|| panic!("no alarm line on /rosout: {v}"));
    // stamped by the peer's clock (within the ticks it published), not the system clock
    let t = alarm["stamp_s"].as_f64().unwrap();
    assert!(
        (lo..=hi).contains(&t),
        "stamp {t} outside the clock's [{lo}, {hi}]: {v}"
    );
}

/// `ros2 param set NODE use_sim_time true` on a running node subscribes it to /clock, the
/// reader listed as the node's, as rclcpp's TimeSource does. Before, a node without
/// simulated time has no /clock endpoint. Set false again, the reader stays the node's (never
/// one of no node; rclcpp deletes it, docs/upstream/ros2-client-clock-subscription.md).
#[test]
fn use_sim_time_set_at_run_time_subscribes_the_node_to_clock_and_back() {
    let out = scratch("sim_time.json");
    let script = format!(
        "{b} diag --seconds 60 --idle-timeout 60 >/dev/null 2>&1 & D=$!; \
         {env} {py} {peer} /rig/rigsim_diag 20 > {o}; kill $D; wait $D",
        b = bin(),
        env = root().join("scripts/ros2-env").display(),
        py = ros_ready().join("bin/python").display(),
        peer = root().join("tests/py/rclpy_sim_time.py").display(),
        o = out.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    assert_eq!(v["found"], true, "{v}");
    assert_eq!(v["before"], serde_json::json!([]), "{v}");
    assert_eq!(v["set_true"], serde_json::json!([true]), "{v}");
    assert_eq!(
        v["after_true"],
        serde_json::json!(["/rig/rigsim_diag"]),
        "{v}"
    );
    assert_eq!(v["set_false"], serde_json::json!([true]), "{v}");
    assert_eq!(
        v["after_false"],
        serde_json::json!(["/rig/rigsim_diag"]),
        "{v}"
    );
}

/// `ros2 param`'s way (rclpy's parameter services) drives the running rig: the changeable
/// keys are parameters with the config's names, an invalid value is refused with the rule as
/// its reason, and switching the fault on gives a new RigState (cause "parameter") and, from
/// the diagnostic node, the fault's alarm. The delay from the set to the alarm is the change's
/// wait for the next block the model has not reached (the model runs up to 8 blocks, 0.8 s,
/// ahead) plus the detection: a 5 s window re-analysed every second with a hysteresis of 2.
/// 15 s bounds it with room for a busy machine; the measured delays are printed.
#[test]
fn a_jazzy_client_sets_the_fault_of_the_running_rig() {
    let out = scratch("param.json");
    let script = format!(
        "{b} sim --seconds 40 >/dev/null 2>&1 & S=$!; \
         {b} diag --seconds 38 --idle-timeout 10 >/dev/null 2>&1 & D=$!; \
         {p} > {o}; \
         kill $S $D; wait $S $D",
        b = bin(),
        p = py_peer("rclpy_param.py", "/rig /rig/rigsim_sim outer-localized 25"),
        o = out.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap_or_else(|| panic!("{v}"))
        .iter()
        .filter_map(|n| n.as_str())
        .collect();
    for key in rigsim::config::CHANGEABLE_KEYS {
        assert!(names.contains(key), "{key} not declared: {names:?}");
    }
    let sets = v["sets"].as_array().unwrap_or_else(|| panic!("{v}"));
    assert_eq!(sets[0]["successful"], false, "{v}");
    assert!(
        sets[0]["reason"]
            .as_str()
            .is_some_and(|r| r.contains("between 1 and 60")),
        "{v}"
    );
    assert_eq!(sets[1]["successful"], false, "{v}");
    assert!(
        sets[1]["reason"]
            .as_str()
            .is_some_and(|r| r.contains("melted")),
        "{v}"
    );
    assert_eq!(sets[2]["successful"], true, "{v}");
    let set_at = v["set_at"].as_f64().unwrap_or_else(|| panic!("{v}"));
    let states = v["states"].as_array().unwrap_or_else(|| panic!("{v}"));
    let changed = states
        .iter()
        .find(|s| s["cause"] == "parameter")
        .unwrap_or_else(|| panic!("no state announced the change: {v}"));
    assert_eq!(changed["fault_kind"], "outer-localized");
    // the change lands on a block boundary
    let index = changed["valid_from_sample_index"].as_u64().unwrap_or(1);
    assert_eq!(index % 4800, 0, "{v}");
    let alarm = v["alarms"]
        .as_array()
        .and_then(|a| a.iter().find(|x| x["verdict"] == "outer-localized"))
        .unwrap_or_else(|| panic!("the alarm did not follow: {v}"));
    let state_s = changed["arrived"].as_f64().unwrap_or(0.0) - set_at;
    let alarm_s = alarm["arrived"].as_f64().unwrap_or(0.0) - set_at;
    eprintln!("live fault switch: state after {state_s:.2} s, alarm after {alarm_s:.2} s");
    assert!(
        alarm_s > 0.0 && alarm_s < 15.0,
        "alarm after {alarm_s} s: {v}"
    );
    // the change is on /parameter_events, from the simulator node
    assert!(sim_announced(&v, "fault.kind", "outer-localized"), "{v}");
    // nothing else changed: the speed set point was refused
    assert!(
        states
            .iter()
            .all(|s| s["cause"] != "parameter" || s["fault_kind"] == "outer-localized")
    );
}

/// The parameters follow the rig's timeline: an `[[event]]` that changes the fault at 6 s
/// shows in a stock client's `get_parameters` (before it, the start's value) and on
/// /parameter_events from the simulator node, as a live set does.
#[test]
fn a_jazzy_client_sees_the_parameters_follow_the_rigs_events() {
    let out = scratch("param_follow.json");
    let event = "event=[{at_s = 6.0, set = {\"fault.kind\" = \"outer-localized\"}}]";
    let script = format!(
        "{b} sim --seconds 30 --set '{event}' >/dev/null 2>&1 & S=$!; \
         {p} > {o}; \
         kill $S; wait $S",
        b = bin(),
        p = py_peer("rclpy_param_follow.py", "/rig/rigsim_sim fault.kind 14"),
        o = out.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    let values: Vec<&str> = v["values"]
        .as_array()
        .unwrap_or_else(|| panic!("{v}"))
        .iter()
        .filter_map(|x| x[1].as_str())
        .collect();
    let first = values.iter().position(|x| *x == "outer-localized");
    assert!(
        values.first() == Some(&"none") && first.is_some(),
        "the start's value, then the event's: {v}"
    );
    // once changed it stays changed
    assert!(
        values[first.unwrap_or(0)..]
            .iter()
            .all(|x| *x == "outer-localized"),
        "{v}"
    );
    assert!(sim_announced(&v, "fault.kind", "outer-localized"), "{v}");
}

/// Replies at and over the size of one UDP datagram reach a stock client, and so does every
/// reply after them: `get_parameters` answers for 1362 names (65 384 bytes, which with the
/// reply's 60 bytes of inline QoS, its related sample identity, no longer fit one datagram)
/// and 2000 names (96 KB), both sent as DATA_FRAG fragments that carry that inline QoS, each followed by a small one, and a set
/// whose 70 KB value (a request over one datagram) is refused with the rule as its reason.
/// Before the vendored RustDDS fixes (docs/upstream/rustdds-datafrag-inline-qos.md), Fast DDS
/// dropped every fragment of the 96 KB reply, the 65 KB one outgrew a datagram and was never
/// sent, and in both cases the client got no reply after it.
#[test]
fn a_jazzy_client_gets_replies_over_one_datagram_and_every_reply_after() {
    let out = scratch("large_reply.json");
    let counts = [1362, 2000];
    let script = format!(
        "{b} sim --seconds 40 >/dev/null 2>&1 & S=$!; \
         {env} {py} {peer} /rig/rigsim_sim {c} 70000 > {o}; \
         kill $S; wait $S",
        b = bin(),
        env = root().join("scripts/ros2-env").display(),
        py = ros_ready().join("bin/python").display(),
        peer = root().join("tests/py/rclpy_large_reply.py").display(),
        c = counts.map(|n| n.to_string()).join(","),
        o = out.display(),
    );
    let (ok, _, err) = in_netns(&script);
    assert!(ok, "{err}");
    let v = read_json(&out);
    let steps = v["steps"].as_array().unwrap_or_else(|| panic!("{v}"));
    let step = |what: &str| {
        steps
            .iter()
            .find(|s| s["what"] == what)
            .unwrap_or_else(|| panic!("no {what}: {v}"))
    };
    assert_eq!(step("warm-up get")["values"], 1, "{v}");
    for n in counts {
        assert_eq!(
            step(&format!("get {n}"))["values"],
            n,
            "no reply for {n} names: {v}"
        );
        assert_eq!(
            step(&format!("small get after {n}"))["values"],
            1,
            "no reply after the one for {n} names: {v}"
        );
    }
    let set = step("oversized set");
    assert_eq!(set["successful"], false, "{v}");
    let reason = set["reason"]
        .as_str()
        .unwrap_or_else(|| panic!("no refusal: {v}"));
    assert!(
        reason.contains("a value of 70000 bytes")
            && reason.len() <= rigsim::ros::params::MAX_REASON_BYTES,
        "{reason}"
    );
    assert_eq!(step("small get after the set")["values"], 1, "{v}");
}
