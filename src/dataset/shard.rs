//! Which shard a process runs, the dataset folder's record of how it is sharded
//! (`shards.json`), and the lock that keeps two processes of one shard apart.
//!
//! The rule a scheduler's task follows:
//!
//! * the shard count is `--shard-count N`, else the count `shards.json` records (written by
//!   the first sharded run in the folder), else, for the first tasks of a Slurm array, the
//!   array's own `SLURM_ARRAY_TASK_COUNT` when the array is one range of consecutive IDs
//!   (`SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1`); a count that differs from the
//!   recorded one is an error;
//! * a Slurm task ID T runs shard T mod N: any N consecutive IDs (`--array=0-7`, `1-8`,
//!   `100-107`) cover every shard once, and a task resubmitted by its ID alone
//!   (`sbatch --array=2`, where Slurm says `SLURM_ARRAY_TASK_COUNT=1`) runs the shard it
//!   ran the first time; an array whose IDs span more than N values is refused (two of
//!   its tasks would run one shard);
//! * a Kubernetes index (`JOB_COMPLETION_INDEX`) is the shard itself, 0 <= index < N.

use super::{DatasetError, Shard};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// The record of a sharded folder.
pub const SHARDS_FILE: &str = "shards.json";

/// How the folder's dataset is sharded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct Layout {
    /// the number of shards
    pub count: usize,
    /// the first task ID of the Slurm array that ran the first shard here, when that array
    /// covered every shard: `dataset merge` names a missing shard by its task ID in it
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slurm_first_task_id: Option<u64>,
}

impl Layout {
    /// The task ID of `shard` in the first Slurm array, if the folder knows it.
    pub fn slurm_task_id(&self, shard: usize) -> Option<u64> {
        let f = self.slurm_first_task_id?;
        let n = self.count as u64;
        Some(f + (shard as u64 + n - f % n) % n)
    }
}

/// The shard a process runs and where that came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Assigned {
    pub shard: Shard,
    /// what chose it, for the logs: `--shard`, `SLURM_ARRAY_TASK_ID=2`, ...
    pub origin: String,
    /// to record with the shard count (see [`Layout::slurm_first_task_id`])
    pub slurm_first_task_id: Option<u64>,
}

fn sched(message: String) -> DatasetError {
    DatasetError::Scheduler(message)
}

/// The shard of this process: `--shard I/N` (`flag`), else the scheduler's variables
/// (`env`), else the whole plan. `recorded` is the folder's [`Layout`], if it holds this
/// dataset already.
pub fn assign(
    flag: Option<&str>,
    shard_count: Option<usize>,
    env: impl Fn(&str) -> Option<String>,
    recorded: Option<&Layout>,
) -> Result<Assigned, DatasetError> {
    let num = |name: &str| -> Result<Option<u64>, DatasetError> {
        match env(name) {
            None => Ok(None),
            Some(v) if v.trim().is_empty() => Ok(None),
            Some(v) => v
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| sched(format!("{name}=`{v}`: not a non-negative integer"))),
        }
    };
    let a = if let Some(s) = flag {
        let shard = Shard::parse(s)?;
        if let Some(c) = shard_count.filter(|&c| c != shard.count) {
            return Err(sched(format!(
                "--shard {s} and --shard-count {c} disagree: give one of them"
            )));
        }
        Assigned {
            shard,
            origin: "--shard".into(),
            slurm_first_task_id: None,
        }
    } else if let Some(index) = num("JOB_COMPLETION_INDEX")? {
        let count = shard_count.or(recorded.map(|r| r.count)).ok_or_else(|| {
            sched(format!(
                "JOB_COMPLETION_INDEX={index} (a Kubernetes Indexed Job): pass the job's \
                 completions as --shard-count N"
            ))
        })?;
        if index >= count as u64 {
            return Err(sched(format!(
                "JOB_COMPLETION_INDEX={index}: shard {index} of {count} does not exist \
                 (0 <= index < count; the job's completions must equal --shard-count)"
            )));
        }
        Assigned {
            shard: Shard {
                index: index as usize,
                count,
            },
            origin: format!("JOB_COMPLETION_INDEX={index}"),
            slurm_first_task_id: None,
        }
    } else if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        slurm(id, &num, shard_count, recorded)?
    } else {
        Assigned {
            shard: Shard::WHOLE,
            origin: "default (no --shard, no scheduler)".into(),
            slurm_first_task_id: None,
        }
    };
    if let Some(r) = recorded.filter(|r| !a.shard.is_whole() && r.count != a.shard.count) {
        return Err(sched(format!(
            "{} gives {} shards, but this folder's dataset was made in {} shards \
             ({SHARDS_FILE}): every task of one dataset runs with the same shard count \
             (resubmit the same command; use another folder for another count)",
            a.origin, a.shard.count, r.count
        )));
    }
    Ok(a)
}

