//! Reading recordings back: the accel, tacho and state topics of a bag, decoded, with
//! truncated or damaged files read as far as they go.

use super::BagError;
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
    pub state: Option<RigState>,
    /// Set when the file ended early or was damaged: what stopped the reading.
    pub truncated: Option<String>,
    /// Topics seen, with their schema names and message counts.
    pub topics: Vec<(String, String, u64)>,
}

/// Reads every message of the rigsim types from an MCAP file, whatever the topic namespace.
pub fn read_recording(path: &Path) -> Result<Recording, BagError> {
    let p = path.display().to_string();
    let buf = std::fs::read(path).map_err(|source| BagError::Open {
        path: p.clone(),
        source,
    })?;
    let stream = mcap::MessageStream::new_with_options(
        &buf,
        enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic),
    )
    .map_err(|source| BagError::Mcap {
        path: p.clone(),
        source,
    })?;
    let mut rec = Recording::default();
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                rec.truncated = Some(e.to_string());
                break;
            }
        };
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        match rec
            .topics
            .iter_mut()
            .find(|(t, _, _)| *t == m.channel.topic)
        {
            Some(t) => t.2 += 1,
            None => rec
                .topics
                .push((m.channel.topic.clone(), schema.clone(), 1)),
        }
        let bad = |e: crate::msgs::CdrError| BagError::Content {
            path: p.clone(),
            message: format!(
                "message on {} at log time {}: {e}",
                m.channel.topic, m.log_time
            ),
        };
        if schema == AccelBlock::TYPE_NAME {
            let block = from_cdr(&m.data).map_err(bad)?;
            let topic = &m.channel.topic;
            match rec.other_accel.iter_mut().find(|(t, _)| t == topic) {
                Some((_, v)) => v.push(block),
                None => rec.other_accel.push((topic.clone(), vec![block])),
            }
        } else if schema == TachoBlock::TYPE_NAME {
            rec.tacho.push(from_cdr(&m.data).map_err(bad)?);
        } else if schema == RigState::TYPE_NAME && rec.state.is_none() {
            rec.state = Some(from_cdr(&m.data).map_err(bad)?);
        }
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
