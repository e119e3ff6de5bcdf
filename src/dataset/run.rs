//! Running a shard of a plan into a dataset folder on several threads, resumably, and
//! merging the shards' manifests.

use super::manifest::{self, Journal, header, journal_path, manifest_path, row, row_file};
use super::shard::{self, Layout, ShardLock};
use super::spec::{Plan, cell};
use super::{DatasetError, Format, Shard, item};
use crate::stop::Stop;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// `dataset.json`: what the folder holds, so a rerun and `merge` know the plan.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DatasetFile {
    pub rigsim: String,
    pub format: String,
    pub fingerprint: String,
    pub header: Vec<String>,
    pub items: Vec<PlannedItem>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PlannedItem {
    pub index: usize,
    pub id: String,
    pub seconds: f64,
    pub values: Vec<String>,
    /// [`manifest::planned_digest`] of the item's row: what `merge` checks a shard's labels
    /// against (absent in descriptions written before it)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<String>,
}

pub const DATASET_FILE: &str = "dataset.json";

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub dir: PathBuf,
    pub jobs: usize,
    pub shard: Shard,
    pub format: Format,
    pub force: bool,
    /// the first task ID of the Slurm array that runs the shard, when that array covers
    /// every shard (recorded in `shards.json`, see [`shard::Layout`])
    pub slurm_first_task_id: Option<u64>,
}

/// Where a run stands, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub items_done: usize,
    pub items_total: usize,
    pub signal_done_s: f64,
    pub signal_total_s: f64,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    /// items of the shard
    pub planned: usize,
    /// complete and verified before this run
    pub skipped: usize,
    /// written by this run
    pub written: usize,
    /// of those, items that had a damaged, partial or unjournaled file before
    pub redone: usize,
    pub failed: Vec<(String, String)>,
    pub interrupted: bool,
    /// simulated seconds written by this run
    pub signal_s: f64,
    pub wall_s: f64,
    /// the manifest, when the shard is complete
    pub manifest: Option<PathBuf>,
}

fn folder_err(dir: &Path, message: String) -> DatasetError {
    DatasetError::Folder {
        path: dir.display().to_string(),
        message,
    }
}

fn describe(plan: &Plan, format: Format) -> DatasetFile {
    let header = header(&plan.axes);
    // the file's columns are left out of the digest, so any values do here
    let no_file = manifest::Written {
        file: String::new(),
        bytes: 0,
        sha256: String::new(),
        sample_count: 0,
    };
    DatasetFile {
        rigsim: env!("CARGO_PKG_VERSION").to_string(),
        format: format.as_str().to_string(),
        fingerprint: plan.fingerprint(format.as_str()),
        items: plan
            .items
            .iter()
            .map(|it| PlannedItem {
                index: it.index,
                id: it.id.clone(),
                seconds: it.seconds,
                values: it.values.iter().map(cell).collect(),
                labels: Some(manifest::planned_digest(
                    &header,
                    &row(it, format.as_str(), &no_file),
                )),
            })
            .collect(),
        header,
    }
}

pub fn read_dataset_file(dir: &Path) -> Result<Option<DatasetFile>, DatasetError> {
    let p = dir.join(DATASET_FILE);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| folder_err(&p, format!("not a rigsim dataset description ({e})"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(&p, e)),
    }
}

fn is_ours(name: &str) -> bool {
    name == DATASET_FILE
        || name == shard::SHARDS_FILE
        || (name.starts_with("journal.") || name.starts_with("manifest.")) && name.ends_with(".csv")
        || name.starts_with("journal.") && name.ends_with(".lock")
}

