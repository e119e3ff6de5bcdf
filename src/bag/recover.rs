//! `rigsim bag recover IN OUT`: a bag whose writer died (SIGKILL, power loss) ends without
//! its summary and footer, and readers that seek refuse it. Every message of every complete,
//! CRC-valid chunk is copied into a new, finished and indexed bag, with its channels, schemas
//! and QoS metadata.

use super::read::for_each_message;
use super::{BagError, BagWriter};
use std::collections::BTreeMap;
use std::path::Path;

/// What a recovery kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    pub messages: u64,
    pub topics: usize,
    /// log times of the first and the last message kept, ns
    pub first_log_time_ns: Option<u64>,
    pub last_log_time_ns: Option<u64>,
    /// why the input's reading stopped (None: it was complete)
    pub damage: Option<String>,
}

/// Copies every readable message of `input` into a new bag at `output` (never over an
/// existing file unless `force`, and never over the input).
pub fn recover(input: &Path, output: &Path, force: bool) -> Result<Recovered, BagError> {
    let same = std::fs::canonicalize(input).ok().is_some()
        && std::fs::canonicalize(input).ok() == std::fs::canonicalize(output).ok();
    if same {
        return Err(BagError::Content {
            path: output.display().to_string(),
            message: "is the input; recover into another file".into(),
        });
    }
    let mut out = BagWriter::create(output, force)?;
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut failed: Option<BagError> = None;
    let (mut first, mut last) = (None, None);
    let end = for_each_message(input, |m| {
        let ch = match channels.get(&m.channel.id) {
            Some(&c) => c,
            None => {
                let schema = m.channel.schema.as_deref();
                match out.add_channel_like(
                    schema.map(|s| (s.name.as_str(), s.encoding.as_str(), &s.data[..])),
                    &m.channel.topic,
                    &m.channel.message_encoding,
                    &m.channel.metadata,
                ) {
                    Ok(c) => {
                        channels.insert(m.channel.id, c);
                        c
                    }
                    Err(e) => {
                        failed = Some(e);
                        return false;
                    }
                }
            }
        };
        if let Err(e) = out.write_raw(ch, m.log_time, m.publish_time, &m.data) {
            failed = Some(e);
            return false;
        }
        first.get_or_insert(m.log_time);
        last = Some(m.log_time);
        true
    })?;
    if let Some(e) = failed {
        return Err(e);
    }
    let messages = out.finish()?;
    Ok(Recovered {
        messages,
        topics: channels.len(),
        first_log_time_ns: first,
        last_log_time_ns: last,
        damage: end.damage,
    })
}
