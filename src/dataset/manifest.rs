//! The manifest: one CSV row per complete item, its swept values and ground-truth labels
//! (from [`crate::stream::ground_truth`], the code that writes `RigState`), and the file's
//! size and sha256. The journal is the same rows appended as items complete.

use super::DatasetError;
use super::spec::{Item, cell};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The label and bookkeeping columns after the swept values.
const LABELS: [&str; 21] = [
    "fault_kind",
    "fault_component",
    "fault_bearing",
    "fault_size_m",
    "fault_depth_m",
    "fault_roughness_rms_m",
    "fault_growth_per_s",
    "fault_onset_s",
    "fault_onset_sample_index",
    "shaft_speed_hz",
    "load_torque_nm",
    "sample_rate_hz",
    "sample_count",
    "seconds",
    "seed",
    "sensors",
    "changes",
    "config_sha256",
    "format",
    "file_bytes",
    "file_sha256",
];

/// What an item's recording turned out to be.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// relative to the dataset folder: `<id>.mcap` or `<id>/meta.json`
    pub file: String,
    pub bytes: u64,
    pub sha256: String,
    pub sample_count: u64,
}

/// The columns: `id`, `file`, one `axis.<key>` per swept key, then the labels.
pub fn header(axes: &[String]) -> Vec<String> {
    let mut h = vec!["id".to_string(), "file".to_string()];
    h.extend(axes.iter().map(|a| format!("axis.{a}")));
    h.extend(LABELS.iter().map(|s| s.to_string()));
    h
}

pub fn row(item: &Item, format: &str, w: &Written) -> Vec<String> {
    let g = &item.labels.truth;
    let mut r = vec![item.id.clone(), w.file.clone()];
    r.extend(item.values.iter().map(cell));
    r.extend([
        g.fault_kind.to_string(),
        g.fault_component.clone(),
        g.fault_bearing.to_string(),
        g.fault_size_m.to_string(),
        g.fault_depth_m.to_string(),
        g.fault_roughness_rms_m.to_string(),
        g.fault_growth_per_s.to_string(),
        g.fault_onset_s.to_string(),
        g.fault_onset_sample_index
            .map(|i| i.to_string())
            .unwrap_or_default(),
        g.shaft_speed_hz.to_string(),
        g.load_torque_nm.to_string(),
        g.sample_rate_hz.to_string(),
        w.sample_count.to_string(),
        item.seconds.to_string(),
        g.seed.to_string(),
        item.labels.sensors.clone(),
        item.labels.changes.clone(),
        item.config_sha256.clone(),
        format.to_string(),
        w.bytes.to_string(),
        w.sha256.clone(),
    ]);
    r
}

/// The columns a row's file decides (the rest come from the plan alone).
const FROM_FILE: [&str; 4] = ["file", "sample_count", "file_bytes", "file_sha256"];

/// A digest of a row's planned cells (id, swept values, labels): every column but those of
/// [`FROM_FILE`]. The dataset description keeps it per item, so that `merge` can tell a
/// shard manifest whose labels differ from the plan.
pub fn planned_digest(header: &[String], r: &[String]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for (name, cell) in header.iter().zip(r) {
        if !FROM_FILE.contains(&name.as_str()) {
            h.update(name.as_bytes());
            h.update([0x1f]);
            h.update(cell.as_bytes());
            h.update([0x1e]);
        }
    }
    h.finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A row's id, file, size and hash (the columns resume and merge check).
pub struct RowFile<'a> {
    pub id: &'a str,
    pub file: &'a str,
    pub bytes: u64,
    pub sha256: &'a str,
}

pub fn row_file(r: &[String]) -> Option<RowFile<'_>> {
    let n = r.len();
    if n < 4 {
        return None;
    }
    Some(RowFile {
        id: &r[0],
        file: &r[1],
        bytes: r[n - 2].parse().ok()?,
        sha256: &r[n - 1],
    })
}

