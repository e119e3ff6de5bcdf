//! Running a shard of a plan into a dataset folder on several threads, resumably, and
//! merging the shards' manifests.

use super::manifest::{self, Journal, header, journal_path, manifest_path, row, row_file};
use super::shard::{self, Layout, ShardLock};
use super::spec::{Item, Plan, cell};
use super::{DatasetError, Format, Shard, item};
use crate::stop::Stop;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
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

/// The folder's [`Layout`] if the folder holds the dataset of this `fingerprint` (a record
/// of another dataset, which the run refuses or `--force` deletes, does not count).
pub fn recorded(dir: &Path, fingerprint: &str) -> Result<Option<Layout>, DatasetError> {
    // a folder not made yet records nothing; what else is at the path, the run says
    if !dir.is_dir() {
        return Ok(None);
    }
    match read_dataset_file(dir)? {
        Some(ds) if ds.fingerprint == fingerprint => shard::read_layout(dir),
        _ => Ok(None),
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
            // another shard's dataset.json on its way in (written, not yet renamed) is no
            // sign of another folder's content: two shards started at once meet here
            let in_flight =
                |n: &str| n.starts_with(&format!(".{DATASET_FILE}.")) && n.ends_with(".partial");
            let mut entries = std::fs::read_dir(dir)
                .map_err(|e| DatasetError::io(dir, e))?
                .flatten()
                .filter(|e| !e.file_name().to_str().is_some_and(in_flight));
            if entries.next().is_some() && !force {
                // ... or one renamed in since it was looked for
                if read_dataset_file(dir)?.is_some_and(|now| now.fingerprint == want.fingerprint) {
                    return Ok(());
                }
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
    let mine: Vec<_> = plan
        .items
        .iter()
        .filter(|it| opts.shard.holds(it.index))
        .collect();
    let Some(_lock) = lock else {
        // stopped while another process ran the shard: nothing of it was looked at
        return Ok(RunReport {
            planned: mine.len(),
            interrupted: true,
            wall_s: start.elapsed().as_secs_f64(),
            ..RunReport::default()
        });
    };
    let hdr = want.header.clone();
    let done = journaled(dir, &hdr)?;
    let (rows, todo, redo) = sort_out(dir, &mine, &done);
    let signal_total_s: f64 = mine.iter().map(|it| it.seconds).sum();
    let skipped_s: f64 = mine
        .iter()
        .filter(|it| rows.contains_key(&it.index))
        .map(|it| it.seconds)
        .sum();
    let mut tally = Tally {
        journal: Journal::open(&journal_path(dir, opts.shard), &hdr)?,
        report: RunReport {
            planned: mine.len(),
            skipped: rows.len(),
            ..RunReport::default()
        },
        rows,
        redo,
        first_error: None,
    };
    write_pending(
        plan,
        opts,
        stop,
        &todo,
        &mut tally,
        &|items_done, simulated_s| {
            progress(Progress {
                items_done,
                items_total: mine.len(),
                signal_done_s: skipped_s + simulated_s,
                signal_total_s,
            })
        },
    );
    let Tally {
        journal,
        rows,
        mut report,
        first_error,
        ..
    } = tally;
    if let Some(e) = first_error {
        return Err(e);
    }
    report.interrupted |= stop.is_requested() && rows.len() < mine.len();
    report.wall_s = start.elapsed().as_secs_f64();
    if rows.len() == mine.len() {
        report.manifest = Some(close_shard(dir, opts.shard, &hdr, &rows, journal)?);
    }
    Ok(report)
}

/// Sorts the shard's items by what the folder holds of them: the rows of those complete
/// and verified, the items still to write, and of those the indices that had a damaged,
/// partial or unjournaled file (to be redone).
fn sort_out<'p>(
    dir: &Path,
    mine: &[&'p Item],
    done: &BTreeMap<String, Vec<String>>,
) -> (BTreeMap<usize, Vec<String>>, Vec<&'p Item>, BTreeSet<usize>) {
    let mut rows: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    let mut todo = Vec::new();
    let mut redo = BTreeSet::new();
    for it in mine {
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
    (rows, todo, redo)
}

/// What a shard's run has booked so far, as the workers' results arrive.
struct Tally {
    journal: Journal,
    /// the shard's complete rows by item index
    rows: BTreeMap<usize, Vec<String>>,
    /// items that had a file before this run
    redo: BTreeSet<usize>,
    report: RunReport,
    /// the first row the journal could not take (the run stops on it)
    first_error: Option<DatasetError>,
}

impl Tally {
    /// Books one item's result; false when its row could not be journaled.
    fn book(
        &mut self,
        plan: &Plan,
        it: &Item,
        format: Format,
        result: Result<Option<manifest::Written>, DatasetError>,
        stop: &Stop,
    ) -> bool {
        match result {
            Ok(Some(w)) => {
                let r = row(it, format.as_str(), &w);
                // the row counts only once it is on disk
                if let Err(e) = self.journal.append(&r) {
                    stop.request();
                    self.first_error.get_or_insert(e);
                    return false;
                }
                self.report.written += 1;
                self.report.signal_s += it.seconds;
                if self.redo.contains(&it.index) {
                    self.report.redone += 1;
                }
                self.rows.insert(it.index, r);
            }
            Ok(None) => self.report.interrupted = true,
            Err(e) => self.report.failed.push(failure(plan, it, &e)),
        }
        true
    }
}

/// The failed item by its id and its swept values, and what went wrong.
fn failure(plan: &Plan, it: &Item, e: &DatasetError) -> (String, String) {
    let why = match e {
        DatasetError::Item { message, .. } => message.clone(),
        other => other.to_string(),
    };
    let at = super::spec::describe(&plan.axes, &it.values);
    let who = match at.is_empty() {
        true => it.id.clone(),
        false => format!("{} ({at})", it.id),
    };
    (who, why)
}

/// Writes `todo` on up to `opts.jobs` threads, booking each result in `tally` as it
/// arrives; `show` gets the items complete and the simulated seconds written, after each
/// result and every 200 ms.
fn write_pending(
    plan: &Plan,
    opts: &RunOptions,
    stop: &Stop,
    todo: &[&Item],
    tally: &mut Tally,
    show: &dyn Fn(usize, f64),
) {
    let next = AtomicUsize::new(0);
    // simulated microseconds written so far, over all workers
    let simulated_us = AtomicU64::new(0);
    let jobs = opts.jobs.clamp(1, todo.len().max(1));
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, simulated_us) = (&next, &simulated_us);
            scope.spawn(move || write_queue(plan, opts, stop, todo, next, simulated_us, &tx));
        }
        drop(tx);
        let by_index: BTreeMap<usize, &Item> = todo.iter().map(|it| (it.index, *it)).collect();
        let show_done = |n: usize| show(n, simulated_us.load(Ordering::Relaxed) as f64 * 1e-6);
        show_done(tally.rows.len());
        loop {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok((index, result)) => {
                    if tally.book(plan, by_index[&index], opts.format, result, stop) {
                        show_done(tally.rows.len());
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => show_done(tally.rows.len()),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
}

/// One worker: takes the next unclaimed item of `todo` and writes it, until none is left,
/// a stop is requested or nobody listens for results.
fn write_queue(
    plan: &Plan,
    opts: &RunOptions,
    stop: &Stop,
    todo: &[&Item],
    next: &AtomicUsize,
    simulated_us: &AtomicU64,
    tx: &mpsc::Sender<(usize, Result<Option<manifest::Written>, DatasetError>)>,
) {
    loop {
        let k = next.fetch_add(1, Ordering::SeqCst);
        if k >= todo.len() || stop.is_requested() {
            break;
        }
        let it = todo[k];
        let mut last_s = 0.0;
        let r = plan.config(it).and_then(|cfg| {
            item::write(&opts.dir, plan, (it, &cfg), opts.format, stop, |t| {
                let d = ((t - last_s) * 1e6).max(0.0) as u64;
                last_s = t;
                simulated_us.fetch_add(d, Ordering::Relaxed);
            })
        });
        if tx.send((it.index, r)).is_err() {
            break;
        }
    }
}

/// Writes the complete shard's manifest and removes its journal; returns the manifest.
fn close_shard(
    dir: &Path,
    shard: Shard,
    hdr: &[String],
    rows: &BTreeMap<usize, Vec<String>>,
    journal: Journal,
) -> Result<PathBuf, DatasetError> {
    let path = manifest_path(dir, shard);
    let ordered: Vec<&Vec<String>> = rows.values().collect();
    manifest::write_csv(&path, hdr, &ordered)?;
    // its rows are all in the manifest now; the folder's bytes no longer depend on the
    // order the jobs finished in
    drop(journal);
    let j = journal_path(dir, shard);
    std::fs::remove_file(&j).map_err(|e| DatasetError::io(&j, e))?;
    Ok(path)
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
    let parts = shard_manifests(dir)?;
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
    let (found, duplicated) = gather_rows(&parts, &ds.header)?;
    let layout = shard::read_layout(dir)?;
    let shard_count = match &layout {
        Some(l) => Some(l.count),
        None => agreed_shard_count(&parts),
    };
    let planned: BTreeMap<&str, &PlannedItem> =
        ds.items.iter().map(|it| (it.id.as_str(), it)).collect();
    let problems: Vec<String> = [
        missing_items(&ds, &found, shard_count, layout.as_ref()),
        (!duplicated.is_empty()).then(|| {
            format!(
                "{} items are in more than one part: {}",
                duplicated.len(),
                list(&duplicated)
            )
        }),
        stray_rows(&found, &planned),
        damaged_files(dir, &found),
        relabelled_rows(&ds.header, &found, &planned),
    ]
    .into_iter()
    .flatten()
    .collect();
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

/// The shards' manifests in `dir` (`manifest.<I>-of-<N>.csv`), sorted by name.
fn shard_manifests(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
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
    Ok(parts)
}

/// Each merged row by item id, with the part it was first found in.
type Found = BTreeMap<String, (Vec<String>, PathBuf)>;

/// The rows of all parts by id, and the ids found again in a later part (with both parts).
fn gather_rows(parts: &[PathBuf], header: &[String]) -> Result<(Found, Vec<String>), DatasetError> {
    let mut found = Found::new();
    let mut duplicated = Vec::new();
    for p in parts {
        for r in manifest::read_rows(p, header)? {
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
    Ok((found, duplicated))
}

/// The shard count, when every part's name agrees on it (to say which shard lacks an item).
fn agreed_shard_count(parts: &[PathBuf]) -> Option<usize> {
    let counts: BTreeSet<usize> = parts
        .iter()
        .filter_map(|p| {
            let n = file_name(p);
            n.strip_suffix(".csv")?.rsplit_once("-of-")?.1.parse().ok()
        })
        .collect();
    (counts.len() == 1)
        .then(|| counts.iter().next().copied())
        .flatten()
}

/// The planned items no part holds, with the shards to run again when the count is known.
fn missing_items(
    ds: &DatasetFile,
    found: &Found,
    shard_count: Option<usize>,
    layout: Option<&Layout>,
) -> Option<String> {
    let missing: Vec<String> = ds
        .items
        .iter()
        .filter(|it| !found.contains_key(&it.id))
        .map(|it| match shard_count {
            Some(n) => format!("{} (item {}, shard {}/{n})", it.id, it.index, it.index % n),
            None => format!("{} (item {})", it.id, it.index),
        })
        .collect();
    if missing.is_empty() {
        return None;
    }
    let mut p = format!(
        "{} planned items are missing: {}",
        missing.len(),
        list(&missing)
    );
    if let Some(n) = shard_count {
        let shards: BTreeSet<usize> = ds
            .items
            .iter()
            .filter(|it| !found.contains_key(&it.id))
            .map(|it| it.index % n)
            .collect();
        p.push_str(&redo_advice(&shards, n, layout));
    }
    Some(p)
}

/// The rows whose id is of no planned item.
fn stray_rows(found: &Found, planned: &BTreeMap<&str, &PlannedItem>) -> Option<String> {
    let stray: Vec<String> = found
        .keys()
        .filter(|id| !planned.contains_key(id.as_str()))
        .map(|s| s.to_string())
        .collect();
    (!stray.is_empty()).then(|| {
        format!(
            "{} rows are of no planned item: {}",
            stray.len(),
            list(&stray)
        )
    })
}

/// The rows whose file is missing or not the bytes the row names.
fn damaged_files(dir: &Path, found: &Found) -> Option<String> {
    let damaged: Vec<String> = found
        .values()
        .filter_map(|(r, _)| {
            let f = row_file(r)?;
            (!item::verify(dir, f.file, f.bytes, f.sha256)).then(|| f.file.to_string())
        })
        .collect();
    (!damaged.is_empty()).then(|| {
        format!(
            "{} files are missing or differ from their manifest row (rerun that shard to \
             redo them): {}",
            damaged.len(),
            list(&damaged)
        )
    })
}

/// The rows whose swept values or labels are not the plan's (by the planned digest).
fn relabelled_rows(
    header: &[String],
    found: &Found,
    planned: &BTreeMap<&str, &PlannedItem>,
) -> Option<String> {
    let relabelled: Vec<String> = found
        .iter()
        .filter(|(id, (r, _))| {
            planned.get(id.as_str()).is_some_and(|it| {
                it.labels
                    .as_ref()
                    .is_some_and(|d| *d != manifest::planned_digest(header, r))
            })
        })
        .map(|(id, (_, p))| format!("{id} (in {})", file_name(p)))
        .collect();
    (!relabelled.is_empty()).then(|| {
        format!(
            "{} rows' swept values or labels differ from the plan (every column but the file's \
             must be what the plan gives; rerun that shard to redo them): {}",
            relabelled.len(),
            list(&relabelled)
        )
    })
}

/// How to run the shards that lack items again, in the forms a user resubmits.
fn redo_advice(shards: &BTreeSet<usize>, n: usize, layout: Option<&Layout>) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_that_meets_another_shards_dataset_file_on_its_way_in_takes_the_folder() {
        let plan = Plan::from_toml("t", "seconds = 1.0\n[grid]\nseed = [1, 2]\n", None)
            .unwrap_or_else(|e| panic!("{e}"));
        let want = describe(&plan, Format::Mcap);
        let d = std::env::temp_dir().join(format!("rigsim-prepare-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{e}"));
        // the other shard's dataset.json, written and not yet renamed
        std::fs::write(d.join(format!(".{DATASET_FILE}.4242.partial")), "{")
            .unwrap_or_else(|e| panic!("{e}"));
        prepare(&d, &want, false).unwrap_or_else(|e| panic!("{e}"));
        assert!(read_dataset_file(&d).ok().flatten().is_some());
        // anything else in a folder without dataset.json is still refused
        let other = d.join("other");
        std::fs::create_dir_all(&other).unwrap_or_else(|e| panic!("{e}"));
        std::fs::write(other.join("notes.txt"), "mine").unwrap_or_else(|e| panic!("{e}"));
        let e = prepare(&other, &want, false).err().map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("not empty")),
            "{e:?}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
