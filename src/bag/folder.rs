//! Writing a rosbag2 folder: MCAP files `<name>_0.mcap`, `<name>_1.mcap`, ... split by
//! duration and size, and the `metadata.yaml` that lists them (what `ros2 bag record -s mcap
//! --max-bag-duration` makes). Messages are encoded once and written to the current file.

use super::BagError;
use super::metadata::{FileStat, TopicMeta, metadata_yaml};
use super::write::{BagWriter, QosProfile};
use crate::msgs::{RosMessage, to_cdr};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// When a folder's current file is closed and the next begun (a file always holds at least
/// one message).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Split {
    /// log time since the file's first message, ns
    pub max_duration_ns: Option<u64>,
    /// bytes of the file on disk (chunks of about 1 MiB reach the disk when they close, so a
    /// file ends up to a chunk past this)
    pub max_bytes: Option<u64>,
}

struct TopicSpec {
    topic: String,
    type_name: &'static str,
    schema: String,
    hash: String,
    qos_yaml: String,
    count: u64,
}

pub struct FolderWriter {
    dir: PathBuf,
    base: String,
    split: Split,
    topics: Vec<TopicSpec>,
    files: Vec<FileStat>,
    current: Option<BagWriter>,
    /// the current file's channel id of each topic
    channels: Vec<u16>,
}

fn content(path: &Path, message: impl Into<String>) -> BagError {
    BagError::Content {
        path: path.display().to_string(),
        message: message.into(),
    }
}

