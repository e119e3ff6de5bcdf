//! `rigsim sim`: the simulator node, and its lateness and CPU report.

use super::common::{FolderArgs, RigArgs, RosArgs, WaitArgs, install_stop, load_config};
use anyhow::{Result, bail};
use clap::Args;
use rigsim::flags::{self, Rate};
use rigsim::ros::sim::SimOptions;
use std::path::PathBuf;

#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub ros: RosArgs,
    /// Pace: R times real time, or `max` (as fast as subscribers take it; publishes /clock).
    #[arg(long, default_value = "1")]
    pub rate: Rate,
    /// Stop after S simulated seconds, rounded up to whole blocks (default: run until
    /// stopped).
    #[arg(long, value_parser = flags::seconds)]
    pub seconds: Option<f64>,
    /// Record the published messages to this MCAP file.
    #[arg(long, value_name = "BAG")]
    pub record: Option<PathBuf>,
    /// Overwrite an existing recording.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub layout: FolderArgs,
    #[command(flatten)]
    pub wait: WaitArgs,
}

pub fn run(a: SimArgs) -> Result<()> {
    if a.record.is_none() && a.layout.split().is_some() {
        bail!("--folder, --split-seconds and --split-mib shape a recording: add --record BAG");
    }
    let cfg = load_config(&a.rig)?;
    let stop = install_stop()?;
    let opts = SimOptions {
        rate: a.rate,
        seconds: a.seconds,
        record: a.record.clone(),
        record_folder: a.layout.split(),
        force: a.force,
        ros: a.ros.options("rigsim_sim")?,
        wait_for_subscriber: a.wait.options(),
    };
    let wall = std::time::Instant::now();
    let s = rigsim::ros::sim::run(&cfg, &opts, &stop)?;
    super::common::report_cpu("sim", wall);
    eprintln!(
        "rigsim sim: {} blocks ({:.1} s simulated){}; publication lateness p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; {} late blocks; drift at the end {:.3} ms{}",
        s.blocks,
        s.simulated_s,
        if s.interrupted { ", interrupted" } else { "" },
        s.lateness_p50_ms,
        s.lateness_p99_ms,
        s.lateness_max_ms,
        s.late_blocks,
        s.final_drift_ms,
        match &a.record {
            Some(p) => format!(
                "; recorded {} messages to {}",
                s.recorded_messages,
                p.display()
            ),
            None => String::new(),
        }
    );
    Ok(())
}
