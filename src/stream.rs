//! The output stream as messages, pure: topic names under a namespace, stamps from one
//! anchor, the `RigState` ground truth, and one `AccelBlock` per sensor plus one
//! `TachoBlock` per block. `simulate`, `sim` and `replay` all speak through here, so a
//! recording and a live stream carry the same bytes.
//!
//! ```
//! use rigsim::{config::RigConfig, daq::Daq, stream};
//! let cfg = RigConfig::default();
//! let mut daq = Daq::new(&cfg).expect("the defaults are valid");
//! let msgs = stream::block_messages(&cfg, 0, &daq.next_block().expect("finite"));
//! assert_eq!(msgs.accel.len(), 1);
//! assert_eq!(stream::accel_topics(&cfg, "/rig"), ["/rig/accel"]);
//! ```

use crate::config::FaultKind;
use crate::config::RigConfig;
use crate::daq::Block;
use crate::msgs::{AccelBlock, Header, RigState, TachoBlock, Time};
use crate::rig::BearingGeometry;
use crate::rig::fault::FaultSize;
use crate::timeline::{Cause, Change};

/// Unit of the acceleration samples.
pub const ACCEL_UNIT: &str = "m/s^2";

/// A namespace that is not a ROS 2 namespace.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("namespace `{0}`: must start with '/' and contain only letters, digits, '_' and '/'")]
pub struct NamespaceError(pub String);

/// Topic `name` under `namespace` (an absolute name is taken as it is).
pub fn topic(namespace: &str, name: &str) -> String {
    if name.starts_with('/') {
        return name.to_string();
    }
    let ns = namespace.trim_end_matches('/');
    format!("{ns}/{name}")
}

pub fn check_namespace(ns: &str) -> Result<(), NamespaceError> {
    let ok = ns.starts_with('/')
        && ns
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
        && !ns.contains("//");
    if ok {
        Ok(())
    } else {
        Err(NamespaceError(ns.into()))
    }
}

/// The topics, relative to the namespace.
pub const STATE: &str = "state";
pub const TACHO: &str = "tacho";
const ACCEL: &str = "accel";

/// Relative topic of sensor `channel`: the first sensor publishes on `accel` (what every
/// existing user and bag knows), each further one on `accel/<sensor name>`.
pub fn accel_topic(channel: usize, sensor_name: &str) -> String {
    channel_topic(ACCEL, channel, sensor_name)
}

/// Relative topic of what is published per sensor (`accel`, and the diagnostic node's
/// `residual` and `sc_slice`): `base` for the first sensor, `base/<sensor name>` for each
/// further one.
pub fn channel_topic(base: &str, channel: usize, sensor_name: &str) -> String {
    if channel == 0 {
        base.to_string()
    } else {
        format!("{base}/{sensor_name}")
    }
}

/// The absolute accel topics of a configuration, in channel order.
pub fn accel_topics(cfg: &RigConfig, namespace: &str) -> Vec<String> {
    cfg.sensors()
        .iter()
        .enumerate()
        .map(|(k, s)| topic(namespace, &accel_topic(k, &s.name)))
        .collect()
}

/// Stamp of sample `index` for a stream whose sample 0 is at `anchor_ns`.
pub fn stamp_ns(anchor_ns: u64, index: u64, sample_rate_hz: f64) -> u64 {
    anchor_ns + (index as f64 / sample_rate_hz * 1e9).round() as u64
}

/// What a run really is: the labels of a recording. `RigState` and a dataset's manifest are
/// both made from this, so they cannot disagree. `RigState` carries the configuration in
/// force ([`ground_truth`]); a manifest row says what the recording holds
/// ([`recording_truth`]): the two differ only for a fault that never starts within the
/// recording, which the manifest labels `none`.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// `none` or a [`crate::config::FaultKind`] name
    pub fault_kind: &'static str,
    /// the first fault's component: `none`, `bearing0` .. `bearing3`, `pinion` or `gear`
    pub fault_component: String,
    pub fault_bearing: u8,
    pub fault_onset_s: f64,
    /// the first sample at or after the onset (the model's sample n is at n / fs); `None`
    /// for good bearings
    pub fault_onset_sample_index: Option<u64>,
    pub fault_size_m: f64,
    pub fault_depth_m: f64,
    pub fault_roughness_rms_m: f64,
    pub fault_growth_per_s: f64,
    pub shaft_speed_hz: f64,
    pub load_torque_nm: f64,
    pub sample_rate_hz: f64,
    pub seed: u64,
}

