//! The spall size (docs/spall-size.md): the estimate against the simulated truth on seeds
//! the method was not tuned on (tuned on 3601-3602), no size where there is no spall, and
//! a growing spall tracked live with its limit warning.

mod common;

use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;
use rigsim::diag::live::{DiagEvent, LiveDiagnosis, LiveOptions};
use rigsim::diag::{Analyzer, GearTeeth, Signal, Thresholds, size};
use rigsim::rig::BearingGeometry;

fn cfg(seed: u64, kind: FaultKind, shaft_hz: f64, width_mm: f64) -> RigConfig {
    let mut c = common::config(kind, seed);
    c.fault.spall_width_m = width_mm * 1e-3;
    c.rig.shaft_speed_hz = shaft_hz;
    c
}

/// The size `diagnose` gives `seconds` of the first sensor of `c` (in process).
fn estimate(c: &RigConfig, seconds: f64) -> size::SpallSize {
    let (x, _) = common::signal(c, seconds);
    let geom = BearingGeometry::from_config(&c.bearing);
    let signal = Signal {
        samples: x,
        sample_rate_hz: c.daq.sample_rate_hz,
        shaft_speed_hz: c.rig.shaft_speed_hz,
        band_top_hz: None,
        orders: geom.orders(),
        gears: GearTeeth::of(c),
    };
    let mut analyzer = Analyzer::new(Thresholds::default());
    let a = analyzer.analyse(&signal).unwrap_or_else(|e| panic!("{e}"));
    let res = &a.separation.residual[a.separation.valid_from..];
    size::estimate(
        analyzer.plans(),
        res,
        c.daq.sample_rate_hz,
        c.rig.shaft_speed_hz,
        a.verdict,
        Some(&geom),
    )
}

#[test]
fn sizes_hold_on_seeds_not_tuned_on() {
    use FaultKind::{InnerLocalized as I, OuterLocalized as O};
    // ten cases over the range (48 kHz, 6-20 Hz, 0.6-3 mm), seeds 5101-5110; 5 s records
    // (the live window). The longer sweep: examples/spall_size_sweep.rs
    let cases = [
        (5101, I, 6.0, 0.6),
        (5102, O, 6.0, 3.0),
        (5103, I, 10.0, 1.2),
        (5104, O, 10.0, 0.6),
        (5105, I, 20.0, 3.0),
        (5106, O, 20.0, 0.6),
        (5107, I, 14.0, 2.0),
        (5108, O, 8.0, 1.5),
        (5109, I, 17.0, 0.9),
        (5110, O, 12.0, 2.5),
    ];
    let mut inside = 0;
    let mut rows = Vec::new();
    for (seed, kind, shaft, width_mm) in cases {
        let s = estimate(&cfg(seed, kind, shaft, width_mm), 5.0);
        let truth = width_mm * 1e-3;
        let (Some(w), Some([lo, hi])) = (s.size_m, s.size_interval_m) else {
            panic!(
                "{seed} {kind:?} {shaft} Hz {width_mm} mm: no size: {:?}",
                s.reason
            );
        };
        // the bar: 20 %, or 0.1 mm for the smallest spalls
        assert!(
            (w - truth).abs() <= (0.2 * truth).max(1e-4),
            "{seed} {kind:?} {shaft} Hz {width_mm} mm: estimated {:.3} mm",
            w * 1e3
        );
        inside += (lo <= truth && truth <= hi) as usize;
        rows.push(format!(
            "{seed} {kind:?} {shaft} Hz {width_mm} mm: {:.3} ({:.3}-{:.3}) mm",
            w * 1e3,
            lo * 1e3,
            hi * 1e3
        ));
    }
    eprintln!("{}", rows.join("\n"));
    assert!(
        inside >= 9,
        "the truth in {inside} of 10 intervals:\n{}",
        rows.join("\n")
    );
}