impl FolderWriter {
    /// Creates the folder `dir` (an existing one is an error unless `force`, which empties it
    /// of earlier bag files).
    pub fn create(dir: &Path, force: bool, split: Split) -> Result<Self, BagError> {
        let p = dir.display().to_string();
        let base = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| content(dir, "a bag folder needs a name"))?
            .to_string();
        if dir.exists() {
            if !force {
                return Err(BagError::Exists { path: p });
            }
            if !dir.is_dir() {
                return Err(content(dir, "exists and is not a folder"));
            }
            for e in std::fs::read_dir(dir).map_err(|source| BagError::Create {
                path: p.clone(),
                source,
            })? {
                let e = e.map_err(|source| BagError::Create {
                    path: p.clone(),
                    source,
                })?;
                let n = e.file_name().to_string_lossy().into_owned();
                if n == "metadata.yaml" || (n.starts_with(&base) && n.ends_with(".mcap")) {
                    std::fs::remove_file(e.path()).map_err(|source| BagError::Create {
                        path: e.path().display().to_string(),
                        source,
                    })?;
                }
            }
        }
        Self::create_named(dir, base, split)
    }

    /// A new folder `dir` whose files are named by `base` (the name of the folder they will
    /// be moved into: a staged folder, [`super::StagedFolder`]).
    pub fn create_named(dir: &Path, base: String, split: Split) -> Result<Self, BagError> {
        std::fs::create_dir_all(dir).map_err(|source| BagError::Create {
            path: dir.display().to_string(),
            source,
        })?;
        let mut w = FolderWriter {
            dir: dir.to_path_buf(),
            base,
            split,
            topics: Vec::new(),
            files: Vec::new(),
            current: None,
            channels: Vec::new(),
        };
        w.open_next()?;
        Ok(w)
    }

    fn open_next(&mut self) -> Result<(), BagError> {
        let name = format!("{}_{}.mcap", self.base, self.files.len());
        let mut bag = BagWriter::create_split(&self.dir.join(&name))?;
        self.channels = self
            .topics
            .iter()
            .map(|t| add(&mut bag, t))
            .collect::<Result<_, _>>()?;
        self.files.push(FileStat {
            name,
            first_ns: None,
            last_ns: 0,
            count: 0,
        });
        self.current = Some(bag);
        Ok(())
    }

    /// Adds a topic of message type `T`; returns its index for [`FolderWriter::write`].
    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<usize, BagError> {
        let hash = T::type_hash().map_err(|e| content(&self.dir, e.to_string()))?;
        let spec = TopicSpec {
            topic: topic.to_string(),
            type_name: T::TYPE_NAME,
            schema: T::schema_text(),
            hash,
            qos_yaml: qos.to_rosbag2_yaml(),
            count: 0,
        };
        if let Some(bag) = self.current.as_mut() {
            self.channels.push(add(bag, &spec)?);
        }
        self.topics.push(spec);
        Ok(self.topics.len() - 1)
    }

    /// Writes one message, after starting the next file if the current one is full.
    pub fn write<T: Serialize>(
        &mut self,
        topic: usize,
        log_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let data = to_cdr(msg).map_err(|e| content(&self.dir, e.to_string()))?;
        let full = match (self.files.last(), self.current.as_ref()) {
            (Some(f), Some(bag)) if f.count > 0 => {
                let since = log_time_ns.saturating_sub(f.first_ns.unwrap_or(log_time_ns));
                self.split.max_duration_ns.is_some_and(|d| since >= d)
                    || self
                        .split
                        .max_bytes
                        .is_some_and(|b| bag.bytes_on_disk() >= b)
            }
            _ => false,
        };
        if full {
            if let Some(bag) = self.current.take() {
                bag.finish()?;
            }
            self.open_next()?;
        }
        let bag = self
            .current
            .as_mut()
            .ok_or_else(|| content(&self.dir, "the folder writer is finished"))?;
        let channel = *self
            .channels
            .get(topic)
            .ok_or_else(|| content(&self.dir, format!("no topic {topic}")))?;
        bag.write_raw(channel, log_time_ns, log_time_ns, &data)?;
        let t = self
            .topics
            .get_mut(topic)
            .ok_or_else(|| content(&self.dir, format!("no topic {topic}")))?;
        t.count += 1;
        if let Some(f) = self.files.last_mut() {
            f.first_ns = Some(f.first_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
            f.last_ns = f.last_ns.max(log_time_ns);
            f.count += 1;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), BagError> {
        match self.current.as_mut() {
            Some(b) => b.flush(),
            None => Ok(()),
        }
    }

    pub fn messages(&self) -> u64 {
        self.files.iter().map(|f| f.count).sum()
    }

    /// Finishes the current file and writes `metadata.yaml`; returns the messages written.
    pub fn finish(mut self) -> Result<u64, BagError> {
        if let Some(bag) = self.current.take() {
            bag.finish()?;
        }
        let yaml = self.metadata_yaml();
        let p = self.dir.join("metadata.yaml");
        std::fs::write(&p, yaml).map_err(|source| BagError::Create {
            path: p.display().to_string(),
            source,
        })?;
        Ok(self.messages())
    }

    fn metadata_yaml(&self) -> String {
        let topics: Vec<TopicMeta> = self
            .topics
            .iter()
            .map(|t| TopicMeta {
                topic: t.topic.clone(),
                type_name: t.type_name.to_string(),
                qos_yaml: t.qos_yaml.clone(),
                hash: t.hash.clone(),
                count: t.count,
            })
            .collect();
        metadata_yaml(&topics, &self.files)
    }
}

fn add(bag: &mut BagWriter, t: &TopicSpec) -> Result<u16, BagError> {
    let meta = std::collections::BTreeMap::from([
        ("offered_qos_profiles".to_string(), t.qos_yaml.clone()),
        ("topic_type_hash".to_string(), t.hash.clone()),
    ]);
    bag.add_channel_like(
        Some((t.type_name, "ros2msg", t.schema.as_bytes())),
        &t.topic,
        "cdr",
        &meta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::AccelBlock;

    fn block(i: u64) -> AccelBlock {
        // noise, so that zstd cannot shrink a block to nothing
        let mut x = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let samples = (0..4800)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 40) as f32
            })
            .collect();
        AccelBlock {
            first_sample_index: i * 4800,
            sample_rate_hz: 48_000.0,
            samples,
            ..AccelBlock::default()
        }
    }

    #[test]
    fn files_split_by_duration_and_by_size_and_the_metadata_lists_them() {
        let dir = tempfile::tempdir().expect("tmp");
        for (split, want_files) in [
            (
                Split {
                    max_duration_ns: Some(1_000_000_000),
                    max_bytes: None,
                },
                3,
            ),
            (
                Split {
                    max_duration_ns: None,
                    max_bytes: Some(40_000),
                },
                5,
            ),
        ] {
            let out = dir.path().join("run");
            let mut w = FolderWriter::create(&out, true, split).expect("create");
            let t = w
                .add_topic::<AccelBlock>("/rig/accel", QosProfile::stream(10))
                .expect("topic");
            // 25 blocks, 0.1 s apart, a chunk closed every 5 (as the recorders do every second)
            for i in 0..25u64 {
                w.write(t, i * 100_000_000, &block(i)).expect("write");
                if i % 5 == 4 {
                    w.flush().expect("flush");
                }
            }
            assert_eq!(w.finish().expect("finish"), 25);
            let meta = std::fs::read_to_string(out.join("metadata.yaml")).expect("metadata");
            let m = crate::bag::source::folder_metadata(&out, &meta).expect("rigsim reads it");
            assert_eq!(m.files.len(), want_files, "{split:?}: {meta}");
            let mut n = 0;
            crate::bag::source::for_each_bag_message(&out, |_| {
                n += 1;
                true
            })
            .expect("reads");
            assert_eq!(n, 25, "{split:?}");
        }
    }
}
