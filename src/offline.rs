//! The offline run: simulate as fast as possible and record the `accel`, `tacho` and `state`
//! topics to MCAP (one file or a rosbag2 folder). The same messages the simulator node
//! publishes.

use crate::bag::folder::Split;
use crate::bag::{BagError, QosProfile, Recorder};
use crate::config::RigConfig;
use crate::daq::{Daq, DaqError};
use crate::msgs::{AccelBlock, RigState, TachoBlock};
use crate::stop::Stop;
use crate::stream::{self, NamespaceError, block_messages, check_namespace, rig_state, topic};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Daq(#[from] DaqError),
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("--seconds {0}: must be a positive number of simulated seconds")]
    Seconds(f64),
    #[error(transparent)]
    Namespace(#[from] NamespaceError),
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
    /// `None`: one MCAP file at `out`; `Some`: a rosbag2 folder at `out`, split so
    pub folder: Option<Split>,
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub blocks: u64,
    pub simulated_s: f64,
    /// samples per channel
    pub samples: u64,
    pub messages: u64,
    pub interrupted: bool,
    /// per sensor
    pub noise_rms_m_s2: Vec<f64>,
}

/// Blocks in `seconds` of simulation (rounded up to whole blocks).
pub fn block_count(cfg: &RigConfig, seconds: f64) -> u64 {
    (seconds * cfg.daq.sample_rate_hz / cfg.daq.block_size as f64).ceil() as u64
}

/// Runs the simulation into a bag. `stop` ends the run early (Ctrl-C); the bag is finished
/// in every case. `progress` is called with the simulated seconds after each block.
pub fn simulate_to_bag(
    cfg: &RigConfig,
    opts: &SimulateOptions,
    stop: &Stop,
    mut progress: impl FnMut(f64),
) -> Result<RunSummary, RunError> {
    if !(opts.seconds.is_finite() && opts.seconds > 0.0) {
        return Err(RunError::Seconds(opts.seconds));
    }
    check_namespace(&opts.namespace)?;
    // Set the model up before creating the file, so a bad model leaves no empty bag behind.
    let mut daq = Daq::new(cfg)?;
    let mut bag = Recorder::create(&opts.out, opts.force, opts.folder)?;
    let ns = &opts.namespace;
    let ch_state = bag.add_topic::<RigState>(&topic(ns, stream::STATE), QosProfile::latched())?;
    let ch_accel = stream::accel_topics(cfg, ns)
        .iter()
        .map(|t| bag.add_topic::<AccelBlock>(t, QosProfile::stream(10)))
        .collect::<Result<Vec<_>, _>>()?;
    let ch_tacho =
        bag.add_topic::<TachoBlock>(&topic(ns, stream::TACHO), QosProfile::stream(10))?;
    let anchor = opts.anchor_ns;
    bag.write(ch_state, anchor, &rig_state(cfg, anchor))?;
    let fs = cfg.daq.sample_rate_hz;
    let total = block_count(cfg, opts.seconds);
    let flush_every = ((fs / cfg.daq.block_size as f64).ceil() as u64).max(1);
    let mut blocks = 0;
    let mut interrupted = false;
    let result: Result<(), RunError> = (|| {
        while blocks < total {
            if stop.is_requested() {
                interrupted = true;
                break;
            }
            let block = daq.next_block()?;
            let m = block_messages(cfg, anchor, &block);
            let t = m.stamp_ns;
            for (ch, accel) in ch_accel.iter().zip(&m.accel) {
                bag.write(*ch, t, accel)?;
            }
            bag.write(ch_tacho, t, &m.tacho)?;
            // a change is announced after the block that holds its sample
            for c in &block.changes {
                let st = stream::change_state(c, anchor);
                bag.write(ch_state, st.header.stamp.to_nanos() as u64, &st)?;
            }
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
        samples: daq.next_sample_index(),
        messages,
        interrupted,
        noise_rms_m_s2: daq.noise_rms(),
    })
}
