//! One MCAP file as a stream of messages: opened only if it is a regular file and begins
//! with the MCAP magic, record lengths bounded, each chunk read whole and CRC-checked before
//! any of its messages is used (a damaged chunk's messages are dropped and counted, and the
//! reading goes on after it). Reading, `bag info`, replay and recovery share this scan.

use super::BagError;
use super::chunk::{Chunk, read_chunk};
use super::message::StreamEnd;
use mcap::records::{MessageHeader, Record, op};
use std::collections::BTreeMap;
use std::path::Path;

pub use super::chunk::RECORD_LENGTH_LIMIT;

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

/// Opens an MCAP file: a regular file that begins with the MCAP magic (read from its start).
pub(crate) fn open_mcap(path: &Path) -> Result<std::fs::File, BagError> {
    use std::io::{Read, Seek};
    let (mut file, meta) = open_regular(path)?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match file.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(source) => {
                return Err(BagError::Open {
                    path: path.display().to_string(),
                    source,
                });
            }
        }
    }
    if got < magic.len() || magic != *mcap::MAGIC {
        return Err(BagError::Content {
            path: path.display().to_string(),
            message: if meta.len() == 0 {
                "empty: holds no MCAP data".into()
            } else {
                "not an MCAP file (it does not begin with the MCAP magic) nor a rosbag2 \
                 sqlite3 file"
                    .into()
            },
        });
    }
    file.rewind().map_err(|source| BagError::Open {
        path: path.display().to_string(),
        source,
    })?;
    Ok(file)
}

/// A schema as read from a file.
#[derive(Debug, Clone)]
pub(crate) struct SchemaDef {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel as read from a file.
#[derive(Debug, Clone)]
pub(crate) struct ChannelDef {
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// The schemas and channels defined so far in a file.
#[derive(Debug, Default)]
pub(crate) struct Defs {
    pub schemas: BTreeMap<u16, SchemaDef>,
    pub channels: BTreeMap<u16, ChannelDef>,
}

impl Defs {
    fn learn(&mut self, rec: &Record<'_>) {
        match rec {
            Record::Schema { header, data } => {
                self.schemas.insert(
                    header.id,
                    SchemaDef {
                        name: header.name.clone(),
                        encoding: header.encoding.clone(),
                        data: data.to_vec(),
                    },
                );
            }
            Record::Channel(c) => {
                self.channels.insert(
                    c.id,
                    ChannelDef {
                        schema_id: c.schema_id,
                        topic: c.topic.clone(),
                        message_encoding: c.message_encoding.clone(),
                        metadata: c.metadata.clone(),
                    },
                );
            }
            _ => {}
        }
    }

    /// The schema name (`pkg/msg/Type`) of channel `id`, or "".
    pub fn type_name(&self, channel: &ChannelDef) -> &str {
        self.schemas
            .get(&channel.schema_id)
            .map_or("", |s| s.name.as_str())
    }
}

/// How a scan of one file went.
#[derive(Debug, Default)]
pub(crate) struct Scan {
    /// why the reading stopped before the file's end (None: it read to the end of the data)
    pub damage: Option<String>,
    /// the chunks skipped as damaged: file offset (about), why, messages dropped
    pub skipped_chunks: Vec<(u64, String, u64)>,
    /// messages dropped because their channel was defined in a damaged chunk
    pub orphaned_messages: u64,
    /// the callback asked to stop
    pub stopped: bool,
}

impl Scan {
    /// What was dropped while the reading went on, in words (None: nothing).
    pub fn skipped(&self) -> Option<String> {
        let mut parts = Vec::new();
        if let Some((at, why, _)) = self.skipped_chunks.first() {
            let n = self.skipped_chunks.len();
            let messages: u64 = self.skipped_chunks.iter().map(|c| c.2).sum();
            parts.push(format!(
                "{n} damaged chunk{} skipped ({}near byte {at}: {why}): {messages} message{} \
                 dropped, never used",
                if n == 1 { "" } else { "s" },
                if n == 1 { "" } else { "the first " },
                if messages == 1 { "" } else { "s" },
            ));
        }
        if self.orphaned_messages > 0 {
            parts.push(format!(
                "{} message{} dropped whose channel was defined in a damaged chunk",
                self.orphaned_messages,
                if self.orphaned_messages == 1 { "" } else { "s" },
            ));
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }
}

/// Reads the MCAP file at `path` in file order and gives `on_message` every message of every
/// sound chunk (and outside chunks) with the definitions in force; `on_message` returns false
/// to stop. Memory is bounded by one chunk, not by the file. A file that does not begin with
/// the MCAP magic is an error; damage after it ends the scan, named in [`Scan::damage`].
pub(crate) fn scan(
    path: &Path,
    mut on_message: impl FnMut(&Defs, &ChannelDef, &MessageHeader, &[u8]) -> Result<bool, BagError>,
) -> Result<Scan, BagError> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    use std::io::Read;
    let mut file = open_mcap(path)?;
    let open = |source| BagError::Open {
        path: path.display().to_string(),
        source,
    };
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut defs = Defs::default();
    let mut s = Scan::default();
    let mut offset: u64 = 0;
    // one message: with its channel, or counted as orphaned
    let mut message = |defs: &Defs, s: &mut Scan, header: &MessageHeader, data: &[u8]| match defs
        .channels
        .get(&header.channel_id)
    {
        Some(ch) => on_message(defs, ch, header, data),
        None => {
            s.orphaned_messages += 1;
            Ok(true)
        }
    };
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let buf = reader.insert(n);
                let got = file.read(buf).map_err(open)?;
                reader.notify_read(got);
                offset += got as u64;
                continue;
            }
            Ok(LinearReadEvent::Record { data, opcode }) => (opcode, data),
            // the data section's CRC covers the skipped chunks: their damage, said already
            Err(mcap::McapError::BadDataCrc { .. }) if !s.skipped_chunks.is_empty() => break,
            Err(e) => {
                s.damage = Some(e.to_string());
                break;
            }
        };
        let go = match opcode {
            op::CHUNK => match read_chunk(data) {
                Chunk::Records(records) => {
                    let mut go = true;
                    for rec in &records {
                        defs.learn(rec);
                        if let Record::Message { header, data } = rec {
                            go = message(&defs, &mut s, header, data)?;
                            if !go {
                                break;
                            }
                        }
                    }
                    go
                }
                Chunk::Damaged { why, messages } => {
                    s.skipped_chunks.push((offset, why, messages));
                    true
                }
            },
            op::SCHEMA | op::CHANNEL | op::MESSAGE => match mcap::parse_record(opcode, data) {
                Ok(Record::Message { header, data }) => message(&defs, &mut s, &header, &data)?,
                Ok(rec) => {
                    defs.learn(&rec);
                    true
                }
                Err(e) => {
                    s.damage = Some(format!("a record near byte {offset} does not parse: {e}"));
                    break;
                }
            },
            // the summary after the data holds nothing the messages need
            op::DATA_END => break,
            _ => true,
        };
        if !go {
            s.stopped = true;
            break;
        }
    }
    Ok(s)
}

