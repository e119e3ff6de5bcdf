//! `rigsim replay BAG`: publishes a bag's accel (every sensor's topic), tacho and state at
//! their recorded pace, so a recording drives the diagnostic node exactly like the simulator
//! does.

use super::{RosError, RosOptions, latched_qos, node, spin, stream_qos, topic};
use crate::bag::{BagError, read_recording};
use crate::flags::Rate;
use crate::msgs::{AccelBlock, RigState, TachoBlock};
use crate::stop::Stop;
use std::path::Path;
use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// pace: times the recorded speed, or as fast as the subscribers take it
    pub rate: Rate,
    pub looped: bool,
    /// skip the first seconds of the recording
    pub start_s: f64,
    pub ros: RosOptions,
    /// wait for accel readers before the first block
    pub wait_for_subscriber: Option<super::ReaderWait>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("{0} has no accel blocks to replay")]
    Empty(String),
    #[error(
        "--start {start_s} s is after the end of {bag} ({length_s:.3} s of accel); use a start before the end"
    )]
    StartAfterEnd {
        bag: String,
        start_s: f64,
        length_s: f64,
    },
    #[error("publishing on {topic} failed: {message}")]
    Publish { topic: String, message: String },
    #[error(transparent)]
    Foxglove(#[from] super::foxglove::FoxgloveError),
}

/// Replays until the end (or forever with `looped`), or `stop`. Returns blocks published.
pub fn run(bag: &Path, opts: &ReplayOptions, stop: &Stop) -> Result<u64, ReplayError> {
    let rec = read_recording(bag)?;
    if let Some(t) = &rec.truncated {
        eprintln!(
            "rigsim replay: {} ends early ({t}); replaying what could be read",
            bag.display()
        );
    }
    if rec.accel.is_empty() {
        return Err(ReplayError::Empty(bag.display().to_string()));
    }
    let t_first = rec.accel[0].header.stamp.to_nanos();
    let length_s = rec
        .accel
        .iter()
        .map(|a| (a.header.stamp.to_nanos() - t_first) as f64 * 1e-9 + duration_s(a))
        .fold(0.0, f64::max);
    // a start of 0 always holds (a bag of one block of an impossible rate lasts no time)
    if opts.start_s > 0.0 && opts.start_s >= length_s {
        return Err(ReplayError::StartAfterEnd {
            bag: bag.display().to_string(),
            start_s: opts.start_s,
            length_s,
        });
    }
    let view = match opts.ros.foxglove {
        Some(addr) => Some(start_view(addr, &rec, &opts.ros.namespace)?),
        None => None,
    };
    let ctx = super::context(&opts.ros)?;
    let mut n = node(&ctx, &opts.ros)?;
    let pubs = Publishers::create(&mut n, &rec, &stream_qos(&opts.ros))?;
    spin(&mut n)?;
    if let Some(w) = opts.wait_for_subscriber {
        pubs.wait_for_readers(&n, w, stop);
    }
    if let (Some(s), Some(v)) = (&rec.state, &view) {
        v.state(s);
    }
    if let Some(s) = &rec.state {
        published_on(
            crate::stream::STATE,
            pubs.state.publish(s.clone()).map_err(|e| format!("{e:?}")),
        )?;
    }
    let mut published = 0;
    loop {
        let t0 = Instant::now();
        for (i, a) in rec.accel.iter().enumerate() {
            if stop.is_requested() {
                return Ok(published);
            }
            let rel = (a.header.stamp.to_nanos() - t_first) as f64 * 1e-9;
            if rel < opts.start_s {
                continue;
            }
            // publish when the block's last sample was recorded
            let end = rel - opts.start_s + duration_s(a);
            if let Some(due) = opts.rate.due_after(end) {
                let stopped = match t0.checked_add(due) {
                    Some(deadline) => stop.sleep_until(deadline),
                    None => stop.sleep(Duration::MAX),
                };
                if stopped {
                    return Ok(published);
                }
            }
            pubs.publish_block(&rec, i, a, &view)?;
            published += 1;
        }
        if !opts.looped {
            break;
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    Ok(published)
}

/// How long a block lasts, s: none for a block whose rate is impossible (it goes out at
/// its stamp; paced by samples over a rate of 0 it would wait forever).
fn duration_s(a: &AccelBlock) -> f64 {
    let d = a.samples.len() as f64 / a.sample_rate_hz;
    if d.is_finite() { d } else { 0.0 }
}

fn published_on(topic: &str, r: Result<(), String>) -> Result<(), ReplayError> {
    r.map_err(|message| ReplayError::Publish {
        topic: topic.into(),
        message,
    })
}

/// The Foxglove view of the first sensor's topic, then each further sensor's the bag holds.
fn start_view(
    addr: std::net::SocketAddr,
    rec: &crate::bag::Recording,
    ns: &str,
) -> Result<super::foxglove::SimView, ReplayError> {
    let mut topics = vec![crate::stream::topic(ns, &crate::stream::accel_topic(0, ""))];
    topics.extend(rec.other_accel.iter().filter_map(|(t, _)| {
        let rel = t.strip_prefix(bag_namespace(rec))?.strip_prefix('/')?;
        rel.starts_with("accel/")
            .then(|| crate::stream::topic(ns, rel))
    }));
    let v = super::foxglove::SimView::start(addr, "rigsim replay", ns, &topics)?;
    super::foxglove::announce("replay", v.addr());
    Ok(v)
}

/// A further sensor's topic (relative), its publisher, its blocks by first sample index
/// (a sensor's block goes out with the first sensor's) and its index in the view.
type OtherSensor<'a> = (
    String,
    ros2_client::Publisher<AccelBlock>,
    std::collections::HashMap<u64, &'a AccelBlock>,
    usize,
);

/// The node's publishers: the first sensor's accel, the further sensors' (under this
/// node's namespace as under the bag's), the tacho and the state.
struct Publishers<'a> {
    accel: ros2_client::Publisher<AccelBlock>,
    others: Vec<OtherSensor<'a>>,
    tacho: ros2_client::Publisher<TachoBlock>,
    state: ros2_client::Publisher<RigState>,
}

