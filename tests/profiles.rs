//! The drive as an input: speed and load profiles, ripple, and timeline events, against
//! analytic cases.

mod common;
use common::*;
use rigsim::config::{Preset, RigConfig};
use rigsim::daq::Daq;
use std::f64::consts::PI;

fn with(over: &[&str]) -> RigConfig {
    let over: Vec<String> = over.iter().map(|s| s.to_string()).collect();
    RigConfig::from_layers(None, &over).unwrap_or_else(|e| panic!("{e}"))
}

/// Every tacho pulse of `seconds`, as fractional sample indices.
fn pulses(cfg: &RigConfig, seconds: f64) -> Vec<f64> {
    let mut daq = Daq::new(cfg).unwrap_or_else(|e| panic!("{e}"));
    let mut p = Vec::new();
    while (daq.next_sample_index() as f64) < seconds * cfg.daq.sample_rate_hz {
        let b = daq.next_block().unwrap_or_else(|e| panic!("{e}"));
        p.extend(b.tacho_positions);
    }
    p
}

/// Run-up 6 -> 18 Hz over 10 s: revolutions(t) = 6 t + 0.6 t^2, so pulse k (one per
/// revolution) is at t_k = (-6 + sqrt(36 + 2.4 k)) / 1.2. On the bench the tacho reads the
/// nominal rotation alone (no torsional DOF), so the pulses must sit at t_k: the only error
/// is the linear interpolation of a quadratic angle inside one internal step, ~1e-9 sample;
/// 1e-3 sample is the required bound.
#[test]
fn tacho_pulses_sit_at_the_integrated_shaft_angle() {
    let mut cfg = with(&["rig.speed_profile_hz=[[0, 6], [10, 18]]"]);
    cfg.rig.preset = Preset::BearingBench;
    cfg.fault.bearing = 0;
    cfg.daq.sensor_bearing = 0;
    let fs = cfg.daq.sample_rate_hz;
    let p = pulses(&cfg, 4.0);
    assert!(p.len() > 30, "{} pulses", p.len());
    let mut worst: f64 = 0.0;
    for (i, &pos) in p.iter().enumerate() {
        // revolution 0 is at t = 0 exactly, the first sample
        let k = i as f64;
        let t = (-6.0 + (36.0 + 2.4 * k).sqrt()) / 1.2;
        worst = worst.max((pos - t * fs).abs());
    }
    assert!(worst < 1e-3, "worst pulse error {worst} samples");
}

