//! rigsim command line: a thin front end over the library.

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rigsim::config::{DEFAULT_TOML, FaultKind, RigConfig};
use rigsim::offline::{SimulateOptions, simulate_to_bag};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
    Simulate(SimulateArgs),
    /// The main job on the embedded defaults: simulator and diagnostic node together over
    /// ROS 2, an extended inner-race fault appearing after a healthy third of the run;
    /// prints alarms as they come and records bags/demo.mcap.
    Demo {
        /// simulated seconds
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
        /// pace: times real time, or `max`
        #[arg(long, default_value = "1")]
        rate: rigsim::ros::sim::Rate,
    },
    /// Diagnose a bag offline: DRS separation, spectral correlation at alpha = 0 and
    /// alpha = shaft speed, envelope and kurtogram; writes summary.json (with "verdict"),
    /// summary.txt and figures.
    Diagnose {
        /// the bag to diagnose
        bag: PathBuf,
        /// a bag of the good rig at the same operating point, for the dB comparisons
        #[arg(long, value_name = "BAG")]
        baseline: Option<PathBuf>,
        /// output folder
        #[arg(long, value_name = "DIR", default_value = "diagnosis")]
        out: PathBuf,
    },
    /// The simulator node: publishes accel, tacho and state (real-time paced) and records
    /// them to MCAP.
    Sim(SimArgs),
    /// The diagnostic node: subscribes to accel and tacho, publishes residual, sc_slice,
    /// alarm and /diagnostics; prints alarms (one JSON object per line on stdout).
    Diag(DiagArgs),
    /// Publish a bag's accel, tacho and state at their recorded pace.
    Replay {
        bag: PathBuf,
        #[command(flatten)]
        ros: RosArgs,
        /// Times the recorded speed.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Start again at the end.
        #[arg(long = "loop")]
        looped: bool,
        /// Skip the first S seconds.
        #[arg(long, default_value_t = 0.0)]
        start: f64,
    },
    /// Print or check configuration files.
    Config {
        /// Print the full default configuration, with comments and units.
        #[arg(long)]
        print_default: bool,
        /// Check a configuration file and print it merged with the defaults.
        #[arg(long, value_name = "FILE")]
        check: Option<PathBuf>,
    },
    /// Inspect bags.
    Bag {
        #[command(subcommand)]
        command: BagCommand,
    },
}

#[derive(Subcommand)]
enum BagCommand {
    /// Topics, types, message counts and the recorded rig state of a bag.
    Info { bag: PathBuf },
}