impl<'a> Publishers<'a> {
    fn create(
        n: &mut ros2_client::Node,
        rec: &'a crate::bag::Recording,
        sq: &ros2_client::QosProfile,
    ) -> Result<Publishers<'a>, ReplayError> {
        let dds = |e: ros2_client::CreateError| RosError::Dds(format!("{e:?}"));
        let ta = topic::<AccelBlock>(n, &crate::stream::accel_topic(0, ""), sq)?;
        let tt = topic::<TachoBlock>(n, crate::stream::TACHO, sq)?;
        let ts = topic::<RigState>(n, crate::stream::STATE, &latched_qos())?;
        let accel = n.create_publisher::<AccelBlock>(&ta, None).map_err(dds)?;
        let bag_ns = bag_namespace(rec);
        let mut others = Vec::new();
        // each further sensor's index in the view (the bag's order, as the view's topics)
        let mut view_index = 0;
        for (bag_topic, blocks) in &rec.other_accel {
            let Some(rel) = bag_topic
                .strip_prefix(bag_ns)
                .and_then(|r| r.strip_prefix('/'))
                .filter(|r| r.starts_with("accel/"))
            else {
                continue;
            };
            let t = topic::<AccelBlock>(n, rel, sq)?;
            let p = n.create_publisher::<AccelBlock>(&t, None).map_err(dds)?;
            let by_index: std::collections::HashMap<u64, &AccelBlock> =
                blocks.iter().map(|b| (b.first_sample_index, b)).collect();
            view_index += 1;
            others.push((rel.to_string(), p, by_index, view_index));
        }
        let tacho = n.create_publisher::<TachoBlock>(&tt, None).map_err(dds)?;
        let state = n.create_publisher::<RigState>(&ts, None).map_err(dds)?;
        Ok(Publishers {
            accel,
            others,
            tacho,
            state,
        })
    }

    /// Holds the first block until readers come: a reader of any sensor's topic counts.
    fn wait_for_readers(&self, n: &ros2_client::Node, w: super::ReaderWait, stop: &Stop) {
        super::wait_for_readers(
            w,
            &|| {
                self.accel.get_subscription_count(n)
                    + self
                        .others
                        .iter()
                        .map(|(_, p, _, _)| p.get_subscription_count(n))
                        .sum::<usize>()
            },
            &|| {
                self.tacho.get_subscription_count(n) > 0
                    && self.accel.get_subscription_count(n) > 0
                    && self
                        .others
                        .iter()
                        .all(|(_, p, _, _)| p.get_subscription_count(n) > 0)
            },
            stop,
        );
    }

    /// The first sensor's block `a` (the bag's `i`-th), the further sensors' blocks of the
    /// same samples and the tacho's: shown, then published.
    fn publish_block(
        &self,
        rec: &crate::bag::Recording,
        i: usize,
        a: &AccelBlock,
        view: &Option<super::foxglove::SimView>,
    ) -> Result<(), ReplayError> {
        if let Some(v) = view {
            v.accel(0, a);
        }
        published_on(
            "accel",
            self.accel.publish(a.clone()).map_err(|e| format!("{e:?}")),
        )?;
        for (rel, p, by_index, k) in &self.others {
            if let Some(b) = by_index.get(&a.first_sample_index) {
                if let Some(v) = view {
                    v.accel(*k, b);
                }
                published_on(rel, p.publish((*b).clone()).map_err(|e| format!("{e:?}")))?;
            }
        }
        if let Some(t) = rec
            .tacho
            .get(i)
            .filter(|t| t.first_sample_index == a.first_sample_index)
        {
            if let Some(v) = view {
                v.tacho(t);
            }
            published_on(
                crate::stream::TACHO,
                self.tacho.publish(t.clone()).map_err(|e| format!("{e:?}")),
            )?;
        }
        Ok(())
    }
}

/// The namespace a recording's accel topic is under (`/rig` of `/rig/accel`).
fn bag_namespace(rec: &crate::bag::Recording) -> &str {
    rec.accel_topic
        .as_deref()
        .and_then(|t| t.strip_suffix("/accel"))
        .unwrap_or("")
}
