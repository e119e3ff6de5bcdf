//! `rigsim bag recover IN OUT`: a bag whose writer died (SIGKILL, power loss) ends without
//! its summary and footer, and readers that seek refuse it. Every message of every complete,
//! CRC-valid chunk is copied into a new, finished and indexed bag, with its channels, schemas
//! and QoS metadata; a damaged chunk is skipped (and counted), the reading goes on after it.
//! The new bag is written staged ([`super::Staged`]): a stop request (SIGINT) or a kill
//! leaves nothing under the output's name, and an existing output (`--force`) is replaced
//! only by a finished one.

use super::mcap_file::{open_mcap, scan};
use super::metadata::{FileStat, TopicMeta, metadata_yaml};
use super::staged::split_files;
use super::{BagError, BagWriter, Staged, StagedFolder, same_file};
use crate::stop::Stop;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a recovery kept.
#[derive(Debug, Clone, PartialEq, Default)]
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
    /// the topics kept, as a folder's `metadata.yaml` lists them
    pub topic_list: Vec<TopicMeta>,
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

/// Copies every readable message of `input` into a new bag at `output` (never over an
/// existing file unless `force`, and never over the input, by whatever name). A `stop`
/// request ends it with [`BagError::Interrupted`] and nothing written.
pub fn recover(
    input: &Path,
    output: &Path,
    force: bool,
    stop: &Stop,
) -> Result<Recovered, BagError> {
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
    let staged = Staged::new(output, force)?;
    let r = copy_readable(input, &staged.path, output, stop)?;
    staged.commit()?;
    Ok(r)
}

/// [`recover`]'s copy, into `path`, a bag that will be named `output`.
fn copy_readable(
    input: &Path,
    path: &Path,
    output: &Path,
    stop: &Stop,
) -> Result<Recovered, BagError> {
    let mut out = BagWriter::create(path, true)?.recorded_as(output);
    let mut interrupted = false;
    // input channel id -> output channel id
    let mut written: BTreeMap<u16, u16> = BTreeMap::new();
    let mut r = Recovered::default();
    // output channel id -> its topic's index in r.topic_list
    let mut listed: BTreeMap<u16, usize> = BTreeMap::new();
    let s = scan(input, |defs, def, header, data| {
        if stop.is_requested() {
            interrupted = true;
            return Ok(false);
        }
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
                let meta = |k: &str| def.metadata.get(k).cloned().unwrap_or_default();
                let type_name = schema.map_or_else(String::new, |s| s.0.to_string());
                let k = match r.topic_list.iter().position(|t| t.topic == def.topic) {
                    Some(k) => k,
                    None => {
                        r.topic_list.push(TopicMeta {
                            topic: def.topic.clone(),
                            type_name,
                            qos_yaml: meta("offered_qos_profiles"),
                            hash: meta("topic_type_hash"),
                            count: 0,
                        });
                        r.topic_list.len() - 1
                    }
                };
                listed.insert(c, k);
                c
            }
        };
        out.write_raw(ch, header.log_time, header.publish_time, data)?;
        if let Some(t) = listed.get(&ch).and_then(|&k| r.topic_list.get_mut(k)) {
            t.count += 1;
        }
        r.first_log_time_ns.get_or_insert(header.log_time);
        r.last_log_time_ns = Some(header.log_time);
        Ok(true)
    })?;
    if interrupted {
        return Err(BagError::Interrupted {
            path: output.display().to_string(),
        });
    }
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

/// Recovers a rosbag2 folder whose writer died before its `metadata.yaml` (or whose
/// metadata is lost): every split file `<name>_<k>.mcap` the folder holds is recovered, in
/// the order of k, into the folder `output` (named `<out>_<k>.mcap` there, renumbered from
/// 0; a file with no readable message is left out), and its `metadata.yaml` is rebuilt from
/// what was kept. `input` is never written to.
pub fn recover_folder(
    input: &Path,
    output: &Path,
    force: bool,
    stop: &Stop,
) -> Result<Recovered, BagError> {
    let name = input
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().and_then(|n| n.to_str()).map(str::to_string))
        .ok_or_else(|| content_err(input, "a bag folder needs a name".into()))?;
    let files = split_files(input, &name)?;
    if files.is_empty() {
        return Err(content_err(
            input,
            format!(
                "holds no split file {name}_<k>.mcap: not a rigsim or rosbag2 folder to \
                 recover"
            ),
        ));
    }
    check_outside(input, output)?;
    // written beside and moved in when finished: a stop leaves the folder as it was
    let staged = StagedFolder::new(output, force)?;
    let out_name = staged.name().to_string();
    let mut all = Recovered::default();
    let mut stats: Vec<FileStat> = Vec::new();
    let mut damage = folder_damage(input, &name, &files);
    for (_, path) in &files {
        let shown = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let file = format!("{out_name}_{}.mcap", stats.len());
        let target = staged.path.join(&file);
        let r = match recover(path, &target, true, stop) {
            Ok(r) => r,
            Err(BagError::Interrupted { .. }) => {
                return Err(BagError::Interrupted {
                    path: output.display().to_string(),
                });
            }
            Err(e) => {
                // a file that is not a bag at all (empty, cut inside its header) holds nothing
                let _ = std::fs::remove_file(&target);
                damage.push(format!("{shown}: {e}"));
                continue;
            }
        };
        all.add_losses(&r, &shown, &mut damage);
        if r.messages == 0 {
            let _ = std::fs::remove_file(&target);
            continue;
        }
        stats.push(FileStat {
            name: file,
            first_ns: r.first_log_time_ns,
            last_ns: r.last_log_time_ns.unwrap_or(0),
            count: r.messages,
        });
        all.add_messages(r);
    }
    all.topics = all.topic_list.len();
    all.damage = (!damage.is_empty()).then(|| damage.join("; "));
    let p = staged.path.join("metadata.yaml");
    std::fs::write(&p, metadata_yaml(&all.topic_list, &stats)).map_err(|source| {
        BagError::Create {
            path: p.display().to_string(),
            source,
        }
    })?;
    staged.commit()?;
    Ok(all)
}

