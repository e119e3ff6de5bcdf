//! `rigsim diag`: the diagnostic node; alarms as JSON lines on stdout.

use super::common::{RosArgs, install_stop, report_cpu};
use anyhow::Result;
use clap::Args;
use rigsim::flags;
use rigsim::ros::diag::{DiagEvent, DiagOptions};
use std::path::PathBuf;

#[derive(Args)]
pub struct DiagArgs {
    #[command(flatten)]
    pub ros: RosArgs,
    /// Analysis window (s, rounded to whole revolutions).
    #[arg(long, default_value_t = 5.0)]
    pub window: f64,
    /// New signal between analyses (s).
    #[arg(long, default_value_t = 1.0)]
    pub hop: f64,
    /// Windows a new verdict must persist before the alarm changes.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub hysteresis: u32,
    /// Stop after S seconds of received signal.
    #[arg(long, value_parser = flags::seconds)]
    pub seconds: Option<f64>,
    /// Stop when no data arrived for S seconds (at most 86400) after the stream started.
    #[arg(long, value_parser = flags::wait_seconds)]
    pub idle_timeout: Option<f64>,
    /// A recording of the good rig to compare with (dB in /diagnostics and sc_slice).
    #[arg(long, value_name = "BAG")]
    pub baseline: Option<PathBuf>,
    /// Or: the first S seconds of the stream are healthy and become the baseline.
    #[arg(long, value_name = "S", conflicts_with = "baseline", value_parser = flags::seconds)]
    pub healthy_seconds: Option<f64>,
    /// Record what the node publishes (residual, sc_slice, alarm, /diagnostics) to this
    /// MCAP file.
    #[arg(long, value_name = "BAG")]
    pub record: Option<PathBuf>,
    /// Overwrite an existing recording.
    #[arg(long)]
    pub force: bool,
    /// Analyse only this sensor (its name: `bearing1`, or a `[[sensor]]` name; default:
    /// every sensor the rig's state lists, compared to say which component is failing).
    #[arg(long, value_name = "NAME", value_parser = flags::sensor_name)]
    pub sensor: Option<String>,
    /// Niceness added to the analysis thread, 0 to 19. Receiving stays at the process's
    /// priority; the analysis gives way to simulators or other real-time work on the same
    /// cores (a node that falls behind analyses the newest window). E.g. 10 for diags that
    /// share two cores with a fleet of simulators.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = clap::value_parser!(u8).range(0..=19))]
    pub analysis_nice: u8,
    /// Warn once a localized spall's size interval reaches L mm; /diagnostics then carries
    /// the time until the size trend reaches it (docs/spall-size.md).
    #[arg(long, value_name = "L", value_parser = flags::size_limit_mm)]
    pub size_limit_mm: Option<f64>,
}

pub fn run(a: DiagArgs) -> Result<()> {
    let wall = std::time::Instant::now();
    let stop = install_stop()?;
    let opts = DiagOptions {
        window_s: a.window,
        hop_s: a.hop,
        hysteresis: a.hysteresis,
        seconds: a.seconds,
        idle_timeout_s: a.idle_timeout.unwrap_or(f64::INFINITY),
        baseline_bag: a.baseline.clone(),
        healthy_s: a.healthy_seconds,
        ros: a.ros.options("rigsim_diag")?,
        record: a.record.clone(),
        force: a.force,
        sensor: a.sensor.clone(),
        analysis_nice: a.analysis_nice,
        size_limit_mm: a.size_limit_mm,
    };
    let received = rigsim::ros::diag::run(&opts, &stop, |e| {
        if let Ok(line) = serde_json::to_string(e) {
            println!("{line}");
        }
        if let DiagEvent::Alarm {
            verdict,
            t_s,
            reason,
            ..
        } = &e.event
        {
            eprintln!("rigsim diag: ALARM {verdict} at t = {t_s:.1} s: {reason}");
        }
        if let DiagEvent::SensorsIgnored { reason, .. } = &e.event {
            eprintln!("rigsim diag: not analysed: {reason}");
        }
    })?;
    eprintln!("rigsim diag: received {received} samples");
    report_cpu("diag", wall);
    Ok(())
}
