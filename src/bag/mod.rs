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
pub mod staged;
pub mod write;

pub use read::{Recording, read_recording};
pub use sink::Recorder;
pub use staged::{Staged, StagedFolder, same_file, staging_path};
pub use write::{BagWriter, QosProfile};

/// The ROS 2 distribution the bags are written for (the `rosbag2` metadata record of each
/// MCAP file and a folder's metadata.yaml), whose message conventions and type hashes
/// (RIHS01) they follow.
pub const ROS_DISTRO: &str = "jazzy";

/// What a file being written is named until it is complete (`NAME.partial`, renamed to
/// `NAME`): a bag written so names itself `NAME` in its `rosbag2` record.
pub const PARTIAL_SUFFIX: &str = ".partial";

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
