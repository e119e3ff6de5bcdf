//! `rigsim diagnose`: a bag's offline diagnosis, with a spinner over its stages.

use anyhow::Result;
use clap::Args;
use indicatif::ProgressBar;
use rigsim::diag::pipeline::{DiagnoseOptions, diagnose_with};
use rigsim::flags;
use rigsim::machine::Machine;
use std::path::PathBuf;

#[derive(Args)]
pub struct DiagnoseArgs {
    /// the bag to diagnose
    pub bag: PathBuf,
    /// a bag of the good rig at the same operating point, for the dB comparisons
    #[arg(long, value_name = "BAG")]
    pub baseline: Option<PathBuf>,
    /// output folder
    #[arg(long, value_name = "DIR", default_value = "diagnosis")]
    pub out: PathBuf,
    /// Analyse only this sensor (its name: `bearing1`, or a `[[sensor]]` name; default:
    /// every sensor of the bag, compared to say which component is failing)
    #[arg(long, value_name = "NAME", value_parser = flags::sensor_name)]
    pub sensor: Option<String>,
    /// The machine description to read the bag for (default: the one its state
    /// carries), e.g. machines/cwru-drive-end.toml.
    #[arg(long, value_name = "FILE")]
    pub machine: Option<PathBuf>,
    /// The shaft speed, Hz, instead of the tacho's or the declared one.
    #[arg(long, value_name = "HZ", value_parser = flags::speed_hz)]
    pub speed_hz: Option<f64>,
}

pub fn run(a: DiagnoseArgs) -> Result<()> {
    let machine = match &a.machine {
        Some(p) => Some(Machine::from_file(p)?),
        None => None,
    };
    let bar = ProgressBar::new_spinner();
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let opts = DiagnoseOptions {
        sensor: a.sensor,
        machine,
        speed_hz: a.speed_hz,
    };
    let s = diagnose_with(&a.bag, a.baseline.as_deref(), &a.out, &opts, |stage| {
        bar.set_message(stage.to_string())
    });
    bar.finish_and_clear();
    let s = s?;
    print!("{}", s.text());
    eprintln!(
        "wrote {}/summary.json, summary.txt and {} figures",
        a.out.display(),
        s.figures.len()
    );
    Ok(())
}
