//! rigsim command line: a thin front end over the library.

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rigsim::config::{DEFAULT_TOML, FaultKind, RigConfig};
use rigsim::flags::{self, Rate};
use rigsim::offline::{SimulateOptions, simulate_to_bag};
use rigsim::stop::Stop;
use std::path::PathBuf;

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
    Simulate(SimulateArgs),
    /// The main job on the embedded defaults: simulator and diagnostic node together over
    /// ROS 2, an extended inner-race fault appearing after a healthy third of the run;
    /// prints alarms as they come and records bags/demo.mcap (bags/demo-2.mcap, ... when
    /// that exists: a recording is never overwritten).
    Demo {
        /// simulated seconds
        #[arg(long, default_value_t = 30.0, value_parser = flags::seconds)]
        seconds: f64,
        /// pace: times real time (0.001 to 1000), or `max`
        #[arg(long, default_value = "1")]
        rate: Rate,
    },
    /// Diagnose a bag offline: DRS separation, spectral correlation at alpha = 0 and
    /// alpha = shaft speed, envelope and kurtogram, the gears' synchronous averages, every
    /// sensor compared; writes summary.json (with "verdict" and "findings"), summary.txt
    /// and figures.
    Diagnose {
        /// the bag to diagnose
        bag: PathBuf,
        /// a bag of the good rig at the same operating point, for the dB comparisons
        #[arg(long, value_name = "BAG")]
        baseline: Option<PathBuf>,
        /// output folder
        #[arg(long, value_name = "DIR", default_value = "diagnosis")]
        out: PathBuf,
        /// Analyse only this sensor (its name: `bearing1`, or a `[[sensor]]` name; default:
        /// every sensor of the bag, compared to say which component is failing)
        #[arg(long, value_name = "NAME", value_parser = flags::sensor_name)]
        sensor: Option<String>,
        /// The machine description to read the bag for (default: the one its state
        /// carries), e.g. machines/cwru-drive-end.toml.
        #[arg(long, value_name = "FILE")]
        machine: Option<PathBuf>,
        /// The shaft speed, Hz, instead of the tacho's or the declared one.
        #[arg(long, value_name = "HZ", value_parser = flags::speed_hz)]
        speed_hz: Option<f64>,
    },
    /// The simulator node: publishes accel, tacho and state (real-time paced) and records
    /// them to MCAP.
    Sim(SimArgs),
    /// The diagnostic node: subscribes to accel and tacho, publishes residual, sc_slice,
    /// alarm and /diagnostics; prints alarms (one JSON object per line on stdout).
    Diag(DiagArgs),
    /// Publish a bag's accel (every sensor's topic), tacho and state at their recorded pace.
    Replay {
        bag: PathBuf,
        #[command(flatten)]
        ros: RosArgs,
        /// Times the recorded speed (0.001 to 1000), or `max`.
        #[arg(long, default_value = "1")]
        rate: Rate,
        /// Start again at the end.
        #[arg(long = "loop")]
        looped: bool,
        /// Skip the first S seconds (must be before the end of the bag).
        #[arg(long, default_value_t = 0.0, value_parser = flags::offset_seconds)]
        start: f64,
        #[command(flatten)]
        wait: WaitArgs,
    },
    /// Print or check configuration files.
    Config {
        /// Print the full default configuration, with comments and units.
        #[arg(long)]
        print_default: bool,
        /// Check a configuration file and print it merged with the defaults.
        #[arg(long, value_name = "FILE")]
        check: Option<PathBuf>,
        /// List the keys a running rig can change ([[event]] tables, live parameters).
        #[arg(long)]
        changeable: bool,
    },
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
        command: BagCommand,
    },
}

