//! `rigsim replay BAG`: publishes a bag's accel, tacho and state at their recorded pace, so
//! a recording drives the diagnostic node exactly like the simulator does.

use super::{RosError, RosOptions, latched_qos, node, spin, stream_qos, topic};
use crate::bag::{BagError, read_recording};
use crate::msgs::{AccelBlock, RigState, TachoBlock};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// pace: times the recorded speed
    pub rate: f64,
    pub looped: bool,
    /// skip the first seconds of the recording
    pub start_s: f64,
    pub ros: RosOptions,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("{0} has no accel blocks to replay")]
    Empty(String),
    #[error("--rate {0}: must be a positive number")]
    Rate(f64),
}

/// Replays until the end (or forever with `looped`), or `stop`. Returns blocks published.
pub fn run(bag: &Path, opts: &ReplayOptions, stop: &AtomicBool) -> Result<u64, ReplayError> {
    if !(opts.rate.is_finite() && opts.rate > 0.0) {
        return Err(ReplayError::Rate(opts.rate));
    }
    let rec = read_recording(bag)?;
    if let Some(t) = &rec.truncated {
        eprintln!(
            "rigsim replay: {} ends early ({t}); replaying what could be read",
            bag.display()
        );
    }
    if rec.accel.is_empty() {
        return Err(ReplayError::Empty(bag.display().to_string()));
    }
    let ctx = super::context(&opts.ros)?;
    let mut n = node(&ctx, &opts.ros)?;
    let dds = |e: ros2_client::CreateError| RosError::Dds(format!("{e:?}"));
    let sq = stream_qos(&opts.ros);
    let ta = topic::<AccelBlock>(&mut n, &crate::stream::accel_topic(0, ""), &sq)?;
    let tt = topic::<TachoBlock>(&mut n, crate::stream::TACHO, &sq)?;
    let ts = topic::<RigState>(&mut n, crate::stream::STATE, &latched_qos())?;
    let pa = n.create_publisher::<AccelBlock>(&ta, None).map_err(dds)?;
    let pt = n.create_publisher::<TachoBlock>(&tt, None).map_err(dds)?;
    let ps = n.create_publisher::<RigState>(&ts, None).map_err(dds)?;
    spin(&mut n)?;
    if let Some(s) = &rec.state {
        let _ = ps.publish(s.clone());
    }
    let t_first = rec.accel[0].header.stamp.to_nanos();
    let mut published = 0;
    loop {
        let t0 = Instant::now();
        for (i, a) in rec.accel.iter().enumerate() {
            if stop.load(Ordering::Relaxed) {
                return Ok(published);
            }
            let rel = (a.header.stamp.to_nanos() - t_first) as f64 * 1e-9;
            if rel < opts.start_s {
                continue;
            }
            // publish when the block's last sample was recorded
            let end = rel - opts.start_s + a.samples.len() as f64 / a.sample_rate_hz;
            let deadline = t0 + Duration::from_secs_f64(end / opts.rate);
            let now = Instant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            }
            let _ = pa.publish(a.clone());
            if let Some(t) = rec
                .tacho
                .get(i)
                .filter(|t| t.first_sample_index == a.first_sample_index)
            {
                let _ = pt.publish(t.clone());
            }
            published += 1;
        }
        if !opts.looped {
            break;
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    Ok(published)
}
