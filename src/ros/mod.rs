//! The ROS 2 edge (ros2-client, pure Rust DDS): context and discovery range, QoS, and the
//! simulator and diagnostic nodes. A thin layer: the work is done by `daq`, `diag` and `bag`.

pub mod diag;
pub mod foxglove;
pub mod params;
pub mod replay;
pub mod sim;

use crate::msgs::{RosMessage, package_and_name};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use std::net::Ipv4Addr;
use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum RosError {
    #[error("ROS_DOMAIN_ID `{0}`: must be an integer 0..=232")]
    Domain(String),
    #[error("cannot start DDS: {0}")]
    Dds(String),
    #[error("node or topic name: {0}")]
    Name(String),
}

/// How the nodes appear on the ROS graph.
#[derive(Debug, Clone)]
pub struct RosOptions {
    pub namespace: String,
    pub node_name: String,
    pub reliable: bool,
    pub depth: usize,
    /// None: from ROS_DOMAIN_ID (default 0)
    pub domain_id: Option<u16>,
    /// the node's `use_sim_time` parameter at start: its clock (the /rosout stamps) follows
    /// `/clock` (`rosgraph_msgs/Clock`) instead of the system clock
    pub use_sim_time: bool,
    /// serve a Foxglove WebSocket view of what the node publishes here (`--foxglove`)
    pub foxglove: Option<std::net::SocketAddr>,
}

impl RosOptions {
    pub fn new(node_name: &str) -> Self {
        RosOptions {
            namespace: "/rig".into(),
            node_name: node_name.into(),
            reliable: true,
            depth: 10,
            domain_id: None,
            use_sim_time: false,
            foxglove: None,
        }
    }
}

/// The domain id: the option, else ROS_DOMAIN_ID, else 0.
pub fn domain_id(opt: Option<u16>) -> Result<u16, RosError> {
    if let Some(d) = opt {
        return crate::flags::domain_id(&d.to_string())
            .map_err(|_| RosError::Domain(d.to_string()));
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => {
            crate::flags::domain_id(&s).map_err(|_| RosError::Domain(s))
        }
        _ => Ok(0),
    }
}

/// True when ROS_LOCALHOST_ONLY=1 or ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or OFF).
pub fn localhost_only() -> bool {
    let only = std::env::var("ROS_LOCALHOST_ONLY")
        .map(|v| v.trim() == "1")
        .unwrap_or(false);
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .map(|v| matches!(v.trim().to_ascii_uppercase().as_str(), "LOCALHOST" | "OFF"))
        .unwrap_or(false);
    only || range
}

/// A DDS context honouring ROS_DOMAIN_ID and the localhost-only settings (which
/// ros2-client does not read itself), whose own endpoints (rosout, parameter events and
/// services, the clock subscription) announce their type hashes.
pub fn context(opts: &RosOptions) -> Result<Context, RosError> {
    let domain = domain_id(opts.domain_id)?;
    let mut b = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain);
    if localhost_only() {
        b = b.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let dp = b.build().map_err(|e| RosError::Dds(format!("{e:?}")))?;
    let hashes = crate::msgs::stock::endpoint_type_hashes()
        .map_err(|e| RosError::Dds(format!("the stock types' hashes: {e}")))?;
    Context::from_domain_participant_with_type_hashes(dp, hashes)
        .map_err(|e| RosError::Dds(format!("{e:?}")))
}

pub fn node(ctx: &Context, opts: &RosOptions) -> Result<Node, RosError> {
    node_with(ctx, opts, |o| o)
}