#[derive(Subcommand)]
enum BagCommand {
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

#[derive(Args, Clone)]
struct RigArgs {
    /// Configuration file (TOML) laid over the embedded defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Fault kind (sets fault.kind).
    #[arg(long)]
    fault: Option<FaultKind>,
    /// Master seed (slip, roughness, noise), 0 to 9223372036854775807.
    #[arg(long, value_parser = flags::seed)]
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
    /// QoS keep-last depth of the streams (1 to 10000).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    qos_depth: u32,
    /// DDS domain, 0 to 232 (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_parser = flags::domain_id)]
    domain_id: Option<u16>,
    /// Start with the node's use_sim_time parameter true: its clock follows /clock
    /// (`sim` at a rate other than 1 sets it itself, as it stamps simulated time).
    #[arg(long)]
    use_sim_time: bool,
    /// Also serve what the node publishes to Foxglove (WebSocket) on ADDR, IP:PORT or a
    /// port (default 127.0.0.1:8765, this machine only).
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = rigsim::ros::foxglove::DEFAULT_ADDR,
          value_parser = rigsim::ros::foxglove::parse_addr)]
    foxglove: Option<std::net::SocketAddr>,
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
            depth: self.qos_depth as usize,
            domain_id: self.domain_id,
            use_sim_time: self.use_sim_time,
            foxglove: self.foxglove,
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
    rate: Rate,
    /// Stop after S simulated seconds, rounded up to whole blocks (default: run until
    /// stopped).
    #[arg(long, value_parser = flags::seconds)]
    seconds: Option<f64>,
    /// Record the published messages to this MCAP file.
    #[arg(long, value_name = "BAG")]
    record: Option<PathBuf>,
    /// Overwrite an existing recording.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    layout: FolderArgs,
    #[command(flatten)]
    wait: WaitArgs,
}

#[derive(Args)]
struct WaitArgs {
    /// Wait up to S seconds (at most 86400) for accel subscribers before starting.
    #[arg(long, value_name = "S", value_parser = flags::wait_seconds)]
    wait_for_subscriber: Option<f64>,
    /// With --wait-for-subscriber: how many accel subscribers to wait for (1 to 64), e.g. a
    /// diag node and a recorder that both want the first block.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = flags::subscriber_count, requires = "wait_for_subscriber")]
    subscribers: usize,
}

impl WaitArgs {
    fn options(&self) -> Option<rigsim::ros::ReaderWait> {
        self.wait_for_subscriber
            .map(|wait_s| rigsim::ros::ReaderWait {
                wait_s,
                readers: self.subscribers,
            })
    }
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
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=1000))]
    hysteresis: u32,
    /// Stop after S seconds of received signal.
    #[arg(long, value_parser = flags::seconds)]
    seconds: Option<f64>,
    /// Stop when no data arrived for S seconds (at most 86400) after the stream started.
    #[arg(long, value_parser = flags::wait_seconds)]
    idle_timeout: Option<f64>,
    /// A recording of the good rig to compare with (dB in /diagnostics and sc_slice).
    #[arg(long, value_name = "BAG")]
    baseline: Option<PathBuf>,
    /// Or: the first S seconds of the stream are healthy and become the baseline.
    #[arg(long, value_name = "S", conflicts_with = "baseline", value_parser = flags::seconds)]
    healthy_seconds: Option<f64>,
    /// Record what the node publishes (residual, sc_slice, alarm, /diagnostics) to this
    /// MCAP file.
    #[arg(long, value_name = "BAG")]
    record: Option<PathBuf>,
    /// Overwrite an existing recording.
    #[arg(long)]
    force: bool,
    /// Analyse only this sensor (its name: `bearing1`, or a `[[sensor]]` name; default:
    /// every sensor the rig's state lists, compared to say which component is failing).
    #[arg(long, value_name = "NAME", value_parser = flags::sensor_name)]
    sensor: Option<String>,
    /// Niceness added to the analysis thread, 0 to 19. Receiving stays at the process's
    /// priority; the analysis gives way to simulators or other real-time work on the same
    /// cores (a node that falls behind analyses the newest window). E.g. 10 for diags that
    /// share two cores with a fleet of simulators.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = clap::value_parser!(u8).range(0..=19))]
    analysis_nice: u8,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    rig: RigArgs,
    /// Simulated seconds, rounded up to whole blocks (0.1 s by default).
    #[arg(long, default_value_t = 10.0, value_parser = flags::seconds)]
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
    #[command(flatten)]
    layout: FolderArgs,
}

/// The layout of a recording.
#[derive(Args, Clone)]
struct FolderArgs {
    /// Write a rosbag2 folder (metadata.yaml and <name>_0.mcap, ...) instead of one file.
    #[arg(long)]
    folder: bool,
    /// Start the next file of the folder after S seconds of messages (implies --folder).
    #[arg(long, value_name = "S", value_parser = flags::seconds)]
    split_seconds: Option<f64>,
    /// Start the next file of the folder once a file holds N MiB (implies --folder).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    split_mib: Option<u64>,
}

