//! `rigsim dataset`: the flags, the plan listing, the progress bar and the summary over
//! [`rigsim::dataset`].

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rigsim::dataset::run::{Progress, RunOptions};
use rigsim::dataset::shard::{self, Assigned};
use rigsim::dataset::spec::{Plan, cell};
use rigsim::dataset::{Format, Shard, load_plan, run};
use rigsim::stop::Stop;
use std::path::PathBuf;

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: Option<DatasetCommand>,
    #[command(flatten)]
    pub run: DatasetRunArgs,
}

#[derive(Subcommand)]
pub enum DatasetCommand {
    /// Check the shards' manifests of DIR and join them into DIR/manifest.csv.
    Merge { dir: PathBuf },
}

#[derive(Args)]
pub struct DatasetRunArgs {
    /// The dataset spec (TOML): `seconds`, `seed`, `[base]`, `[grid]`, `[random]`.
    #[arg(value_name = "SPEC", required = true)]
    spec: Option<PathBuf>,
    /// Output folder.
    #[arg(long, value_name = "DIR", required_unless_present = "plan")]
    out: Option<PathBuf>,
    /// Items simulated at once (default: every core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    jobs: Option<u32>,
    /// Run only shard I of N: the items k with k mod N = I (default: the scheduler's
    /// JOB_COMPLETION_INDEX, or SLURM_ARRAY_TASK_ID mod N, else the whole plan).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// The number of shards N for a scheduler's task (a Kubernetes Indexed Job's
    /// completions; default: the count the folder's shards.json records, else a Slurm
    /// array's task count); a count other than the folder's is refused.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    shard_count: Option<u32>,
    /// What each item is written as.
    #[arg(long, default_value = "mcap")]
    format: Format,
    /// Print the items (of the shard) and their count; run nothing.
    #[arg(long)]
    plan: bool,
    /// Make the dataset in a folder that holds another one (whose files are deleted).
    #[arg(long)]
    force: bool,
}

/// The shard by `--shard`, the scheduler's variables and the folder's record of the shard
/// count (the rules: [`rigsim::dataset::shard`]).
fn shard_of(a: &DatasetRunArgs, plan: &Plan) -> Result<Assigned> {
    let recorded = match &a.out {
        Some(dir) => rigsim::dataset::run::recorded(dir, &plan.fingerprint(a.format.as_str()))?,
        None => None,
    };
    let count = a.shard_count.map(|c| c as usize);
    let env = |k: &str| std::env::var(k).ok();
    Ok(shard::assign(
        a.shard.as_deref(),
        count,
        env,
        recorded.as_ref(),
    )?)
}

fn print_plan(plan: &Plan, shard: Shard) {
    let mut cols = vec!["index".to_string(), "id".to_string(), "seconds".to_string()];
    cols.extend(plan.axes.iter().cloned());
    println!("{}", cols.join("\t"));
    let mut n = 0;
    let mut signal_s = 0.0;
    for it in plan.items.iter().filter(|it| shard.holds(it.index)) {
        let mut row = vec![it.index.to_string(), it.id.clone(), it.seconds.to_string()];
        row.extend(it.values.iter().map(cell));
        println!("{}", row.join("\t"));
        n += 1;
        signal_s += it.seconds;
    }
    let of = if shard.is_whole() {
        String::new()
    } else {
        format!(" in shard {shard} (of {} in the plan)", plan.items.len())
    };
    println!("{n} items{of}, {:.3} h of signal", signal_s / 3600.0);
}

pub fn run_dataset(a: DatasetArgs, stop: impl FnOnce() -> Result<Stop>) -> Result<()> {
    if let Some(DatasetCommand::Merge { dir }) = a.command {
        let r = run::merge(&dir)?;
        eprintln!(
            "merged {} parts: {} items into {}",
            r.parts.len(),
            r.items,
            r.manifest.display()
        );
        return Ok(());
    }
    let a = a.run;
    let Some(spec) = &a.spec else {
        bail!("pass a dataset SPEC (or `dataset merge DIR`)");
    };
    // the handler is in place before the planning, which a stop request ends too
    let stop = stop()?;
    let plan = load_plan(spec)?;
    let assigned = shard_of(&a, &plan)?;
    let shard = assigned.shard;
    if a.plan {
        print_plan(&plan, shard);
        return Ok(());
    }
    let Some(dir) = a.out.clone() else {
        bail!("--out DIR: the folder of the dataset");
    };
    let jobs = a.jobs.map(|j| j as usize).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let opts = RunOptions {
        dir: dir.clone(),
        jobs,
        shard,
        format: a.format,
        force: a.force,
        slurm_first_task_id: assigned.slurm_first_task_id,
    };
    let r = run::run(&plan, &opts, &stop, &|p: Progress| {
        // the bar counts simulated milliseconds: items differ in length
        bar.set_length((p.signal_total_s * 1e3) as u64);
        bar.set_position((p.signal_done_s * 1e3) as u64);
        bar.set_message(format!("{}/{} items", p.items_done, p.items_total));
    });
    bar.finish_and_clear();
    let r = r?;
    let rtf = r.signal_s / r.wall_s.max(1e-9);
    eprintln!(
        "dataset {} (shard {shard} by {}, {} jobs): {} items: {} already complete, {} written \
         ({} redone), {} failed; {:.3} h of signal written in {:.1} s, {:.1}x real time",
        dir.display(),
        assigned.origin,
        jobs,
        r.planned,
        r.skipped,
        r.written,
        r.redone,
        r.failed.len(),
        r.signal_s / 3600.0,
        r.wall_s,
        rtf
    );
    if !r.failed.is_empty() {
        let list: Vec<String> = r
            .failed
            .iter()
            .map(|(id, e)| format!("{id}: {e}"))
            .collect();
        bail!(
            "{} items failed (the rest are kept; rerun to retry): {}",
            r.failed.len(),
            list.join("; ")
        );
    }
    if r.interrupted {
        bail!(
            "interrupted: {} of {} items complete; run the same command again to finish",
            r.skipped + r.written,
            r.planned
        );
    }
    match &r.manifest {
        Some(m) => eprintln!("manifest: {}", m.display()),
        None => bail!("the shard is not complete; run the same command again to finish"),
    }
    Ok(())
}
