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
    /// Set when reading stopped at [`ReadLimits::max_accel_s`] seconds of accel.
    pub capped: Option<f64>,
    /// Topics seen, with their schema names and message counts.
    pub topics: Vec<(String, String, u64)>,
}

/// How much of a bag to read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadLimits {
    /// stop after this many seconds of accel signal (on any accel topic); None: all
    pub max_accel_s: Option<f64>,
}

/// Records longer than this are refused as damaged (rigsim's chunks hold about one second,
/// well under 1 MiB; a corrupt length field must not become an allocation).
pub const RECORD_LENGTH_LIMIT: usize = 256 << 20;

/// Reads every message of the rigsim types from a bag (an MCAP file, a rosbag2 `.db3` or a
/// rosbag2 folder), whatever the topic namespace.
pub fn read_recording(path: &Path) -> Result<Recording, BagError> {
    read_recording_with(path, ReadLimits::default())
}

/// How a streamed read ended.
#[derive(Debug, Clone, Default)]
pub struct StreamEnd {
    /// what stopped the reading before the end: damage, a cut, a failed CRC
    pub damage: Option<String>,
    /// the file ends with the MCAP magic (its writer finished it)
    pub ends_with_magic: bool,
}

/// Opens a bag that must be a regular file (a device or a pipe could be endless).
pub(crate) fn open_regular(path: &Path) -> Result<(std::fs::File, std::fs::Metadata), BagError> {
    let open = |source| BagError::Open {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(open)?;
    if !meta.is_file() {
        return Err(BagError::Content {
            path: path.display().to_string(),
            message: "not a regular file; give the path of an .mcap file".into(),
        });
    }
    Ok((std::fs::File::open(path).map_err(open)?, meta))
}

/// Streams every message of an MCAP file to `on_message` (which returns false to stop),
/// with chunk CRCs checked and record lengths bounded: memory is bounded by a chunk, not by
/// the file. A damaged or cut file is read up to the damage, which [`StreamEnd`] names.
pub fn for_each_message(
    path: &Path,
    mut on_message: impl FnMut(mcap::Message<'static>) -> bool,
) -> Result<StreamEnd, BagError> {
    use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
    use std::io::{Read, Seek, SeekFrom};
    let (mut file, meta) = open_regular(path)?;
    let open = |source| BagError::Open {
        path: path.display().to_string(),
        source,
    };
    let mut tail = [0u8; 8];
    let ends_with_magic = meta.len() >= 16
        && file.seek(SeekFrom::End(-8)).is_ok()
        && file.read_exact(&mut tail).is_ok()
        && tail == *mcap::MAGIC;
    file.seek(SeekFrom::Start(0)).map_err(open)?;
    let mut reader = MessageReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut end = StreamEnd {
        damage: None,
        ends_with_magic,
    };
    while let Some(event) = reader.next_event() {
        match event {
            Ok(MessageReadEvent::ReadRequest(n)) => {
                let buf = reader.insert(n);
                let got = file.read(buf).map_err(open)?;
                reader.notify_read(got);
            }
            Ok(MessageReadEvent::Message(m)) => {
                if !on_message(m) {
                    return Ok(end);
                }
            }
            Err(e) => {
                end.damage = Some(e.to_string());
                break;
            }
        }
    }
    if end.damage.is_none() && !ends_with_magic {
        end.damage = Some(
            "the file does not end with the MCAP magic: the writer did not finish \
             (`rigsim bag recover` rebuilds it)"
                .into(),
        );
    }
    Ok(end)
}

/// Reads a bag as a stream (memory bounded by what is kept, not by the file's size), with
/// chunk CRCs checked. A damaged or cut file is read up to the damage and says so in
/// [`Recording::truncated`].
pub fn read_recording_with(path: &Path, limits: ReadLimits) -> Result<Recording, BagError> {
    let mut rec = Recording::default();
    let mut accel_samples: Vec<(String, f64)> = Vec::new();
    let end = super::source::for_each_bag_message(path, |m| {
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
        } else if schema == RigState::TYPE_NAME && rec.state.is_none() {
            rec.state = Some(decode!(RigState));
        }
        true
    })?;
    if rec.truncated.is_none() && rec.capped.is_none() {
        rec.truncated = end.damage;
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
