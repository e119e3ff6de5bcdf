//! Labelled datasets: a spec expands to a plan of items ([`spec`]), each item is one
//! recording ([`item`]: MCAP or `.npy`), every complete item is a row of the manifest
//! ([`manifest`]), and [`run`] runs a shard of the plan on every core, resumably.
//!
//! The folder of a dataset:
//!
//! ```text
//! DIR/dataset.json            the plan: format, fingerprint, every item's id and values
//! DIR/<id>.mcap               one bag per item (--format mcap), or
//! DIR/<id>/meta.json, *.npy   one folder per item (--format npy)
//! DIR/journal.<I>-of-<N>.csv  rows of the items shard I completed, in completion order
//! DIR/manifest.csv            every item in plan order (a whole run, or `dataset merge`)
//! DIR/manifest.<I>-of-<N>.csv the part of shard I, in plan order
//! DIR/shards.json             the shard count N every task of the folder uses ([`shard`])
//! DIR/journal.<I>-of-<N>.lock held while a process runs shard I
//! ```
//!
//! Item k belongs to shard k mod N: the plan's last axes vary fastest, so striding spreads
//! every fault kind and speed evenly over the shards (a contiguous range would give one
//! shard all the slow items).

pub mod item;
pub mod manifest;
pub mod run;
pub mod shard;
pub mod spec;

use std::fmt;
use std::path::Path;

/// Reads a spec file and the base configuration file it names (relative to the spec's
/// folder) and expands it.
pub fn load_plan(path: &Path) -> Result<spec::Plan, DatasetError> {
    let read = |p: &Path, what| {
        crate::config::read_bounded(p, crate::config::MAX_CONFIG_BYTES).map_err(|source| {
            DatasetError::Read {
                what,
                path: p.display().to_string(),
                source,
            }
        })
    };
    let text = read(path, "dataset spec")?;
    let origin = path.display().to_string();
    // the spec's `config` key, if any, read before the spec is expanded
    let named: Option<String> = toml::from_str::<toml::Table>(&text)
        .ok()
        .and_then(|t| t.get("config").and_then(|v| v.as_str().map(str::to_string)));
    match named {
        Some(rel) => {
            let p = path.parent().unwrap_or(Path::new(".")).join(&rel);
            let base = read(&p, "base configuration")?;
            spec::Plan::from_toml(&origin, &text, Some((&p.display().to_string(), &base)))
        }
        None => spec::Plan::from_toml(&origin, &text, None),
    }
}

/// Everything that can go wrong with a dataset, with the offending item, key or file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("dataset spec `{key}`: {message}")]
    Spec { key: String, message: String },
    #[error("dataset spec: {}", .0.join("; "))]
    Items(Vec<String>),
    #[error("interrupted while planning ({done} of {total} items expanded): nothing was written")]
    Interrupted { done: usize, total: usize },
    #[error("{path}: {message}")]
    Folder { path: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot read the {what} {path}: {source}")]
    Read {
        what: &'static str,
        path: String,
        source: std::io::Error,
    },
    #[error("--shard `{0}`: expected I/N with 0 <= I < N, e.g. 0/4")]
    Shard(String),
    #[error("{0}")]
    Scheduler(String),
    #[error("item {id}: {message}")]
    Item { id: String, message: String },
    #[error("merge {dir}: {message}")]
    Merge { dir: String, message: String },
}

impl DatasetError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// What one item is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// one rosbag2 MCAP per item, the same bags as `rigsim simulate`
    Mcap,
    /// one folder per item: a float32 `.npy` per sensor, the tacho pulses and `meta.json`
    Npy,
}

impl Format {
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Mcap => "mcap",
            Format::Npy => "npy",
        }
    }
}

/// The part of the plan one process runs: items k with k mod count == index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    pub fn parse(s: &str) -> Result<Shard, DatasetError> {
        let bad = || DatasetError::Shard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn holds(self, item_index: usize) -> bool {
        item_index % self.count == self.index
    }

    pub fn is_whole(self) -> bool {
        self.count == 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_plan() {
        assert_eq!(Shard::parse("1/3").ok(), Some(Shard { index: 1, count: 3 }));
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let shards: Vec<Shard> = (0..3).map(|i| Shard { index: i, count: 3 }).collect();
        for k in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(k)).count(), 1);
        }
    }
}
