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
    for_each_message(path, |m| {
        let type_name = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        on_message(RawMessage {
            topic: &m.channel.topic,
            type_name,
            log_time_ns: m.log_time,
            data: &m.data,
        })
    })
}

/// What rigsim needs of a rosbag2 `metadata.yaml`.
#[derive(Debug, Clone, PartialEq)]
pub struct FolderMetadata {
    pub storage_identifier: String,
    pub files: Vec<PathBuf>,
}

/// Parses `metadata.yaml` of the folder `dir`: its files, each inside the folder.
pub fn folder_metadata(dir: &Path, text: &str) -> Result<FolderMetadata, BagError> {
    let meta_path = dir.join("metadata.yaml");
    let bad = |m: String| content(&meta_path, m);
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
    for f in &meta.files {
        if !f.is_file() {
            return Ok(StreamEnd {
                damage: Some(format!(
                    "{} is listed in metadata.yaml but missing: the bag is read up to it",
                    f.display()
                )),
                ends_with_magic: true,
            });
        }
        let end = for_each_in_file(f, &mut |m| {
            let go = on_message(m);
            stopped |= !go;
            go
        })?;
        if stopped {
            return Ok(end);
        }
        if let Some(d) = end.damage {
            return Ok(StreamEnd {
                damage: Some(format!("{}: {d}", f.display())),
                ends_with_magic: end.ends_with_magic,
            });
        }
    }
    Ok(StreamEnd {
        damage: None,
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