#[derive(Args, Clone)]
struct RigArgs {
    /// Configuration file (TOML) laid over the embedded defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Fault kind (sets fault.kind).
    #[arg(long)]
    fault: Option<FaultKind>,
    /// Master seed (slip, roughness, noise).
    #[arg(long)]
    seed: Option<u64>,
    /// Override any configuration field, e.g. --set fault.onset_s=2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Args, Clone)]
struct RosArgs {
    /// Namespace of the topics (accel, tacho, state, ...).
    #[arg(long, default_value = "/rig")]
    namespace: String,
    /// Node name.
    #[arg(long)]
    node_name: Option<String>,
    /// QoS reliability of the streams: reliable or best_effort.
    #[arg(long, default_value = "reliable")]
    qos_reliability: String,
    /// QoS keep-last depth of the streams.
    #[arg(long, default_value_t = 10)]
    qos_depth: usize,
    /// DDS domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    domain_id: Option<u16>,
}

impl RosArgs {
    fn options(&self, default_name: &str) -> Result<rigsim::ros::RosOptions> {
        let reliable = match self.qos_reliability.as_str() {
            "reliable" => true,
            "best_effort" => false,
            other => bail!("--qos-reliability `{other}`: reliable or best_effort"),
        };
        rigsim::stream::check_namespace(&self.namespace)?;
        Ok(rigsim::ros::RosOptions {
            namespace: self.namespace.clone(),
            node_name: self
                .node_name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            reliable,
            depth: self.qos_depth,
            domain_id: self.domain_id,
        })
    }
}

#[derive(Args)]
struct SimArgs {
    #[command(flatten)]
    rig: RigArgs,
    #[command(flatten)]
    ros: RosArgs,
    /// Pace: R times real time, or `max` (as fast as subscribers take it; publishes /clock).
    #[arg(long, default_value = "1")]
    rate: rigsim::ros::sim::Rate,
    /// Stop after S simulated seconds (default: run until stopped).
    #[arg(long)]
    seconds: Option<f64>,
    /// Record the published messages to this MCAP file.
    #[arg(long, value_name = "BAG")]
    record: Option<PathBuf>,
    /// Overwrite an existing recording.
    #[arg(long)]
    force: bool,
    /// Wait up to S seconds for a first accel subscriber before starting.
    #[arg(long, value_name = "S")]
    wait_for_subscriber: Option<f64>,
}

#[derive(Args)]
struct DiagArgs {
    #[command(flatten)]
    ros: RosArgs,
    /// Analysis window (s, rounded to whole revolutions).
    #[arg(long, default_value_t = 5.0)]
    window: f64,
    /// New signal between analyses (s).
    #[arg(long, default_value_t = 1.0)]
    hop: f64,
    /// Windows a new verdict must persist before the alarm changes.
    #[arg(long, default_value_t = 2)]
    hysteresis: u32,
    /// Stop after S seconds of received signal.
    #[arg(long)]
    seconds: Option<f64>,
    /// Stop when no data arrived for S seconds after the stream started.
    #[arg(long)]
    idle_timeout: Option<f64>,
    /// A recording of the good rig to compare with (dB in /diagnostics and sc_slice).
    #[arg(long, value_name = "BAG")]
    baseline: Option<PathBuf>,
    /// Or: the first S seconds of the stream are healthy and become the baseline.
    #[arg(long, value_name = "S", conflicts_with = "baseline")]
    healthy_seconds: Option<f64>,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    rig: RigArgs,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Output MCAP file.
    #[arg(long, value_name = "BAG")]
    out: PathBuf,
    /// Overwrite an existing output.
    #[arg(long)]
    force: bool,
    /// Topic namespace.
    #[arg(long, default_value = "/rig")]
    namespace: String,
    /// Stamp of the first sample, ns since the Unix epoch (default: now).
    #[arg(long, value_name = "NS")]
    start_time_ns: Option<u64>,
}

fn load_config(a: &RigArgs) -> Result<RigConfig> {
    let mut overrides = a.set.clone();
    if let Some(f) = a.fault {
        overrides.push(format!("fault.kind=\"{}\"", f.as_str()));
    }
    if let Some(s) = a.seed {
        overrides.push(format!("seed={s}"));
    }
    let cfg = match &a.config {
        Some(p) => RigConfig::from_file(p, &overrides)?,
        None => RigConfig::from_layers(None, &overrides)?,
    };
    Ok(cfg)
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn install_stop() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            // second signal: the user insists
            std::process::exit(130);
        }
    })
    .context("cannot install the Ctrl-C / SIGTERM handler")?;
    Ok(stop)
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

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("rigsim: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => {
            let cfg = load_config(&a.rig)?;
            run_simulation(
                &cfg,
                SimulateOptions {
                    out: a.out,
                    seconds: a.seconds,
                    force: a.force,
                    namespace: a.namespace,
                    anchor_ns: a.start_time_ns.unwrap_or_else(now_ns),
                },
            )
        }
        Command::Demo { seconds, rate } => {
            // the simulator and the diagnostic node on the embedded defaults, an extended
            // inner-race fault appearing after a healthy start
            let onset = (seconds / 3.0).max(1.0);
            let cfg = RigConfig::from_layers(
                None,
                &[
                    "fault.kind=\"inner-extended\"".into(),
                    format!("fault.onset_s={onset}"),
                ],
            )?;
            let stop = install_stop()?;
            let diag_stop = Arc::new(AtomicBool::new(false));
            let ds = diag_stop.clone();
            let diag = std::thread::spawn(move || {
                let opts = rigsim::ros::diag::DiagOptions {
                    idle_timeout_s: 5.0,
                    ..Default::default()
                };
                rigsim::ros::diag::run(&opts, &ds, |e| {
                    if let rigsim::ros::diag::DiagEvent::Alarm {
                        verdict,
                        t_s,
                        reason,
                        level,
                    } = e
                    {
                        println!("ALARM level {level} {verdict} at t = {t_s:.1} s: {reason}");
                    }
                })
            });
            let opts = rigsim::ros::sim::SimOptions {
                rate,
                seconds: Some(seconds),
                record: Some(PathBuf::from("bags/demo.mcap")),
                force: true,
                ros: rigsim::ros::RosOptions::new("rigsim_sim"),
                wait_for_subscriber_s: Some(5.0),
            };
            eprintln!(
                "rigsim demo: {seconds} s of the UNSW rig, extended inner-race fault from t = {onset:.1} s; publishing on /rig/*, recording bags/demo.mcap"
            );
            let s = rigsim::ros::sim::run(&cfg, &opts, &stop);
            std::thread::sleep(std::time::Duration::from_secs(2));
            diag_stop.store(true, Ordering::SeqCst);
            let d = diag
                .join()
                .map_err(|_| anyhow::anyhow!("the diagnostic node panicked"))?;
            let s = s?;
            d?;
            eprintln!(
                "rigsim demo: {} blocks published, lateness p99 {:.3} ms, {} late; bag bags/demo.mcap ({} messages)",
                s.blocks, s.lateness_p99_ms, s.late_blocks, s.recorded_messages
            );
            Ok(())
        }
        Command::Sim(a) => {
            let cfg = load_config(&a.rig)?;
            let stop = install_stop()?;
            let opts = rigsim::ros::sim::SimOptions {
                rate: a.rate,
                seconds: a.seconds,
                record: a.record.clone(),
                force: a.force,
                ros: a.ros.options("rigsim_sim")?,
                wait_for_subscriber_s: a.wait_for_subscriber,
            };
            let wall = std::time::Instant::now();
            let s = rigsim::ros::sim::run(&cfg, &opts, &stop)?;
            if let Some(cpu) = rigsim::ros::process_cpu_s() {
                eprintln!(
                    "rigsim sim: cpu {cpu:.2} s over {:.2} s wall ({:.0} % of one core)",
                    wall.elapsed().as_secs_f64(),
                    100.0 * cpu / wall.elapsed().as_secs_f64()
                );
            }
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
        Command::Replay {
            bag,
            ros,
            rate,
            looped,
            start,
        } => {
            let stop = install_stop()?;
            let opts = rigsim::ros::replay::ReplayOptions {
                rate,
                looped,
                start_s: start,
                ros: ros.options("rigsim_replay")?,
            };
            let n = rigsim::ros::replay::run(&bag, &opts, &stop)?;
            eprintln!("rigsim replay: published {n} blocks from {}", bag.display());
            Ok(())
        }
        Command::Diag(a) => {
            let wall = std::time::Instant::now();
            let stop = install_stop()?;
            let opts = rigsim::ros::diag::DiagOptions {
                window_s: a.window,
                hop_s: a.hop,
                hysteresis: a.hysteresis,
                seconds: a.seconds,
                idle_timeout_s: a.idle_timeout.unwrap_or(f64::INFINITY),
                baseline_bag: a.baseline.clone(),
                healthy_s: a.healthy_seconds,
                ros: a.ros.options("rigsim_diag")?,
            };
            let received = rigsim::ros::diag::run(&opts, &stop, |e| {
                if let Ok(line) = serde_json::to_string(e) {
                    println!("{line}");
                }
                if let rigsim::ros::diag::DiagEvent::Alarm {
                    verdict,
                    t_s,
                    reason,
                    ..
                } = e
                {
                    eprintln!("rigsim diag: ALARM {verdict} at t = {t_s:.1} s: {reason}");
                }
            })?;
            eprintln!("rigsim diag: received {received} samples");
            if let Some(cpu) = rigsim::ros::process_cpu_s() {
                eprintln!(
                    "rigsim diag: cpu {cpu:.2} s over {:.2} s wall ({:.0} % of one core)",
                    wall.elapsed().as_secs_f64(),
                    100.0 * cpu / wall.elapsed().as_secs_f64()
                );
            }
            Ok(())
        }
        Command::Diagnose { bag, baseline, out } => {
            let bar = ProgressBar::new_spinner();
            bar.enable_steady_tick(std::time::Duration::from_millis(120));
            let s = rigsim::diag::pipeline::diagnose(&bag, baseline.as_deref(), &out, |stage| {
                bar.set_message(stage.to_string());
            });
            bar.finish_and_clear();
            let s = s?;
            print!("{}", s.text());
            eprintln!(
                "wrote {}/summary.json, summary.txt and {} figures",
                out.display(),
                s.figures.len()
            );
            Ok(())
        }
        Command::Config {
            print_default,
            check,
        } => {
            if print_default {
                print!("{DEFAULT_TOML}");
                return Ok(());
            }
            match check {
                Some(p) => {
                    let cfg = RigConfig::from_file(&p, &[])?;
                    print!("{}", cfg.to_toml());
                    eprintln!("{}: valid", p.display());
                    Ok(())
                }
                None => bail!("nothing to do: pass --print-default or --check FILE"),
            }
        }
        Command::Bag {
            command: BagCommand::Info { bag },
        } => {
            let rec = rigsim::bag::read_recording(&bag)?;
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
                println!(
                    "  rig: shaft {} Hz, load {} N m, fault {} on bearing {} (onset {} s), seed {}",
                    s.shaft_speed_hz,
                    s.load_torque_nm,
                    s.fault_kind,
                    s.fault_bearing,
                    s.fault_onset_s,
                    s.seed
                );
            }
            if let Some(t) = &rec.truncated {
                println!(
                    "  warning: the file ends early or is damaged ({t}); the messages above are what could be read"
                );
            }
            Ok(())
        }
    }
}
