//! Writing MCAP with the rosbag2 conventions: profile `ros2`, one `ros2msg` schema per type
//! (full text, dependencies appended), `cdr` channels carrying `offered_qos_profiles` and
//! `topic_type_hash`, a `rosbag2` metadata record, zstd chunks, statistics and summary.
//!
//! The `rosbag2` record is the one rosbag2's MCAP storage writes when it closes a file: key
//! `serialized_metadata`, the YAML of the bag's `BagMetadata` (what a folder's
//! `metadata.yaml` holds under `rosbag2_bagfile_information`), which rosbag2 from Jazzy on
//! reads the bag's metadata from, and key `ROS_DISTRO`, which earlier releases wrote and read.
//! A split file of a folder carries `ROS_DISTRO` alone (its folder's `metadata.yaml` lists
//! the bag), written first, so that a file whose writer died carries it too.

use super::BagError;
use super::metadata::{FileStat, TopicMeta, bagfile_information};
use crate::msgs::{RosMessage, to_cdr};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The QoS a topic is offered with (what rosbag2 records per channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfile {
    pub reliable: bool,
    pub transient_local: bool,
    pub depth: u32,
}

impl QosProfile {
    /// Reliable, volatile, keep-last `depth`: the sample streams.
    pub fn stream(depth: u32) -> Self {
        QosProfile {
            reliable: true,
            transient_local: false,
            depth,
        }
    }
    /// Reliable, transient local, keep-last 1: the latched state.
    pub fn latched() -> Self {
        QosProfile {
            reliable: true,
            transient_local: true,
            depth: 1,
        }
    }

    /// `offered_qos_profiles` in the integer form that rosbag2 of Humble and later reads
    /// (metadata version <= 8 semantics).
    pub fn to_rosbag2_yaml(&self) -> String {
        let inf = "{sec: 9223372036, nsec: 854775807}";
        format!(
            "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline: {inf}\n  lifespan: {inf}\n  liveliness: 1\n  liveliness_lease_duration: {inf}\n  avoid_ros_namespace_conventions: false\n",
            self.depth,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
        )
    }
}

/// An MCAP file being written.
pub struct BagWriter {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    sequences: BTreeMap<u16, u32>,
    messages: u64,
    /// a single-file bag: what its `rosbag2` record will say (None: a folder's split file)
    listing: Option<Listing>,
    /// the file's name in its `rosbag2` record when it is written under another (staged)
    record_name: Option<String>,
}

/// What a single-file bag's `rosbag2` record lists: its topics (by channel id) with their
/// counts, and the range of its log times.
#[derive(Default)]
struct Listing {
    topics: BTreeMap<u16, TopicMeta>,
    first_ns: Option<u64>,
    last_ns: u64,
}

impl BagWriter {
    /// Creates `path`; an existing file is an error unless `force`.
    /// A single-file bag (its `rosbag2` record, with `serialized_metadata`, is written when
    /// it is finished).
    pub fn create(path: &Path, force: bool) -> Result<Self, BagError> {
        Self::open(path, force, Some(Listing::default()))
    }

    /// A split file of a rosbag2 folder (its `rosbag2` record carries `ROS_DISTRO` alone,
    /// written at once).
    pub(crate) fn create_split(path: &Path) -> Result<Self, BagError> {
        Self::open(path, true, None)
    }

    fn open(path: &Path, force: bool, listing: Option<Listing>) -> Result<Self, BagError> {
        let p = path.display().to_string();
        if path.exists() && !force {
            return Err(BagError::Exists { path: p });
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| BagError::Create {
                path: p.clone(),
                source,
            })?;
        }
        let file = File::create(path).map_err(|source| BagError::Create {
            path: p.clone(),
            source,
        })?;
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("rigsim ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(1024 * 1024))
            .create(BufWriter::new(file))
            .map_err(|source| BagError::Mcap {
                path: p.clone(),
                source,
            })?;
        if listing.is_none() {
            writer
                .write_metadata(&rosbag2_record(None))
                .map_err(|source| BagError::Mcap { path: p, source })?;
        }
        Ok(BagWriter {
            writer: Some(writer),
            path: path.to_path_buf(),
            sequences: BTreeMap::new(),
            messages: 0,
            listing,
            record_name: None,
        })
    }

    /// Names the file `name` in its `rosbag2` record: the name it will have once a staged
    /// output ([`super::Staged`]) is committed.
    pub fn recorded_as(mut self, name: &Path) -> Self {
        self.record_name = name.file_name().map(|n| n.to_string_lossy().into_owned());
        self
    }

    fn err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.path.display().to_string(),
            source,
        }
    }

    fn w(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, BagError> {
        let p = self.path.display().to_string();
        self.writer.as_mut().ok_or(BagError::Content {
            path: p,
            message: "the bag is already finished".into(),
        })
    }

    /// Adds a topic of message type `T` and returns its channel id.
    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<u16, BagError> {
        let schema = T::schema_text();
        let hash = T::type_hash().map_err(|e| BagError::Content {
            path: self.path.display().to_string(),
            message: e.to_string(),
        })?;
        let w = self.w()?;
        let sid = w.add_schema(T::TYPE_NAME, "ros2msg", schema.as_bytes());
        let sid = sid.map_err(|e| self.err(e))?;
        let meta = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.to_rosbag2_yaml()),
            ("topic_type_hash".to_string(), hash),
        ]);
        let w = self.w()?;
        let ch = w.add_channel(sid, topic, "cdr", &meta);
        let ch = ch.map_err(|e| self.err(e))?;
        self.list(ch, topic, T::TYPE_NAME, &meta);
        Ok(ch)
    }

    /// Lists a channel for the `rosbag2` record (once per channel).
    fn list(
        &mut self,
        channel: u16,
        topic: &str,
        type_name: &str,
        meta: &BTreeMap<String, String>,
    ) {
        if let Some(l) = &mut self.listing {
            let m = |k: &str| meta.get(k).cloned().unwrap_or_default();
            l.topics.entry(channel).or_insert_with(|| TopicMeta {
                topic: topic.to_string(),
                type_name: type_name.to_string(),
                qos_yaml: m("offered_qos_profiles"),
                hash: m("topic_type_hash"),
                count: 0,
            });
        }
    }

    /// Adds a channel with the schema, encodings and metadata of another bag's (recovery).
    pub fn add_channel_like(
        &mut self,
        schema: Option<(&str, &str, &[u8])>,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, BagError> {
        let w = self.w()?;
        let sid = match schema {
            Some((name, encoding, data)) => w.add_schema(name, encoding, data),
            None => Ok(0),
        };
        let sid = sid.map_err(|e| self.err(e))?;
        let w = self.w()?;
        let ch = w.add_channel(sid, topic, message_encoding, metadata);
        let ch = ch.map_err(|e| self.err(e))?;
        self.list(ch, topic, schema.map_or("", |s| s.0), metadata);
        Ok(ch)
    }

    /// Writes one message: CDR-encoded exactly as on the wire.
    pub fn write<T: Serialize>(
        &mut self,
        channel: u16,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let data = to_cdr(msg).map_err(|e| BagError::Content {
            path: self.path.display().to_string(),
            message: e.to_string(),
        })?;
        self.write_raw(channel, log_time_ns, publish_time_ns, &data)
    }

    /// Writes an already encoded CDR payload.
    pub fn write_raw(
        &mut self,
        channel: u16,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let seq = self.sequences.entry(channel).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let w = self.w()?;
        let r = w.write_to_known_channel(&header, data);
        r.map_err(|e| self.err(e))?;
        self.messages += 1;
        if let Some(l) = &mut self.listing {
            if let Some(t) = l.topics.get_mut(&channel) {
                t.count += 1;
            }
            l.first_ns = Some(l.first_ns.map_or(log_time_ns, |f| f.min(log_time_ns)));
            l.last_ns = l.last_ns.max(log_time_ns);
        }
        Ok(())
    }

    /// Closes the current chunk and flushes it to disk, so that a crash after this point
    /// loses nothing before it (`rigsim bag recover` reads such a file).
    pub fn flush(&mut self) -> Result<(), BagError> {
        let w = self.w()?;
        let r = w.flush();
        r.map_err(|e| self.err(e))
    }

    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Bytes of the file on disk so far (closed chunks; the open one is in memory).
    pub fn bytes_on_disk(&self) -> u64 {
        std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the summary, statistics and footer. Always call it; dropping the writer
    /// finishes too, but cannot report errors.
    pub fn finish(mut self) -> Result<u64, BagError> {
        self.close().map_err(|e| self.err(e))?;
        Ok(self.messages)
    }

    /// The `rosbag2` record of a single-file bag, then the summary and footer.
    fn close(&mut self) -> Result<(), mcap::McapError> {
        let Some(mut w) = self.writer.take() else {
            return Ok(());
        };
        if let Some(l) = &self.listing {
            // the name the file will have once complete
            let name = self
                .path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let name = match &self.record_name {
                Some(n) => n.clone(),
                None => name
                    .strip_suffix(super::PARTIAL_SUFFIX)
                    .map(str::to_string)
                    .unwrap_or(name),
            };
            let topics: Vec<TopicMeta> = l.topics.values().cloned().collect();
            let file = FileStat {
                name,
                first_ns: l.first_ns,
                last_ns: l.last_ns,
                count: self.messages,
            };
            w.write_metadata(&rosbag2_record(Some(bagfile_information(&topics, &[file]))))?;
        }
        w.finish().map(|_| ())
    }
}

/// The `rosbag2` metadata record: `ROS_DISTRO`, and `serialized_metadata` when given.
fn rosbag2_record(serialized_metadata: Option<String>) -> mcap::records::Metadata {
    let mut metadata = BTreeMap::from([("ROS_DISTRO".to_string(), super::ROS_DISTRO.into())]);
    if let Some(y) = serialized_metadata {
        metadata.insert("serialized_metadata".to_string(), y);
    }
    mcap::records::Metadata {
        name: "rosbag2".into(),
        metadata,
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if let Err(e) = self.close() {
            eprintln!("rigsim: could not finish {}: {e}", self.path.display());
        }
    }
}

#[cfg(test)]
mod record_tests {
    use super::*;

    #[test]
    fn a_file_written_under_its_partial_name_names_itself_by_its_final_one() {
        let dir = tempfile::tempdir().expect("a folder");
        let p = dir
            .path()
            .join(format!("item.mcap{}", super::super::PARTIAL_SUFFIX));
        let mut w = BagWriter::create(&p, false).expect("created");
        let c = w
            .add_topic::<crate::msgs::RigState>("/rig/state", QosProfile::latched())
            .expect("a topic");
        w.write(c, 5, 5, &crate::msgs::RigState::default())
            .expect("written");
        assert_eq!(w.finish().expect("finished"), 1);
        let buf = std::fs::read(&p).expect("read");
        let summary = mcap::Summary::read(&buf).expect("read").expect("a summary");
        let idx = &summary.metadata_indexes[0];
        let m = mcap::read::metadata(&buf, idx).expect("the record");
        assert_eq!(m.name, "rosbag2");
        let y = &m.metadata["serialized_metadata"];
        assert!(y.contains("relative_file_paths:\n  - item.mcap\n"), "{y}");
        assert!(y.contains("message_count: 1\n"), "{y}");
        assert!(!y.contains("partial"), "{y}");
    }
}
