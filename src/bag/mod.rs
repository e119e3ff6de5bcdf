//! rosbag2-compatible MCAP: writing, reading (streamed, CRC-checked, bounded) and recovering
//! recordings whose writer died; reading rosbag2's other layouts too (sqlite3 `.db3` files,
//! bag folders with `metadata.yaml`, split or not).

mod chunk;
pub mod folder;
pub mod mcap_file;
pub mod message;
pub mod metadata;
pub mod read;
pub mod recover;
pub mod sink;
pub mod source;
pub mod sqlite;
pub mod write;

use std::path::{Path, PathBuf};

pub use read::{Recording, read_recording};
pub use sink::Recorder;
pub use write::{BagWriter, QosProfile};

/// The ROS 2 distribution the bags are written for (the `rosbag2` metadata record of each
/// MCAP file and a folder's metadata.yaml), whose message conventions and type hashes
/// (RIHS01) they follow.
pub const ROS_DISTRO: &str = "jazzy";

/// What a file being written is named until it is complete (`NAME.partial`, renamed to
/// `NAME`): a bag written so names itself `NAME` in its `rosbag2` record.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// Where a batch job (`bag recover`, `import`) writes its output until it is complete:
/// beside it, hidden and named by the process, so that an interrupted or killed run never
/// leaves a part of a bag under the output's name, nor (with `--force`) replaces the one
/// that was there.
pub fn staging_path(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!(".{name}.{}{PARTIAL_SUFFIX}", std::process::id()))
}

/// Whether `a` and `b` name one file (the same device and inode: a hard link, a symlink or
/// another spelling of the path).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// A staged output file ([`staging_path`]): removed when dropped unless [`Staged::commit`]
/// renamed it to its final name.
pub struct Staged {
    pub path: PathBuf,
    output: PathBuf,
    done: bool,
}

impl Staged {
    /// Stages the file `output`, refusing an existing one unless `force`, and a folder
    /// always (before any work is done, not at the rename).
    pub fn new(output: &Path, force: bool) -> Result<Staged, BagError> {
        if output.is_dir() {
            return Err(BagError::Content {
                path: output.display().to_string(),
                message: "is a folder; give the path of the file to write".into(),
            });
        }
        if output.exists() && !force {
            return Err(BagError::Exists {
                path: output.display().to_string(),
            });
        }
        Ok(Staged {
            path: staging_path(output),
            output: output.to_path_buf(),
            done: false,
        })
    }

    /// Gives the finished file its name, replacing what was there.
    pub fn commit(mut self) -> Result<(), BagError> {
        std::fs::rename(&self.path, &self.output).map_err(|source| BagError::Create {
            path: self.output.display().to_string(),
            source,
        })?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Everything that can go wrong with a bag, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path} already exists; pass --force to overwrite it")]
    Exists { path: String },
    #[error("cannot create {path}: {source}")]
    Create {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Open {
        path: String,
        source: std::io::Error,
    },
    #[error("MCAP error in {path}: {}", mcap_cause(source))]
    Mcap {
        path: String,
        source: mcap::McapError,
    },
    #[error("{path}: {message}")]
    Content { path: String, message: String },
    #[error(
        "interrupted: nothing written to {path} (the input is untouched); run the same \
         command again"
    )]
    Interrupted { path: String },
}

/// An MCAP error in words: an I/O error by its own message ("No space left on device"),
/// which mcap's says only as "I/O error from writing, or reading a compression stream".
fn mcap_cause(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => format!("cannot write or read the file: {io}"),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_io_error_is_said_by_its_cause() {
        let full = std::io::Error::from_raw_os_error(28);
        let e = super::BagError::Mcap {
            path: "b.mcap".into(),
            source: mcap::McapError::Io(full),
        };
        let s = e.to_string();
        assert!(
            s.contains("b.mcap") && s.contains("No space left on device"),
            "{s}"
        );
    }
}
