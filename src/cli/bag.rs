//! `rigsim bag info` and `rigsim bag recover`.

use anyhow::Result;
use clap::Subcommand;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum BagCommand {
    /// Topics, types, message counts and the recorded rig state of a bag.
    Info { bag: PathBuf },
    /// Rebuild a finished, indexed bag from one whose writer died (every complete chunk); of
    /// a folder, every split file and the folder's metadata.yaml.
    Recover {
        /// the damaged bag, or a bag folder (its split files NAME_K.mcap)
        input: PathBuf,
        /// the new bag (a new folder for a folder)
        output: PathBuf,
        /// overwrite OUTPUT if it exists
        #[arg(long)]
        force: bool,
    },
}

pub fn run(command: BagCommand) -> Result<()> {
    match command {
        BagCommand::Info { bag } => info(&bag),
        BagCommand::Recover {
            input,
            output,
            force,
        } => recover(&input, &output, force),
    }
}

fn recover(input: &Path, output: &Path, force: bool) -> Result<()> {
    // a folder (split files; its metadata.yaml lost with a killed writer) is recovered file
    // by file, and its metadata rebuilt
    // a batch job: a signal ends it with nothing written (and exit code 1)
    let stop = super::common::install_stop()?;
    let r = if input.is_dir() {
        rigsim::bag::recover::recover_folder(input, output, force, &stop)?
    } else {
        rigsim::bag::recover::recover(input, output, force, &stop)?
    };
    for (at, why) in &r.skipped_chunks {
        eprintln!("skipped the damaged chunk near byte {at}: {why}");
    }
    if r.orphaned_messages > 0 {
        eprintln!(
            "dropped {} messages whose channel was defined in a damaged chunk",
            r.orphaned_messages
        );
    }
    eprintln!(
        "recovered {} messages on {} topics into {}{}",
        r.messages,
        r.topics,
        output.display(),
        match (&r.damage, r.first_log_time_ns.zip(r.last_log_time_ns)) {
            (Some(d), Some((a, b))) => format!(
                "; the input stops {:.3} s after its first message: {d}",
                b.saturating_sub(a) as f64 * 1e-9
            ),
            (Some(d), None) => format!("; nothing before the damage: {d}"),
            (None, _) => r.ending(),
        }
    );
    Ok(())
}

fn info(bag: &Path) -> Result<()> {
    let rec = rigsim::bag::read_recording(bag)?;
    println!("bag: {}", bag.display());
    for (t, ty, n) in &rec.topics {
        println!("  {t:<24} {ty:<32} {n} messages");
    }
    if let (Some(a), Some(b)) = (rec.accel.first(), rec.accel.last()) {
        let n: usize = rec.accel.iter().map(|m| m.samples.len()).sum();
        let dur = (b.header.stamp.to_nanos() - a.header.stamp.to_nanos()) as f64 * 1e-9
            + b.samples.len() as f64 / b.sample_rate_hz;
        println!(
            "  accel: {n} samples at {} Hz, {dur:.3} s",
            a.sample_rate_hz
        );
    }
    if let Some(s) = &rec.state {
        // the bench carries a radial load, the gearbox a torque
        let bench = toml::from_str::<rigsim::config::RigConfig>(&s.config_toml)
            .ok()
            .filter(|c| c.rig.preset == rigsim::config::Preset::BearingBench);
        let load = match bench {
            Some(c) => format!(
                "radial load {} N ({:.1} N with the shaft's weight)",
                c.rig.bench_radial_load_n,
                c.rig.bench_radial_load_n + c.bearing.shaft_mass_kg * c.rig.gravity_m_s2
            ),
            None => format!("load {} N m", s.load_torque_nm),
        };
        println!(
            "  rig: shaft {} Hz, {load}, fault {} on bearing {} (onset {} s), seed {}",
            s.shaft_speed_hz, s.fault_kind, s.fault_bearing, s.fault_onset_s, s.seed
        );
    }
    if let Some(t) = &rec.truncated {
        println!(
            "  warning: the file ends early or is damaged ({t}); the messages above are what could be read"
        );
    }
    Ok(())
}