/// Deletes the files of the dataset `old` describes (and nothing else).
fn remove_dataset(dir: &Path, old: &DatasetFile) -> Result<(), DatasetError> {
    for it in &old.items {
        for p in [dir.join(format!("{}.mcap", it.id)), dir.join(&it.id)] {
            for q in [manifest::partial_name(&p), p] {
                let r = if q.is_dir() {
                    std::fs::remove_dir_all(&q)
                } else if q.exists() {
                    std::fs::remove_file(&q)
                } else {
                    Ok(())
                };
                r.map_err(|e| DatasetError::io(&q, e))?;
            }
        }
    }
    for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let e = e.map_err(|e| DatasetError::io(dir, e))?;
        if e.file_name().to_str().is_some_and(is_ours) {
            std::fs::remove_file(e.path()).map_err(|err| DatasetError::io(&e.path(), err))?;
        }
    }
    Ok(())
}

/// Makes `dir` this plan's folder: new, or holding this plan already (a rerun, another
/// shard), or, with `force`, holding another plan whose files are deleted first.
fn prepare(dir: &Path, want: &DatasetFile, force: bool) -> Result<(), DatasetError> {
    if dir.exists() && !dir.is_dir() {
        return Err(folder_err(
            dir,
            "exists and is not a folder: --out names the dataset's folder (new, or one \
             this spec wrote)"
                .into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
    match read_dataset_file(dir)? {
        Some(old) if old.fingerprint == want.fingerprint => return Ok(()),
        Some(old) if force => remove_dataset(dir, &old)?,
        Some(old) => {
            return Err(folder_err(
                dir,
                format!(
                    "holds another dataset ({} items, {}, fingerprint {}): use another folder, \
                     or --force to delete that dataset's files and make this one",
                    old.items.len(),
                    old.format,
                    old.fingerprint.chars().take(12).collect::<String>()
                ),
            ));
        }
        None => {
            let mut entries = std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))?;
            if entries.next().is_some() && !force {
                return Err(folder_err(
                    dir,
                    "is not empty and holds no dataset.json: use a new or empty folder (or \
                     --force to write into it; nothing in it is deleted)"
                        .into(),
                ));
            }
        }
    }
    // every shard writes the same bytes; a private temporary name keeps writers apart
    let p = dir.join(DATASET_FILE);
    let tmp = dir.join(format!(".{DATASET_FILE}.{}.partial", std::process::id()));
    let text = serde_json::to_string_pretty(want).map_err(|e| folder_err(&p, e.to_string()))?;
    std::fs::write(&tmp, text + "\n").map_err(|e| DatasetError::io(&tmp, e))?;
    std::fs::rename(&tmp, &p).map_err(|e| DatasetError::io(&p, e))
}

/// Every recorded row in `dir` by id: journals and manifests of any shard (a whole run
/// reuses what shards made, a rerun what an earlier run made).
fn journaled(dir: &Path, header: &[String]) -> Result<BTreeMap<String, Vec<String>>, DatasetError> {
    let mut rows = BTreeMap::new();
    for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let e = e.map_err(|e| DatasetError::io(dir, e))?;
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let listed = name.starts_with("journal.") || name.starts_with("manifest.");
        if listed && name.ends_with(".csv") {
            for r in manifest::read_rows(&e.path(), header)? {
                rows.insert(r[0].clone(), r);
            }
        }
    }
    Ok(rows)
}