/// The ground truth of a configuration.
pub fn ground_truth(cfg: &RigConfig) -> GroundTruth {
    let f = &cfg.fault;
    let size = FaultSize::of(f, &BearingGeometry::from_config(&cfg.bearing));
    let faulty = f.kind.is_fault();
    GroundTruth {
        fault_kind: f.kind.as_str(),
        fault_component: match f.kind {
            FaultKind::None => "none".into(),
            k if k.is_gear() => f.gear.as_str().into(),
            _ => format!("bearing{}", f.bearing),
        },
        fault_bearing: f.bearing as u8,
        fault_onset_s: f.onset_s,
        fault_onset_sample_index: faulty
            .then(|| crate::timeline::first_sample_at(f.onset_s, cfg.daq.sample_rate_hz)),
        fault_size_m: size.size_m,
        fault_depth_m: size.depth_m,
        fault_roughness_rms_m: size.roughness_rms_m,
        fault_growth_per_s: f.growth_per_s,
        shaft_speed_hz: set_point(cfg.speed_profile_hz(), cfg.rig.shaft_speed_hz, 0.0),
        load_torque_nm: set_point(cfg.load_profile_nm(), cfg.rig.load_torque_nm, 0.0),
        sample_rate_hz: cfg.daq.sample_rate_hz,
        seed: cfg.seed,
    }
}

/// The labels of a recording `seconds` long: the fault the recording really holds. The
/// first configuration in force (the start's, then each `[[event]]` change's) whose fault's
/// onset falls before the end of its stretch and of the recording gives the fault labels,
/// with that onset (a fault an event switches on starts at the event). A fault whose onset
/// is at or past the recording's end, however large, is absent from it: the labels are
/// `none` (its size 0, no onset sample; `fault_onset_s` stays the configured onset). Speed,
/// load, rate and seed are the start's.
pub fn recording_truth(cfg: &RigConfig, seconds: f64) -> GroundTruth {
    let fs = cfg.daq.sample_rate_hz;
    // the recording's samples, as the writer counts them: every n with n / fs < seconds
    let end = first_sample_at_f64(seconds, fs);
    let changes = crate::timeline::events(cfg).unwrap_or_default();
    let stretches =
        std::iter::once((0u64, cfg)).chain(changes.iter().map(|c| (c.sample_index, &c.config)));
    let starts: Vec<u64> = changes.iter().map(|c| c.sample_index).collect();
    for (k, (_, c)) in stretches.enumerate() {
        let stop = starts.get(k).map_or(end, |&s| (s as f64).min(end));
        let onset = c.fault.onset_s * fs;
        // compared as floats: an onset of 1e308 s must not saturate a sample index
        if c.fault.kind.is_fault()
            && onset.is_finite()
            && first_sample_at_f64(c.fault.onset_s, fs) < stop
        {
            let mut g = ground_truth(c);
            let start = ground_truth(cfg);
            g.shaft_speed_hz = start.shaft_speed_hz;
            g.load_torque_nm = start.load_torque_nm;
            return g;
        }
    }
    let mut healthy = cfg.clone();
    healthy.fault.kind = FaultKind::None;
    ground_truth(&healthy)
}

/// [`crate::timeline::first_sample_at`] without the conversion to an integer.
fn first_sample_at_f64(t_s: f64, fs: f64) -> f64 {
    (t_s * fs - 1e-9).ceil().max(0.0)
}

/// A profile's value at `t_s` (the constant where the profile does not hold).
fn set_point(
    p: Result<crate::profile::Profile, crate::config::ConfigError>,
    constant: f64,
    t_s: f64,
) -> f64 {
    p.map_or(constant, |p| p.value(t_s))
}

