//! `rigsim replay`: publish a bag at its recorded pace.

use super::common::{RosArgs, WaitArgs, install_stop};
use anyhow::Result;
use clap::Args;
use rigsim::flags::{self, Rate};
use rigsim::ros::replay::ReplayOptions;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReplayArgs {
    pub bag: PathBuf,
    #[command(flatten)]
    pub ros: RosArgs,
    /// Times the recorded speed (0.001 to 1000), or `max`.
    #[arg(long, default_value = "1")]
    pub rate: Rate,
    /// Start again at the end.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Skip the first S seconds (must be before the end of the bag).
    #[arg(long, default_value_t = 0.0, value_parser = flags::offset_seconds)]
    pub start: f64,
    #[command(flatten)]
    pub wait: WaitArgs,
}

pub fn run(a: ReplayArgs) -> Result<()> {
    let stop = install_stop()?;
    let opts = ReplayOptions {
        rate: a.rate,
        looped: a.looped,
        start_s: a.start,
        ros: a.ros.options("rigsim_replay")?,
        wait_for_subscriber: a.wait.options(),
    };
    let n = rigsim::ros::replay::run(&a.bag, &opts, &stop)?;
    eprintln!(
        "rigsim replay: published {n} blocks from {}",
        a.bag.display()
    );
    Ok(())
}
