//! One item's recording, written under a temporary name and renamed when complete, and the
//! check that a recording on disk is still the one the journal describes.

use super::manifest::{Written, partial_name};
use super::spec::{Item, Plan, hex};
use super::{DatasetError, Format};
use crate::config::RigConfig;
use crate::daq::Daq;
use crate::offline::{SimulateOptions, block_count, simulate_to_bag};
use crate::stop::Stop;
use crate::stream::{self, accel_topics};
use npyz::WriterBuilder;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::Path;

/// The sidecar of an `.npy` item: what each array is, and its hash.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NpyMeta {
    pub id: String,
    pub sample_rate_hz: f64,
    pub sample_count: u64,
    /// stamp of sample 0, ns since the Unix epoch (the bag's anchor)
    pub start_time_ns: u64,
    pub channels: Vec<NpyChannel>,
    pub tacho: NpyTacho,
    /// the item's configuration, as `RigState.config_toml` carries it
    pub config_toml: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NpyChannel {
    /// the sensor's name
    pub name: String,
    /// the topic the same samples have in a bag
    pub topic: String,
    pub frame_id: String,
    pub file: String,
    pub dtype: String,
    pub shape: Vec<u64>,
    pub unit: String,
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NpyTacho {
    pub file: String,
    /// float64: pulse times as fractional sample indices (float32 would lose the fraction
    /// after 2^24 samples, 5.8 min)
    pub dtype: String,
    pub shape: Vec<u64>,
    pub pulses_per_rev: u32,
    pub sha256: String,
}

pub const META: &str = "meta.json";

fn sha256_file(path: &Path) -> Result<(u64, String), DatasetError> {
    let mut f = File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n_total = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(|e| DatasetError::io(path, e))?;
        if n == 0 {
            break;
        }
        n_total += n as u64;
        h.update(&buf[..n]);
    }
    Ok((n_total, hex(&h.finalize())))
}

fn sync(path: &Path) -> Result<(), DatasetError> {
    File::open(path)
        .and_then(|f| f.sync_all())
        .map_err(|e| DatasetError::io(path, e))
}

/// Writes `item` of `plan`, with its configuration `cfg`, into `dir`. `Ok(None)`: stopped
/// before the end (nothing left behind).
pub fn write(
    dir: &Path,
    plan: &Plan,
    (item, cfg): (&Item, &RigConfig),
    format: Format,
    stop: &Stop,
    progress: impl FnMut(f64),
) -> Result<Option<Written>, DatasetError> {
    let (start_time_ns, namespace) = (plan.start_time_ns, plan.namespace.as_str());
    let r = match format {
        Format::Mcap => write_mcap(dir, item, cfg, start_time_ns, namespace, stop, progress),
        Format::Npy => write_npy(dir, item, cfg, start_time_ns, namespace, stop, progress),
    };
    match r {
        // the model's warm-up ends on the stop request with an error: an interrupted item
        // (left behind by neither writer, redone by the next run), not a failed one
        Err(DatasetError::Item { .. }) if stop.is_requested() => Ok(None),
        other => other,
    }
}

fn item_err(item: &Item, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Item {
        id: item.id.clone(),
        message: e.to_string(),
    }
}

fn write_mcap(
    dir: &Path,
    item: &Item,
    cfg: &RigConfig,
    start_time_ns: u64,
    namespace: &str,
    stop: &Stop,
    progress: impl FnMut(f64),
) -> Result<Option<Written>, DatasetError> {
    let name = format!("{}.mcap", item.id);
    let path = dir.join(&name);
    let tmp = partial_name(&path);
    let opts = SimulateOptions {
        out: tmp.clone(),
        seconds: item.seconds,
        force: true,
        namespace: namespace.to_string(),
        anchor_ns: start_time_ns,
        folder: None,
    };
    let summary = simulate_to_bag(cfg, &opts, stop, progress);
    let summary = match summary {
        Ok(s) if !s.interrupted => s,
        Ok(_) => {
            let _ = std::fs::remove_file(&tmp);
            return Ok(None);
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(item_err(item, e));
        }
    };
    sync(&tmp)?;
    let (bytes, sha256) = sha256_file(&tmp)?;
    std::fs::rename(&tmp, &path).map_err(|e| DatasetError::io(&path, e))?;
    Ok(Some(Written {
        file: name,
        bytes,
        sha256,
        sample_count: summary.samples,
    }))
}

type NpyFile = npyz::NpyWriter<f32, BufWriter<File>>;

fn npy_writer(path: &Path) -> Result<NpyFile, DatasetError> {
    let f = File::create(path).map_err(|e| DatasetError::io(path, e))?;
    npyz::WriteOptions::new()
        .default_dtype()
        .writer(BufWriter::new(f))
        .begin_1d()
        .map_err(|e| DatasetError::io(path, e))
}

