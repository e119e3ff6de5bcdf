//! `--foxglove`: Foxglove's own WebSocket client library (@foxglove/ws-protocol, in the node
//! peer tests/node/foxglove_peer.cjs, installed by scripts/setup) connects to `sim`, `diag`
//! and `replay`, subscribes to every channel, and decodes every message with the schema the
//! channel advertised (ROS 2 `.msg` + CDR with @foxglove/rosmsg2-serialization, JSON against
//! its JSON Schema). What it received is checked against what the nodes recorded; a late
//! client gets the latched state; a stalled client delays neither publishing nor recording.
//! Everything runs inside a private loopback-only network namespace (scripts/netns).

mod common;
use common::{bin, in_netns, root};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// This file's scratch folder, shared by its tests.
fn tmp(name: &str) -> PathBuf {
    static D: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    D.get_or_init(|| common::shared_dir("foxglove")).join(name)
}

/// The node peer's command line (to append `--stall S` and a redirection to).
fn peer(args: &str) -> String {
    let modules = root().join("target/node/node_modules");
    assert!(
        modules.join("@foxglove/ws-protocol").exists(),
        "{} missing: run scripts/setup (scripts/test does)",
        modules.display()
    );
    format!(
        "NODE_PATH={} node {} --seconds 90 {args}",
        modules.display(),
        root().join("tests/node/foxglove_peer.cjs").display()
    )
}

fn read_json(p: &Path) -> Value {
    let s = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("{}: {e}: {s}", p.display()))
}

fn channels(v: &Value) -> &serde_json::Map<String, Value> {
    v["channels"]
        .as_object()
        .unwrap_or_else(|| panic!("no channels: {v}"))
}

/// Every channel decoded without an error; the ROS ones as ros2msg + CDR of `types`.
fn assert_decoded(v: &Value, types: &[(&str, &str)]) {
    for (topic, c) in channels(v) {
        assert_eq!(c["decode_errors"], 0, "{topic}: {c}");
        assert!(
            c["count"].as_u64().unwrap_or(0) > 0,
            "{topic} got nothing: {c}"
        );
    }
    for (topic, ty) in types {
        let c = &channels(v)[*topic];
        assert_eq!(c["encoding"], "cdr", "{topic}");
        assert_eq!(c["schema_encoding"], "ros2msg", "{topic}");
        assert_eq!(c["schema_name"], *ty, "{topic}");
    }
}

/// (first sample index, samples, sum of the samples) of each block a channel received.
fn blocks(v: &Value, topic: &str) -> Vec<(u64, u64, f64)> {
    channels(v)[topic]["blocks"]
        .as_array()
        .unwrap_or_else(|| panic!("{topic}: no blocks"))
        .iter()
        .map(|b| {
            (
                b[0].as_u64().unwrap_or(u64::MAX),
                b[1].as_u64().unwrap_or(0),
                b[2].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

/// The same, of blocks a node recorded.
fn recorded(bs: &[rigsim::msgs::AccelBlock]) -> Vec<(u64, u64, f64)> {
    bs.iter()
        .map(|b| {
            (
                b.first_sample_index,
                b.samples.len() as u64,
                b.samples.iter().map(|&x| x as f64).sum(),
            )
        })
        .collect()
}

/// Blocks equal: the same first sample indices and lengths, sums to the last digits (JSON
/// carries them as decimal text).
fn assert_same_blocks(got: &[(u64, u64, f64)], want: &[(u64, u64, f64)], what: &str) {
    let key = |b: &[(u64, u64, f64)]| b.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>();
    assert_eq!(key(got), key(want), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g.2 - w.2).abs() <= 1e-9 * w.2.abs().max(1.0),
            "{what}: block {} sums {} and {}",
            g.0,
            g.2,
            w.2
        );
    }
}

fn count(v: &Value, topic: &str) -> u64 {
    channels(v)
        .get(topic)
        .and_then(|c| c["count"].as_u64())
        .unwrap_or(0)
}

/// Messages per topic of an MCAP file.
fn topic_counts(bag: &Path) -> BTreeMap<String, Vec<Vec<u8>>> {
    let bytes = std::fs::read(bag).unwrap_or_else(|e| panic!("{}: {e}", bag.display()));
    let mut out: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a readable message");
        out.entry(m.channel.topic.clone())
            .or_default()
            .push(m.data.into_owned());
    }
    out
}

/// p99 lateness (ms) and late blocks from a sim's last line.
fn lateness(stderr: &str) -> (f64, u64) {
    let line = stderr
        .lines()
        .find(|l| l.contains("publication lateness"))
        .unwrap_or_else(|| panic!("no lateness line: {stderr}"));
    let after = |key: &str| -> &str {
        let i = line.find(key).unwrap_or_else(|| panic!("{key} in {line}"));
        line[i + key.len()..].trim_start()
    };
    let p99: f64 = after("p99")
        .split_whitespace()
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("p99 in {line}"));
    let late: u64 = line
        .split("; ")
        .find(|p| p.ends_with("late blocks"))
        .and_then(|p| p.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("late blocks in {line}"));
    (p99, late)
}

