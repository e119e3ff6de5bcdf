//! `rigsim bag recover IN OUT`: a bag whose writer died (SIGKILL, power loss) ends without
//! its summary and footer, and readers that seek refuse it. Every message of every complete,
//! CRC-valid chunk is copied into a new, finished and indexed bag, with its channels, schemas
//! and QoS metadata; a damaged chunk is skipped (and counted), the reading goes on after it.

use super::mcap_file::{open_mcap, scan};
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
    /// chunks that failed their CRC or did not decode, with their file offsets
    pub skipped_chunks: Vec<(u64, String)>,
    /// messages of the skipped chunks (dropped)
    pub skipped_messages: u64,
    /// messages dropped because the chunk defining their channel was lost
    pub orphaned_messages: u64,
    /// why the input's reading stopped before its end (None: it was read to its end)
    pub damage: Option<String>,
}

impl Recovered {
    /// Whether everything the input held was kept: read to its end, nothing skipped.
    pub fn lossless(&self) -> bool {
        self.damage.is_none() && self.skipped_chunks.is_empty() && self.orphaned_messages == 0
    }

    /// How the input ended, for the line that reports the recovery when it was read to its
    /// end: complete only if nothing was dropped.
    pub fn ending(&self) -> String {
        if self.lossless() {
            "; the input was complete".into()
        } else {
            format!(
                "; the input was read to its end, but {} damaged chunk(s) ({} messages) and {} \
                 orphaned messages were dropped",
                self.skipped_chunks.len(),
                self.skipped_messages,
                self.orphaned_messages
            )
        }
    }
}

/// Whether `a` and `b` name one file (the same device and inode: a hard link, a symlink or
/// another spelling of the path).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Copies every readable message of `input` into a new bag at `output` (never over an
/// existing file unless `force`, and never over the input, by whatever name).
pub fn recover(input: &Path, output: &Path, force: bool) -> Result<Recovered, BagError> {
    if same_file(input, output) {
        return Err(BagError::Content {
            path: output.display().to_string(),
            message: format!(
                "is the input {} (the same file: same device and inode); recover into \
                 another file",
                input.display()
            ),
        });
    }
    // the input must be an MCAP file before anything is created
    open_mcap(input)?;
    let mut out = BagWriter::create(output, force)?;
    // input channel id -> output channel id
    let mut written: BTreeMap<u16, u16> = BTreeMap::new();
    let mut r = Recovered {
        messages: 0,
        topics: 0,
        first_log_time_ns: None,
        last_log_time_ns: None,
        skipped_chunks: Vec::new(),
        skipped_messages: 0,
        orphaned_messages: 0,
        damage: None,
    };
    let s = scan(input, |defs, def, header, data| {
        let ch = match written.get(&header.channel_id) {
            Some(&c) => c,
            None => {
                let schema = defs
                    .schemas
                    .get(&def.schema_id)
                    .map(|s| (s.name.as_str(), s.encoding.as_str(), &s.data[..]));
                let c =
                    out.add_channel_like(schema, &def.topic, &def.message_encoding, &def.metadata)?;
                written.insert(header.channel_id, c);
                c
            }
        };
        out.write_raw(ch, header.log_time, header.publish_time, data)?;
        r.first_log_time_ns.get_or_insert(header.log_time);
        r.last_log_time_ns = Some(header.log_time);
        Ok(true)
    })?;
    r.skipped_messages = s.skipped_chunks.iter().map(|c| c.2).sum();
    r.skipped_chunks = s
        .skipped_chunks
        .into_iter()
        .map(|(at, why, n)| {
            let s = if n == 1 { "" } else { "s" };
            (at, format!("{why} ({n} message{s} dropped)"))
        })
        .collect();
    r.orphaned_messages = s.orphaned_messages;
    r.damage = s.damage;
    r.topics = written.len();
    r.messages = out.finish()?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::AccelBlock;

    fn bag(path: &Path, blocks: u64) {
        let mut w = BagWriter::create(path, true).unwrap_or_else(|e| panic!("{e}"));
        let ch = w
            .add_topic::<AccelBlock>("/rig/accel", crate::bag::QosProfile::stream(10))
            .unwrap_or_else(|e| panic!("{e}"));
        for k in 0..blocks {
            let m = AccelBlock {
                first_sample_index: k * 1000,
                sample_rate_hz: 48_000.0,
                samples: (0..1000)
                    .map(|i| ((k * 1000 + i) as f32 * 0.01).sin())
                    .collect(),
                ..Default::default()
            };
            w.write(ch, k, k, &m).unwrap_or_else(|e| panic!("{e}"));
            w.flush().unwrap_or_else(|e| panic!("{e}")); // one chunk per message
        }
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn a_damaged_chunk_is_skipped_and_the_rest_kept() {
        let d = std::env::temp_dir().join(format!("rigsim-recover-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        let (src, bad, out) = (d.join("src.mcap"), d.join("bad.mcap"), d.join("out.mcap"));
        bag(&src, 6);
        let mut bytes = std::fs::read(&src).unwrap_or_default();
        // flip a byte in the middle of the file (inside the third or fourth chunk), and cut
        // the footer off as a crash would
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x55;
        bytes.truncate(bytes.len() - 200);
        std::fs::write(&bad, &bytes).unwrap_or_default();
        let r = recover(&bad, &out, true).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.skipped_chunks.len(), 1, "{r:?}");
        assert_eq!(r.messages, 5, "{r:?}");
        let rec = crate::bag::read_recording(&out).unwrap_or_else(|e| panic!("{e}"));
        assert!(rec.truncated.is_none());
        assert_eq!(rec.accel.len(), 5);
        assert!(recover(&out, &out, true).is_err(), "never over the input");
        let _ = std::fs::remove_dir_all(&d);
    }
}