#[test]
fn diagnose_sizes_a_spall_and_no_other_fault() {
    let d = common::temp_dir("size");
    let run = |name: &str, args: &[&str]| -> serde_json::Value {
        let bag = d.path().join(format!("{name}.mcap"));
        let mut a = vec!["--seconds", "4", "--seed", "5301"];
        a.extend_from_slice(args);
        common::simulate(&bag, &a);
        let out = d.path().join(name);
        common::run_ok(
            common::rigsim()
                .args(["diagnose", "--out"])
                .arg(&out)
                .arg(&bag),
        );
        let text = std::fs::read_to_string(out.join("summary.json"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let txt = std::fs::read_to_string(out.join("summary.txt"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let v: serde_json::Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        if v["findings"]
            .as_array()
            .is_some_and(|f| f.iter().any(|f| f["size_m"].is_number()))
        {
            assert!(txt.contains("spall size: "), "{name}: {txt}");
        }
        v
    };
    let spall = run(
        "outer",
        &[
            "--fault",
            "outer-localized",
            "--set",
            "fault.spall_width_m=1.6e-3",
        ],
    );
    let f = &spall["findings"][0];
    assert_eq!(f["fault"], "outer-localized", "{spall}");
    let w = f["size_m"].as_f64().unwrap_or_else(|| panic!("{f}"));
    assert!((w - 1.6e-3).abs() <= 0.2 * 1.6e-3, "{f}");
    let iv = f["size_interval_m"]
        .as_array()
        .unwrap_or_else(|| panic!("{f}"));
    assert!(iv[0].as_f64() < Some(w) && Some(w) < iv[1].as_f64(), "{f}");
    assert!(f["size_reason"].is_null(), "{f}");
    // good bearings: no finding at all; an extended fault and a tooth crack: findings
    // without a size, each with its reason
    let good = run("good", &["--fault", "none"]);
    assert_eq!(good["findings"].as_array().map(Vec::len), Some(0), "{good}");
    for (name, fault, why) in [
        ("extended", "inner-extended", "extended fault"),
        ("crack", "tooth-crack", "tooth fault"),
    ] {
        let v = run(name, &["--fault", fault]);
        let findings = v["findings"].as_array().unwrap_or_else(|| panic!("{v}"));
        assert!(!findings.is_empty(), "{name}: {v}");
        for f in findings {
            assert!(f["size_m"].is_null(), "{name}: {f}");
            let reason = f["size_reason"].as_str().unwrap_or_default();
            assert!(reason.contains(why), "{name}: {f}");
        }
    }
}

#[test]
fn a_growing_spall_is_tracked_live_and_its_limit_warned() {
    // 1 mm at onset growing 1 %/s over 60 s: 10 um/s (36 mm/h); the limit 1.4 mm is
    // crossed at t = 40 s. Outer race, 10 Hz, seed 5201; the node's default 5 s windows
    // every second, fed in process as the node feeds them
    let mut c = cfg(5201, FaultKind::OuterLocalized, 10.0, 1.0);
    c.fault.growth_per_s = 0.01;
    let mut o = LiveOptions::new(5.0, 1.0).unwrap_or_else(|e| panic!("{e}"));
    o.size_limit_m = Some(1.4e-3);
    let mut d: LiveDiagnosis<u8> = LiveDiagnosis::new(o, None);
    d.on_state(&rigsim::stream::rig_state(&c, 0));
    let mut daq = Daq::new(&c).unwrap_or_else(|e| panic!("{e}"));
    let blocks = (60.0 * c.daq.sample_rate_hz / c.daq.block_size as f64) as usize;
    let (mut warned_at, mut last_rate, mut sizes) = (None, None, 0);
    for _ in 0..blocks {
        let b = daq.next_block().unwrap_or_else(|e| panic!("{e}"));
        let m = rigsim::stream::block_messages(&c, 0, &b);
        d.on_tacho(&m.tacho);
        for a in &m.accel {
            d.on_accel(1, a);
        }
        while let Some(out) = d.poll() {
            let out = out.unwrap_or_else(|e| panic!("{e}"));
            let st = &out.diagnostics.status[0];
            let get = |k: &str| {
                st.values
                    .iter()
                    .find(|v| v.key == k)
                    .map(|v| v.value.clone())
            };
            if get("spall_size_mm").is_some_and(|v| v.parse::<f64>().is_ok()) {
                sizes += 1;
                assert!(get("spall_size_low_mm").is_some() && get("spall_size_high_mm").is_some());
            }
            if let (Some(r), Some(lo), Some(hi)) = (
                get("spall_growth_mm_per_h"),
                get("spall_growth_low_mm_per_h"),
                get("spall_growth_high_mm_per_h"),
            ) {
                let p = |s: String| s.parse::<f64>().unwrap_or(f64::NAN);
                last_rate = Some((p(r), p(lo), p(hi)));
                assert!(get("spall_time_to_limit_s").is_some(), "{:?}", st.values);
            }
            for e in &out.events {
                if let DiagEvent::SizeLimit { t_s, .. } = e {
                    assert!(warned_at.is_none(), "warned twice");
                    warned_at = Some(*t_s);
                }
            }
        }
    }
    assert!(sizes >= 45, "{sizes} windows sized");
    let (rate, lo, hi) = last_rate.unwrap_or_else(|| panic!("no growth rate"));
    // the bar: within 25 % of the true 36 mm/h
    assert!((rate - 36.0).abs() <= 9.0, "{rate} mm/h ({lo}-{hi})");
    assert!(lo < rate && rate < hi, "{rate} ({lo}-{hi})");
    let at = warned_at.unwrap_or_else(|| panic!("no limit warning"));
    eprintln!(
        "growth {rate:.1} mm/h ({lo:.1}-{hi:.1}), warned at {at:.1} s, {sizes} windows sized"
    );
    assert!(
        (at - 40.0).abs() <= 10.0,
        "warned at {at} s, the truth crossed at 40 s"
    );
}

#[test]
fn a_bad_size_limit_is_refused_by_name() {
    // refused while parsing the command line, before any socket is opened
    for bad in ["nan", "inf", "0", "-1", "1e9", "wide"] {
        let out = common::rigsim()
            .arg("diag")
            .arg(format!("--size-limit-mm={bad}"))
            .args(["--seconds", "1"])
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!out.status.success(), "{bad}: accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--size-limit-mm") && err.contains("spall width in mm"),
            "{bad}: {err}"
        );
        assert!(!err.contains("panicked"), "{bad}: {err}");
    }
}

#[test]
fn the_diag_node_publishes_the_size_in_diagnostics() {
    // the nodes over DDS, in a private network namespace: a 1.2 mm outer-race spall, the
    // size key/values of every recorded /diagnostics status within the 20 %
    let d = common::temp_dir("size-node");
    let (out, rec) = (d.path().join("ev.jsonl"), d.path().join("d.mcap"));
    let script = format!(
        "{b} diag --idle-timeout 4 --size-limit-mm 2.5 --record {r} --force > {o} & D=$!; \
         {b} sim --seconds 10 --rate 2 --seed 5401 --fault outer-localized \
         --set fault.spall_width_m=1.2e-3 --wait-for-subscriber 5 >/dev/null 2>&1; wait $D",
        b = common::bin(),
        o = out.display(),
        r = rec.display()
    );
    let (ok, _, err) = common::in_netns(&script);
    assert!(ok, "{err}");
    let buf = std::fs::read(&rec).unwrap_or_else(|e| panic!("{e}"));
    let mut sized = 0;
    for m in mcap::MessageStream::new(&buf).unwrap_or_else(|e| panic!("{e}")) {
        let m = m.unwrap_or_else(|e| panic!("{e}"));
        if m.channel.topic != "/diagnostics" {
            continue;
        }
        let a: rigsim::msgs::DiagnosticArray =
            rigsim::msgs::from_cdr(&m.data).unwrap_or_else(|e| panic!("{e}"));
        for st in &a.status {
            let get = |k: &str| {
                st.values
                    .iter()
                    .find(|v| v.key == k)
                    .and_then(|v| v.value.parse::<f64>().ok())
            };
            if let (Some(w), Some(lo), Some(hi)) = (
                get("spall_size_mm"),
                get("spall_size_low_mm"),
                get("spall_size_high_mm"),
            ) {
                sized += 1;
                assert!((w - 1.2).abs() <= 0.24, "{w} mm ({lo}-{hi})");
                assert!(lo < w && w < hi, "{w} mm ({lo}-{hi})");
            }
        }
    }
    assert!(sized >= 1, "no sized /diagnostics: {err}");
}
