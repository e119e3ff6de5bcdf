//! A recording, whatever its layout: one MCAP file ([`BagWriter`]) or a rosbag2 folder
//! ([`FolderWriter`]), behind the calls the recorders make.

use super::BagError;
use super::folder::{FolderWriter, Split};
use super::write::{BagWriter, QosProfile};
use crate::msgs::RosMessage;
use std::path::Path;

/// A recording: one MCAP file or a rosbag2 folder, behind the same calls.
pub enum Recorder {
    File(BagWriter),
    Folder(FolderWriter),
}

impl Recorder {
    /// One file at `path`, or (`folder`) a rosbag2 folder split so.
    pub fn create(path: &Path, force: bool, folder: Option<Split>) -> Result<Self, BagError> {
        Ok(match folder {
            None => Recorder::File(BagWriter::create(path, force)?),
            Some(split) => Recorder::Folder(FolderWriter::create(path, force, split)?),
        })
    }

    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<usize, BagError> {
        match self {
            Recorder::File(b) => b.add_topic::<T>(topic, qos).map(usize::from),
            Recorder::Folder(f) => f.add_topic::<T>(topic, qos),
        }
    }
    pub fn write<T: serde::Serialize>(
        &mut self,
        topic: usize,
        t: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        match self {
            Recorder::File(b) => b.write(topic as u16, t, t, msg),
            Recorder::Folder(f) => f.write(topic, t, msg),
        }
    }
    pub fn flush(&mut self) -> Result<(), BagError> {
        match self {
            Recorder::File(b) => b.flush(),
            Recorder::Folder(f) => f.flush(),
        }
    }
    pub fn messages(&self) -> u64 {
        match self {
            Recorder::File(b) => b.messages(),
            Recorder::Folder(f) => f.messages(),
        }
    }
    pub fn finish(self) -> Result<u64, BagError> {
        match self {
            Recorder::File(b) => b.finish(),
            Recorder::Folder(f) => f.finish(),
        }
    }
}
