//! `rigsim simulate`: the offline simulation into a bag, with a progress bar.

use super::common::{FolderArgs, RigArgs, install_stop, load_config, now_ns};
use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rigsim::config::RigConfig;
use rigsim::flags;
use rigsim::offline::{SimulateOptions, simulate_to_bag};
use std::path::PathBuf;

#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub rig: RigArgs,
    /// Simulated seconds, rounded up to whole blocks (`daq.block_size` samples each: 0.1 s
    /// at the defaults).
    #[arg(long, default_value_t = 10.0, value_parser = flags::seconds)]
    pub seconds: f64,
    /// Output MCAP file.
    #[arg(long, value_name = "BAG")]
    pub out: PathBuf,
    /// Overwrite an existing output.
    #[arg(long)]
    pub force: bool,
    /// Topic namespace.
    #[arg(long, default_value = "/rig")]
    pub namespace: String,
    /// Stamp of the first sample, ns since the Unix epoch (default: now).
    #[arg(long, value_name = "NS")]
    pub start_time_ns: Option<u64>,
    #[command(flatten)]
    pub layout: FolderArgs,
}

pub fn run(a: SimulateArgs) -> Result<()> {
    let cfg = load_config(&a.rig)?;
    run_simulation(
        &cfg,
        SimulateOptions {
            out: a.out,
            seconds: a.seconds,
            force: a.force,
            namespace: a.namespace,
            anchor_ns: a.start_time_ns.unwrap_or_else(now_ns),
            folder: a.layout.split(),
        },
    )
}

fn run_simulation(cfg: &RigConfig, opts: SimulateOptions) -> Result<()> {
    let stop = install_stop()?;
    let bar = ProgressBar::new((opts.seconds * 1000.0) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} simulating {msg} [{bar:30}] {elapsed_precise} eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = std::time::Instant::now();
    let summary = simulate_to_bag(cfg, &opts, &stop, |t| {
        bar.set_position((t * 1000.0) as u64);
        bar.set_message(format!("{t:.1} s"));
    });
    bar.finish_and_clear();
    let summary = summary?;
    let wall = start.elapsed().as_secs_f64();
    eprintln!(
        "{}wrote {} ({} messages, {:.2} s simulated in {:.2} s, {:.1}x real time, fault {}, seed {}, noise rms {} m/s^2)",
        if summary.interrupted {
            "interrupted; "
        } else {
            ""
        },
        opts.out.display(),
        summary.messages,
        summary.simulated_s,
        wall,
        summary.simulated_s / wall.max(1e-9),
        cfg.fault.kind.as_str(),
        cfg.seed,
        summary
            .noise_rms_m_s2
            .iter()
            .map(|v| format!("{v:.3e}"))
            .collect::<Vec<_>>()
            .join(", "),
    );
    Ok(())
}
