//! What several verbs share: the rig's flags, the ROS flags, the wait for subscribers, a
//! recording's layout, and the Ctrl-C handler.

use anyhow::{Context, Result, bail};
use clap::Args;
use rigsim::config::{FaultKind, RigConfig};
use rigsim::flags;
use rigsim::stop::Stop;
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct RigArgs {
    /// Configuration file (TOML) laid over the embedded defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Fault kind (sets fault.kind).
    #[arg(long)]
    pub fault: Option<FaultKind>,
    /// Master seed (slip, roughness, noise), 0 to 9223372036854775807.
    #[arg(long, value_parser = flags::seed)]
    pub seed: Option<u64>,
    /// Override any configuration field, e.g. --set fault.onset_s=2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Args, Clone)]
pub struct RosArgs {
    /// Namespace of the topics (accel, tacho, state, ...).
    #[arg(long, default_value = "/rig")]
    pub namespace: String,
    /// Node name.
    #[arg(long)]
    pub node_name: Option<String>,
    /// QoS reliability of the streams: reliable or best_effort.
    #[arg(long, default_value = "reliable")]
    pub qos_reliability: String,
    /// QoS keep-last depth of the streams (1 to 10000).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub qos_depth: u32,
    /// DDS domain, 0 to 232 (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_parser = flags::domain_id)]
    pub domain_id: Option<u16>,
    /// Start with the node's use_sim_time parameter true: its clock follows /clock
    /// (`sim` at a rate other than 1 sets it itself, as it stamps simulated time).
    #[arg(long)]
    pub use_sim_time: bool,
    /// Also serve what the node publishes to Foxglove (WebSocket) on ADDR, IP:PORT or a
    /// port (default 127.0.0.1:8765, this machine only).
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = rigsim::ros::foxglove::DEFAULT_ADDR,
          value_parser = rigsim::ros::foxglove::parse_addr)]
    pub foxglove: Option<std::net::SocketAddr>,
}

impl RosArgs {
    pub fn options(&self, default_name: &str) -> Result<rigsim::ros::RosOptions> {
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
pub struct WaitArgs {
    /// Wait up to S seconds (at most 86400) for accel subscribers before starting.
    #[arg(long, value_name = "S", value_parser = flags::wait_seconds)]
    pub wait_for_subscriber: Option<f64>,
    /// With --wait-for-subscriber: how many accel subscribers to wait for (1 to 64), e.g. a
    /// diag node and a recorder that both want the first block.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = flags::subscriber_count, requires = "wait_for_subscriber")]
    pub subscribers: usize,
}

impl WaitArgs {
    pub fn options(&self) -> Option<rigsim::ros::ReaderWait> {
        self.wait_for_subscriber
            .map(|wait_s| rigsim::ros::ReaderWait {
                wait_s,
                readers: self.subscribers,
            })
    }
}

/// The layout of a recording.
#[derive(Args, Clone)]
pub struct FolderArgs {
    /// Write a rosbag2 folder (metadata.yaml and <name>_0.mcap, ...) instead of one file.
    #[arg(long)]
    pub folder: bool,
    /// Start the next file of the folder after S seconds of messages (implies --folder).
    #[arg(long, value_name = "S", value_parser = flags::seconds)]
    pub split_seconds: Option<f64>,
    /// Start the next file of the folder once a file holds N MiB (implies --folder).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub split_mib: Option<u64>,
}

impl FolderArgs {
    pub fn split(&self) -> Option<rigsim::bag::folder::Split> {
        (self.folder || self.split_seconds.is_some() || self.split_mib.is_some()).then_some(
            rigsim::bag::folder::Split {
                max_duration_ns: self.split_seconds.map(|s| (s * 1e9).round() as u64),
                max_bytes: self.split_mib.map(|m| m << 20),
            },
        )
    }
}

pub fn load_config(a: &RigArgs) -> Result<RigConfig> {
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

pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

pub fn install_stop() -> Result<Stop> {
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

/// The process's CPU time over its wall time, when the system tells it.
pub fn report_cpu(verb: &str, wall: std::time::Instant) {
    if let Some(cpu) = rigsim::ros::process_cpu_s() {
        eprintln!(
            "rigsim {verb}: cpu {cpu:.2} s over {:.2} s wall ({:.0} % of one core)",
            wall.elapsed().as_secs_f64(),
            100.0 * cpu / wall.elapsed().as_secs_f64()
        );
    }
}