/// The ground-truth message of a configuration at the start of a run.
pub fn rig_state(cfg: &RigConfig, stamp_ns: u64) -> RigState {
    state_message(cfg, stamp_ns, 0, &Cause::Start)
}

/// The ground-truth message announcing a change, stamped at its sample.
pub fn change_state(c: &Change, anchor_ns: u64) -> RigState {
    let fs = c.config.daq.sample_rate_hz;
    state_message(
        &c.config,
        stamp_ns(anchor_ns, c.sample_index, fs),
        c.sample_index,
        &c.cause,
    )
}

fn state_message(cfg: &RigConfig, stamp_ns: u64, from_index: u64, cause: &Cause) -> RigState {
    let g = ground_truth(cfg);
    let t_s = from_index as f64 / cfg.daq.sample_rate_hz;
    let split = |points: &[[f64; 2]]| -> (Vec<f64>, Vec<f64>) {
        points.iter().map(|p| (p[0], p[1])).unzip()
    };
    let (speed_t, speed_hz) = split(&cfg.rig.speed_profile_hz);
    let (load_t, load_nm) = split(&cfg.rig.load_profile_nm);
    RigState {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: cfg.daq.frame_id.clone(),
        },
        shaft_speed_hz: set_point(cfg.speed_profile_hz(), cfg.rig.shaft_speed_hz, t_s),
        load_torque_nm: set_point(cfg.load_profile_nm(), cfg.rig.load_torque_nm, t_s),
        fault_kind: g.fault_kind.to_string(),
        fault_bearing: g.fault_bearing,
        fault_onset_s: g.fault_onset_s,
        fault_size_m: g.fault_size_m,
        fault_depth_m: g.fault_depth_m,
        fault_roughness_rms_m: g.fault_roughness_rms_m,
        fault_growth_per_s: g.fault_growth_per_s,
        seed: g.seed,
        config_toml: match cause {
            Cause::Start => cfg.to_toml(),
            // the timeline is the run's, carried once by the start's state: n changes each
            // carrying n events made a bag of n^2
            _ => RigConfig {
                event: Default::default(),
                ..cfg.clone()
            }
            .to_toml(),
        },
        valid_from_sample_index: from_index,
        cause: cause.to_string(),
        speed_profile_t_s: speed_t,
        speed_profile_hz: speed_hz,
        load_profile_t_s: load_t,
        load_profile_nm: load_nm,
        speed_ripple_percent: cfg.rig.speed_ripple_percent,
        speed_ripple_hz: cfg.rig.speed_ripple_hz,
        machine_toml: crate::machine::Machine::of_config(cfg).to_toml(),
    }
}

/// The messages of one block: one AccelBlock per sensor (channel order) and the tacho.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockMessages {
    /// stamp of the block's first sample, ns
    pub stamp_ns: u64,
    pub accel: Vec<AccelBlock>,
    pub tacho: TachoBlock,
}