/// Streams every message of an MCAP file to `on_message` (topic, type name, log time, data;
/// it returns false to stop): see [`scan`]. A damaged or cut file is read up to the damage,
/// which [`StreamEnd`] names; skipped chunks are named in [`StreamEnd::skipped`].
pub fn for_each_message(
    path: &Path,
    mut on_message: impl FnMut(&str, &str, u64, &[u8]) -> bool,
) -> Result<StreamEnd, BagError> {
    use std::io::{Read, Seek, SeekFrom};
    let (mut file, meta) = open_regular(path)?;
    let mut tail = [0u8; 8];
    let ends_with_magic = meta.len() >= 16
        && file.seek(SeekFrom::End(-8)).is_ok()
        && file.read_exact(&mut tail).is_ok()
        && tail == *mcap::MAGIC;
    drop(file);
    let s = scan(path, |defs, ch, header, data| {
        Ok(on_message(
            &ch.topic,
            defs.type_name(ch),
            header.log_time,
            data,
        ))
    })?;
    let mut end = StreamEnd {
        damage: s.damage.clone(),
        skipped: s.skipped(),
        ends_with_magic,
    };
    if !s.stopped && end.damage.is_none() && !ends_with_magic {
        end.damage = Some(
            "the file does not end with the MCAP magic: the writer did not finish \
             (`rigsim bag recover` rebuilds it)"
                .into(),
        );
    }
    Ok(end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;
    use std::sync::Arc;

    /// An MCAP file of `chunks` uncompressed chunks of two messages each; message k's data
    /// is `MSG<k>` followed by 64 bytes of k.
    fn uncompressed(path: &Path, chunks: u32) {
        let f = std::fs::File::create(path).unwrap_or_else(|e| panic!("{e}"));
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(None)
            .create(std::io::BufWriter::new(f))
            .unwrap_or_else(|e| panic!("{e}"));
        let ch = Arc::new(mcap::Channel {
            id: 0,
            topic: "/t".into(),
            schema: None,
            message_encoding: "cdr".into(),
            metadata: Default::default(),
        });
        for k in 0..2 * chunks {
            let mut data = format!("MSG{k}").into_bytes();
            data.extend([k as u8; 64]);
            w.write(&mcap::Message {
                channel: ch.clone(),
                sequence: k,
                log_time: u64::from(k),
                publish_time: u64::from(k),
                data: Cow::Owned(data),
            })
            .unwrap_or_else(|e| panic!("{e}"));
            if k % 2 == 1 {
                w.flush().unwrap_or_else(|e| panic!("{e}"));
            }
        }
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn a_chunk_that_fails_its_crc_gives_none_of_its_messages() {
        let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let p = d.path().join("crc.mcap");
        uncompressed(&p, 3);
        let mut bytes = std::fs::read(&p).unwrap_or_default();
        // a sample of message 2 (the second chunk's first) changed: the records still
        // decode, the chunk's CRC fails
        let at = bytes
            .windows(4)
            .position(|w| w == b"MSG2")
            .unwrap_or_else(|| panic!("no MSG2"));
        bytes[at + 10] ^= 0x7f;
        std::fs::write(&p, &bytes).unwrap_or_else(|e| panic!("{e}"));
        let mut seen = Vec::new();
        let end = for_each_message(&p, |_, _, t, _| {
            seen.push(t);
            true
        })
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            seen,
            [0, 1, 4, 5],
            "the damaged chunk's messages are not used"
        );
        let s = end.skipped.unwrap_or_default();
        assert!(
            s.contains("1 damaged chunk") && s.contains("2 messages dropped") && s.contains("CRC"),
            "{s}"
        );
        assert!(end.damage.is_none(), "{:?}", end.damage);
    }

    #[test]
    fn a_file_that_is_not_mcap_is_an_error() {
        let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let p = d.path().join("x.mcap");
        for (bytes, want) in [
            (&b""[..], "empty"),
            (b"hello, not a bag at all", "not an MCAP file"),
        ] {
            std::fs::write(&p, bytes).unwrap_or_else(|e| panic!("{e}"));
            let e = for_each_message(&p, |_, _, _, _| true).expect_err("not a bag");
            assert!(e.to_string().contains(want), "{e}");
        }
    }
}