/// The topics a Foxglove layout's panels read (message paths start with the topic; a topic
/// has no '.').
fn layout_topics(v: &Value, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                match (k.as_str(), x) {
                    ("value" | "path" | "topicPath" | "topicToRender", Value::String(p))
                        if p.starts_with('/') =>
                    {
                        let topic = p.split(['.', '[']).next().unwrap_or(p);
                        out.insert(topic.to_string());
                    }
                    _ => layout_topics(x, out),
                }
            }
        }
        Value::Array(a) => a.iter().for_each(|x| layout_topics(x, out)),
        _ => {}
    }
}

const TWO_SENSORS: &str = "sensor=[{name=\"housing0\", location=\"bearing0\", frame_id=\"b0\"}]";

/// A client that joins a running `sim` gets the latched state it missed, then every block
/// from where it joined to the end, on each sensor's topic, decoded with the advertised
/// schemas, with the envelope view's points for each block; what it got is what the sim
/// recorded.
#[test]
fn a_late_client_gets_the_latched_state_and_every_block_after() {
    let (bag, out, err) = (tmp("sim.mcap"), tmp("sim.json"), tmp("sim.err"));
    let script = format!(
        "{b} sim --seconds 5 --foxglove --record {bag} --force --set '{TWO_SENSORS}' 2> {err} & S=$!; \
         sleep 1.5; {p} > {out}; wait $S",
        b = bin(),
        bag = bag.display(),
        err = err.display(),
        out = out.display(),
        p = peer(""),
    );
    let (ok, _, e) = in_netns(&script);
    let sim_err = std::fs::read_to_string(&err).unwrap_or_default();
    assert!(ok, "{e}\n{sim_err}");
    assert!(
        sim_err.contains("Foxglove view on ws://127.0.0.1:8765 (this machine only)"),
        "{sim_err}"
    );
    let v = read_json(&out);
    assert_eq!(v["server"], "rigsim sim", "{v}");
    assert_eq!(v["reason"], "closed by the server", "{v}");
    let topics: BTreeSet<&str> = channels(&v).keys().map(|s| s.as_str()).collect();
    assert_eq!(
        topics,
        BTreeSet::from([
            "/rig/accel",
            "/rig/accel/housing0",
            "/rig/tacho",
            "/rig/state",
            "/rig/view/accel",
            "/rig/view/accel/housing0",
        ]),
        "every topic the sim publishes, and the views"
    );
    assert_decoded(
        &v,
        &[
            ("/rig/accel", "rigsim_msgs/msg/AccelBlock"),
            ("/rig/accel/housing0", "rigsim_msgs/msg/AccelBlock"),
            ("/rig/tacho", "rigsim_msgs/msg/TachoBlock"),
            ("/rig/state", "rigsim_msgs/msg/RigState"),
        ],
    );
    let rec = rigsim::bag::read_recording(&bag).expect("the sim's recording");
    assert_eq!(rec.accel.len(), 50, "5 s of 0.1 s blocks");
    // the state was published before the client joined: it came from the latch
    let got = blocks(&v, "/rig/accel");
    assert!(
        got[0].0 >= 3 * 4800,
        "the client joined after the start: {:?}",
        got[0]
    );
    assert_eq!(count(&v, "/rig/state"), 1, "{v}");
    let state = &channels(&v)["/rig/state"]["last"];
    let st = rec.state.as_ref().expect("the recorded state");
    assert_eq!(state["fault_kind"], st.fault_kind.as_str());
    assert_eq!(state["shaft_speed_hz"].as_f64(), Some(st.shaft_speed_hz));
    assert_eq!(
        state["header"]["stamp"]["sec"].as_i64(),
        Some(st.header.stamp.sec as i64)
    );
    // from where it joined to the end: every block, as recorded, on each sensor's topic
    let housing = &rec
        .other_accel
        .iter()
        .find(|(t, _)| t == "/rig/accel/housing0")
        .expect("the second sensor in the bag")
        .1;
    for (topic, blocks_recorded) in [("/rig/accel", &rec.accel), ("/rig/accel/housing0", housing)] {
        let got = blocks(&v, topic);
        let want = recorded(blocks_recorded);
        let from = want
            .iter()
            .position(|b| b.0 == got[0].0)
            .unwrap_or_else(|| panic!("{topic}: {:?} not recorded", got[0]));
        assert_same_blocks(
            &got,
            &want[from..],
            &format!("{topic}: the blocks after joining"),
        );
        assert!(
            got.len() >= 25,
            "{topic}: joined within 2.5 s: {}",
            got.len()
        );
        let view = count(&v, &topic.replace("/rig/", "/rig/view/"));
        let points = rigsim::ros::foxglove::ENVELOPE_POINTS_PER_BLOCK as u64 * got.len() as u64;
        // the view's subscription may start a block before or after the stream's
        assert!(
            view.abs_diff(points) <= 2 * 25,
            "{topic}: {view} envelope points for {} blocks",
            got.len()
        );
    }
    assert_eq!(
        blocks(&v, "/rig/tacho").len(),
        got.len(),
        "a tacho block with every accel block"
    );
    let point = &channels(&v)["/rig/view/accel"]["last"];
    for k in ["t_s", "min", "max", "rms"] {
        assert!(point[k].is_number(), "{k}: {point}");
    }
}

