//! A bag as a stream of raw messages, whatever its storage: an MCAP file, a rosbag2 sqlite3
//! file (`.db3`, Humble's default), or a rosbag2 folder (`metadata.yaml` and its files, split
//! or not, MCAP or sqlite3, read in the order the metadata lists them).

use super::BagError;
use super::mcap_file::{for_each_message, open_regular};
use super::message::{RawMessage, StreamEnd};
use std::io::Read;
use std::path::{Path, PathBuf};

const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

fn content(path: &Path, message: impl Into<String>) -> BagError {
    BagError::Content {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// Streams every message of the bag at `path` to `on_message` (false stops). A damaged,
/// cut or missing part ends the stream there, named in [`StreamEnd::damage`].
pub fn for_each_bag_message(
    path: &Path,
    mut on_message: impl FnMut(RawMessage<'_>) -> bool,
) -> Result<StreamEnd, BagError> {
    if path.is_dir() {
        return for_each_in_folder(path, &mut on_message);
    }
    for_each_in_file(path, &mut on_message)
}

fn for_each_in_file(
    path: &Path,
    on_message: &mut dyn FnMut(RawMessage<'_>) -> bool,
) -> Result<StreamEnd, BagError> {
    let (mut f, _) = open_regular(path)?;
    let mut head = [0u8; 16];
    let n = f.read(&mut head).map_err(|source| BagError::Open {
        path: path.display().to_string(),
        source,
    })?;
    if n == 16 && &head == SQLITE_MAGIC {
        return super::sqlite::for_each_message(path, on_message);
    }
    for_each_message(path, |topic, type_name, log_time_ns, data| {
        on_message(RawMessage {
            topic,
            type_name,
            log_time_ns,
            data,
        })
    })
}

/// What rigsim needs of a rosbag2 `metadata.yaml`.
#[derive(Debug, Clone, PartialEq)]
pub struct FolderMetadata {
    pub storage_identifier: String,
    pub files: Vec<PathBuf>,
}

/// The most nodes a `metadata.yaml` may stand for with its aliases expanded. rosbag2 writes
/// a few dozen per topic and file and no aliases; a document of nested aliases (nine levels
/// of nine stand for 9^9 nodes) would take the loader minutes and gigabytes.
pub const YAML_NODE_LIMIT: u64 = 1_000_000;

/// Checks the YAML event stream of `text` before it is loaded: the number of nodes it
/// stands for, each alias counted as the size of what it names, must stay within
/// [`YAML_NODE_LIMIT`]. Takes time linear in the text.
fn bounded_yaml(text: &str) -> Result<(), String> {
    use yaml_rust2::parser::{Event, Parser};
    let mut parser = Parser::new_from_str(text);
    // the size of each anchor's node, and the open collections (anchor, size so far)
    let mut anchors: std::collections::HashMap<usize, u64> = Default::default();
    let mut open: Vec<(usize, u64)> = Vec::new();
    let mut total: u64 = 0;
    loop {
        let (ev, _) = parser.next_token().map_err(|e| format!("not YAML: {e}"))?;
        // a node of `size` done: into its collection (or the document)
        let mut done = |size: u64, open: &mut Vec<(usize, u64)>| match open.last_mut() {
            Some((_, s)) => *s = s.saturating_add(size),
            None => total = total.saturating_add(size),
        };
        match ev {
            Event::StreamEnd => break,
            Event::Scalar(_, _, anchor, _) => {
                if anchor > 0 {
                    anchors.insert(anchor, 1);
                }
                done(1, &mut open);
            }
            Event::Alias(anchor) => done(anchors.get(&anchor).copied().unwrap_or(1), &mut open),
            Event::SequenceStart(anchor, _) | Event::MappingStart(anchor, _) => {
                open.push((anchor, 1))
            }
            Event::SequenceEnd | Event::MappingEnd => {
                if let Some((anchor, size)) = open.pop() {
                    if anchor > 0 {
                        anchors.insert(anchor, size);
                    }
                    done(size, &mut open);
                }
            }
            _ => {}
        }
        let inside: u64 = open.iter().fold(0, |a, (_, s)| a.saturating_add(*s));
        if total.saturating_add(inside) > YAML_NODE_LIMIT {
            return Err(format!(
                "the YAML stands for more than {YAML_NODE_LIMIT} nodes with its aliases \
                 expanded (rosbag2 writes no aliases): refused as an alias bomb or not a \
                 rosbag2 metadata file"
            ));
        }
    }
    Ok(())
}

/// Parses `metadata.yaml` of the folder `dir`: its files, each inside the folder.
pub fn folder_metadata(dir: &Path, text: &str) -> Result<FolderMetadata, BagError> {
    let meta_path = dir.join("metadata.yaml");
    let bad = |m: String| content(&meta_path, m);
    bounded_yaml(text).map_err(bad)?;
    let docs =
        yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| bad(format!("not YAML: {e}")))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .filter(|i| !i.is_badvalue())
        .ok_or_else(|| {
            bad("no `rosbag2_bagfile_information`: not a rosbag2 metadata file".into())
        })?;
    let s = |k: &str| info[k].as_str().unwrap_or_default().to_string();
    let (format, mode) = (s("compression_format"), s("compression_mode"));
    if !format.is_empty() && !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
        return Err(bad(format!(
            "the bag is compressed ({format}, mode {mode}), which rigsim does not read: \
             decompress it first (`rosbags-convert --src IN --dst OUT` or `ros2 bag convert`)"
        )));
    }
    let storage_identifier = s("storage_identifier");
    if !matches!(storage_identifier.as_str(), "mcap" | "sqlite3") {
        return Err(bad(format!(
            "storage_identifier `{storage_identifier}`: rigsim reads `mcap` and `sqlite3`"
        )));
    }
    let list = info["relative_file_paths"]
        .as_vec()
        .ok_or_else(|| bad("no `relative_file_paths` list".into()))?;
    let mut files = Vec::new();
    for v in list {
        let rel = v
            .as_str()
            .ok_or_else(|| bad("a `relative_file_paths` entry is not a string".into()))?;
        let p = Path::new(rel);
        // rosbag2 writes bare file names (older versions the folder's name in front)
        let inside = p
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)));
        if !inside {
            return Err(bad(format!(
                "file `{rel}` is outside the bag folder (absolute or with ..)"
            )));
        }
        let direct = dir.join(p);
        let named = p.file_name().map(|n| dir.join(n));
        files.push(match named {
            Some(n) if !direct.exists() && n.exists() => n,
            _ => direct,
        });
    }
    if files.is_empty() {
        return Err(bad("`relative_file_paths` is empty".into()));
    }
    Ok(FolderMetadata {
        storage_identifier,
        files,
    })
}