fn slurm(
    id: u64,
    num: &dyn Fn(&str) -> Result<Option<u64>, DatasetError>,
    shard_count: Option<usize>,
    recorded: Option<&Layout>,
) -> Result<Assigned, DatasetError> {
    let (min, max) = (num("SLURM_ARRAY_TASK_MIN")?, num("SLURM_ARRAY_TASK_MAX")?);
    let task_count = num("SLURM_ARRAY_TASK_COUNT")?;
    let span = match (min, max) {
        (Some(lo), Some(hi)) if hi >= lo && (lo..=hi).contains(&id) => Some(hi - lo + 1),
        (Some(lo), Some(hi)) => {
            return Err(sched(format!(
                "SLURM_ARRAY_TASK_ID={id} lies outside SLURM_ARRAY_TASK_MIN={lo} .. \
                 SLURM_ARRAY_TASK_MAX={hi}"
            )));
        }
        _ => None,
    };
    let (count, from) = match (shard_count, recorded) {
        (Some(c), _) => (c, "--shard-count"),
        (None, Some(r)) => (r.count, SHARDS_FILE),
        (None, None) => match (task_count, span) {
            (Some(c), Some(s)) if c == s => (c as usize, "SLURM_ARRAY_TASK_COUNT"),
            (Some(c), None) => (c as usize, "SLURM_ARRAY_TASK_COUNT"),
            (Some(c), Some(s)) => {
                return Err(sched(format!(
                    "SLURM_ARRAY_TASK_COUNT={c} but the array's IDs span {s} values \
                     (SLURM_ARRAY_TASK_MIN..MAX): it is not one range of consecutive IDs (a \
                     resubmitted subset?) and this folder records no shard count: pass \
                     --shard-count N"
                )));
            }
            (None, _) => {
                return Err(sched(format!(
                    "SLURM_ARRAY_TASK_ID={id} without SLURM_ARRAY_TASK_COUNT: pass \
                     --shard-count N"
                )));
            }
        },
    };
    if count == 0 {
        return Err(sched(format!("{from}: the shard count must be at least 1")));
    }
    if count == 1 && from == "SLURM_ARRAY_TASK_COUNT" {
        // what Slurm says to a task resubmitted alone (`sbatch --array=2`): taken at its
        // word it would run the whole plan as one shard
        return Err(sched(format!(
            "SLURM_ARRAY_TASK_ID={id} is an array of one task and this folder records no \
             shard count: a task resubmitted before its array recorded one? Pass the \
             array's size as --shard-count N (or run without an array for one shard)"
        )));
    }
    if let Some(s) = span.filter(|&s| s > count as u64) {
        return Err(sched(format!(
            "the array's task IDs span {s} values (SLURM_ARRAY_TASK_MIN..MAX) but the \
             dataset has {count} shards ({from}): task T runs shard T mod {count}, so two \
             of its tasks would run one shard; submit at most {count} consecutive IDs \
             (e.g. --array=0-{} or --array=1-{count})",
            count - 1
        )));
    }
    // the array's first ID names the shards' tasks, if this array covers every shard
    let first = match (min, span) {
        (Some(lo), Some(s)) if s == count as u64 => Some(lo),
        _ => None,
    };
    Ok(Assigned {
        shard: Shard {
            index: (id % count as u64) as usize,
            count,
        },
        origin: format!("SLURM_ARRAY_TASK_ID={id}, {count} shards from {from}"),
        slurm_first_task_id: first,
    })
}

fn folder_err(path: &Path, message: String) -> DatasetError {
    DatasetError::Folder {
        path: path.display().to_string(),
        message,
    }
}

/// The folder's [`Layout`], if it has one.
pub fn read_layout(dir: &Path) -> Result<Option<Layout>, DatasetError> {
    let p = dir.join(SHARDS_FILE);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t).map(Some).map_err(|e| {
            folder_err(
                &p,
                format!("not a rigsim shard record ({e}); it says how the dataset is sharded"),
            )
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(&p, e)),
    }
}

