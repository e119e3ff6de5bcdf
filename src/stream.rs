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

use crate::config::RigConfig;
use crate::daq::Block;
use crate::msgs::{AccelBlock, Header, RigState, TachoBlock, Time};
use crate::rig::BearingGeometry;
use crate::rig::fault::FaultSize;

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
    if channel == 0 {
        ACCEL.to_string()
    } else {
        format!("{ACCEL}/{sensor_name}")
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

/// The ground-truth message of a configuration.
pub fn rig_state(cfg: &RigConfig, stamp_ns: u64) -> RigState {
    let f = &cfg.fault;
    let size = FaultSize::of(f, &BearingGeometry::from_config(&cfg.bearing));
    RigState {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: cfg.daq.frame_id.clone(),
        },
        shaft_speed_hz: cfg.rig.shaft_speed_hz,
        load_torque_nm: cfg.rig.load_torque_nm,
        fault_kind: f.kind.as_str().to_string(),
        fault_bearing: f.bearing as u8,
        fault_onset_s: f.onset_s,
        fault_size_m: size.size_m,
        fault_depth_m: size.depth_m,
        fault_roughness_rms_m: size.roughness_rms_m,
        fault_growth_per_s: f.growth_per_s,
        seed: cfg.seed,
        config_toml: cfg.to_toml(),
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