fn csv_err(path: &Path, e: csv::Error) -> DatasetError {
    DatasetError::Folder {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a whole CSV under a temporary name and renames it into place, so a reader never
/// sees half a manifest.
pub fn write_csv(
    path: &Path,
    header: &[String],
    rows: &[&Vec<String>],
) -> Result<(), DatasetError> {
    let tmp = partial_name(path);
    {
        let f = File::create(&tmp).map_err(|e| DatasetError::io(&tmp, e))?;
        let mut w = csv::Writer::from_writer(f);
        w.write_record(header).map_err(|e| csv_err(&tmp, e))?;
        for r in rows {
            w.write_record(r.iter()).map_err(|e| csv_err(&tmp, e))?;
        }
        let f = w
            .into_inner()
            .map_err(|e| DatasetError::io(&tmp, e.into_error()))?;
        f.sync_all().map_err(|e| DatasetError::io(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| DatasetError::io(path, e))
}

/// The rows of a manifest or journal. A row that does not have the header's width (a
/// journal cut off by a kill) is left out: its item is simply not complete.
pub fn read_rows(path: &Path, header: &[String]) -> Result<Vec<Vec<String>>, DatasetError> {
    let mut rd = csv::ReaderBuilder::new()
        .flexible(true)
        .has_headers(true)
        .from_path(path)
        .map_err(|e| csv_err(path, e))?;
    let got: Vec<String> = rd
        .headers()
        .map_err(|e| csv_err(path, e))?
        .iter()
        .map(str::to_string)
        .collect();
    if got != header {
        return Err(DatasetError::Folder {
            path: path.display().to_string(),
            message: format!(
                "its columns are not this dataset's ({} columns, expected {}): it was made \
                 by another spec or rigsim version",
                got.len(),
                header.len()
            ),
        });
    }
    let mut rows = Vec::new();
    for rec in rd.records() {
        match rec {
            Ok(r) if r.len() == header.len() => rows.push(r.iter().map(str::to_string).collect()),
            _ => {}
        }
    }
    Ok(rows)
}

/// `manifest.csv` for a whole run, `manifest.<I>-of-<N>.csv` for a shard.
pub fn manifest_path(dir: &Path, shard: super::Shard) -> PathBuf {
    if shard.is_whole() {
        dir.join("manifest.csv")
    } else {
        dir.join(format!("manifest.{}-of-{}.csv", shard.index, shard.count))
    }
}

pub fn journal_path(dir: &Path, shard: super::Shard) -> PathBuf {
    dir.join(format!("journal.{}-of-{}.csv", shard.index, shard.count))
}

/// `x` → `x.partial`: where a file is written before it is complete.
pub fn partial_name(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(crate::bag::PARTIAL_SUFFIX);
    PathBuf::from(s)
}

/// The journal of a shard: rows appended, each flushed to disk before the next item counts
/// as complete.
pub struct Journal {
    path: PathBuf,
    file: File,
}

impl Journal {
    pub fn open(path: &Path, header: &[String]) -> Result<Journal, DatasetError> {
        let fresh = std::fs::metadata(path)
            .map(|m| m.len() == 0)
            .unwrap_or(true);
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| DatasetError::io(path, e))?;
        if fresh {
            file.write_all(&record(header))
                .and_then(|_| file.sync_data())
                .map_err(|e| DatasetError::io(path, e))?;
        } else {
            // a kill in the middle of a row leaves no newline: start the next row on its own
            let last = last_byte(path).map_err(|e| DatasetError::io(path, e))?;
            if last != Some(b'\n') {
                file.write_all(b"\n")
                    .map_err(|e| DatasetError::io(path, e))?;
            }
        }
        Ok(Journal {
            path: path.to_path_buf(),
            file,
        })
    }

    pub fn append(&mut self, row: &[String]) -> Result<(), DatasetError> {
        self.file
            .write_all(&record(row))
            .and_then(|_| self.file.sync_data())
            .map_err(|e| DatasetError::io(&self.path, e))
    }
}

fn last_byte(path: &Path) -> std::io::Result<Option<u8>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = File::open(path)?;
    if f.metadata()?.len() == 0 {
        return Ok(None);
    }
    f.seek(SeekFrom::End(-1))?;
    let mut b = [0u8; 1];
    f.read_exact(&mut b)?;
    Ok(Some(b[0]))
}

fn record(cells: &[String]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    // writing to memory cannot fail
    let _ = w.write_record(cells);
    w.into_inner().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::super::spec::changes;
    use super::*;

    #[test]
    fn the_changes_column_names_each_events_sample_and_keys() {
        let cfg = crate::config::RigConfig::from_layers(
            None,
            &[
                "event=[{at_s = 0.5, set = {\"fault.kind\" = \"outer-localized\"}}, \
               {at_s = 1.0, set = {rig = {load_torque_nm = 150.0}}}]"
                    .into(),
            ],
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            changes(&cfg),
            "24000:fault.kind=outer-localized; 48000:rig.load_torque_nm=150.0"
        );
        assert_eq!(changes(&crate::config::RigConfig::default()), "");
        assert_eq!(header(&[]).len(), 2 + LABELS.len());
    }
}
