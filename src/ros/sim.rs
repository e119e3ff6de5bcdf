//! `rigsim sim`: the simulator node. A producer thread steps the rig ahead of time; the
//! publishing loop sends each block on a wall-clock deadline computed from one anchor (no
//! drift), and records the same messages to MCAP.

use super::{PublishError, RosError, RosOptions, latched_qos, publish, spin, stream_qos, topic};
use crate::bag::{BagError, QosProfile as BagQos, Recorder};
use crate::config::RigConfig;
use crate::daq::{Block, Daq, DaqError};
pub use crate::flags::Rate;
use crate::msgs::{AccelBlock, Clock, RigState, TachoBlock, Time};
use crate::stop::Stop;
use crate::stream::{self, block_messages, rig_state, stamp_ns, topic as bag_topic};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Blocks the model may run ahead of the publishing loop.
const PRODUCER_LEAD_BLOCKS: usize = 8;

/// The lead at which the model, having made its full lead, starts again: half of it, so
/// that it wakes every 400 ms at real time instead of every block, with 400 ms in hand.
/// (A fleet of 12 rigs on two cores, a busy machine, had 11 and 17 late blocks in two runs
/// with this, 3 with a block per wake-up; a lead of 12 refilled at 8 gave 6, but its sim
/// at real time used as much CPU as the binary from before, alternated: 2.93 and 3.04 s over
/// 30 s against 3.05 and 3.06 s, where this took 2.71 and 2.80 s.)
const PRODUCER_REFILL_AT: usize = 4;

/// The longest the clock waits for the model's first blocks (a machine too busy to make
/// them in this long starts late rather than not at all).
const PREFILL_LIMIT: Duration = Duration::from_secs(10);

/// The producer's lead, shared with the publishing loop: once the model is
/// [`PRODUCER_LEAD_BLOCKS`] ahead it sleeps until the lead has fallen to
/// [`PRODUCER_REFILL_AT`], then makes the missing blocks in one run. A thread woken for
/// every block pays for its wake-up (cold caches, a core coming up from idle) every 100 ms;
/// at real time that cost was a quarter of the sim's CPU beside `--rate max`.
#[derive(Default)]
struct Lead {
    queued: std::sync::Mutex<usize>,
    fallen: std::sync::Condvar,
}

impl Lead {
    /// Before making a block: waits while the lead is full until it has fallen to
    /// [`PRODUCER_REFILL_AT`] (or `stop` is set; checked every 200 ms).
    fn wait_for_room(&self, stop: &AtomicBool) {
        let Ok(mut q) = self.queued.lock() else {
            return;
        };
        if *q < PRODUCER_LEAD_BLOCKS {
            return;
        }
        while *q > PRODUCER_REFILL_AT && !stop.load(Ordering::Relaxed) {
            q = match self.fallen.wait_timeout(q, Duration::from_millis(200)) {
                Ok((q, _)) => q,
                Err(_) => return,
            };
        }
    }

    /// Whether at least `blocks` are made and not yet taken.
    fn holds(&self, blocks: usize) -> bool {
        self.queued.lock().map(|q| *q >= blocks).unwrap_or(true)
    }

    fn made(&self) {
        if let Ok(mut q) = self.queued.lock() {
            *q += 1;
        }
    }

    fn taken(&self) {
        if let Ok(mut q) = self.queued.lock() {
            *q = q.saturating_sub(1);
            if *q <= PRODUCER_REFILL_AT {
                self.fallen.notify_one();
            }
        }
    }
}

