//! The offline run: simulate as fast as possible and record the `accel`, `tacho` and `state`
//! topics to MCAP. The same messages the simulator node publishes.

use crate::bag::{BagError, BagWriter, QosProfile};
use crate::config::{FaultKind, RigConfig};
use crate::daq::{Block, Daq, DaqError, stamp_ns};
use crate::msgs::{AccelBlock, Header, RigState, TachoBlock, Time};
use crate::rig::BearingGeometry;
use crate::rig::fault::ball_drop_depth_m;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Unit of the acceleration samples.
pub const ACCEL_UNIT: &str = "m/s^2";

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Daq(#[from] DaqError),
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("--seconds {0}: must be a positive number of simulated seconds")]
    Seconds(f64),
    #[error("namespace `{0}`: must start with '/' and contain only letters, digits, '_' and '/'")]
    Namespace(String),
}

/// Options of an offline run.
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    pub out: PathBuf,
    pub seconds: f64,
    pub force: bool,
    /// topic namespace, e.g. "/rig"
    pub namespace: String,
    /// time of sample 0, ns since the Unix epoch
    pub anchor_ns: u64,
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub blocks: u64,
    pub simulated_s: f64,
    pub messages: u64,
    pub interrupted: bool,
    pub noise_rms_m_s2: f64,
}

/// Topic names under a namespace.
pub fn topic(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    format!("{ns}/{name}")
}

pub fn check_namespace(ns: &str) -> Result<(), RunError> {
    let ok = ns.starts_with('/')
        && ns
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
        && !ns.contains("//");
    if ok {
        Ok(())
    } else {
        Err(RunError::Namespace(ns.into()))
    }
}

/// The ground-truth message of a configuration.
pub fn rig_state(cfg: &RigConfig, stamp_ns: u64) -> RigState {
    let f = &cfg.fault;
    let g = BearingGeometry {
        balls: cfg.bearing.balls,
        ball_diameter_m: cfg.bearing.ball_diameter_m,
        pitch_diameter_m: cfg.bearing.pitch_diameter_m,
        contact_angle_rad: cfg.bearing.contact_angle_deg.to_radians(),
    };
    let (size, depth, rough) = match f.kind {
        FaultKind::None => (0.0, 0.0, 0.0),
        FaultKind::InnerLocalized | FaultKind::OuterLocalized => (
            f.spall_width_m,
            f.spall_depth_m
                .min(ball_drop_depth_m(g.ball_diameter_m, f.spall_width_m)),
            0.0,
        ),
        FaultKind::InnerExtended => (
            f.extent_deg.to_radians() * g.inner_race_radius_m(),
            f.bucket_depth_m,
            f.roughness_rms_m,
        ),
    };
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
        fault_size_m: size,
        fault_depth_m: depth,
        fault_roughness_rms_m: rough,
        fault_growth_per_s: f.growth_per_s,
        seed: cfg.seed,
        config_toml: cfg.to_toml(),
    }
}

/// The AccelBlock and TachoBlock messages of one block.
pub fn block_messages(cfg: &RigConfig, anchor_ns: u64, b: &Block) -> (AccelBlock, TachoBlock) {
    let fs = cfg.daq.sample_rate_hz;
    let stamp = Time::from_nanos(stamp_ns(anchor_ns, b.first_sample_index, fs));
    let header = Header {
        stamp,
        frame_id: cfg.daq.frame_id.clone(),
    };
    (
        AccelBlock {
            header: header.clone(),
            first_sample_index: b.first_sample_index,
            sample_rate_hz: fs,
            unit: ACCEL_UNIT.to_string(),
            samples: b.samples.clone(),
        },
        TachoBlock {
            header,
            first_sample_index: b.first_sample_index,
            sample_rate_hz: fs,
            pulses_per_rev: cfg.daq.tacho_pulses_per_rev,
            pulse_sample_positions: b.tacho_positions.clone(),
        },
    )
}

/// Runs the simulation into a bag. `stop` ends the run early (Ctrl-C); the bag is finished
/// in every case. `progress` is called with the simulated seconds after each block.
pub fn simulate_to_bag(
    cfg: &RigConfig,
    opts: &SimulateOptions,
    stop: &AtomicBool,
    mut progress: impl FnMut(f64),
) -> Result<RunSummary, RunError> {
    if !(opts.seconds.is_finite() && opts.seconds > 0.0) {
        return Err(RunError::Seconds(opts.seconds));
    }
    check_namespace(&opts.namespace)?;
    // Set the model up before creating the file, so a bad model leaves no empty bag behind.
    let mut daq = Daq::new(cfg)?;
    let mut bag = BagWriter::create(&opts.out, opts.force)?;
    let ns = &opts.namespace;
    let ch_state = bag.add_topic::<RigState>(&topic(ns, "state"), QosProfile::latched())?;
    let ch_accel = bag.add_topic::<AccelBlock>(&topic(ns, "accel"), QosProfile::stream(10))?;
    let ch_tacho = bag.add_topic::<TachoBlock>(&topic(ns, "tacho"), QosProfile::stream(10))?;
    let anchor = opts.anchor_ns;
    bag.write(ch_state, anchor, anchor, &rig_state(cfg, anchor))?;
    let fs = cfg.daq.sample_rate_hz;
    let total = (opts.seconds * fs / cfg.daq.block_size as f64).ceil() as u64;
    let flush_every = ((fs / cfg.daq.block_size as f64).ceil() as u64).max(1);
    let mut blocks = 0;
    let mut interrupted = false;
    let result: Result<(), RunError> = (|| {
        while blocks < total {
            if stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            let b = daq.next_block();
            let (accel, tacho) = block_messages(cfg, anchor, &b);
            let t = stamp_ns(anchor, b.first_sample_index, fs);
            bag.write(ch_accel, t, t, &accel)?;
            bag.write(ch_tacho, t, t, &tacho)?;
            blocks += 1;
            if blocks % flush_every == 0 {
                bag.flush()?;
            }
            progress(daq.next_sample_index() as f64 / fs);
        }
        Ok(())
    })();
    // finish whatever happened, then report the first error
    let messages = bag.messages();
    let finished = bag.finish();
    result?;
    finished?;
    Ok(RunSummary {
        blocks,
        simulated_s: daq.next_sample_index() as f64 / fs,
        messages,
        interrupted,
        noise_rms_m_s2: daq.noise_rms(),
    })
}
