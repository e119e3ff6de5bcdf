//! rigsim command line: a thin front end over the library. This file parses and
//! dispatches; each verb's flags and wiring live in `src/cli/<verb>.rs`.

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser)]
#[command(
    name = "rigsim",
    version,
    about = "A virtual accelerometer for a gearbox test rig"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate offline, as fast as possible, into an MCAP bag (rosbag2 layout).
    Simulate(cli::simulate::SimulateArgs),
    /// The main job on the embedded defaults: simulator and diagnostic node together over
    /// ROS 2, an extended inner-race fault appearing after a healthy third of the run;
    /// prints alarms as they come and records bags/demo.mcap (bags/demo-2.mcap, ... when
    /// that exists: a recording is never overwritten).
    Demo(cli::demo::DemoArgs),
    /// Diagnose a bag offline: DRS separation, spectral correlation at alpha = 0 and
    /// alpha = shaft speed, envelope and kurtogram, the gears' synchronous averages, every
    /// sensor compared; writes summary.json (with "verdict" and "findings"), summary.txt
    /// and figures.
    Diagnose(cli::diagnose::DiagnoseArgs),
    /// The simulator node: publishes accel, tacho and state (real-time paced) and records
    /// them to MCAP.
    Sim(cli::sim::SimArgs),
    /// The diagnostic node: subscribes to accel and tacho, publishes residual, sc_slice,
    /// alarm and /diagnostics; prints alarms (one JSON object per line on stdout).
    Diag(cli::diag::DiagArgs),
    /// Publish a bag's accel (every sensor's topic), tacho and state at their recorded pace.
    Replay(cli::replay::ReplayArgs),
    /// Print or check configuration files.
    Config(cli::config::ConfigArgs),
    /// Make a labelled dataset: the items of a spec (a grid and/or a random design over
    /// any config keys), one recording each, and manifest.csv; on every core, resumable,
    /// shardable over a cluster scheduler.
    Dataset(cli::dataset::DatasetArgs),
    /// Import a measured recording (WAV, CSV, NumPy, MATLAB v5) into a bag that
    /// `diagnose`, `replay` and `diag` take as they take a simulated one.
    Import(cli::import::ImportArgs),
    /// Inspect bags.
    Bag {
        #[command(subcommand)]
        command: cli::bag::BagCommand,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        // the chain of causes, each once (most messages already quote their cause)
        let mut msg = e.to_string();
        for cause in e.chain().skip(1) {
            let c = cause.to_string();
            if !msg.contains(&c) {
                msg = format!("{msg}: {c}");
            }
        }
        eprintln!("rigsim: error: {msg}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Demo(a) => cli::demo::run(a),
        Command::Diagnose(a) => cli::diagnose::run(a),
        Command::Sim(a) => cli::sim::run(a),
        Command::Diag(a) => cli::diag::run(a),
        Command::Replay(a) => cli::replay::run(a),
        Command::Config(a) => cli::config::run(a),
        Command::Dataset(a) => cli::dataset::run_dataset(a, cli::common::install_stop),
        Command::Import(a) => cli::import::run_import(a),
        Command::Bag { command } => cli::bag::run(command),
    }
}