/// A problem with what a path holds.
fn content_err(path: &Path, message: String) -> BagError {
    BagError::Content {
        path: path.display().to_string(),
        message,
    }
}

/// Refuses an output that is the input folder or lies inside it (where the output would
/// be, although it may not exist yet).
fn check_outside(input: &Path, output: &Path) -> Result<(), BagError> {
    let out_abs = output.file_name().and_then(|n| {
        let parent = output.parent().filter(|p| !p.as_os_str().is_empty());
        let parent = match parent {
            Some(p) => p.canonicalize().ok(),
            None => std::env::current_dir().ok(),
        };
        parent.map(|p| p.join(n))
    });
    let inside = match (out_abs, input.canonicalize()) {
        (Some(o), Ok(i)) => o.starts_with(&i),
        _ => false,
    };
    if same_file(input, output) || inside {
        return Err(content_err(
            output,
            format!(
                "is the input folder {} or inside it; recover into another folder",
                input.display()
            ),
        ));
    }
    Ok(())
}

/// What the folder itself lost: its metadata, and the split files missing from the
/// numbering (a gap is a lost file).
fn folder_damage(input: &Path, name: &str, files: &[(u64, PathBuf)]) -> Vec<String> {
    let mut damage = Vec::new();
    let lost: Vec<String> = (0..files.last().map_or(0, |f| f.0))
        .filter(|k| !files.iter().any(|f| f.0 == *k))
        .map(|k| format!("{name}_{k}.mcap"))
        .collect();
    if !input.join("metadata.yaml").is_file() {
        damage.push(format!(
            "the folder has no metadata.yaml (its writer did not finish); rebuilt from its {} \
             split files",
            files.len()
        ));
    }
    if !lost.is_empty() {
        damage.push(format!("the split files {} are missing", lost.join(", ")));
    }
    damage
}

impl Recovered {
    /// Adds what recovering split file `shown` dropped (its chunks named by the file).
    fn add_losses(&mut self, r: &Recovered, shown: &str, damage: &mut Vec<String>) {
        self.skipped_messages += r.skipped_messages;
        self.orphaned_messages += r.orphaned_messages;
        self.skipped_chunks.extend(
            r.skipped_chunks
                .iter()
                .map(|(at, why)| (*at, format!("{shown}: {why}"))),
        );
        if let Some(d) = &r.damage {
            damage.push(format!("{shown}: {d}"));
        }
    }

    /// Adds a kept split file's messages: their count, time span and topics.
    fn add_messages(&mut self, r: Recovered) {
        self.messages += r.messages;
        self.first_log_time_ns = self
            .first_log_time_ns
            .min(r.first_log_time_ns)
            .or(self.first_log_time_ns.or(r.first_log_time_ns));
        self.last_log_time_ns = self.last_log_time_ns.max(r.last_log_time_ns);
        for t in r.topic_list {
            match self.topic_list.iter_mut().find(|a| a.topic == t.topic) {
                Some(a) => a.count += t.count,
                None => self.topic_list.push(t),
            }
        }
    }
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
        let r = recover(&bad, &out, true, &Stop::new()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.skipped_chunks.len(), 1, "{r:?}");
        assert_eq!(r.messages, 5, "{r:?}");
        let rec = crate::bag::read_recording(&out).unwrap_or_else(|e| panic!("{e}"));
        assert!(rec.truncated.is_none());
        assert_eq!(rec.accel.len(), 5);
        assert!(
            recover(&out, &out, true, &Stop::new()).is_err(),
            "never over the input"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_stopped_recovery_writes_nothing_and_keeps_what_was_there() {
        let d = std::env::temp_dir().join(format!("rigsim-recover-stop-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        let (src, out) = (d.join("src.mcap"), d.join("out.mcap"));
        bag(&src, 6);
        let stop = Stop::new();
        stop.request();
        let e = recover(&src, &out, false, &stop)
            .err()
            .map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("interrupted")),
            "{e:?}"
        );
        let names = || -> Vec<String> {
            std::fs::read_dir(&d)
                .map(|r| {
                    r.flatten()
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default()
        };
        assert_eq!(
            names(),
            vec!["src.mcap".to_string()],
            "no output, no staged file"
        );
        // with --force, the existing output survives a stopped run untouched
        std::fs::write(&out, b"the earlier output").unwrap_or_default();
        assert!(recover(&src, &out, true, &stop).is_err());
        assert_eq!(
            std::fs::read(&out).unwrap_or_default(),
            b"the earlier output"
        );
        // and a finished one names itself by the output's name, not the staged one's
        recover(&src, &out, true, &Stop::new()).unwrap_or_else(|e| panic!("{e}"));
        let rec = crate::bag::read_recording(&out).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(rec.accel.len(), 6);
        assert_eq!(names().len(), 2, "{:?}", names());
        // a folder as the output file is refused before any work, even with --force
        let e = recover(&src, &d, true, &Stop::new())
            .err()
            .map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("is a folder")),
            "{e:?}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