/// The gearbox's tacho (the pinion's actual angle) follows the run-up: the speed between two
/// pulses is the mean speed over that revolution, which on a linear ramp is the profile at
/// the revolution's middle. Past the speed controller's settling (its mode: sqrt(k / J) =
/// 2.2 Hz, damping ratio 0.7, so ~0.5 s) it must agree within 0.5 %. The steady lag of the
/// pinion behind the nominal rotation during the ramp is the inertial torque through the
/// drive's springs: alpha [J/k_sc + (J - J_m)/k_ms + (J - J_m - J_h)/k_c + (J - J_m - J_h -
/// J_f)/k_s] (J the whole train's inertia; each spring carries the inertia beyond it). It
/// must agree within 1 % (the mesh's torsional vibration and the controller's decaying
/// transient remain in the mean).
#[test]
fn the_tacho_follows_a_run_up_and_lags_by_the_inertial_torque() {
    let cfg = with(&["rig.speed_profile_hz=[[0, 6], [10, 18]]"]);
    let fs = cfg.daq.sample_rate_hz;
    let p = pulses(&cfg, 13.0);
    let mut worst: f64 = 0.0;
    for w in p.windows(2) {
        let mid_s = 0.5 * (w[0] + w[1]) / fs;
        if !(1.0..9.5).contains(&mid_s) {
            continue;
        }
        let measured = fs / (w[1] - w[0]);
        let expected = 6.0 + 1.2 * mid_s;
        worst = worst.max((measured / expected - 1.0).abs());
    }
    assert!(worst < 0.005, "worst speed error {:.3} %", 100.0 * worst);
    // lag = nominal angle at the pulse minus the pulse's angle (2 pi per revolution; the
    // static twist under load is common to both spans and cancels)
    let revs = |t: f64| {
        if t < 10.0 {
            6.0 * t + 0.6 * t * t
        } else {
            120.0 + 18.0 * (t - 10.0)
        }
    };
    // the pinion lags by far less than a revolution, so each pulse's revolution is the
    // nominal count rounded
    let lag = |lo: f64, hi: f64| {
        let v: Vec<f64> = p
            .iter()
            .filter(|&&x| (lo..hi).contains(&(x / fs)))
            .map(|&x| 2.0 * PI * (revs(x / fs) - revs(x / fs).round()))
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let ramp = lag(3.0, 9.0) - lag(11.5, 13.0);
    let d = &cfg.drive;
    let j = d.reflected_inertia_kg_m2(&cfg.gear);
    let (jm, jh, jf) = (
        d.motor_inertia_kg_m2,
        d.hub_inertia_kg_m2,
        d.flywheel_inertia_kg_m2,
    );
    let alpha = 2.0 * PI * 1.2;
    let expected = alpha
        * (j / d.speed_control_stiffness_nm_per_rad
            + (j - jm) / d.motor_shaft_stiffness_nm_per_rad
            + (j - jm - jh) / d.coupling_stiffness_nm_per_rad
            + (j - jm - jh - jf) / d.shaft_torsion_stiffness_nm_per_rad);
    assert!(
        (ramp / expected - 1.0).abs() < 0.01,
        "lag {ramp:.5} rad, expected {expected:.5} rad"
    );
}

/// An event lands on its sample: the fault switched on at 1.5 s leaves the signal before
/// sample 72 000 as it was without the event (up to the anti-alias filter's reach, 1 ms
/// before the change) and changes it after. Same config twice: the same samples.
#[test]
fn an_event_takes_effect_at_its_sample_and_runs_are_reproducible() {
    let base = with(&["daq.snr_db=200"]);
    let ev = with(&[
        "daq.snr_db=200",
        "event=[{at_s = 1.5, set = {\"fault.kind\" = \"outer-localized\"}}]",
    ]);
    let (a, _) = signal(&base, 2.5);
    let (b, _) = signal(&ev, 2.5);
    let (b2, _) = signal(&ev, 2.5);
    assert_eq!(b, b2, "the same timeline twice must give the same samples");
    let n = 72_000;
    let reach = 48; // 1 ms: the filter's half-length is 0.3 ms
    assert_eq!(
        a[..n - reach],
        b[..n - reach],
        "before the event nothing changes"
    );
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let diff: Vec<f64> = a[n..].iter().zip(&b[n..]).map(|(x, y)| y - x).collect();
    assert!(
        rms(&diff) > 0.1 * rms(&a[n..]),
        "after the event the fault shows: {} vs {}",
        rms(&diff),
        rms(&a[n..])
    );
}

/// A load step 100 -> 200 N m: the mean mesh force doubles, so the bearings' static loads
/// grow and the simulation stays finite and bounded; a profile the motor cannot drive is a
/// config error naming the rule.
#[test]
fn load_steps_run_and_impossible_drives_are_refused() {
    let cfg = with(&["rig.load_profile_nm=[[1, 100], [1.2, 200]]"]);
    let (x, _) = signal(&cfg, 2.0);
    assert!(x.iter().all(|v| v.is_finite()));
    let e = RigConfig::from_layers(None, &["rig.speed_profile_hz=[[0, 6], [0.01, 18]]".into()])
        .map(|_| ())
        .map_err(|e| e.to_string());
    let e = e.err().unwrap_or_default();
    assert!(e.contains("drive.max_motor_torque_nm"), "{e}");
    for bad in [
        "rig.speed_profile_hz=[[0, 6], [5, 80]]",
        "rig.speed_profile_hz=[[0, 0.5]]",
        "rig.speed_profile_hz=[[2, 6], [1, 8]]",
        "rig.load_profile_nm=[[0, -5]]",
        "rig.speed_ripple_percent=50",
    ] {
        let r = RigConfig::from_layers(None, &[bad.into()]);
        assert!(r.is_err(), "{bad} was accepted");
    }
}

/// The same config and timeline twice, under one file name: byte-identical bags. Each event is announced by a
/// RigState after the first, holding from the event's sample (the first at or after at_s:
/// 1.25 s at 48 kHz is sample 60 000; 2.000013 s rounds up to 96 001), with its cause and the
/// configuration in force (the speed ramp as a profile).
#[test]
fn a_timeline_gives_the_same_bag_twice_and_each_event_its_sample() {
    let dir = temp_dir("timeline");
    let args = [
        "--seconds",
        "3",
        "--start-time-ns",
        "0",
        "--set",
        "event=[{at_s = 1.25, set = {\"fault.kind\" = \"outer-localized\"}}, \
         {at_s = 2.000013, set = {\"rig.shaft_speed_hz\" = 11.0}}]",
    ];
    // the same file name in two folders: a single file's rosbag2 record names the file
    for sub in ["a", "b"] {
        std::fs::create_dir_all(dir.path().join(sub)).unwrap_or_else(|e| panic!("{e}"));
    }
    let a = simulate(&dir.path().join("a/run.mcap"), &args);
    let b = simulate(&dir.path().join("b/run.mcap"), &args);
    let (ba, bb) = (
        std::fs::read(&a).unwrap_or_default(),
        std::fs::read(&b).unwrap_or_default(),
    );
    assert!(!ba.is_empty());
    assert!(ba == bb, "the same timeline gave different bags");
    let rec = rigsim::bag::read_recording(&a).unwrap_or_else(|e| panic!("{e}"));
    let first = rec.state.unwrap_or_else(|| panic!("no state"));
    assert_eq!(
        (first.cause.as_str(), first.valid_from_sample_index),
        ("start", 0)
    );
    let ch: Vec<(String, u64, String)> = rec
        .changes
        .iter()
        .map(|s| {
            (
                s.cause.clone(),
                s.valid_from_sample_index,
                s.fault_kind.clone(),
            )
        })
        .collect();
    assert_eq!(
        ch,
        vec![
            ("event 0".to_string(), 60_000, "outer-localized".to_string()),
            ("event 1".to_string(), 96_001, "outer-localized".to_string()),
        ]
    );
    let st = &rec.changes[1];
    // from 10 Hz at the event's sample, at 2 Hz/s to 11 Hz: the profile from the change on
    // (the past is the run's), and the timeline only in the start's configuration
    let t0 = 96_001.0 / 48_000.0;
    assert_eq!(st.speed_profile_t_s.len(), 2, "{:?}", st.speed_profile_t_s);
    assert!((st.speed_profile_t_s[0] - t0).abs() < 1e-12);
    assert!((st.speed_profile_t_s[1] - (t0 + 0.5)).abs() < 1e-9);
    assert_eq!(st.speed_profile_hz, vec![10.0, 11.0]);
    let in_force = |s: &rigsim::msgs::RigState| {
        toml::from_str::<RigConfig>(&s.config_toml).unwrap_or_else(|e| panic!("{e}"))
    };
    assert_eq!(in_force(&first).event.len(), 2);
    assert!(in_force(st).event.is_empty());
    // the state is stamped at its sample
    assert_eq!(st.header.stamp.to_nanos(), (t0 * 1e9).round() as i64);
}