fn write_npy(
    dir: &Path,
    item: &Item,
    cfg: &RigConfig,
    start_time_ns: u64,
    namespace: &str,
    stop: &Stop,
    mut progress: impl FnMut(f64),
) -> Result<Option<Written>, DatasetError> {
    let final_dir = dir.join(&item.id);
    let tmp = partial_name(&final_dir);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| DatasetError::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| DatasetError::io(&tmp, e))?;
    let result = (|| {
        let mut daq = Daq::new(cfg).map_err(|e| item_err(item, e))?;
        let sensors = cfg.sensors();
        let topics = accel_topics(cfg, namespace);
        let files: Vec<String> = sensors
            .iter()
            .map(|s| format!("accel_{}.npy", s.name))
            .collect();
        let mut writers = files
            .iter()
            .map(|f| npy_writer(&tmp.join(f)))
            .collect::<Result<Vec<_>, _>>()?;
        let tacho_file = "tacho.npy";
        let tacho_path = tmp.join(tacho_file);
        let mut tacho = {
            let f = File::create(&tacho_path).map_err(|e| DatasetError::io(&tacho_path, e))?;
            npyz::WriteOptions::<f64>::new()
                .default_dtype()
                .writer(BufWriter::new(f))
                .begin_1d()
                .map_err(|e| DatasetError::io(&tacho_path, e))?
        };
        let mut pulses = 0u64;
        let fs = cfg.daq.sample_rate_hz;
        for _ in 0..block_count(cfg, item.seconds) {
            if stop.is_requested() {
                return Ok(None);
            }
            let b = daq.next_block().map_err(|e| item_err(item, e))?;
            for ((w, ch), f) in writers.iter_mut().zip(&b.channels).zip(&files) {
                w.extend(ch.samples.iter().copied())
                    .map_err(|e| DatasetError::io(&tmp.join(f), e))?;
            }
            tacho
                .extend(b.tacho_positions.iter().copied())
                .map_err(|e| DatasetError::io(&tacho_path, e))?;
            pulses += b.tacho_positions.len() as u64;
            progress(daq.next_sample_index() as f64 / fs);
        }
        for (w, f) in writers.into_iter().zip(&files) {
            w.finish().map_err(|e| DatasetError::io(&tmp.join(f), e))?;
        }
        tacho
            .finish()
            .map_err(|e| DatasetError::io(&tacho_path, e))?;
        let n = daq.next_sample_index();
        let mut channels = Vec::new();
        for ((s, f), topic) in sensors.into_iter().zip(files).zip(topics) {
            let p = tmp.join(&f);
            sync(&p)?;
            channels.push(NpyChannel {
                name: s.name,
                topic,
                frame_id: s.frame_id,
                sha256: sha256_file(&p)?.1,
                file: f,
                dtype: "<f4".into(),
                shape: vec![n],
                unit: stream::ACCEL_UNIT.into(),
            });
        }
        sync(&tacho_path)?;
        let meta = NpyMeta {
            id: item.id.clone(),
            sample_rate_hz: fs,
            sample_count: n,
            start_time_ns,
            channels,
            tacho: NpyTacho {
                file: tacho_file.into(),
                dtype: "<f8".into(),
                shape: vec![pulses],
                pulses_per_rev: cfg.daq.tacho_pulses_per_rev,
                sha256: sha256_file(&tacho_path)?.1,
            },
            config_toml: cfg.to_toml(),
        };
        let meta_path = tmp.join(META);
        let text = serde_json::to_string_pretty(&meta).map_err(|e| item_err(item, e))?;
        std::fs::write(&meta_path, text + "\n").map_err(|e| DatasetError::io(&meta_path, e))?;
        sync(&meta_path)?;
        let (bytes, sha256) = sha256_file(&meta_path)?;
        Ok(Some((bytes, sha256, n)))
    })();
    match result {
        Ok(Some((bytes, sha256, sample_count))) => {
            if final_dir.exists() {
                std::fs::remove_dir_all(&final_dir).map_err(|e| DatasetError::io(&final_dir, e))?;
            }
            std::fs::rename(&tmp, &final_dir).map_err(|e| DatasetError::io(&final_dir, e))?;
            Ok(Some(Written {
                file: format!("{}/{META}", item.id),
                bytes,
                sha256,
                sample_count,
            }))
        }
        other => {
            let _ = std::fs::remove_dir_all(&tmp);
            other.map(|_| None)
        }
    }
}

/// Whether the recording a row names is on disk, whole and unchanged: its size and sha256
/// (and, for `.npy` items, every array's sha256 listed in `meta.json`).
pub fn verify(dir: &Path, file: &str, bytes: u64, sha256: &str) -> bool {
    let path = dir.join(file);
    match sha256_file(&path) {
        Ok((n, h)) if n == bytes && h == sha256 => {}
        _ => return false,
    }
    if !file.ends_with(META) {
        return true;
    }
    let Some(item_dir) = path.parent() else {
        return false;
    };
    let meta: NpyMeta = match std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
    {
        Some(m) => m,
        None => return false,
    };
    let arrays = meta
        .channels
        .iter()
        .map(|c| (&c.file, &c.sha256))
        .chain([(&meta.tacho.file, &meta.tacho.sha256)]);
    for (f, want) in arrays {
        if f.contains('/') || f.contains("..") {
            return false;
        }
        match sha256_file(&item_dir.join(f)) {
            Ok((_, h)) if &h == want => {}
            _ => return false,
        }
    }
    true
}
