//! `rigsim bag recover IN OUT`: a bag whose writer died (SIGKILL, power loss) ends without
//! its summary and footer, and readers that seek refuse it. Every message of every complete,
//! CRC-valid chunk is copied into a new, finished and indexed bag, with its channels, schemas
//! and QoS metadata; a damaged chunk is skipped (and counted), the reading goes on after it.

use super::mcap_file::{RECORD_LENGTH_LIMIT, open_regular};
use super::{BagError, BagWriter};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::io::Read;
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
    /// messages dropped because the chunk defining their channel was lost
    pub orphaned_messages: u64,
    /// why the input's reading stopped before its end (None: it was complete)
    pub damage: Option<String>,
}

/// A schema and a channel as read from the input.
#[derive(Clone)]
struct ChannelDef {
    schema_id: u16,
    topic: String,
    message_encoding: String,
    metadata: BTreeMap<String, String>,
}

/// Copies every readable message of `input` into a new bag at `output` (never over an
/// existing file unless `force`, and never over the input).
pub fn recover(input: &Path, output: &Path, force: bool) -> Result<Recovered, BagError> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let (mut file, _) = open_regular(input)?;
    let open = |source| BagError::Open {
        path: input.display().to_string(),
        source,
    };
    if std::fs::canonicalize(input).ok() == std::fs::canonicalize(output).ok() {
        return Err(BagError::Content {
            path: output.display().to_string(),
            message: "is the input; recover into another file".into(),
        });
    }
    let mut out = BagWriter::create(output, force)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_emit_chunks(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    let mut defs: BTreeMap<u16, ChannelDef> = BTreeMap::new();
    let mut written: BTreeMap<u16, u16> = BTreeMap::new();
    let mut r = Recovered {
        messages: 0,
        topics: 0,
        first_log_time_ns: None,
        last_log_time_ns: None,
        skipped_chunks: Vec::new(),
        orphaned_messages: 0,
        damage: None,
    };
    let mut offset: u64 = 0;
    let mut write_message = |out: &mut BagWriter,
                             r: &mut Recovered,
                             defs: &BTreeMap<u16, ChannelDef>,
                             schemas: &BTreeMap<u16, (String, String, Vec<u8>)>,
                             header: &mcap::records::MessageHeader,
                             data: &[u8]|
     -> Result<(), BagError> {
        let ch = match written.get(&header.channel_id) {
            Some(&c) => c,
            None => {
                let Some(def) = defs.get(&header.channel_id) else {
                    r.orphaned_messages += 1;
                    return Ok(());
                };
                let schema = schemas
                    .get(&def.schema_id)
                    .map(|(n, e, d)| (n.as_str(), e.as_str(), &d[..]));
                let c =
                    out.add_channel_like(schema, &def.topic, &def.message_encoding, &def.metadata)?;
                written.insert(header.channel_id, c);
                c
            }
        };
        out.write_raw(ch, header.log_time, header.publish_time, data)?;
        r.first_log_time_ns.get_or_insert(header.log_time);
        r.last_log_time_ns = Some(header.log_time);
        Ok(())
    };
    // the definitions and messages of one record, inside or outside a chunk
    fn learn(
        rec: &Record<'_>,
        schemas: &mut BTreeMap<u16, (String, String, Vec<u8>)>,
        defs: &mut BTreeMap<u16, ChannelDef>,
    ) {
        match rec {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (header.name.clone(), header.encoding.clone(), data.to_vec()),
                );
            }
            Record::Channel(c) => {
                defs.insert(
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
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let buf = reader.insert(n);
                let got = file.read(buf).map_err(open)?;
                reader.notify_read(got);
                offset += got as u64;
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                let rec = match mcap::parse_record(opcode, data) {
                    Ok(rec) => rec,
                    Err(e) => {
                        r.damage = Some(format!("a record near byte {offset} does not parse: {e}"));
                        break;
                    }
                };
                match rec {
                    Record::Chunk { header, data } => {
                        // a chunk counts only whole: its records are kept once it has read
                        // to its end with a valid CRC
                        let mut records = Vec::new();
                        let mut bad = None;
                        match mcap::read::ChunkReader::new(header, &data) {
                            Ok(chunk) => {
                                for rec in chunk {
                                    match rec {
                                        Ok(rec) => records.push(rec.into_owned()),
                                        Err(e) => {
                                            bad = Some(e.to_string());
                                            break;
                                        }
                                    }
                                }
                            }
                            Err(e) => bad = Some(e.to_string()),
                        }
                        if let Some(why) = bad {
                            r.skipped_chunks.push((offset, why));
                            continue;
                        }
                        for rec in &records {
                            learn(rec, &mut schemas, &mut defs);
                            if let Record::Message { header, data } = rec {
                                write_message(&mut out, &mut r, &defs, &schemas, header, data)?;
                            }
                        }
                    }
                    Record::Message { header, data } => {
                        write_message(&mut out, &mut r, &defs, &schemas, &header, &data)?;
                    }
                    Record::DataEnd(_) => break,
                    other => learn(&other, &mut schemas, &mut defs),
                }
            }
            Err(e) => {
                r.damage = Some(e.to_string());
                break;
            }
        }
    }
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
