//! Reading recordings back: the accel, tacho and state topics of a bag, decoded, with
//! truncated or damaged files read as far as they go.

use super::BagError;
use super::source::for_each_bag_message;
use crate::msgs::{AccelBlock, RigState, RosMessage, TachoBlock, from_cdr};
use std::path::Path;

/// What a bag holds of the rigsim interface.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// the first accel topic's blocks (the first sensor's: `<ns>/accel`)
    pub accel: Vec<AccelBlock>,
    /// the topic of `accel`
    pub accel_topic: Option<String>,
    /// blocks of further AccelBlock topics (more sensors), by topic
    pub other_accel: Vec<(String, Vec<AccelBlock>)>,
    pub tacho: Vec<TachoBlock>,
    /// the run's first state (its configuration and labels at the start)
    pub state: Option<RigState>,
    /// the states that followed it: each change of the running rig (timeline events, live
    /// parameters), with the sample it holds from (at most [`MAX_CHANGES`])
    pub changes: Vec<RigState>,
    /// Set when the file ended early or was damaged: what stopped the reading, and the
    /// damaged chunks skipped on the way (their messages dropped, none kept).
    pub truncated: Option<String>,
    /// Set when reading stopped at [`ReadLimits::max_accel_s`] seconds of accel.
    pub capped: Option<f64>,
    /// Topics seen, with their schema names and message counts.
    pub topics: Vec<(String, String, u64)>,
}

/// States kept after the first (a change every block for an hour and a half).
pub const MAX_CHANGES: usize = 50_000;

/// How much of a bag to read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadLimits {
    /// stop after this many seconds of accel signal (on any accel topic); None: all
    pub max_accel_s: Option<f64>,
}

/// Reads every message of the rigsim types from a bag (an MCAP file, a rosbag2 `.db3` or a
/// rosbag2 folder), whatever the topic namespace.
pub fn read_recording(path: &Path) -> Result<Recording, BagError> {
    read_recording_with(path, ReadLimits::default())
}

/// Reads a bag as a stream (memory bounded by what is kept, not by the file's size), with
/// chunk CRCs checked. A damaged or cut file is read up to the damage and says so in
/// [`Recording::truncated`].
pub fn read_recording_with(path: &Path, limits: ReadLimits) -> Result<Recording, BagError> {
    let mut rec = Recording::default();
    let mut accel_samples: Vec<(String, f64)> = Vec::new();
    let end = for_each_bag_message(path, |m| {
        let schema = m.type_name;
        match rec.topics.iter_mut().find(|(t, _, _)| *t == m.topic) {
            Some(t) => t.2 += 1,
            None => rec
                .topics
                .push((m.topic.to_string(), schema.to_string(), 1)),
        }
        // a message that does not decode is damage: read up to it, keep what came before
        let bad = |e: crate::msgs::CdrError| {
            format!(
                "message on {} at log time {} does not decode: {e}",
                m.topic, m.log_time_ns
            )
        };
        macro_rules! decode {
            ($t:ty) => {
                match from_cdr::<$t>(m.data) {
                    Ok(v) => v,
                    Err(e) => {
                        rec.truncated = Some(bad(e));
                        return false;
                    }
                }
            };
        }
        if schema == AccelBlock::TYPE_NAME {
            let block = decode!(AccelBlock);
            let topic = m.topic;
            let seconds = block.samples.len() as f64 / block.sample_rate_hz;
            match rec.other_accel.iter_mut().find(|(t, _)| t == topic) {
                Some((_, v)) => v.push(block),
                None => rec.other_accel.push((topic.to_string(), vec![block])),
            }
            let total = match accel_samples.iter_mut().find(|(t, _)| t == topic) {
                Some((_, s)) => {
                    *s += seconds;
                    *s
                }
                None => {
                    accel_samples.push((topic.to_string(), seconds));
                    seconds
                }
            };
            if limits.max_accel_s.is_some_and(|cap| total >= cap) {
                rec.capped = limits.max_accel_s;
                return false;
            }
        } else if schema == TachoBlock::TYPE_NAME {
            rec.tacho.push(decode!(TachoBlock));
        } else if schema == RigState::TYPE_NAME {
            let st = match RigState::from_cdr_any(m.data) {
                Ok(v) => v,
                Err(e) => {
                    rec.truncated = Some(bad(e));
                    return false;
                }
            };
            if rec.state.is_none() {
                rec.state = Some(st);
            } else if rec.changes.len() < MAX_CHANGES {
                rec.changes.push(st);
            }
        }
        true
    })?;
    if rec.truncated.is_none() && rec.capped.is_none() {
        rec.truncated = end.damage;
    }
    // damaged chunks: their messages were dropped (never used), which is said with the rest
    if let Some(skipped) = end.skipped {
        rec.truncated = Some(match rec.truncated.take() {
            Some(t) => format!("{t}; and before it, {skipped}"),
            None => skipped,
        });
    }
    // the first sensor's topic is `<ns>/accel`; a bag of other origin: its first accel topic
    let primary = rec
        .other_accel
        .iter()
        .position(|(t, _)| t.ends_with("/accel"))
        .unwrap_or(0);
    if primary < rec.other_accel.len() {
        let (topic, blocks) = rec.other_accel.remove(primary);
        rec.accel = blocks;
        rec.accel_topic = Some(topic);
    }
    Ok(rec)
}