/// Runs the items of `opts.shard` that are not complete yet. Stop (Ctrl-C) ends it between
/// blocks; what was complete stays complete.
pub fn run(
    plan: &Plan,
    opts: &RunOptions,
    stop: &Stop,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<RunReport, DatasetError> {
    let start = Instant::now();
    let dir = &opts.dir;
    let want = describe(plan, opts.format);
    prepare(dir, &want, opts.force)?;
    if !opts.shard.is_whole() {
        shard::record_layout(
            dir,
            &Layout {
                count: opts.shard.count,
                slurm_first_task_id: opts.slurm_first_task_id,
            },
        )?;
    }
    // one process per shard: a second one (a task resubmitted while the first still runs)
    // waits here, then finds the first one's items complete
    let lock = ShardLock::acquire(dir, opts.shard, stop, || {
        eprintln!(
            "rigsim dataset: shard {} of {} is being run by another process; waiting for it",
            opts.shard,
            dir.display()
        )
    })?;
    let Some(_lock) = lock else {
        // stopped while another process ran the shard: nothing of it was looked at
        return Ok(RunReport {
            planned: plan
                .items
                .iter()
                .filter(|it| opts.shard.holds(it.index))
                .count(),
            interrupted: true,
            wall_s: start.elapsed().as_secs_f64(),
            ..RunReport::default()
        });
    };
    let hdr = want.header.clone();
    let done = journaled(dir, &hdr)?;

    let mine: Vec<_> = plan
        .items
        .iter()
        .filter(|it| opts.shard.holds(it.index))
        .collect();
    let mut rows: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    let mut todo = Vec::new();
    let mut redo = std::collections::BTreeSet::new();
    for it in &mine {
        let ok = done.get(&it.id).and_then(|r| {
            let f = row_file(r)?;
            item::verify(dir, f.file, f.bytes, f.sha256).then_some(r)
        });
        match ok {
            Some(r) => {
                rows.insert(it.index, r.clone());
            }
            None => {
                let leftovers = [dir.join(format!("{}.mcap", it.id)), dir.join(&it.id)]
                    .into_iter()
                    .any(|p| p.exists() || manifest::partial_name(&p).exists());
                if done.contains_key(&it.id) || leftovers {
                    redo.insert(it.index);
                }
                todo.push(*it);
            }
        }
    }
    let mut report = RunReport {
        planned: mine.len(),
        skipped: rows.len(),
        ..RunReport::default()
    };
    let signal_total_s: f64 = mine.iter().map(|it| it.seconds).sum();
    let skipped_s: f64 = mine
        .iter()
        .filter(|it| rows.contains_key(&it.index))
        .map(|it| it.seconds)
        .sum();

    let mut journal = Journal::open(&journal_path(dir, opts.shard), &hdr)?;
    let next = AtomicUsize::new(0);
    // simulated microseconds written so far, over all workers
    let simulated_us = AtomicU64::new(0);
    let jobs = opts.jobs.clamp(1, todo.len().max(1));
    let (tx, rx) = mpsc::channel();
    let mut first_error = None;
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, simulated_us, todo) = (&next, &simulated_us, &todo);
            scope.spawn(move || {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= todo.len() || stop.is_requested() {
                        break;
                    }
                    let it = todo[k];
                    let mut last_s = 0.0;
                    let r = item::write(
                        dir,
                        it,
                        opts.format,
                        plan.start_time_ns,
                        &plan.namespace,
                        stop,
                        |t| {
                            let d = ((t - last_s) * 1e6).max(0.0) as u64;
                            last_s = t;
                            simulated_us.fetch_add(d, Ordering::Relaxed);
                        },
                    );
                    if tx.send((it.index, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let by_index: BTreeMap<usize, &super::spec::Item> =
            todo.iter().map(|it| (it.index, *it)).collect();
        let show = |n: usize| {
            progress(Progress {
                items_done: n,
                items_total: mine.len(),
                signal_done_s: skipped_s + simulated_us.load(Ordering::Relaxed) as f64 * 1e-6,
                signal_total_s,
            })
        };
        show(rows.len());
        loop {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok((index, result)) => {
                    let it = by_index[&index];
                    match result {
                        Ok(Some(w)) => {
                            let r = row(it, opts.format.as_str(), &w);
                            // the row counts only once it is on disk
                            if let Err(e) = journal.append(&r) {
                                stop.request();
                                first_error.get_or_insert(e);
                                continue;
                            }
                            report.written += 1;
                            report.signal_s += it.seconds;
                            if redo.contains(&index) {
                                report.redone += 1;
                            }
                            rows.insert(index, r);
                        }
                        Ok(None) => report.interrupted = true,
                        Err(e) => {
                            // the item by its id and its swept values, and what went wrong
                            let why = match &e {
                                DatasetError::Item { message, .. } => message.clone(),
                                other => other.to_string(),
                            };
                            let at = super::spec::describe(&plan.axes, &it.values);
                            let who = match at.is_empty() {
                                true => it.id.clone(),
                                false => format!("{} ({at})", it.id),
                            };
                            report.failed.push((who, why));
                        }
                    }
                    show(rows.len());
                }
                Err(mpsc::RecvTimeoutError::Timeout) => show(rows.len()),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    report.interrupted |= stop.is_requested() && rows.len() < mine.len();
    report.wall_s = start.elapsed().as_secs_f64();
    if rows.len() == mine.len() {
        let path = manifest_path(dir, opts.shard);
        let ordered: Vec<&Vec<String>> = rows.values().collect();
        manifest::write_csv(&path, &hdr, &ordered)?;
        // its rows are all in the manifest now; the folder's bytes no longer depend on the
        // order the jobs finished in
        drop(journal);
        let j = journal_path(dir, opts.shard);
        std::fs::remove_file(&j).map_err(|e| DatasetError::io(&j, e))?;
        report.manifest = Some(path);
    }
    Ok(report)
}

/// What `merge` did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    pub parts: Vec<PathBuf>,
    pub items: usize,
    pub manifest: PathBuf,
}

/// Joins the shards' manifests of `dir` into `manifest.csv`, in plan order, after checking
/// that every planned item is there exactly once and its file is whole.
pub fn merge(dir: &Path) -> Result<MergeReport, DatasetError> {
    let merr = |message: String| DatasetError::Merge {
        dir: dir.display().to_string(),
        message,
    };
    let ds = read_dataset_file(dir)?
        .ok_or_else(|| merr(format!("no {DATASET_FILE}: not a rigsim dataset folder")))?;
    let mut parts = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let e = e.map_err(|e| DatasetError::io(dir, e))?;
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        if name.starts_with("manifest.") && name.ends_with(".csv") && name.contains("-of-") {
            parts.push(e.path());
        }
    }
    parts.sort();
    if parts.is_empty() && dir.join("manifest.csv").is_file() {
        return Err(merr(
            "the dataset was written whole (not in shards): its manifest.csv is complete, \
             there is nothing to merge"
                .into(),
        ));
    }
    if parts.is_empty() {
        return Err(merr(
            "no shard manifests (manifest.<I>-of-<N>.csv): no shard has finished".into(),
        ));
    }
    let mut found: BTreeMap<String, (Vec<String>, PathBuf)> = BTreeMap::new();
    let mut duplicated = Vec::new();
    for p in &parts {
        for r in manifest::read_rows(p, &ds.header)? {
            let id = r[0].clone();
            if let Some((_, first)) = found.get(&id) {
                duplicated.push(format!(
                    "{id} (in {} and {})",
                    file_name(first),
                    file_name(p)
                ));
                continue;
            }
            found.insert(id, (r, p.clone()));
        }
    }
    // the shard count, when every part agrees on it (to say which shard lacks an item)
    let counts: std::collections::BTreeSet<usize> = parts
        .iter()
        .filter_map(|p| {
            let n = file_name(p);
            n.strip_suffix(".csv")?.rsplit_once("-of-")?.1.parse().ok()
        })
        .collect();
    let layout = shard::read_layout(dir)?;
    let shard_count = match &layout {
        Some(l) => Some(l.count),
        None => (counts.len() == 1)
            .then(|| counts.iter().next().copied())
            .flatten(),
    };
    let planned: BTreeMap<&str, &PlannedItem> =
        ds.items.iter().map(|it| (it.id.as_str(), it)).collect();
    let missing: Vec<String> = ds
        .items
        .iter()
        .filter(|it| !found.contains_key(&it.id))
        .map(|it| match shard_count {
            Some(n) => format!("{} (item {}, shard {}/{n})", it.id, it.index, it.index % n),
            None => format!("{} (item {})", it.id, it.index),
        })
        .collect();
    let stray: Vec<&String> = found
        .keys()
        .filter(|id| !planned.contains_key(id.as_str()))
        .collect();
    let mut problems = Vec::new();
    if !missing.is_empty() {
        let mut p = format!(
            "{} planned items are missing: {}",
            missing.len(),
            list(&missing)
        );
        if let Some(n) = shard_count {
            let shards: std::collections::BTreeSet<usize> = ds
                .items
                .iter()
                .filter(|it| !found.contains_key(&it.id))
                .map(|it| it.index % n)
                .collect();
            p.push_str(&redo_advice(&shards, n, layout.as_ref()));
        }
        problems.push(p);
    }
    if !duplicated.is_empty() {
        problems.push(format!(
            "{} items are in more than one part: {}",
            duplicated.len(),
            list(&duplicated)
        ));
    }
    if !stray.is_empty() {
        let s: Vec<String> = stray.iter().map(|s| s.to_string()).collect();
        problems.push(format!(
            "{} rows are of no planned item: {}",
            s.len(),
            list(&s)
        ));
    }
    let damaged: Vec<String> = found
        .values()
        .filter_map(|(r, _)| {
            let f = row_file(r)?;
            (!item::verify(dir, f.file, f.bytes, f.sha256)).then(|| f.file.to_string())
        })
        .collect();
    if !damaged.is_empty() {
        problems.push(format!(
            "{} files are missing or differ from their manifest row (rerun that shard to \
             redo them): {}",
            damaged.len(),
            list(&damaged)
        ));
    }
    let relabelled: Vec<String> = found
        .iter()
        .filter(|(id, (r, _))| {
            planned.get(id.as_str()).is_some_and(|it| {
                it.labels
                    .as_ref()
                    .is_some_and(|d| *d != manifest::planned_digest(&ds.header, r))
            })
        })
        .map(|(id, (_, p))| format!("{id} (in {})", file_name(p)))
        .collect();
    if !relabelled.is_empty() {
        problems.push(format!(
            "{} rows' swept values or labels differ from the plan (every column but the file's \
             must be what the plan gives; rerun that shard to redo them): {}",
            relabelled.len(),
            list(&relabelled)
        ));
    }
    if !problems.is_empty() {
        return Err(merr(problems.join("; ")));
    }
    let ordered: Vec<&Vec<String>> = ds.items.iter().map(|it| &found[&it.id].0).collect();
    let path = manifest_path(dir, Shard::WHOLE);
    manifest::write_csv(&path, &ds.header, &ordered)?;
    Ok(MergeReport {
        parts,
        items: ordered.len(),
        manifest: path,
    })
}

/// How to run the shards that lack items again, in the forms a user resubmits.
fn redo_advice(
    shards: &std::collections::BTreeSet<usize>,
    n: usize,
    layout: Option<&Layout>,
) -> String {
    let named: Vec<String> = shards.iter().map(|s| format!("{s}/{n}")).collect();
    // a Slurm task T runs shard T mod n: the IDs of the first array if the folder knows it
    let ids: Vec<String> = shards
        .iter()
        .map(|&k| {
            layout
                .and_then(|l| l.slurm_task_id(k))
                .unwrap_or(k as u64)
                .to_string()
        })
        .collect();
    format!(
        "; to finish, run shard {} again (--shard I/N; the Kubernetes index is I), or \
         resubmit the same batch script as `sbatch --array={}`",
        named.join(", "),
        ids.join(",")
    )
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The first few entries of a long list, and how many more.
fn list(v: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut s = v.iter().take(SHOWN).cloned().collect::<Vec<_>>().join(", ");
    if v.len() > SHOWN {
        s.push_str(&format!(" and {} more", v.len() - SHOWN));
    }
    s
}