/// Records `want` as the folder's layout unless one is there already, which must then
/// have the same shard count. Two processes may do this at once: the record appears
/// whole (hard link of a complete file, which fails if the name exists) and the first
/// one's stands.
pub fn record_layout(dir: &Path, want: &Layout) -> Result<(), DatasetError> {
    let p = dir.join(SHARDS_FILE);
    if read_layout(dir)?.is_none() {
        let tmp = dir.join(format!(".{SHARDS_FILE}.{}.partial", std::process::id()));
        let text = serde_json::to_string_pretty(want).map_err(|e| folder_err(&p, e.to_string()))?;
        std::fs::write(&tmp, text + "\n").map_err(|e| DatasetError::io(&tmp, e))?;
        let linked = std::fs::hard_link(&tmp, &p);
        let _ = std::fs::remove_file(&tmp);
        match linked {
            Ok(()) => return Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(DatasetError::io(&p, e)),
        }
    }
    match read_layout(dir)? {
        Some(have) if have.count == want.count => Ok(()),
        Some(have) => Err(folder_err(
            &p,
            format!(
                "the dataset is made in {} shards; this run is a shard of {}: every task \
                 of one dataset runs with the same shard count",
                have.count, want.count
            ),
        )),
        None => Err(folder_err(&p, "vanished while it was being read".into())),
    }
}

/// `journal.<I>-of-<N>.lock`: held while a process runs shard I of N.
pub fn lock_path(dir: &Path, shard: Shard) -> PathBuf {
    dir.join(format!("journal.{}-of-{}.lock", shard.index, shard.count))
}

/// An exclusive lock on one shard of a folder (`flock`, which a killed process releases):
/// a second process of the same shard waits for the first, then finds its items complete.
/// The lock file is removed when the lock is released.
pub struct ShardLock {
    path: PathBuf,
    _file: File,
}

impl ShardLock {
    /// Takes the lock, waiting for another holder; `waiting` is called once if it must.
    /// `None`: `stop` was requested while it waited.
    pub fn acquire(
        dir: &Path,
        shard: Shard,
        stop: &crate::stop::Stop,
        waiting: impl Fn(),
    ) -> Result<Option<ShardLock>, DatasetError> {
        use std::os::unix::fs::MetadataExt;
        let path = lock_path(dir, shard);
        let mut told = false;
        loop {
            let file = OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&path)
                .map_err(|e| DatasetError::io(&path, e))?;
            // polled, so that a stop request (scancel's SIGTERM) ends the wait
            loop {
                match file.try_lock() {
                    Ok(()) => break,
                    Err(std::fs::TryLockError::WouldBlock) => {
                        if !told {
                            waiting();
                            told = true;
                        }
                        if stop.is_requested() {
                            return Ok(None);
                        }
                        std::thread::sleep(std::time::Duration::from_millis(50));
                    }
                    Err(std::fs::TryLockError::Error(e)) => {
                        return Err(DatasetError::io(&path, e));
                    }
                }
            }
            // the holder before us removes the file as it lets go: ours must still be the
            // one at the path, or we lock a file nobody else will see
            let held = file.metadata().map_err(|e| DatasetError::io(&path, e))?;
            match std::fs::metadata(&path) {
                Ok(now) if now.ino() == held.ino() && now.dev() == held.dev() => {
                    return Ok(Some(ShardLock { path, _file: file }));
                }
                Ok(_) => continue,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(DatasetError::io(&path, e)),
            }
        }
    }
}