#[derive(Debug, Clone)]
pub struct SimOptions {
    pub rate: Rate,
    pub seconds: Option<f64>,
    pub record: Option<PathBuf>,
    /// record a rosbag2 folder (split so) instead of one MCAP file
    pub record_folder: Option<crate::bag::folder::Split>,
    pub force: bool,
    pub ros: RosOptions,
    /// wait for accel subscribers before starting
    pub wait_for_subscriber: Option<super::ReaderWait>,
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error(transparent)]
    Daq(#[from] DaqError),
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error(transparent)]
    Publish(#[from] PublishError),
    #[error(transparent)]
    Foxglove(#[from] super::foxglove::FoxgloveError),
    #[error("--seconds {0}: must be a positive number of simulated seconds")]
    Seconds(f64),
}

/// Figures of a run.
#[derive(Debug, Clone, Default)]
pub struct SimStats {
    pub blocks: u64,
    pub simulated_s: f64,
    pub late_blocks: u64,
    pub lateness_p50_ms: f64,
    pub lateness_p99_ms: f64,
    pub lateness_max_ms: f64,
    /// publication time of the last block minus its deadline
    pub final_drift_ms: f64,
    pub interrupted: bool,
    pub recorded_messages: u64,
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// A block from the model thread with what it cost.
struct Produced {
    block: Block,
    wall_s: f64,
    cpu_s: Option<f64>,
}

/// Why blocks are late: the model needs more than a core at this rate, or the machine does
/// not give it the core (its thread got a small share of the wall time it took).
fn why_late(cost: &std::collections::VecDeque<(f64, Option<f64>)>, budget_s: f64) -> String {
    let wall: f64 = cost.iter().map(|c| c.0).sum();
    let n = cost.len().max(1) as f64;
    let cpu: Option<f64> = cost.iter().map(|c| c.1).sum();
    match cpu {
        Some(cpu) if wall > 0.0 => {
            let share = cpu / wall;
            let need = cpu / n / budget_s;
            if share < 0.7 && need < 1.0 {
                format!(
                    "the machine is busy: the model thread got {:.0} % of a core while computing (it needs {:.0} % at this rate)",
                    100.0 * share,
                    100.0 * need
                )
            } else {
                format!(
                    "the model is too slow for this rate: a block takes {:.0} ms of CPU, {:.0} ms are available",
                    1e3 * cpu / n,
                    1e3 * budget_s
                )
            }
        }
        _ => format!(
            "the model took {:.0} ms per block, {:.0} ms are available",
            1e3 * wall / n,
            1e3 * budget_s
        ),
    }
}

/// Publication lateness in bounded memory (a node may run for weeks): a histogram with bins
/// 1 % wide from 1 us to 1000 s; quantiles are good to the bin width.
struct Lateness {
    bins: Vec<u64>,
    below: u64,
    count: u64,
    max_ms: f64,
}

impl Lateness {
    const LOWEST_MS: f64 = 1e-3;
    const STEP: f64 = 1.01;
    // ln(1e6) / ln(1.01): 1 us to 1000 s
    const BINS: usize = 1389;

    fn add(&mut self, ms: f64) {
        self.count += 1;
        self.max_ms = self.max_ms.max(ms);
        if ms < Self::LOWEST_MS {
            self.below += 1;
            return;
        }
        let k = ((ms / Self::LOWEST_MS).ln() / Self::STEP.ln()) as usize;
        self.bins[k.min(Self::BINS - 1)] += 1;
    }

    /// The `q` quantile, ms (the upper edge of its bin; 0 below 1 us).
    fn quantile(&self, q: f64) -> f64 {
        let rank = (q * self.count as f64).ceil().max(1.0) as u64;
        if self.count == 0 || rank <= self.below {
            return 0.0;
        }
        let mut seen = self.below;
        for (k, n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return (Self::LOWEST_MS * Self::STEP.powi(k as i32 + 1)).min(self.max_ms);
            }
        }
        self.max_ms
    }
}

impl Default for Lateness {
    fn default() -> Self {
        Lateness {
            bins: vec![0; Self::BINS],
            below: 0,
            count: 0,
            max_ms: 0.0,
        }
    }
}

/// Runs the node until `seconds` of simulated time or `stop`: the setup (model, recorder,
/// Foxglove view, node and publishers), the producer thread, the paced publishing of each
/// block, and the shutdown that finishes the recording.
pub fn run(cfg: &RigConfig, opts: &SimOptions, stop: &Stop) -> Result<SimStats, SimError> {
    if let Some(s) = opts.seconds
        && !(s.is_finite() && s > 0.0)
    {
        return Err(SimError::Seconds(s));
    }
    let fs = cfg.daq.sample_rate_hz;
    let block_s = cfg.daq.block_size as f64 / fs;
    let total_blocks = opts.seconds.map(|s| (s / block_s).ceil() as u64);
    // the model first: a bad model must not leave an empty bag or a half-started node
    let daq = Daq::new(cfg)?;
    let bag = match &opts.record {
        Some(p) => Some(Recorder::create(p, opts.force, opts.record_folder)?),
        None => None,
    };
    // the Foxglove view next: a port in use is said before DDS starts
    let view = match opts.ros.foxglove {
        Some(addr) => {
            let v = super::foxglove::SimView::start(
                addr,
                "rigsim sim",
                &opts.ros.namespace,
                &stream::accel_topics(cfg, &opts.ros.namespace),
            )?;
            super::foxglove::announce("sim", v.addr());
            Some(v)
        }
        None => None,
    };
    let ctx = super::context(&opts.ros)?;
    let sim_time = opts.rate != Rate::Factor(1.0);
    // stamping simulated time (and publishing it on /clock) is what use_sim_time says
    let ros = super::RosOptions {
        use_sim_time: opts.ros.use_sim_time || sim_time,
        ..opts.ros.clone()
    };
    let (param_tx, param_rx) = mpsc::channel::<super::params::LiveSet>();
    let params: super::params::Shared = std::sync::Arc::new(std::sync::Mutex::new(cfg.clone()));
    let mut n = super::node_with(&ctx, &ros, |o| super::params::declare(o, &params, param_tx))?;
    let pubs = Publishers::create(&mut n, cfg, &opts.ros, sim_time)?;
    spin(&mut n)?;
    if let Some(w) = opts.wait_for_subscriber {
        pubs.wait_for_readers(&n, w, stop);
    }
    let mut out = Outputs::open(bag, view, &pubs.accel_names, &opts.ros)?;
    let producer = Producer::start(daq, param_rx, total_blocks)?;
    producer.prefill(stop);
    let anchor = now_ns();
    let mut pacer = Pacer::new(opts.rate, block_s);
    let state = rig_state(cfg, anchor);
    publish(&pubs.state, state.clone(), "state", false, stop)?;
    out.state(anchor, &state)?;
    let mut stats = SimStats::default();
    let result = (|| -> Result<(), SimError> {
        loop {
            if stop.is_requested() {
                stats.interrupted = true;
                break;
            }
            let p = match producer.rx.recv_timeout(Duration::from_millis(200)) {
                Ok(p) => {
                    producer.lead.taken();
                    p?
                }
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            if pacer.wait(&p, &mut stats, &n, stop) {
                stats.interrupted = true;
                break;
            }
            let k = stats.blocks;
            publish_block(cfg, anchor, &p.block, k, &pubs, &mut out, opts.rate, stop)?;
            announce_changes(&p.block, anchor, &pubs, &mut out, &n, stop)?;
            for c in &p.block.changes {
                super::params::follow(&n, &params, c);
            }
            stats.blocks += 1;
        }
        Ok(())
    })();
    producer.stop();
    if let Some(b) = out.bag {
        stats.recorded_messages = b.finish()?;
    }
    result?;
    stats.simulated_s = stats.blocks as f64 * block_s;
    stats.lateness_p50_ms = pacer.lateness.quantile(0.5);
    stats.lateness_p99_ms = pacer.lateness.quantile(0.99);
    stats.lateness_max_ms = pacer.lateness.max_ms;
    // let DDS deliver what is queued before the context goes
    std::thread::sleep(Duration::from_millis(300));
    Ok(stats)
}

/// The node's publishers: each sensor's accel topic, the tacho, the state, and /clock
/// when the node stamps simulated time.
struct Publishers {
    accel_names: Vec<String>,
    accel: Vec<ros2_client::Publisher<AccelBlock>>,
    tacho: ros2_client::Publisher<TachoBlock>,
    state: ros2_client::Publisher<RigState>,
    clock: Option<ros2_client::Publisher<Clock>>,
}

impl Publishers {
    fn create(
        n: &mut ros2_client::Node,
        cfg: &RigConfig,
        ros: &RosOptions,
        sim_time: bool,
    ) -> Result<Publishers, RosError> {
        let sq = stream_qos(ros);
        let accel_names: Vec<String> = cfg
            .sensors()
            .iter()
            .enumerate()
            .map(|(k, s)| stream::accel_topic(k, &s.name))
            .collect();
        let dds = |e: ros2_client::CreateError| RosError::Dds(format!("{e:?}"));
        let accel = accel_names
            .iter()
            .map(|name| {
                let t = topic::<AccelBlock>(n, name, &sq)?;
                n.create_publisher::<AccelBlock>(&t, None).map_err(dds)
            })
            .collect::<Result<Vec<_>, RosError>>()?;
        let t_tacho = topic::<TachoBlock>(n, stream::TACHO, &sq)?;
        let t_state = topic::<RigState>(n, stream::STATE, &latched_qos())?;
        let tacho = n
            .create_publisher::<TachoBlock>(&t_tacho, None)
            .map_err(dds)?;
        let state = n
            .create_publisher::<RigState>(&t_state, None)
            .map_err(dds)?;
        let clock = if sim_time {
            let q = ros2_client::QosProfile::default()
                .reliability_best_effort()
                .history(ros2_client::qos::History::KeepLast { depth: 1 });
            let t = topic::<Clock>(n, "/clock", &q)?;
            Some(n.create_publisher::<Clock>(&t, None).map_err(dds)?)
        } else {
            None
        };
        Ok(Publishers {
            accel_names,
            accel,
            tacho,
            state,
            clock,
        })
    }

    /// Holds the first block until the accel readers `w` asks for are there (then a tacho
    /// reader and a reader of every further sensor's topic).
    fn wait_for_readers(&self, n: &ros2_client::Node, w: super::ReaderWait, stop: &Stop) {
        super::wait_for_readers(
            w,
            &|| self.accel[0].get_subscription_count(n),
            &|| {
                self.tacho.get_subscription_count(n) > 0
                    && self.accel[1..]
                        .iter()
                        .all(|p| p.get_subscription_count(n) > 0)
            },
            stop,
        );
    }
}

/// Where the messages go besides DDS: the recording (with its state, accel and tacho
/// channels) and the Foxglove view.
struct Outputs {
    bag: Option<Recorder>,
    /// the recording's (state, accel per sensor, tacho) channels
    channels: Option<(usize, Vec<usize>, usize)>,
    view: Option<super::foxglove::SimView>,
}

impl Outputs {
    fn open(
        mut bag: Option<Recorder>,
        view: Option<super::foxglove::SimView>,
        accel_names: &[String],
        ros: &RosOptions,
    ) -> Result<Outputs, SimError> {
        let ns = &ros.namespace;
        let bq = BagQos {
            reliable: ros.reliable,
            transient_local: false,
            depth: ros.depth as u32,
        };
        let channels = match &mut bag {
            Some(b) => Some((
                b.add_topic::<RigState>(&bag_topic(ns, stream::STATE), BagQos::latched())?,
                accel_names
                    .iter()
                    .map(|name| b.add_topic::<AccelBlock>(&bag_topic(ns, name), bq))
                    .collect::<Result<Vec<_>, _>>()?,
                b.add_topic::<TachoBlock>(&bag_topic(ns, stream::TACHO), bq)?,
            )),
            None => None,
        };
        Ok(Outputs {
            bag,
            channels,
            view,
        })
    }

    /// A state message, recorded at `stamp_ns` and shown.
    fn state(&mut self, stamp_ns: u64, st: &RigState) -> Result<(), SimError> {
        if let (Some(b), Some((cs, _, _))) = (&mut self.bag, &self.channels) {
            b.write(*cs, stamp_ns, st)?;
        }
        if let Some(v) = &self.view {
            v.state(st);
        }
        Ok(())
    }
}

/// The producer: the rig runs ahead on its own thread, bounded by the channel (each block
/// with the wall and CPU seconds its thread spent making it, so a late block can be told
/// from a slow model or a busy machine). The lead: enough blocks to ride out a busy
/// machine, few enough that a live parameter change (taken at the next block the model has
/// not reached) lands within a second.
struct Producer {
    rx: mpsc::Receiver<Result<Produced, DaqError>>,
    lead: std::sync::Arc<Lead>,
    stop: std::sync::Arc<AtomicBool>,
    thread: std::thread::JoinHandle<()>,
}

impl Producer {
    fn start(
        mut daq: Daq,
        param_rx: mpsc::Receiver<super::params::LiveSet>,
        total_blocks: Option<u64>,
    ) -> Result<Producer, RosError> {
        let (tx, rx) = mpsc::sync_channel::<Result<Produced, DaqError>>(PRODUCER_LEAD_BLOCKS);
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let ps = stop.clone();
        let lead = std::sync::Arc::new(Lead::default());
        let producer_lead = lead.clone();
        let thread = std::thread::Builder::new()
            .name("rig".into())
            .spawn(move || {
                let mut k = 0u64;
                while !ps.load(Ordering::Relaxed) && total_blocks.is_none_or(|t| k < t) {
                    producer_lead.wait_for_room(&ps);
                    if ps.load(Ordering::Relaxed) {
                        break;
                    }
                    // live parameter changes, at the next block the model has not reached
                    // (they were checked when set; a refusal here is the timeline's, and is
                    // reported)
                    while let Ok(set) = param_rx.try_recv() {
                        if let Err(e) = daq.schedule_live(set) {
                            eprintln!("rigsim sim: WARNING: a parameter change was dropped: {e}");
                        }
                    }
                    let (wall, cpu) = (Instant::now(), super::thread_cpu_s());
                    let made = daq.next_block().map(|block| Produced {
                        block,
                        wall_s: wall.elapsed().as_secs_f64(),
                        cpu_s: super::thread_cpu_s().zip(cpu).map(|(b, a)| b - a),
                    });
                    let failed = made.is_err();
                    producer_lead.made();
                    if tx.send(made).is_err() || failed {
                        break;
                    }
                    k += 1;
                }
            })
            .map_err(|e| RosError::Dds(e.to_string()))?;
        Ok(Producer {
            rx,
            lead,
            stop,
            thread,
        })
    }

    /// The clock starts once the model has made its first blocks: a fleet of rigs started
    /// at once otherwise met its first deadlines while every model was making its first
    /// block on the shared cores (12 rigs on two cores: the late blocks of a run all ended
    /// in the stream's first 0.3 s).
    fn prefill(&self, stop: &Stop) {
        let prefill = Instant::now();
        while !self.lead.holds(PRODUCER_REFILL_AT)
            && !self.thread.is_finished()
            && !stop.is_requested()
            && prefill.elapsed() < PREFILL_LIMIT
        {
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        // a producer waiting for room sees the stop at once, not at its next 200 ms check
        self.lead.fallen.notify_all();
        drop(self.rx);
        let _ = self.thread.join();
    }
}

/// The deadlines: each block goes out when its last sample is "acquired", counted from the
/// anchor at the rate; how late each went, and why the late ones were.
struct Pacer {
    rate: Rate,
    block_s: f64,
    t0: Instant,
    lateness: Lateness,
    /// the model's recent cost: (wall, cpu) seconds over the last 20 blocks
    cost: std::collections::VecDeque<(f64, Option<f64>)>,
    warned_at: Option<Instant>,
}

impl Pacer {
    fn new(rate: Rate, block_s: f64) -> Pacer {
        Pacer {
            rate,
            block_s,
            t0: Instant::now(),
            lateness: Lateness::default(),
            cost: Default::default(),
            warned_at: None,
        }
    }

    /// Waits for block `stats.blocks`'s deadline; true when `stop` came first.
    fn wait(
        &mut self,
        p: &Produced,
        stats: &mut SimStats,
        n: &ros2_client::Node,
        stop: &Stop,
    ) -> bool {
        self.cost.push_back((p.wall_s, p.cpu_s));
        if self.cost.len() > 20 {
            self.cost.pop_front();
        }
        let k = stats.blocks;
        let Some(due) = self.rate.due_after((k + 1) as f64 * self.block_s) else {
            return false;
        };
        let deadline = self.t0.checked_add(due);
        let stopped = match deadline {
            Some(d) => stop.sleep_until(d),
            None => stop.sleep(Duration::MAX),
        };
        if stopped {
            return true;
        }
        let deadline = deadline.unwrap_or(self.t0);
        let late = Instant::now()
            .saturating_duration_since(deadline)
            .as_secs_f64()
            * 1e3;
        self.lateness.add(late);
        stats.final_drift_ms = late;
        if late > 1000.0 * self.block_s {
            stats.late_blocks += 1;
            self.warn_late(late, k, stats.late_blocks, n);
        }
        false
    }

    /// Says where in the stream blocks fall late, and why, at most every 5 s: a stall at the
    /// start (every rig starting at once) reads differently from one in the middle of a run.
    fn warn_late(&mut self, late: f64, k: u64, late_blocks: u64, n: &ros2_client::Node) {
        if self
            .warned_at
            .is_some_and(|w| w.elapsed() <= Duration::from_secs(5))
        {
            return;
        }
        let factor = match self.rate {
            Rate::Factor(r) => r,
            Rate::Max => f64::INFINITY,
        };
        let line = format!(
            "{late_blocks} late blocks so far, the last ending at {:.1} s of the stream ({late:.0} ms behind {factor}x real time): {}",
            (k + 1) as f64 * self.block_s,
            why_late(&self.cost, self.block_s / factor)
        );
        eprintln!("rigsim sim: WARNING: {line}");
        super::log(n, ros2_client::ros2::LogLevel::Warn, &line);
        self.warned_at = Some(Instant::now());
    }
}

/// Block `k`'s messages: /clock, the recording (flushed every 10 blocks), the view, then
/// DDS.
#[allow(clippy::too_many_arguments)]
fn publish_block(
    cfg: &RigConfig,
    anchor: u64,
    b: &Block,
    k: u64,
    pubs: &Publishers,
    out: &mut Outputs,
    rate: Rate,
    stop: &Stop,
) -> Result<(), SimError> {
    let max_mode = rate == Rate::Max;
    let m = block_messages(cfg, anchor, b);
    let t = m.stamp_ns;
    if let Some(pc) = &pubs.clock {
        let fs = cfg.daq.sample_rate_hz;
        let end = stamp_ns(anchor, b.first_sample_index + cfg.daq.block_size as u64, fs);
        let _ = pc.publish(Clock {
            clock: Time::from_nanos(end),
        });
    }
    if let (Some(bg), Some((_, ca, ct))) = (&mut out.bag, &out.channels) {
        for (c, accel) in ca.iter().zip(&m.accel) {
            bg.write(*c, t, accel)?;
        }
        bg.write(*ct, t, &m.tacho)?;
        if k % 10 == 9 {
            bg.flush()?;
        }
    }
    if let Some(v) = &out.view {
        for (k, accel) in m.accel.iter().enumerate() {
            v.accel(k, accel);
        }
        v.tacho(&m.tacho);
    }
    for ((p, accel), name) in pubs.accel.iter().zip(m.accel).zip(&pubs.accel_names) {
        publish(p, accel, name, max_mode, stop)?;
    }
    publish(&pubs.tacho, m.tacho, stream::TACHO, max_mode, stop)?;
    Ok(())
}

/// A change is announced after the block that holds its sample: recorded, logged, shown
/// and published as a state.
fn announce_changes(
    b: &Block,
    anchor: u64,
    pubs: &Publishers,
    out: &mut Outputs,
    n: &ros2_client::Node,
    stop: &Stop,
) -> Result<(), SimError> {
    for c in &b.changes {
        let st = stream::change_state(c, anchor);
        out.state(st.header.stamp.to_nanos() as u64, &st)?;
        let line = format!(
            "{} at sample {}: {}",
            c.cause,
            c.sample_index,
            c.set
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        super::log(n, ros2_client::ros2::LogLevel::Info, &line);
        publish(&pubs.state, st, "state", false, stop)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lateness_quantiles_hold_to_the_bin_width_in_fixed_memory() {
        let mut l = Lateness::default();
        // 0.01 .. 10 ms, evenly
        for i in 1..=1000 {
            l.add(i as f64 * 0.01);
        }
        let (p50, p99) = (l.quantile(0.5), l.quantile(0.99));
        assert!((p50 / 5.0 - 1.0).abs() < 0.011, "{p50}");
        assert!((p99 / 9.9 - 1.0).abs() < 0.011, "{p99}");
        assert_eq!(l.max_ms, 10.0);
        assert_eq!(
            l.bins.len(),
            Lateness::BINS,
            "memory does not grow with the run"
        );
        assert_eq!(Lateness::default().quantile(0.99), 0.0);
    }

    #[test]
    fn late_blocks_tell_a_busy_machine_from_a_slow_model() {
        // 20 blocks of 0.1 s at real time; the model thread used 30 ms of CPU per block
        let busy: std::collections::VecDeque<(f64, Option<f64>)> =
            (0..20).map(|_| (0.15, Some(0.03))).collect();
        let m = why_late(&busy, 0.1);
        assert!(m.contains("machine is busy") && m.contains("20 %"), "{m}");
        let slow: std::collections::VecDeque<(f64, Option<f64>)> =
            (0..20).map(|_| (0.15, Some(0.145))).collect();
        let m = why_late(&slow, 0.1);
        assert!(m.contains("too slow") && m.contains("145 ms"), "{m}");
        let unknown: std::collections::VecDeque<(f64, Option<f64>)> =
            (0..20).map(|_| (0.15, None)).collect();
        assert!(why_late(&unknown, 0.1).contains("150 ms per block"));
    }
}