impl FolderArgs {
    fn split(&self) -> Option<rigsim::bag::folder::Split> {
        (self.folder || self.split_seconds.is_some() || self.split_mib.is_some()).then_some(
            rigsim::bag::folder::Split {
                max_duration_ns: self.split_seconds.map(|s| (s * 1e9).round() as u64),
                max_bytes: self.split_mib.map(|m| m << 20),
            },
        )
    }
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

fn install_stop() -> Result<Stop> {
    let stop = Stop::process();
    let s = stop.clone();
    ctrlc::set_handler(move || {
        if s.request() {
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
                    folder: a.layout.split(),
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
            let diag_stop = Stop::new();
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
                    } = &e.event
                    {
                        println!("ALARM level {level} {verdict} at t = {t_s:.1} s: {reason}");
                    }
                })
            });
            // a new recording every run: an earlier one is never overwritten
            std::fs::create_dir_all("bags").context("cannot create the folder bags/")?;
            let record = (1..)
                .map(|k| match k {
                    1 => PathBuf::from("bags/demo.mcap"),
                    k => PathBuf::from(format!("bags/demo-{k}.mcap")),
                })
                .find(|p| !p.exists())
                .unwrap_or_else(|| PathBuf::from("bags/demo.mcap"));
            let opts = rigsim::ros::sim::SimOptions {
                rate,
                seconds: Some(seconds),
                record: Some(record.clone()),
                record_folder: None,
                force: false,
                ros: rigsim::ros::RosOptions::new("rigsim_sim"),
                wait_for_subscriber: Some(rigsim::ros::ReaderWait {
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
        Command::Sim(a) => {
            if a.record.is_none() && a.layout.split().is_some() {
                bail!(
                    "--folder, --split-seconds and --split-mib shape a recording: add --record BAG"
                );
            }
            let cfg = load_config(&a.rig)?;
            let stop = install_stop()?;
            let opts = rigsim::ros::sim::SimOptions {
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
            wait,
        } => {
            let stop = install_stop()?;
            let opts = rigsim::ros::replay::ReplayOptions {
                rate,
                looped,
                start_s: start,
                ros: ros.options("rigsim_replay")?,
                wait_for_subscriber: wait.options(),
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
                record: a.record.clone(),
                force: a.force,
                sensor: a.sensor.clone(),
                analysis_nice: a.analysis_nice,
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
                } = &e.event
                {
                    eprintln!("rigsim diag: ALARM {verdict} at t = {t_s:.1} s: {reason}");
                }
                if let rigsim::ros::diag::DiagEvent::SensorsIgnored { reason, .. } = &e.event {
                    eprintln!("rigsim diag: not analysed: {reason}");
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
        Command::Diagnose {
            bag,
            baseline,
            out,
            sensor,
            machine,
            speed_hz,
        } => {
            let machine = match machine {
                Some(p) => Some(rigsim::machine::Machine::from_file(&p)?),
                None => None,
            };
            let bar = ProgressBar::new_spinner();
            bar.enable_steady_tick(std::time::Duration::from_millis(120));
            let opts = rigsim::diag::pipeline::DiagnoseOptions {
                sensor,
                machine,
                speed_hz,
            };
            let s = rigsim::diag::pipeline::diagnose_with(
                &bag,
                baseline.as_deref(),
                &out,
                &opts,
                |stage| bar.set_message(stage.to_string()),
            );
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
        Command::Dataset(a) => cli::dataset::run_dataset(a, install_stop),
        Command::Import(a) => cli::import::run_import(a),
        Command::Config {
            print_default,
            check,
            changeable,
        } => {
            if print_default {
                print!("{DEFAULT_TOML}");
                return Ok(());
            }
            if changeable {
                for k in rigsim::config::CHANGEABLE_KEYS {
                    println!("{k}");
                }
                return Ok(());
            }
            match check {
                Some(p) => {
                    let cfg = RigConfig::from_file(&p, &[])?;
                    // every check a run makes: the model is built, split into modes and
                    // warmed up, exactly as `simulate` does before its first sample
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
                None => bail!("nothing to do: pass --print-default, --changeable or --check FILE"),
            }
        }
        Command::Bag {
            command:
                BagCommand::Recover {
                    input,
                    output,
                    force,
                },
        } => {
            // a folder (split files; its metadata.yaml lost with a killed writer) is
            // recovered file by file, and its metadata rebuilt
            let r = if input.is_dir() {
                rigsim::bag::recover::recover_folder(&input, &output, force)?
            } else {
                rigsim::bag::recover::recover(&input, &output, force)?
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