impl Drop for ShardLock {
    fn drop(&mut self) {
        // removed while still held; the file's lock goes with the handle just after
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    fn shard(index: usize, count: usize) -> Shard {
        Shard { index, count }
    }

    fn slurm_array(id: u64, lo: u64, hi: u64, count: u64) -> Vec<(String, String)> {
        vec![
            ("SLURM_ARRAY_TASK_ID".into(), id.to_string()),
            ("SLURM_ARRAY_TASK_MIN".into(), lo.to_string()),
            ("SLURM_ARRAY_TASK_MAX".into(), hi.to_string()),
            ("SLURM_ARRAY_TASK_COUNT".into(), count.to_string()),
        ]
    }

    fn assign_slurm(
        vars: &[(String, String)],
        shard_count: Option<usize>,
        recorded: Option<&Layout>,
    ) -> Result<Assigned, DatasetError> {
        let get = |k: &str| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        assign(None, shard_count, get, recorded)
    }

    #[test]
    fn no_scheduler_is_the_whole_plan_and_the_flag_wins() {
        let none: [(&str, &str); 0] = [];
        let a = assign(None, None, env(&none), None).expect("whole");
        assert_eq!(a.shard, Shard::WHOLE);
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        let a = assign(Some("1/2"), None, env(&slurm), None).expect("flag");
        assert_eq!(a.shard, shard(1, 2));
        let e = assign(Some("1/2"), Some(3), env(&none), None).expect_err("disagree");
        assert!(e.to_string().contains("disagree"), "{e}");
    }

    #[test]
    fn kubernetes_index_is_the_shard() {
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        let a = assign(None, Some(3), env(&k8s), None).expect("k8s");
        assert_eq!(a.shard, shard(2, 3));
        let e = assign(None, None, env(&k8s), None).expect_err("needs a count");
        assert!(e.to_string().contains("--shard-count"), "{e}");
        let e = assign(None, Some(2), env(&k8s), None).expect_err("index 2 of 2");
        assert!(e.to_string().contains("does not exist"), "{e}");
        // a retried index of a folder that records the count needs no flag
        let rec = Layout {
            count: 3,
            slurm_first_task_id: None,
        };
        let a = assign(None, None, env(&k8s), Some(&rec)).expect("recorded");
        assert_eq!(a.shard, shard(2, 3));
        let bad = [("JOB_COMPLETION_INDEX", "-1")];
        let e = assign(None, Some(3), env(&bad), None).expect_err("negative");
        assert!(e.to_string().contains("not a non-negative integer"), "{e}");
    }

    #[test]
    fn zero_and_one_based_arrays_cover_every_shard_once() {
        for (lo, hi) in [(0, 3), (1, 4), (100, 103)] {
            let mut seen = Vec::new();
            for id in lo..=hi {
                let a = assign_slurm(&slurm_array(id, lo, hi, 4), None, None).expect("array");
                assert_eq!(a.shard.count, 4);
                assert_eq!(a.shard.index as u64, id % 4);
                assert_eq!(a.slurm_first_task_id, Some(lo));
                seen.push(a.shard.index);
            }
            seen.sort();
            assert_eq!(seen, [0, 1, 2, 3], "--array={lo}-{hi}");
        }
    }

    #[test]
    fn a_resubmitted_task_runs_the_shard_it_ran_first() {
        // the first submission, --array=1-4, records 4 shards from task 1
        let first = assign_slurm(&slurm_array(2, 1, 4, 4), None, None).expect("first");
        let rec = Layout {
            count: first.shard.count,
            slurm_first_task_id: first.slurm_first_task_id,
        };
        assert_eq!(rec.slurm_task_id(first.shard.index), Some(2));
        // `sbatch --array=2`: Slurm says COUNT=1, MIN=MAX=2
        let again = assign_slurm(&slurm_array(2, 2, 2, 1), None, Some(&rec)).expect("again");
        assert_eq!(again.shard, first.shard);
        assert_eq!(
            again.slurm_first_task_id, None,
            "a subset names no first ID"
        );
        // `sbatch --array=2,4`: COUNT=2, MIN=2, MAX=4
        for id in [2, 4] {
            let a = assign_slurm(&slurm_array(id, 2, 4, 2), None, Some(&rec)).expect("subset");
            let orig = assign_slurm(&slurm_array(id, 1, 4, 4), None, None).expect("orig");
            assert_eq!(a.shard, orig.shard, "task {id}");
        }
        // without the record, an array of one task is not taken for the whole plan
        let e = assign_slurm(&slurm_array(2, 2, 2, 1), None, None).expect_err("alone");
        assert!(e.to_string().contains("--shard-count"), "{e}");
        // the same with --shard-count in the command and no record
        let a = assign_slurm(&slurm_array(2, 2, 2, 1), Some(4), None).expect("flag");
        assert_eq!(a.shard, first.shard);
        // task 4 of a 1-based array is shard 0, and merge names it by its ID
        assert_eq!(rec.slurm_task_id(0), Some(4));
        assert_eq!(rec.slurm_task_id(3), Some(3));
    }

    #[test]
    fn counts_that_cannot_be_right_are_refused_with_the_rule() {
        let rec = Layout {
            count: 4,
            slurm_first_task_id: Some(0),
        };
        // a new array of another count in a folder made in 4 shards
        let e = assign_slurm(&slurm_array(1, 0, 7, 8), None, None)
            .and_then(|a| assign_slurm(&slurm_array(1, 0, 7, 8), Some(a.shard.count), Some(&rec)))
            .expect_err("8 against 4");
        assert!(e.to_string().contains("made in 4 shards"), "{e}");
        let e = assign(Some("0/3"), None, env(&[]), Some(&rec)).expect_err("flag 3 vs 4");
        assert!(e.to_string().contains("made in 4 shards"), "{e}");
        // an array wider than the shard count would run a shard twice
        let e = assign_slurm(&slurm_array(5, 0, 7, 8), Some(4), None).expect_err("span 8 > 4");
        assert!(e.to_string().contains("T mod 4"), "{e}");
        assert!(e.to_string().contains("--array=0-3"), "{e}");
        // a list that is not one range, in a folder without a record
        let e = assign_slurm(&slurm_array(2, 2, 5, 2), None, None).expect_err("2,5");
        assert!(e.to_string().contains("--shard-count"), "{e}");
        // the variables must be numbers, the ID inside the array
        let bad = [
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(assign(None, None, env(&bad), None).is_err());
        let e = assign_slurm(&slurm_array(9, 0, 3, 4), None, None).expect_err("outside");
        assert!(e.to_string().contains("outside"), "{e}");
        let only = [("SLURM_ARRAY_TASK_ID", "1")];
        let e = assign(None, None, env(&only), None).expect_err("no count");
        assert!(e.to_string().contains("--shard-count"), "{e}");
        // the whole plan ignores the record: a whole run reuses what the shards made
        let a = assign(None, None, env(&[]), Some(&rec)).expect("whole");
        assert_eq!(a.shard, Shard::WHOLE);
    }

    #[test]
    fn the_record_is_written_once_and_a_second_count_is_refused() {
        let tmp = tempfile::tempdir().expect("tmp");
        let four = Layout {
            count: 4,
            slurm_first_task_id: Some(1),
        };
        assert_eq!(read_layout(tmp.path()).ok(), Some(None));
        record_layout(tmp.path(), &four).expect("first");
        // a later task of the same dataset without the first ID keeps the record as it is
        record_layout(
            tmp.path(),
            &Layout {
                count: 4,
                slurm_first_task_id: None,
            },
        )
        .expect("same count");
        assert_eq!(read_layout(tmp.path()).ok(), Some(Some(four)));
        let e = record_layout(
            tmp.path(),
            &Layout {
                count: 3,
                slurm_first_task_id: None,
            },
        )
        .expect_err("3 against 4");
        assert!(e.to_string().contains("made in 4 shards"), "{e}");
        std::fs::write(tmp.path().join(SHARDS_FILE), "{").expect("damage");
        let e = read_layout(tmp.path()).expect_err("damaged");
        assert!(e.to_string().contains("not a rigsim shard record"), "{e}");
        let names: Vec<String> = std::fs::read_dir(tmp.path())
            .expect("ls")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, [SHARDS_FILE], "no temporary file is left");
    }

    #[test]
    fn a_second_holder_of_a_shard_waits_and_the_lock_file_goes() {
        let tmp = tempfile::tempdir().expect("tmp");
        let s = shard(1, 4);
        let stop = crate::stop::Stop::new();
        let first = ShardLock::acquire(tmp.path(), s, &stop, || panic!("free"))
            .expect("first")
            .expect("not stopped");
        let waited = std::sync::atomic::AtomicBool::new(false);
        let got = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let second = ShardLock::acquire(tmp.path(), s, &stop, || {
                    waited.store(true, std::sync::atomic::Ordering::SeqCst)
                })
                .expect("second")
                .expect("not stopped");
                got.store(true, std::sync::atomic::Ordering::SeqCst);
                drop(second);
            });
            let t0 = std::time::Instant::now();
            while !waited.load(std::sync::atomic::Ordering::SeqCst)
                && t0.elapsed() < std::time::Duration::from_secs(10)
            {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            assert!(
                waited.load(std::sync::atomic::Ordering::SeqCst),
                "did not wait"
            );
            assert!(
                !got.load(std::sync::atomic::Ordering::SeqCst),
                "took a held lock"
            );
            // another shard is not held up
            let other = ShardLock::acquire(tmp.path(), shard(2, 4), &stop, || panic!("free"));
            assert!(matches!(other, Ok(Some(_))));
            drop(other);
            // a stop request ends a wait
            let stopped = crate::stop::Stop::new();
            stopped.request();
            let r = ShardLock::acquire(tmp.path(), s, &stopped, || {});
            assert!(matches!(r, Ok(None)), "a stopped wait must give up");
            drop(first);
        });
        assert!(got.load(std::sync::atomic::Ordering::SeqCst));
        assert!(
            !lock_path(tmp.path(), s).exists(),
            "the lock file is removed"
        );
    }
}
