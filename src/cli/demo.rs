//! `rigsim demo`: the simulator and the diagnostic node together on the embedded defaults.

use super::common::install_stop;
use anyhow::{Context, Result};
use clap::Args;
use rigsim::config::RigConfig;
use rigsim::flags::{self, Rate};
use rigsim::ros::diag::{DiagEvent, DiagOptions};
use rigsim::ros::sim::SimOptions;
use rigsim::ros::{ReaderWait, RosOptions};
use rigsim::stop::Stop;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// simulated seconds
    #[arg(long, default_value_t = 30.0, value_parser = flags::seconds)]
    pub seconds: f64,
    /// pace: times real time (0.001 to 1000), or `max`
    #[arg(long, default_value = "1")]
    pub rate: Rate,
}

pub fn run(a: DemoArgs) -> Result<()> {
    let DemoArgs { seconds, rate } = a;
    // an extended inner-race fault appearing after a healthy start
    let onset = (seconds / 3.0).max(1.0);
    let cfg = RigConfig::from_layers(
        None,
        &[
            "fault.kind=\"inner-extended\"".into(),
            format!("fault.onset_s={onset}"),
        ],
    )?;
    let stop = install_stop()?;
    let diag_stop = Stop::new();
    let diag = spawn_diag(diag_stop.clone());
    let record = new_recording()?;
    let opts = SimOptions {
        rate,
        seconds: Some(seconds),
        record: Some(record.clone()),
        record_folder: None,
        force: false,
        ros: RosOptions::new("rigsim_sim"),
        wait_for_subscriber: Some(ReaderWait {
            wait_s: 5.0,
            readers: 1,
        }),
    };
    eprintln!(
        "rigsim demo: {seconds} s of the UNSW rig, extended inner-race fault from t = {onset:.1} s; publishing on /rig/*, recording {}",
        record.display()
    );
    let s = rigsim::ros::sim::run(&cfg, &opts, &stop);
    stop.sleep(std::time::Duration::from_secs(2));
    diag_stop.request();
    let d = diag
        .join()
        .map_err(|_| anyhow::anyhow!("the diagnostic node panicked"))?;
    let s = s?;
    d?;
    eprintln!(
        "rigsim demo: {} blocks published, lateness p99 {:.3} ms, {} late; bag {} ({} messages)",
        s.blocks,
        s.lateness_p99_ms,
        s.late_blocks,
        record.display(),
        s.recorded_messages
    );
    Ok(())
}

/// The diagnostic node on its own thread, printing alarms as they come.
fn spawn_diag(stop: Stop) -> std::thread::JoinHandle<Result<u64, rigsim::ros::diag::DiagError>> {
    std::thread::spawn(move || {
        let opts = DiagOptions {
            idle_timeout_s: 5.0,
            ..Default::default()
        };
        rigsim::ros::diag::run(&opts, &stop, |e| {
            if let DiagEvent::Alarm {
                verdict,
                t_s,
                reason,
                level,
            } = &e.event
            {
                println!("ALARM level {level} {verdict} at t = {t_s:.1} s: {reason}");
            }
        })
    })
}

/// A new recording every run: an earlier one is never overwritten.
fn new_recording() -> Result<PathBuf> {
    std::fs::create_dir_all("bags").context("cannot create the folder bags/")?;
    Ok((1..)
        .map(|k| match k {
            1 => PathBuf::from("bags/demo.mcap"),
            k => PathBuf::from(format!("bags/demo-{k}.mcap")),
        })
        .find(|p| !p.exists())
        .unwrap_or_else(|| PathBuf::from("bags/demo.mcap")))
}