/// The messages of one block, stamped from the anchor.
pub fn block_messages(cfg: &RigConfig, anchor_ns: u64, b: &Block) -> BlockMessages {
    let fs = cfg.daq.sample_rate_hz;
    let t = stamp_ns(anchor_ns, b.first_sample_index, fs);
    let stamp = Time::from_nanos(t);
    let accel = cfg
        .sensors()
        .into_iter()
        .zip(&b.channels)
        .map(|(s, ch)| AccelBlock {
            header: Header {
                stamp,
                frame_id: s.frame_id,
            },
            first_sample_index: b.first_sample_index,
            sample_rate_hz: fs,
            unit: ACCEL_UNIT.to_string(),
            samples: ch.samples.clone(),
        })
        .collect();
    BlockMessages {
        stamp_ns: t,
        accel,
        tacho: TachoBlock {
            header: Header {
                stamp,
                frame_id: cfg.daq.frame_id.clone(),
            },
            first_sample_index: b.first_sample_index,
            sample_rate_hz: fs,
            pulses_per_rev: cfg.daq.tacho_pulses_per_rev,
            pulse_sample_positions: b.tacho_positions.clone(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_come_from_the_anchor() {
        assert_eq!(stamp_ns(1_000, 48_000, 48_000.0), 1_000_001_000);
        assert_eq!(
            stamp_ns(0, 4_800 * 1_000_000, 48_000.0),
            100_000 * 1_000_000_000
        );
    }

    #[test]
    fn onset_sample_is_the_first_at_or_after_the_onset() {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = crate::config::FaultKind::OuterLocalized;
        cfg.daq.sample_rate_hz = 48_000.0;
        for (onset_s, index) in [(0.0, 0), (1.0, 48_000), (0.5 + 0.1 / 48_000.0, 24_001)] {
            cfg.fault.onset_s = onset_s;
            assert_eq!(ground_truth(&cfg).fault_onset_sample_index, Some(index));
        }
        cfg.fault.kind = crate::config::FaultKind::None;
        assert_eq!(ground_truth(&cfg).fault_onset_sample_index, None);
        assert_eq!(ground_truth(&cfg).fault_component, "none");
        cfg.fault.kind = crate::config::FaultKind::ToothCrack;
        cfg.fault.gear = crate::config::GearSide::Gear;
        assert_eq!(ground_truth(&cfg).fault_component, "gear");
    }

    #[test]
    fn a_recording_is_labelled_with_the_fault_it_holds() {
        let mut cfg = RigConfig::default();
        cfg.daq.sample_rate_hz = 48_000.0;
        cfg.fault.kind = crate::config::FaultKind::OuterLocalized;
        cfg.fault.onset_s = 1.0;
        let g = recording_truth(&cfg, 2.0);
        assert_eq!(
            (g.fault_kind, g.fault_onset_sample_index),
            ("outer-localized", Some(48_000))
        );
        // an onset at or past the end: the recording holds no fault
        for onset_s in [2.0, 5.0, 1e308] {
            cfg.fault.onset_s = onset_s;
            let g = recording_truth(&cfg, 2.0);
            assert_eq!(
                (g.fault_kind, g.fault_component.as_str()),
                ("none", "none"),
                "{onset_s}"
            );
            assert_eq!((g.fault_onset_sample_index, g.fault_size_m), (None, 0.0));
        }
        // a fault an event switches on is labelled with the event's onset
        let over = |layers: &[&str]| -> RigConfig {
            let mut l: Vec<String> = layers.iter().map(|s| s.to_string()).collect();
            l.push("daq.sample_rate_hz=48000.0".into());
            RigConfig::from_layers(None, &l).expect("a valid timeline")
        };
        let cfg = over(&["event=[{at_s = 1.5, set = {\"fault.kind\" = \"inner-extended\"}}]"]);
        let g = recording_truth(&cfg, 3.0);
        assert_eq!(g.fault_kind, "inner-extended");
        assert_eq!(
            (g.fault_onset_s, g.fault_onset_sample_index),
            (1.5, Some(72_000))
        );
        assert_eq!(g.fault_component, format!("bearing{}", cfg.fault.bearing));
        // ... unless the event comes after the end
        assert_eq!(recording_truth(&cfg, 1.5).fault_kind, "none");
        // a fault switched off by an event before its onset never shows
        let cfg = over(&[
            "event=[{at_s = 1.0, set = {\"fault.kind\" = \"none\"}}]",
            "fault.kind=\"outer-localized\"",
            "fault.onset_s=2.0",
        ]);
        assert_eq!(recording_truth(&cfg, 3.0).fault_kind, "none");
    }

    #[test]
    fn topics_follow_the_naming_rule() {
        assert_eq!(topic("/rig", STATE), "/rig/state");
        assert_eq!(topic("/rig/", "accel"), "/rig/accel");
        assert_eq!(topic("/rig", "/diagnostics"), "/diagnostics");
        assert_eq!(accel_topic(0, "bearing1"), "accel");
        assert_eq!(accel_topic(2, "casing"), "accel/casing");
        assert!(check_namespace("/rig_2/a").is_ok());
        for bad in ["rig", "/ri g", "/a//b", ""] {
            assert!(check_namespace(bad).is_err(), "{bad}");
        }
    }
}
