//! Independent peers: a Python subscriber on Eclipse Cyclone DDS receives every accel block
//! (types written from msgs/), and bags are decoded completely by rosbags and by mcap +
//! mcap-ros2-support from their embedded schemas. The Python environment is installed by
//! scripts/setup (target/py); DDS runs inside a private network namespace.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
    let p = root().join("target/py/bin/python");
    assert!(
        p.exists(),
        "{} missing: run scripts/setup (scripts/test does)",
        p.display()
    );
    p
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigsim-py-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn read_bag(bag: &Path) -> serde_json::Value {
    let out = Command::new(python())
        .arg(root().join("tests/py/read_bag.py"))
        .arg(bag)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn cyclone_dds_receives_every_accel_block() {
    let out = tmp("cyclone.json");
    let script = format!(
        "{py} {sub} /rig/accel 14 > {o} & P=$!; {b} sim --seconds 6 --wait-for-subscriber 10; wait $P",
        py = python().display(),
        sub = root().join("tests/py/cyclone_sub.py").display(),
        o = out.display(),
        b = env!("CARGO_BIN_EXE_rigsim"),
    );
    let st = Command::new(root().join("scripts/netns"))
        .args(["sh", "-c", &script])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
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
    let st = Command::new(env!("CARGO_BIN_EXE_rigsim"))
        .args(["simulate", "--seconds", "1", "--force", "--out"])
        .arg(&bag)
        .status()
        .unwrap();
    assert!(st.success());
    // a bag recorded by the live node and ended by SIGINT
    let live = tmp("live.mcap");
    let script = format!(
        "{b} sim --record {l} --force & S=$!; sleep 3; kill -INT $S; wait $S",
        b = env!("CARGO_BIN_EXE_rigsim"),
        l = live.display()
    );
    let st = Command::new(root().join("scripts/netns"))
        .args(["sh", "-c", &script])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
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
    }
}
