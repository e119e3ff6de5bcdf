//! `rigsim dataset` throughput: items per hour and the overall real-time factor with one and
//! with two jobs, side by side in each repeat, and the speed-up of two jobs over one.
//!
//! Run: `cargo bench --bench dataset` (`RIGSIM_BENCH_ITEMS`, default 12 items of 2 s)

use rigsim::dataset::run::{Progress, RunOptions, run};
use rigsim::dataset::spec::Plan;
use rigsim::dataset::{Format, Shard};
use rigsim::stop::Stop;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let seeds: usize = std::env::var("RIGSIM_BENCH_ITEMS")
        .ok()
        .and_then(|s| s.parse().ok())
        .map(|n: usize| n.div_ceil(4).max(1))
        .unwrap_or(3);
    let seeds: Vec<String> = (1..=seeds).map(|s| s.to_string()).collect();
    let spec = format!(
        "seconds = 2.0\n[grid]\n\"fault.kind\" = [\"none\", \"inner-localized\", \
         \"outer-localized\", \"inner-extended\"]\nseed = [{}]\n",
        seeds.join(", ")
    );
    let plan = match Plan::from_toml("bench", &spec, None) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let signal_s: f64 = plan.items.iter().map(|i| i.seconds).sum();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "dataset: {} items of 2 s (every fault kind), MCAP, {cores} cores; 3 repeats, jobs 1 \
         and 2 side by side in each",
        plan.items.len()
    );
    let mut per_jobs = [Vec::new(), Vec::new()];
    let mut speedups = Vec::new();
    for _ in 0..3 {
        let mut walls = [0.0; 2];
        for (k, jobs) in [1usize, 2].into_iter().enumerate() {
            let dir = match tempfile::tempdir() {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("no temporary folder: {e}");
                    std::process::exit(1);
                }
            };
            let opts = RunOptions {
                dir: dir.path().join("ds"),
                jobs,
                shard: Shard::WHOLE,
                format: Format::Mcap,
                force: false,
                slurm_first_task_id: None,
            };
            let t = Instant::now();
            if let Err(e) = run(&plan, &opts, &Stop::new(), &|_: Progress| {}) {
                eprintln!("{e}");
                std::process::exit(1);
            }
            walls[k] = t.elapsed().as_secs_f64();
            per_jobs[k].push(walls[k]);
        }
        speedups.push(walls[0] / walls[1]);
    }
    for (k, jobs) in [1, 2].into_iter().enumerate() {
        let wall = median(&mut per_jobs[k]);
        println!(
            "  --jobs {jobs}: median {wall:6.2} s wall, {:7.0} items/h, {:5.1}x real time overall",
            plan.items.len() as f64 / wall * 3600.0,
            signal_s / wall
        );
    }
    println!(
        "  speed-up of 2 jobs over 1: median {:.2}x (per repeat: {})",
        median(&mut speedups),
        speedups
            .iter()
            .map(|s| format!("{s:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
}