/// A node whose options `extra` extends (the simulator declares the rig's parameters).
pub fn node_with(
    ctx: &Context,
    opts: &RosOptions,
    extra: impl FnOnce(NodeOptions) -> NodeOptions,
) -> Result<Node, RosError> {
    let name = NodeName::new(&opts.namespace, &opts.node_name)
        .map_err(|e| RosError::Name(format!("{e:?}")))?;
    let n = ctx
        .new_node(name, extra(NodeOptions::new().enable_rosout(true)))
        .map_err(|e| RosError::Dds(format!("{e:?}")))?;
    if opts.use_sim_time {
        n.set_parameter("use_sim_time", ros2_client::ParameterValue::Boolean(true))
            .map_err(|e| RosError::Dds(format!("use_sim_time: {e}")))?;
    }
    Ok(n)
}

/// A line to /rosout, stamped by the node's clock: simulated time (the last `/clock`) when
/// its `use_sim_time` parameter is true, set at start or later with `ros2 param set`.
pub fn log(node: &Node, level: ros2_client::ros2::LogLevel, line: &str) {
    use ros2_client::RosoutRaw;
    let stamp = node.time_now().into();
    node.rosout_raw(stamp, level, node.base_name(), line, file!(), "", line!());
}

/// The sample streams: reliable (never blocking the pacing loop for long) or best effort,
/// keep-last depth, volatile.
pub fn stream_qos(opts: &RosOptions) -> QosProfile {
    let q = QosProfile::default()
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: opts.depth.max(1),
        });
    if opts.reliable {
        q.reliability_reliable(WhenFull::Wait(Duration::from_millis(20)))
    } else {
        q.reliability_best_effort()
    }
}

/// The latched state: reliable, transient local, depth 1.
pub fn latched_qos() -> QosProfile {
    QosProfile::default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
}

/// A topic of a rigsim message type: relative to the node namespace unless it starts with '/'.
pub fn topic<T: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, RosError> {
    // "x", "a/x" (relative to the node's namespace), "/x", "/a/x" (absolute)
    let (ns, base) = match name.rsplit_once('/') {
        Some(("", base)) => ("/", base),
        Some((ns, base)) => (ns, base),
        None => ("", name),
    };
    let n = Name::new(ns, base).map_err(|e| RosError::Name(format!("{name}: {e:?}")))?;
    let (pkg, ty) = package_and_name::<T>();
    let type_name = MessageTypeName::new(pkg, ty);
    // the endpoints announce the type's hash, as a Jazzy node's do
    let hash = T::type_hash().map_err(|e| RosError::Dds(format!("topic {name}: {e}")))?;
    node.create_topic_with_type_hash(&n, type_name, qos, &hash)
        .map_err(|e| RosError::Dds(format!("topic {name}: {e:?}")))
}

/// Runs the node's spinner (discovery, parameters, rosout) on its own thread.
pub fn spin(node: &mut Node) -> Result<(), RosError> {
    let spinner = node
        .spinner()
        .map_err(|e| RosError::Dds(format!("{e:?}")))?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            let _ = smol::block_on(spinner.spin());
        })
        .map_err(|e| RosError::Dds(e.to_string()))?;
    Ok(())
}

/// Lowers the calling thread's scheduling priority: its niceness goes up by `nice` (0 to 19).
/// On Linux niceness belongs to each thread, and raising it needs no privilege; threads
/// spawned afterwards by this one inherit it, those spawned before keep theirs. Elsewhere
/// this does nothing.
pub fn lower_thread_priority(nice: u8) -> std::io::Result<()> {
    if nice == 0 {
        return Ok(());
    }
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain system calls on the calling thread's own id
        unsafe {
            let tid = libc::gettid() as libc::id_t;
            *libc::__errno_location() = 0;
            let now = libc::getpriority(libc::PRIO_PROCESS, tid);
            if now == -1 && *libc::__errno_location() != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let to = (now + i32::from(nice)).min(19);
            if libc::setpriority(libc::PRIO_PROCESS, tid, to) != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
    }
    Ok(())
}