/// `diag --foxglove`: residual, sc_slice, alarm and /diagnostics as ROS 2 channels, and the
/// views (residual envelope, envelope spectrum and SC slice as arrays, the alarm's level,
/// and the envelope of the accel it receives); a client connected from the start gets as
/// many of each as the diag recorded, the same.
#[test]
fn diag_serves_every_output_and_its_views() {
    let (dbag, out, derr, serr, ready) = (
        tmp("diag.mcap"),
        tmp("diag.json"),
        tmp("diag.err"),
        tmp("diag-sim.err"),
        tmp("diag.ready"),
    );
    let _ = std::fs::remove_file(&ready);
    // the sim starts once the client has subscribed: the views of every block the diag
    // receives reach it (a view is sent to whoever looks, and a loaded machine can connect
    // the client after the first blocks)
    let script = format!(
        "{b} diag --foxglove --window 3 --hop 1 --seconds 8 --record {dbag} --force > /dev/null 2> {derr} & D=$!; \
         {p} > {out} & P=$!; \
         i=0; while [ ! -e {ready} ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i+1)); done; \
         {b} sim --seconds 9 --fault inner-extended --wait-for-subscriber 20 2> {serr}; wait $D; wait $P",
        b = bin(),
        dbag = dbag.display(),
        derr = derr.display(),
        serr = serr.display(),
        out = out.display(),
        ready = ready.display(),
        p = peer(&format!("--ready {}", ready.display())),
    );
    let (ok, _, e) = in_netns(&script);
    let diag_err = std::fs::read_to_string(&derr).unwrap_or_default();
    assert!(ok, "{e}\n{diag_err}");
    let v = read_json(&out);
    assert_eq!(v["server"], "rigsim diag", "{v}");
    let topics: BTreeSet<&str> = channels(&v).keys().map(|s| s.as_str()).collect();
    assert_eq!(
        topics,
        BTreeSet::from([
            "/rig/residual",
            "/rig/sc_slice",
            "/rig/alarm",
            "/diagnostics",
            "/rig/view/accel",
            "/rig/view/residual",
            "/rig/view/sc_slice",
            "/rig/view/envelope_spectrum",
            "/rig/view/alarm",
        ]),
        "every topic the diag publishes, and the views"
    );
    assert_decoded(
        &v,
        &[
            ("/rig/residual", "rigsim_msgs/msg/AccelBlock"),
            ("/rig/sc_slice", "rigsim_msgs/msg/SpectralSlice"),
            ("/rig/alarm", "rigsim_msgs/msg/BearingAlarm"),
            ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ],
    );
    let bag = topic_counts(&dbag);
    let n = |t: &str| bag.get(t).map_or(0, |m| m.len() as u64);
    assert!(n("/rig/residual") >= 4, "windows at 3 .. 8 s: {bag:?}");
    for t in [
        "/rig/residual",
        "/rig/sc_slice",
        "/rig/alarm",
        "/diagnostics",
    ] {
        assert_eq!(count(&v, t), n(t), "{t}: received as recorded");
    }
    // the residual blocks themselves
    let residual: Vec<rigsim::msgs::AccelBlock> = bag["/rig/residual"]
        .iter()
        .map(|d| rigsim::msgs::from_cdr(d).expect("a residual block"))
        .collect();
    assert_same_blocks(
        &blocks(&v, "/rig/residual"),
        &recorded(&residual),
        "/rig/residual",
    );
    // a view per output
    let per = rigsim::ros::foxglove::ENVELOPE_POINTS_PER_BLOCK as u64;
    assert_eq!(count(&v, "/rig/view/residual"), per * n("/rig/residual"));
    assert_eq!(count(&v, "/rig/view/sc_slice"), n("/rig/sc_slice"));
    // and the input: the envelope of every accel block the diag received
    let received: u64 = diag_err
        .lines()
        .find_map(|l| l.strip_prefix("rigsim diag: received "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the diag's received samples: {diag_err}"));
    assert_eq!(received % 4800, 0, "{diag_err}");
    assert_eq!(count(&v, "/rig/view/accel"), per * (received / 4800));
    assert_eq!(count(&v, "/rig/view/envelope_spectrum"), n("/rig/sc_slice"));
    assert_eq!(count(&v, "/rig/view/alarm"), n("/rig/alarm"));
    let c = channels(&v);
    for t in ["/rig/view/sc_slice", "/rig/view/envelope_spectrum"] {
        let last = &c[t]["last"];
        let (f, l) = (&last["f_hz"]["length"], &last["level_db"]["length"]);
        assert!(f.as_u64().unwrap_or(0) > 10 && f == l, "{t}: {last}");
    }
    // the shipped layout plots only what this connection serves
    let layout = read_json(&root().join("docs/foxglove/rigsim-layout.json"));
    let mut used = BTreeSet::new();
    layout_topics(&layout["configById"], &mut used);
    assert!(used.len() >= 6, "{used:?}");
    for t in &used {
        assert!(
            topics.contains(t.as_str()),
            "the layout's {t} is not served: {topics:?}"
        );
    }
    let last_alarm: rigsim::msgs::BearingAlarm =
        rigsim::msgs::from_cdr(bag["/rig/alarm"].last().expect("an alarm")).expect("decodes");
    assert_eq!(
        c["/rig/view/alarm"]["last"]["level"].as_u64(),
        Some(last_alarm.level as u64)
    );
    assert_eq!(
        c["/rig/view/alarm"]["last"]["verdict"].as_str(),
        Some(last_alarm.verdict.as_str())
    );
    assert_eq!(
        c["/rig/alarm"]["last"]["verdict"].as_str(),
        Some(last_alarm.verdict.as_str())
    );
}

/// `replay --foxglove`: a client that connects while the replay waits for subscribers gets
/// every recorded block of each sensor, the tacho and the state.
#[test]
fn replay_serves_every_recorded_block() {
    let (bag, out, err) = (tmp("replay.mcap"), tmp("replay.json"), tmp("replay.err"));
    common::simulate(&bag, &["--seconds", "3", "--set", TWO_SENSORS]);
    let script = format!(
        "{p} > {out} & P=$!; {b} replay {bag} --rate 4 --foxglove --wait-for-subscriber 3 2> {err}; wait $P",
        b = bin(),
        bag = bag.display(),
        err = err.display(),
        out = out.display(),
        p = peer(""),
    );
    let (ok, _, e) = in_netns(&script);
    assert!(
        ok,
        "{e}\n{}",
        std::fs::read_to_string(&err).unwrap_or_default()
    );
    let v = read_json(&out);
    assert_eq!(v["server"], "rigsim replay", "{v}");
    assert_decoded(
        &v,
        &[
            ("/rig/accel", "rigsim_msgs/msg/AccelBlock"),
            ("/rig/accel/housing0", "rigsim_msgs/msg/AccelBlock"),
            ("/rig/tacho", "rigsim_msgs/msg/TachoBlock"),
            ("/rig/state", "rigsim_msgs/msg/RigState"),
        ],
    );
    let rec = rigsim::bag::read_recording(&bag).expect("the bag");
    assert_same_blocks(&blocks(&v, "/rig/accel"), &recorded(&rec.accel), "accel");
    assert_same_blocks(
        &blocks(&v, "/rig/accel/housing0"),
        &recorded(&rec.other_accel[0].1),
        "accel/housing0",
    );
    assert_eq!(count(&v, "/rig/tacho"), rec.tacho.len() as u64);
    assert_eq!(count(&v, "/rig/state"), 1);
}

/// A client that stops reading for 8 s (its socket buffers small, as on a slow link) loses
/// messages, dropped by the server, while the sim beside it keeps its pace: no late block,
/// p99 lateness as without the client (to the shared cores' noise), and a complete recording.
#[test]
fn a_stalled_client_delays_neither_publishing_nor_recording() {
    let sensors = "sensor=[{name=\"h2\", location=\"bearing0\", frame_id=\"b2\"}, \
                   {name=\"h3\", location=\"bearing0\", frame_id=\"b3\"}, \
                   {name=\"h4\", location=\"bearing0\", frame_id=\"b4\"}]";
    let (bag, out, free, stalled) = (
        tmp("stalled.mcap"),
        tmp("stalled.json"),
        tmp("free.err"),
        tmp("stalled.err"),
    );
    let script = format!(
        "echo '4096 16384 65536' > /proc/sys/net/ipv4/tcp_rmem && \
         echo '4096 16384 65536' > /proc/sys/net/ipv4/tcp_wmem && \
         {b} sim --seconds 12 --foxglove --set '{sensors}' 2> {free} && \
         {{ {p} > {out} & P=$!; \
         {b} sim --seconds 12 --foxglove --record {bag} --force --set '{sensors}' 2> {stalled}; wait $P; }}",
        b = bin(),
        bag = bag.display(),
        free = free.display(),
        stalled = stalled.display(),
        out = out.display(),
        p = peer("--stall 8"),
    );
    let (ok, _, e) = in_netns(&script);
    let (free, stalled) = (
        std::fs::read_to_string(&free).unwrap_or_default(),
        std::fs::read_to_string(&stalled).unwrap_or_default(),
    );
    assert!(ok, "{e}\n{free}\n{stalled}");
    let v = read_json(&out);
    assert!(v["stalled_ms"].as_u64().unwrap_or(0) >= 7900, "{v}");
    // the client really fell behind: the server dropped what it could not take
    let got = blocks(&v, "/rig/accel");
    let gaps = got.windows(2).filter(|w| w[1].0 != w[0].0 + 4800).count();
    assert!(
        got.len() < 110 && gaps >= 1,
        "the stalled client got {} blocks with {gaps} gaps",
        got.len()
    );
    assert_eq!(channels(&v)["/rig/accel"]["decode_errors"], 0);
    // the sim did not wait for it
    let (p99_free, late_free) = lateness(&free);
    let (p99_stalled, late_stalled) = lateness(&stalled);
    eprintln!(
        "p99 lateness without a client {p99_free:.3} ms, with a stalled client {p99_stalled:.3} ms"
    );
    assert_eq!((late_free, late_stalled), (0, 0), "{free}\n{stalled}");
    // a sim that waited for the stalled client would fall whole blocks (100 ms each) behind
    // within the 8 s stall; a few ms either way is the shared cores (the file's other tests
    // run beside this one), which the pacing bench, not this test, measures
    assert!(
        p99_stalled <= p99_free + 20.0,
        "p99 {p99_stalled} ms with the stalled client, {p99_free} ms without"
    );
    // and recorded everything
    let rec = rigsim::bag::read_recording(&bag).expect("the recording");
    assert_eq!(rec.accel.len(), 120);
    assert_eq!(rec.other_accel.len(), 3);
    for (t, b) in &rec.other_accel {
        assert_eq!(b.len(), 120, "{t}");
    }
}

/// A port in use and an address that is not one are said plainly, before anything starts.
#[test]
fn bad_addresses_and_ports_in_use_are_clear_errors() {
    let out = common::rigsim()
        .args(["sim", "--seconds", "1", "--foxglove", "localhost"])
        .output()
        .expect("rigsim runs");
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        e.contains("--foxglove") && e.contains("IP:PORT") && !e.contains("panicked"),
        "{e}"
    );
    let err = tmp("in-use.err");
    let script = format!(
        "{b} sim --seconds 4 --foxglove 127.0.0.1:8790 2>/dev/null & S=$!; sleep 1; \
         {b} diag --foxglove 8790 --seconds 1 2> {err}; echo \"exit $?\" >> {err}; wait $S",
        b = bin(),
        err = err.display()
    );
    let (ok, _, e) = in_netns(&script);
    assert!(ok, "{e}");
    let said = std::fs::read_to_string(&err).unwrap_or_default();
    assert!(
        said.contains("--foxglove 127.0.0.1:8790: the port is in use")
            && said.contains("--foxglove 127.0.0.1:8791")
            && said.contains("exit 1")
            && !said.contains("panicked"),
        "{said}"
    );
}