fn for_each_in_folder(
    dir: &Path,
    on_message: &mut dyn FnMut(RawMessage<'_>) -> bool,
) -> Result<StreamEnd, BagError> {
    let meta_path = dir.join("metadata.yaml");
    if meta_path.exists() && !meta_path.is_file() {
        return Err(content(
            &meta_path,
            "is not a regular file (a folder, a device or a pipe): a rosbag2 bag's \
             metadata.yaml is a file",
        ));
    }
    if !meta_path.is_file() {
        return Err(content(
            dir,
            "a folder without metadata.yaml is not a rosbag2 bag: give the bag's folder or an \
             .mcap / .db3 file",
        ));
    }
    let text =
        crate::config::read_bounded(&meta_path, 16 << 20).map_err(|source| BagError::Open {
            path: meta_path.display().to_string(),
            source,
        })?;
    let meta = folder_metadata(dir, &text)?;
    let mut stopped = false;
    // what was skipped in each file, the reading going on
    let mut skipped: Vec<String> = Vec::new();
    let joined = |skipped: &[String]| (!skipped.is_empty()).then(|| skipped.join("; "));
    for f in &meta.files {
        if !f.is_file() {
            let what = if f.exists() {
                "is not a regular file (a folder, a device or a pipe)"
            } else {
                "is missing"
            };
            return Ok(StreamEnd {
                damage: Some(format!(
                    "{} is listed in metadata.yaml but {what}: the bag is read up to it",
                    f.display()
                )),
                skipped: joined(&skipped),
                ends_with_magic: true,
            });
        }
        let end = for_each_in_file(f, &mut |m| {
            let go = on_message(m);
            stopped |= !go;
            go
        })?;
        if let Some(s) = &end.skipped {
            skipped.push(format!("{}: {s}", f.display()));
        }
        if stopped {
            return Ok(StreamEnd {
                skipped: joined(&skipped),
                ..end
            });
        }
        if let Some(d) = end.damage {
            return Ok(StreamEnd {
                damage: Some(format!("{}: {d}", f.display())),
                skipped: joined(&skipped),
                ends_with_magic: end.ends_with_magic,
            });
        }
    }
    Ok(StreamEnd {
        damage: None,
        skipped: joined(&skipped),
        ends_with_magic: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const META: &str = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
                        relative_file_paths:\n    - b_0.mcap\n    - b_1.mcap\n  \
                        compression_format: ''\n  compression_mode: ''\n";

    #[test]
    fn metadata_lists_the_files_in_order() {
        let m = folder_metadata(Path::new("/bags/b"), META).expect("valid");
        assert_eq!(m.storage_identifier, "mcap");
        assert_eq!(
            m.files,
            [
                PathBuf::from("/bags/b/b_0.mcap"),
                PathBuf::from("/bags/b/b_1.mcap")
            ]
        );
    }

    #[test]
    fn an_alias_bomb_is_refused_at_once() {
        // nine levels of nine aliases: 9^9 nodes once expanded
        let mut text = String::from("a0: &a0 [x, x, x, x, x, x, x, x, x]\n");
        for k in 1..=9 {
            let p = format!("*a{}", k - 1);
            text += &format!("a{k}: &a{k} [{}]\n", vec![p; 9].join(", "));
        }
        text += META;
        let t = std::time::Instant::now();
        let e = folder_metadata(Path::new("/b"), &text)
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("aliases expanded") && e.contains("1000000"),
            "{e}"
        );
        assert!(
            t.elapsed() < std::time::Duration::from_secs(2),
            "{:?}",
            t.elapsed()
        );
        // a few aliases are fine
        let few = format!("x: &x [1, 2]\ny: *x\n{META}");
        assert!(folder_metadata(Path::new("/b"), &few).is_ok());
    }

    #[test]
    fn bad_metadata_is_named() {
        let cases = [
            ("key: [", "not YAML"),
            ("other: 1\n", "not a rosbag2 metadata file"),
            (
                &META.replace("b_1.mcap", "../x.mcap"),
                "outside the bag folder",
            ),
            (
                &META.replace("b_1.mcap", "/etc/x.mcap"),
                "outside the bag folder",
            ),
            (
                &META.replace("mcap\n  rel", "mongo\n  rel"),
                "storage_identifier `mongo`",
            ),
            (
                &META.replace(
                    "compression_format: ''\n  compression_mode: ''",
                    "compression_format: zstd\n  compression_mode: FILE",
                ),
                "compressed (zstd, mode FILE)",
            ),
        ];
        for (text, want) in cases {
            let e = folder_metadata(Path::new("/b"), text)
                .expect_err(text)
                .to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
    }
}
