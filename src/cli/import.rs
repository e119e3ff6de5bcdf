//! `rigsim import`: the flags over [`rigsim::import`].

use anyhow::{Context, Result, bail};
use clap::Args;
use rigsim::import::{ChannelArg, ImportOptions, Speed, Unit, import};
use rigsim::machine::Machine;
use std::path::PathBuf;

#[derive(Args)]
pub struct ImportArgs {
    /// The recording: .wav (integer or float PCM), .csv (a header row naming the columns),
    /// .npy / .npz, or a MATLAB v5 .mat.
    #[arg(value_name = "INPUT")]
    input: PathBuf,
    /// The bag to write (one MCAP file; a rosbag2 folder with --folder).
    #[arg(long, value_name = "BAG")]
    out: PathBuf,
    /// Write a rosbag2 folder (metadata.yaml and <name>_0.mcap) instead of one file.
    #[arg(long)]
    folder: bool,
    /// Overwrite an existing OUT.
    #[arg(long)]
    force: bool,
    /// The machine description (TOML: shafts, bearings, gears, sensors), e.g.
    /// machines/cwru-drive-end.toml.
    #[arg(long, value_name = "FILE")]
    machine: PathBuf,
    /// A channel to import (repeatable): its name in the file (a CSV column, a MAT or NPZ
    /// variable, `ch0` .. of a WAV or a 2-D array), or NAME=SENSOR to give it a machine
    /// sensor; without `=SENSOR` the machine's sensor of that name, or whose
    /// channel_contains the name holds, is taken. The first is the bag's `accel` topic, each
    /// further one `accel/<sensor>`.
    #[arg(long = "channel", value_name = "NAME[=SENSOR]", required = true)]
    channels: Vec<ChannelArg>,
    /// Samples per second (required where the file does not say: every format but WAV).
    #[arg(long, value_name = "HZ")]
    sample_rate_hz: Option<f64>,
    /// The unit of the samples: g or m/s^2 (the bag stores m/s^2).
    #[arg(long, default_value = "m/s^2")]
    unit: Unit,
    /// The shaft speed, rpm (one of --speed-rpm, --speed-from, --tacho-channel).
    #[arg(long, value_name = "RPM", group = "speed")]
    speed_rpm: Option<f64>,
    /// The shaft speed, rpm, from a scalar of the file (CWRU's `X106RPM`).
    #[arg(long, value_name = "VAR", group = "speed")]
    speed_from: Option<String>,
    /// The speed from a tacho channel's pulses (rising edges with hysteresis).
    #[arg(long, value_name = "NAME", group = "speed")]
    tacho_channel: Option<String>,
    /// The tacho's pulses per revolution.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10_000), requires = "tacho_channel")]
    pulses_per_rev: u32,
    /// Topic namespace of the bag.
    #[arg(long, default_value = "/rig")]
    namespace: String,
    /// Samples per accel block (default: a tenth of a second).
    #[arg(long, value_name = "N")]
    block_size: Option<usize>,
}

pub fn run_import(a: ImportArgs) -> Result<()> {
    let speed = match (a.speed_rpm, a.speed_from, a.tacho_channel) {
        (Some(r), None, None) => Speed::Rpm(r),
        (None, Some(v), None) => Speed::FromScalar(v),
        (None, None, Some(c)) => Speed::Tacho {
            channel: c,
            pulses_per_rev: a.pulses_per_rev,
        },
        _ => bail!(
            "give the speed with exactly one of --speed-rpm RPM, --speed-from VAR or --tacho-channel NAME"
        ),
    };
    // a signal ends an import at once, in whatever phase (reading, checking, writing), with
    // nothing written: the staged file or folder is removed
    let staged = rigsim::bag::staging_path(&a.out);
    let shown = a.out.display().to_string();
    ctrlc::set_handler(move || {
        let _ = std::fs::remove_file(&staged);
        let _ = std::fs::remove_dir_all(&staged);
        eprintln!(
            "rigsim import: interrupted: nothing written to {shown}; run the same command again"
        );
        std::process::exit(1);
    })
    .context("cannot install the Ctrl-C / SIGTERM handler")?;
    let machine = Machine::from_file(&a.machine)?;
    let opts = ImportOptions {
        input: a.input,
        out: a.out,
        force: a.force,
        folder: a.folder.then(rigsim::bag::folder::Split::default),
        channels: a.channels,
        sample_rate_hz: a.sample_rate_hz,
        unit: a.unit,
        speed,
        machine,
        machine_source: a.machine.display().to_string(),
        namespace: a.namespace,
        block_size: a.block_size,
    };
    let done = import(&opts)?;
    let r = &done.record.import;
    let channels: Vec<String> = r
        .channel
        .iter()
        .map(|c| format!("{} -> {} ({})", c.name, c.sensor, c.topic))
        .collect();
    eprintln!(
        "wrote {} ({} messages): {} samples at {} Hz, {} x {} -> m/s^2, speed {}{}, machine `{}`; channels {}",
        opts.out.display(),
        done.messages,
        r.samples,
        r.sample_rate_hz,
        r.unit,
        r.scale_to_m_s2,
        r.speed_from,
        if r.declared_speed_hz > 0.0 {
            format!(" ({:.3} Hz)", r.declared_speed_hz)
        } else {
            format!(" ({} pulses)", done.pulses)
        },
        r.machine,
        channels.join(", ")
    );
    Ok(())
}