#[cfg(all(test, target_os = "linux"))]
mod priority_tests {
    #[test]
    fn a_thread_lowers_its_own_priority_and_no_other() {
        // SAFETY: reads of this thread's and the process's niceness
        let of = |tid: libc::id_t| unsafe { libc::getpriority(libc::PRIO_PROCESS, tid) };
        let main = unsafe { libc::gettid() } as libc::id_t;
        let before = of(main);
        let (inside, outside) = std::thread::spawn(move || {
            let me = unsafe { libc::gettid() } as libc::id_t;
            let start = of(me);
            super::lower_thread_priority(3).expect("raising niceness needs no privilege");
            // 0 asks for nothing
            super::lower_thread_priority(0).expect("a no-op");
            (of(me) - start, of(main))
        })
        .join()
        .expect("the thread ran");
        // capped at 19: a thread already above 16 rises less
        assert_eq!(inside, 3.min(19 - before), "the thread's own niceness");
        assert_eq!(
            outside, before,
            "the spawning thread's niceness is untouched"
        );
    }
}

/// A publication that failed, naming the topic.
#[derive(Debug, thiserror::Error)]
#[error("publishing on {topic} failed: {message}")]
pub struct PublishError {
    pub topic: String,
    pub message: String,
}

/// When a publishing node starts: after `wait_s` seconds at most (until `stop`) for
/// `readers` accel readers (`accel_readers` counts them), then up to a second more for
/// `others_ready` (the tacho reader and the other sensors' topics: a node that takes them
/// creates its readers one after the other; one that takes only accel is not held up long),
/// then a little longer so the readers' discovery settles before the first message.
#[derive(Debug, Clone, Copy)]
pub struct ReaderWait {
    pub wait_s: f64,
    /// accel readers to wait for (several peers each want the first block)
    pub readers: usize,
}

pub fn wait_for_readers(
    wait: ReaderWait,
    accel_readers: &dyn Fn() -> usize,
    others_ready: &dyn Fn() -> bool,
    stop: &crate::stop::Stop,
) {
    let now = std::time::Instant::now;
    let deadline = |s: f64| {
        Duration::try_from_secs_f64(s.max(0.0))
            .ok()
            .and_then(|d| now().checked_add(d))
    };
    let enough = || accel_readers() >= wait.readers.max(1);
    let until = deadline(wait.wait_s);
    while !enough() && until.is_none_or(|u| now() < u) && !stop.sleep(Duration::from_millis(20)) {}
    if enough() {
        let until = deadline(1.0);
        while !others_ready()
            && until.is_none_or(|u| now() < u)
            && !stop.sleep(Duration::from_millis(20))
        {}
    }
    stop.sleep(Duration::from_millis(200));
}

/// Publishes `msg` on `topic`. With `wait_when_full` a full reliable window is waited out
/// (the consumers set the pace) until `stop`; otherwise it is an error.
pub fn publish<M: serde::Serialize + Clone + std::fmt::Debug>(
    p: &ros2_client::Publisher<M>,
    msg: M,
    topic: &str,
    wait_when_full: bool,
    stop: &crate::stop::Stop,
) -> Result<(), PublishError> {
    let mut m = msg;
    loop {
        match p.publish(m) {
            Ok(()) => return Ok(()),
            Err(ros2_client::WriteError::WouldBlock { data })
                if wait_when_full && !stop.is_requested() =>
            {
                m = data;
            }
            Err(e) => {
                return Err(PublishError {
                    topic: topic.into(),
                    message: format!("{e:?}"),
                });
            }
        }
    }
}

/// CPU time (user + system) this process has used, seconds (Linux; None elsewhere).
pub fn process_cpu_s() -> Option<f64> {
    cpu_s_of("/proc/self/stat")
}

/// CPU time (user + system) the calling thread has used, seconds (Linux; None elsewhere).
pub fn thread_cpu_s() -> Option<f64> {
    cpu_s_of("/proc/thread-self/stat")
}

fn cpu_s_of(path: &str) -> Option<f64> {
    let stat = std::fs::read_to_string(path).ok()?;
    // fields after the command name, which is in parentheses and may hold spaces
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // USER_HZ is 100 on Linux
    Some((utime + stime) / 100.0)
}
