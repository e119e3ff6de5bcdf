//! `rigsim config`: print the defaults, list the changeable keys, check a file.

use anyhow::{Context, Result, bail};
use clap::Args;
use rigsim::config::{DEFAULT_TOML, RigConfig};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ConfigArgs {
    /// Print the full default configuration, with comments and units.
    #[arg(long)]
    pub print_default: bool,
    /// Check a configuration file and print it merged with the defaults.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
    /// List the keys a running rig can change ([[event]] tables, live parameters).
    #[arg(long)]
    pub changeable: bool,
}

pub fn run(a: ConfigArgs) -> Result<()> {
    if a.print_default {
        print!("{DEFAULT_TOML}");
        return Ok(());
    }
    if a.changeable {
        for k in rigsim::config::CHANGEABLE_KEYS {
            println!("{k}");
        }
        return Ok(());
    }
    match &a.check {
        Some(p) => check(p),
        None => bail!("nothing to do: pass --print-default, --changeable or --check FILE"),
    }
}

fn check(p: &Path) -> Result<()> {
    let cfg = RigConfig::from_file(p, &[])?;
    // every check a run makes: the model is built, split into modes and warmed up, exactly
    // as `simulate` does before its first sample
    rigsim::daq::Daq::new(&cfg)
        .with_context(|| format!("{}: the model cannot run", p.display()))?;
    print!("{}", cfg.to_toml());
    for c in rigsim::timeline::events(&cfg)? {
        let keys: Vec<&str> = c.set.iter().map(|(k, _)| k.as_str()).collect();
        eprintln!(
            "{}: at sample {} ({} s): {}",
            c.cause,
            c.sample_index,
            c.sample_index as f64 / cfg.daq.sample_rate_hz,
            keys.join(", ")
        );
    }
    eprintln!("{}: valid (the model was built and warmed up)", p.display());
    Ok(())
}
