//! `--foxglove [ADDR]`: a Foxglove WebSocket view of a node, served by the Foxglove SDK.
//!
//! Every topic the node publishes on DDS is a channel here too, with the same name, the ROS 2
//! `.msg` schema (`ros2msg`, each dependency after a line of '=' as foxglove_bridge and
//! rosbag2 send it) and CDR messages. Beside them, `<namespace>/view/...` channels (JSON)
//! carry what a Plot or Indicator panel can show: a decimated envelope of each stream
//! (min, max, rms per bucket), the latest envelope spectrum and spectral-correlation slice as
//! arrays, and the alarm's level.
//!
//! A thin edge: nothing is encoded for a channel nobody is subscribed to (except the latched
//! ones, whose last message a late client is sent when it subscribes). Logging never waits
//! for a client: the SDK queues each client's messages and drops the oldest of a client that
//! does not keep up, so a stalled client delays neither the publishing loop nor a recording.

use crate::msgs::{
    AccelBlock, BearingAlarm, DiagnosticArray, RigState, RosMessage, SpectralSlice, TachoBlock,
    to_cdr,
};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelId, Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};
use serde_json::json;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

/// Where `--foxglove` serves when no address is given: loopback only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Buckets of a block's decimated envelope (`view/...` of accel and residual): 25 points
/// per 0.1 s block, 4 ms each at 48 kHz, enough to see impacts at bearing fault rates.
pub const ENVELOPE_POINTS_PER_BLOCK: usize = 25;

/// Messages queued for each client before its oldest are dropped (the SDK's default): about
/// 3.8 s of a one-sensor sim's channels and views, 2 s of a two-sensor one.
const BACKLOG: usize = 1024;

/// `--foxglove`'s ADDR: `HOST:PORT` with an IP address (`127.0.0.1:8765`, `0.0.0.0:8765` for
/// every interface, `[::1]:8765`), or a bare port on loopback.
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    let s = s.trim();
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    s.parse::<SocketAddr>().map_err(|_| {
        format!(
            "`{s}` is not an address to serve on: give IP:PORT, e.g. {DEFAULT_ADDR} (loopback) \
             or 0.0.0.0:8765 (every interface), or a port alone"
        )
    })
}

#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    #[error(
        "--foxglove {addr}: the port is in use (another rigsim node or Foxglove bridge?); \
         stop it or give another port, e.g. --foxglove {}:{}",
        addr.ip(),
        addr.port().wrapping_add(1).max(1)
    )]
    InUse { addr: SocketAddr },
    #[error("--foxglove {addr}: cannot serve there: {message}")]
    Start { addr: SocketAddr, message: String },
    #[error("Foxglove channel {topic}: {message}")]
    Channel { topic: String, message: String },
}

/// A latched channel's last message: the channel, the bytes, the log time (ns).
type LastMessage = (Arc<RawChannel>, Vec<u8>, u64);

/// The last message of each latched channel, sent to a client when it subscribes.
#[derive(Default)]
struct Latched {
    last: Mutex<HashMap<ChannelId, LastMessage>>,
}

impl ServerListener for Latched {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let Some(sink) = client.sink_id() else {
            return;
        };
        let last = match self.last.lock() {
            Ok(l) => l.get(&channel.id()).cloned(),
            Err(_) => None,
        };
        if let Some((raw, bytes, t)) = last {
            raw.log_with_meta_to_sink(&bytes, PartialMetadata { log_time: Some(t) }, Some(sink));
        }
    }
}

/// A running Foxglove WebSocket server and its channels (stopped when dropped).
pub struct Server {
    ctx: Arc<Context>,
    latched: Arc<Latched>,
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
}

impl Server {
    /// Serves on `addr` (port 0: any free port, see [`Server::addr`]).
    pub fn start(addr: SocketAddr, name: &str) -> Result<Server, FoxgloveError> {
        // a port in use is told plainly, before the SDK's own wording
        if let Err(e) = std::net::TcpListener::bind(addr) {
            return Err(match e.kind() {
                std::io::ErrorKind::AddrInUse => FoxgloveError::InUse { addr },
                _ => FoxgloveError::Start {
                    addr,
                    message: e.to_string(),
                },
            });
        }
        let ctx = Context::new();
        let latched = Arc::new(Latched::default());
        let handle = ctx
            .websocket_server()
            .name(name)
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(BACKLOG)
            .listener(latched.clone())
            .start_blocking()
            .map_err(|e| match &e {
                foxglove::FoxgloveError::Bind(io) if io.kind() == std::io::ErrorKind::AddrInUse => {
                    FoxgloveError::InUse { addr }
                }
                _ => FoxgloveError::Start {
                    addr,
                    message: e.to_string(),
                },
            })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Server {
            ctx,
            latched,
            handle: Some(handle),
            addr,
        })
    }

    /// The address served (with the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Connected clients.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    fn channel(
        &self,
        topic: &str,
        encoding: &str,
        schema: Schema,
        latched: bool,
    ) -> Result<Channel, FoxgloveError> {
        let raw = self
            .ctx
            .channel_builder(topic)
            .message_encoding(encoding)
            .schema(schema)
            .build_raw()
            .map_err(|e| FoxgloveError::Channel {
                topic: topic.into(),
                message: e.to_string(),
            })?;
        Ok(Channel {
            raw,
            latched: latched.then(|| self.latched.clone()),
        })
    }

    /// A channel of ROS 2 message type `T` in CDR, as foxglove_bridge serves it.
    pub fn ros<T: RosMessage>(&self, topic: &str, latched: bool) -> Result<Channel, FoxgloveError> {
        let schema = Schema::new(T::TYPE_NAME, "ros2msg", T::schema_text().into_bytes());
        self.channel(topic, "cdr", schema, latched)
    }

    /// A JSON channel with a JSON Schema.
    pub fn json(
        &self,
        topic: &str,
        name: &str,
        schema: serde_json::Value,
        latched: bool,
    ) -> Result<Channel, FoxgloveError> {
        let schema = Schema::new(name, "jsonschema", schema.to_string().into_bytes());
        self.channel(topic, "json", schema, latched)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            // the server's tasks end on their own; nothing here waits for a client
            drop(h.stop());
        }
    }
}

/// One channel of a [`Server`].
pub struct Channel {
    raw: Arc<RawChannel>,
    latched: Option<Arc<Latched>>,
}

impl Channel {
    /// Whether a message would go anywhere (a subscriber, or the latch).
    pub fn wanted(&self) -> bool {
        self.latched.is_some() || self.raw.has_sinks()
    }

    fn log_bytes(&self, bytes: Vec<u8>, log_time_ns: u64) {
        self.raw.log_with_meta(
            &bytes,
            PartialMetadata {
                log_time: Some(log_time_ns),
            },
        );
        if let Some(l) = &self.latched
            && let Ok(mut last) = l.last.lock()
        {
            last.insert(self.raw.id(), (self.raw.clone(), bytes, log_time_ns));
        }
    }

    /// Logs a ROS 2 message (CDR with its encapsulation header).
    pub fn log_cdr<T: serde::Serialize>(&self, m: &T, log_time_ns: u64) {
        if !self.wanted() {
            return;
        }
        if let Ok(bytes) = to_cdr(m) {
            self.log_bytes(bytes, log_time_ns);
        }
    }

    /// Logs a JSON message.
    pub fn log_json(&self, m: &serde_json::Value, log_time_ns: u64) {
        if self.wanted() {
            self.log_bytes(m.to_string().into_bytes(), log_time_ns);
        }
    }
}

/// Stamp of a message header, ns (0 before the epoch).
fn stamp(t: crate::msgs::Time) -> u64 {
    t.to_nanos().max(0) as u64
}

/// `<namespace>/view/<rest>` of an absolute topic `<namespace>/<rest>`.
pub fn view_topic(namespace: &str, topic: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    let rest = topic
        .strip_prefix(ns)
        .and_then(|r| r.strip_prefix('/'))
        .unwrap_or_else(|| topic.trim_start_matches('/'));
    format!("{ns}/view/{rest}")
}

/// A block's samples as `points` buckets of (min, max, rms), each with the stamp of its
/// middle sample, ns.
pub fn envelope_points(
    stamp_ns: u64,
    sample_rate_hz: f64,
    samples: &[f32],
    points: usize,
) -> Vec<(u64, f32, f32, f32)> {
    if samples.is_empty() || points == 0 || sample_rate_hz.is_nan() || sample_rate_hz <= 0.0 {
        return Vec::new();
    }
    let per = samples.len().div_ceil(points);
    samples
        .chunks(per)
        .enumerate()
        .map(|(k, c)| {
            let (lo, hi) = c
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let rms = (c.iter().map(|&v| (v as f64).powi(2)).sum::<f64>() / c.len() as f64).sqrt();
            let mid = (k * per) as f64 + c.len() as f64 / 2.0;
            let t = stamp_ns + (mid / sample_rate_hz * 1e9) as u64;
            (t, lo, hi, rms as f32)
        })
        .collect()
}

fn envelope_schema() -> serde_json::Value {
    json!({
        "type": "object",
        "title": "rigsim envelope point: min, max and rms of a bucket of samples",
        "properties": {
            "t_s": {"type": "number", "description": "bucket middle, s since the epoch"},
            "min": {"type": "number"},
            "max": {"type": "number"},
            "rms": {"type": "number"}
        },
        "required": ["t_s", "min", "max", "rms"]
    })
}

fn spectrum_schema() -> serde_json::Value {
    json!({
        "type": "object",
        "title": "rigsim spectrum: level (dB) against frequency (Hz)",
        "properties": {
            "f_hz": {"type": "array", "items": {"type": "number"}},
            "level_db": {"type": "array", "items": {"type": "number"}},
            "baseline_db": {"type": "array", "items": {"type": "number"}},
            "difference_db": {"type": "array", "items": {"type": "number"}},
            "alpha_hz": {"type": "number"}
        },
        "required": ["f_hz", "level_db"]
    })
}

/// A stream's channel and its envelope view.
struct Stream {
    ros: Channel,
    view: Channel,
}

impl Stream {
    fn new(s: &Server, ns: &str, topic: &str) -> Result<Stream, FoxgloveError> {
        Ok(Stream {
            ros: s.ros::<AccelBlock>(topic, false)?,
            view: s.json(
                &view_topic(ns, topic),
                "rigsim.EnvelopePoint",
                envelope_schema(),
                false,
            )?,
        })
    }

    fn log(&self, b: &AccelBlock) {
        self.ros.log_cdr(b, stamp(b.header.stamp));
        log_envelope(&self.view, b);
    }
}

/// A block's envelope points on its view channel (when someone looks).
fn log_envelope(view: &Channel, b: &AccelBlock) {
    if !view.wanted() {
        return;
    }
    let points = envelope_points(
        stamp(b.header.stamp),
        b.sample_rate_hz,
        &b.samples,
        ENVELOPE_POINTS_PER_BLOCK,
    );
    for (t, lo, hi, rms) in points {
        view.log_json(
            &json!({"t_s": t as f64 * 1e-9, "min": lo, "max": hi, "rms": rms}),
            t,
        );
    }
}

/// What `sim` and `replay` publish: each sensor's accel, tacho, state (latched).
struct SimChannels {
    server: Server,
    accel: Vec<Stream>,
    tacho: Channel,
    state: Channel,
}

impl SimChannels {
    /// `accel_topics`: the absolute accel topics, first sensor first.
    pub fn start(
        addr: SocketAddr,
        name: &str,
        namespace: &str,
        accel_topics: &[String],
    ) -> Result<SimChannels, FoxgloveError> {
        let server = Server::start(addr, name)?;
        let t = |rel: &str| crate::stream::topic(namespace, rel);
        let accel = accel_topics
            .iter()
            .map(|topic| Stream::new(&server, namespace, topic))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SimChannels {
            tacho: server.ros::<TachoBlock>(&t(crate::stream::TACHO), false)?,
            state: server.ros::<RigState>(&t(crate::stream::STATE), true)?,
            accel,
            server,
        })
    }

    /// Sensor `k`'s block.
    pub fn accel(&self, k: usize, b: &AccelBlock) {
        if let Some(s) = self.accel.get(k) {
            s.log(b);
        }
    }

    pub fn tacho(&self, b: &TachoBlock) {
        self.tacho.log_cdr(b, stamp(b.header.stamp));
    }

    pub fn state(&self, s: &RigState) {
        self.state.log_cdr(s, stamp(s.header.stamp));
    }
}

/// A sensor's outputs in the diagnostic node's view.
struct DiagSensor {
    channel: usize,
    /// the envelope of the accel blocks the node receives (one view shows the input too)
    accel_view: Channel,
    residual: Stream,
    slice: Channel,
    slice_view: Channel,
    envelope_view: Channel,
}

/// What `diag` publishes: each sensor's residual and sc_slice, alarm (latched),
/// /diagnostics, and the views.
struct DiagChannels {
    server: Server,
    namespace: String,
    sensors: Vec<DiagSensor>,
    alarm: Channel,
    alarm_view: Channel,
    diagnostics: Channel,
}

/// Frequencies of `n` bins `df` apart from `f0`.
fn frequencies(f0: f64, df: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| f0 + k as f64 * df).collect()
}

impl DiagChannels {
    pub fn start(
        addr: SocketAddr,
        name: &str,
        namespace: &str,
    ) -> Result<DiagChannels, FoxgloveError> {
        let server = Server::start(addr, name)?;
        let t = |rel: &str| crate::stream::topic(namespace, rel);
        Ok(DiagChannels {
            alarm: server.ros::<BearingAlarm>(&t("alarm"), true)?,
            alarm_view: server.json(
                &view_topic(namespace, &t("alarm")),
                "rigsim.AlarmLevel",
                json!({
                    "type": "object",
                    "title": "rigsim alarm: level 0 ok, 1 warning, 2 fault",
                    "properties": {
                        "level": {"type": "integer"},
                        "verdict": {"type": "string"},
                        "fault_class": {"type": "string"},
                        "indicator_db": {"type": "number"},
                        "threshold_db": {"type": "number"},
                        "message": {"type": "string"}
                    },
                    "required": ["level", "verdict"]
                }),
                true,
            )?,
            diagnostics: server.ros::<DiagnosticArray>("/diagnostics", false)?,
            namespace: namespace.to_string(),
            sensors: Vec::new(),
            server,
        })
    }

    /// A sensor's channels (its residual, sc_slice and envelope spectrum topics are named
    /// as [`crate::stream::channel_topic`] names them).
    pub fn add_sensor(&mut self, channel: usize, sensor_name: &str) -> Result<(), FoxgloveError> {
        if self.sensors.iter().any(|s| s.channel == channel) {
            return Ok(());
        }
        let ns = self.namespace.clone();
        let t = |base: &str| {
            crate::stream::topic(
                &ns,
                &crate::stream::channel_topic(base, channel, sensor_name),
            )
        };
        let (residual, sc_slice, env) = (t("residual"), t("sc_slice"), t("envelope_spectrum"));
        let s = &self.server;
        let accel = t("accel");
        self.sensors.push(DiagSensor {
            channel,
            accel_view: s.json(
                &view_topic(&ns, &accel),
                "rigsim.EnvelopePoint",
                envelope_schema(),
                false,
            )?,
            residual: Stream::new(s, &ns, &residual)?,
            slice: s.ros::<SpectralSlice>(&sc_slice, false)?,
            slice_view: s.json(
                &view_topic(&ns, &sc_slice),
                "rigsim.Spectrum",
                spectrum_schema(),
                true,
            )?,
            envelope_view: s.json(
                &view_topic(&ns, &env),
                "rigsim.Spectrum",
                spectrum_schema(),
                true,
            )?,
        });
        Ok(())
    }

    fn sensor(&self, channel: usize) -> Option<&DiagSensor> {
        self.sensors.iter().find(|s| s.channel == channel)
    }

    pub fn residual(&self, channel: usize, r: &AccelBlock) {
        if let Some(s) = self.sensor(channel) {
            s.residual.log(r);
        }
    }

    fn accel(&self, channel: usize, b: &AccelBlock) {
        if let Some(s) = self.sensor(channel) {
            log_envelope(&s.accel_view, b);
        }
    }

    pub fn slice(&self, channel: usize, sl: &SpectralSlice) {
        let Some(s) = self.sensor(channel) else {
            return;
        };
        let t = stamp(sl.header.stamp);
        s.slice.log_cdr(sl, t);
        s.slice_view.log_json(
            &json!({
                "f_hz": frequencies(sl.f0_hz, sl.df_hz, sl.level_db.len()),
                "level_db": sl.level_db,
                "baseline_db": sl.baseline_db,
                "difference_db": sl.difference_db,
                "alpha_hz": sl.alpha_hz,
            }),
            t,
        );
    }

    /// The window's squared envelope spectrum, dB, `df_hz` apart from 0 Hz.
    pub fn envelope_spectrum(&self, channel: usize, stamp_ns: u64, df_hz: f64, level_db: &[f32]) {
        if let Some(s) = self.sensor(channel) {
            s.envelope_view.log_json(
                &json!({
                    "f_hz": frequencies(0.0, df_hz, level_db.len()),
                    "level_db": level_db,
                }),
                stamp_ns,
            );
        }
    }

    pub fn alarm(&self, a: &BearingAlarm, d: &DiagnosticArray) {
        let t = stamp(a.header.stamp);
        self.alarm.log_cdr(a, t);
        self.alarm_view.log_json(
            &json!({
                "level": a.level,
                "verdict": a.verdict,
                "fault_class": a.fault_class,
                "indicator_db": a.indicator_db,
                "threshold_db": a.threshold_db,
                "message": a.message,
            }),
            t,
        );
        self.diagnostics.log_cdr(d, stamp(d.header.stamp));
    }
}

/// Niceness added to the view's thread and the server's (the SDK's runtime threads are
/// spawned from it and inherit it): encoding and sending give way to the publishing loop.
const VIEW_NICE: u8 = 5;

/// Messages waiting for the view's thread; past this the newest are dropped (counted), so
/// the publishing loop never waits for the view.
const VIEW_QUEUE: usize = 256;

/// A view served from its own thread: the node hands it messages (a clone, never waiting),
/// the thread encodes them and logs them to the server.
struct Worker<M: Send + 'static> {
    tx: Option<std::sync::mpsc::SyncSender<M>>,
    thread: Option<std::thread::JoinHandle<()>>,
    addr: SocketAddr,
    dropped: Arc<std::sync::atomic::AtomicU64>,
    clients: Arc<std::sync::atomic::AtomicUsize>,
}

impl<M: Send + 'static> Worker<M> {
    fn spawn<V: 'static>(
        start: impl FnOnce() -> Result<(V, SocketAddr), FoxgloveError> + Send + 'static,
        server_of: fn(&V) -> &Server,
        mut apply: impl FnMut(&mut V, M) + Send + 'static,
    ) -> Result<Worker<M>, FoxgloveError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<M>(VIEW_QUEUE);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let clients = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let seen = clients.clone();
        let thread = std::thread::Builder::new()
            .name("foxglove".into())
            .spawn(move || {
                // before the server starts, so that its runtime's threads inherit it
                let _ = super::lower_thread_priority(VIEW_NICE);
                let mut v = match start() {
                    Ok((v, addr)) => {
                        let _ = ready_tx.send(Ok(addr));
                        v
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                while let Ok(m) = rx.recv() {
                    apply(&mut v, m);
                    seen.store(
                        server_of(&v).clients(),
                        std::sync::atomic::Ordering::Relaxed,
                    );
                }
            })
            .map_err(|e| FoxgloveError::Channel {
                topic: "(the view's thread)".into(),
                message: e.to_string(),
            })?;
        let addr = match ready_rx.recv() {
            Ok(Ok(addr)) => addr,
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => {
                let _ = thread.join();
                return Err(FoxgloveError::Channel {
                    topic: "(the view's thread)".into(),
                    message: "it ended before the server started".into(),
                });
            }
        };
        Ok(Worker {
            tx: Some(tx),
            thread: Some(thread),
            addr,
            dropped: Default::default(),
            clients,
        })
    }

    fn send(&self, m: M) {
        if let Some(tx) = &self.tx
            && tx.try_send(m).is_err()
        {
            self.dropped
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    }
}

impl<M: Send + 'static> Drop for Worker<M> {
    fn drop(&mut self) {
        let dropped = self.dropped.load(std::sync::atomic::Ordering::Relaxed);
        if dropped > 0 {
            eprintln!(
                "rigsim: the Foxglove view on {} left out {dropped} messages (its thread was behind; publishing did not wait)",
                self.addr
            );
        }
        // the thread logs what is queued, then stops the server
        self.tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

enum SimItem {
    Accel(usize, AccelBlock),
    Tacho(TachoBlock),
    State(Box<RigState>),
}

/// What `sim` and `replay` publish, served to Foxglove: each sensor's accel (and its
/// envelope view), tacho, state (latched).
pub struct SimView(Worker<SimItem>);

impl SimView {
    /// Connected Foxglove clients (as of the last message the view logged).
    pub fn clients(&self) -> usize {
        self.0.clients.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Serves on `addr` (port 0: any free one; see [`SimView::addr`]); `accel_topics`: the
    /// absolute accel topics, first sensor first.
    pub fn start(
        addr: SocketAddr,
        name: &str,
        namespace: &str,
        accel_topics: &[String],
    ) -> Result<SimView, FoxgloveError> {
        let (name, ns, topics) = (
            name.to_string(),
            namespace.to_string(),
            accel_topics.to_vec(),
        );
        Worker::spawn(
            move || {
                let c = SimChannels::start(addr, &name, &ns, &topics)?;
                let a = c.server.addr();
                Ok((c, a))
            },
            |c: &SimChannels| &c.server,
            |c, m| match m {
                SimItem::Accel(k, b) => c.accel(k, &b),
                SimItem::Tacho(b) => c.tacho(&b),
                SimItem::State(s) => c.state(&s),
            },
        )
        .map(SimView)
    }

    pub fn addr(&self) -> SocketAddr {
        self.0.addr
    }

    /// Messages the view's thread could not take in time (dropped, never waited for).
    pub fn dropped(&self) -> u64 {
        self.0.dropped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Sensor `k`'s block.
    pub fn accel(&self, k: usize, b: &AccelBlock) {
        self.0.send(SimItem::Accel(k, b.clone()));
    }

    pub fn tacho(&self, b: &TachoBlock) {
        self.0.send(SimItem::Tacho(b.clone()));
    }

    pub fn state(&self, s: &RigState) {
        self.0.send(SimItem::State(Box::new(s.clone())));
    }
}

enum DiagItem {
    Sensor(usize, String),
    Accel(usize, AccelBlock),
    Residual(usize, AccelBlock),
    Slice(usize, SpectralSlice),
    Envelope(usize, u64, f64, Vec<f32>),
    Alarm(BearingAlarm, DiagnosticArray),
}

/// What `diag` publishes, served to Foxglove: each sensor's residual (and its envelope
/// view), sc_slice (and as arrays), envelope spectrum, alarm (latched, and as a level),
/// /diagnostics; and the envelope of the accel it receives, so that one connection to the
/// diagnostic node shows input and outputs.
pub struct DiagView(Worker<DiagItem>);

impl DiagView {
    /// Connected Foxglove clients (as of the last message the view logged).
    pub fn clients(&self) -> usize {
        self.0.clients.load(std::sync::atomic::Ordering::Relaxed)
    }

    pub fn start(addr: SocketAddr, name: &str, namespace: &str) -> Result<DiagView, FoxgloveError> {
        let (name, ns) = (name.to_string(), namespace.to_string());
        Worker::spawn(
            move || {
                let c = DiagChannels::start(addr, &name, &ns)?;
                let a = c.server.addr();
                Ok((c, a))
            },
            |c: &DiagChannels| &c.server,
            |c, m| match m {
                DiagItem::Sensor(k, name) => {
                    if let Err(e) = c.add_sensor(k, &name) {
                        eprintln!("rigsim diag: WARNING: the Foxglove view lacks {name}: {e}");
                    }
                }
                DiagItem::Accel(k, b) => c.accel(k, &b),
                DiagItem::Residual(k, r) => c.residual(k, &r),
                DiagItem::Slice(k, s) => c.slice(k, &s),
                DiagItem::Envelope(k, t, df, l) => c.envelope_spectrum(k, t, df, &l),
                DiagItem::Alarm(a, d) => c.alarm(&a, &d),
            },
        )
        .map(DiagView)
    }

    pub fn addr(&self) -> SocketAddr {
        self.0.addr
    }

    pub fn dropped(&self) -> u64 {
        self.0.dropped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// A sensor's channels (its topics named as [`crate::stream::channel_topic`] does).
    pub fn add_sensor(&self, channel: usize, sensor_name: &str) {
        self.0
            .send(DiagItem::Sensor(channel, sensor_name.to_string()));
    }

    /// A block the node received from sensor `channel` (its envelope, for a view of the
    /// input beside the outputs).
    pub fn accel(&self, channel: usize, b: &AccelBlock) {
        self.0.send(DiagItem::Accel(channel, b.clone()));
    }

    pub fn residual(&self, channel: usize, r: &AccelBlock) {
        self.0.send(DiagItem::Residual(channel, r.clone()));
    }

    pub fn slice(&self, channel: usize, s: &SpectralSlice) {
        self.0.send(DiagItem::Slice(channel, s.clone()));
    }

    /// The window's squared envelope spectrum, dB, `df_hz` apart from 0 Hz.
    pub fn envelope_spectrum(&self, channel: usize, stamp_ns: u64, df_hz: f64, level_db: &[f32]) {
        self.0.send(DiagItem::Envelope(
            channel,
            stamp_ns,
            df_hz,
            level_db.to_vec(),
        ));
    }

    pub fn alarm(&self, a: &BearingAlarm, d: &DiagnosticArray) {
        self.0.send(DiagItem::Alarm(a.clone(), d.clone()));
    }
}

/// Says where a view is served (stderr), and that only loopback reaches it unless asked.
pub fn announce(node: &str, addr: SocketAddr) {
    eprintln!(
        "rigsim {node}: Foxglove view on ws://{addr} ({})",
        if addr.ip().is_loopback() {
            "this machine only"
        } else {
            "reachable from the network"
        }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_or_say_what_is_wanted() {
        assert_eq!(
            parse_addr("127.0.0.1:8765"),
            Ok(SocketAddr::from(([127, 0, 0, 1], 8765)))
        );
        assert_eq!(
            parse_addr("9000"),
            Ok(SocketAddr::from(([127, 0, 0, 1], 9000)))
        );
        assert!(parse_addr("[::1]:8765").is_ok());
        for bad in ["localhost", "1.2.3.4", "127.0.0.1:99999", "", "host:80"] {
            let e = parse_addr(bad).expect_err(bad);
            assert!(e.contains("IP:PORT"), "{e}");
        }
    }

    #[test]
    fn a_port_in_use_is_a_clear_error() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
        let addr = taken.local_addr().expect("its address");
        let e = Server::start(addr, "test")
            .err()
            .expect("the port is taken");
        let m = e.to_string();
        assert!(m.contains("in use") && m.contains(&addr.to_string()), "{m}");
    }

    #[test]
    fn view_topics_sit_under_the_namespace() {
        assert_eq!(view_topic("/rig", "/rig/accel"), "/rig/view/accel");
        assert_eq!(
            view_topic("/rig/", "/rig/accel/bearing2"),
            "/rig/view/accel/bearing2"
        );
        assert_eq!(view_topic("/rig", "/diagnostics"), "/rig/view/diagnostics");
    }

    #[test]
    fn the_envelope_holds_every_sample_in_its_buckets() {
        let x: Vec<f32> = (0..4800).map(|i| ((i % 97) as f32) - 48.0).collect();
        let p = envelope_points(1_000_000_000, 48_000.0, &x, ENVELOPE_POINTS_PER_BLOCK);
        assert_eq!(p.len(), ENVELOPE_POINTS_PER_BLOCK);
        let lo = p.iter().map(|q| q.1).fold(f32::INFINITY, f32::min);
        let hi = p.iter().map(|q| q.2).fold(f32::NEG_INFINITY, f32::max);
        assert_eq!((lo, hi), (-48.0, 48.0));
        // the middle of the first bucket of 192 samples: 96 samples after the stamp, 2 ms
        assert_eq!(p[0].0, 1_000_000_000 + 2_000_000);
        assert!(p.windows(2).all(|w| w[1].0 > w[0].0));
        assert!(envelope_points(0, 48_000.0, &[], 25).is_empty());
        assert!(envelope_points(0, f64::NAN, &x, 25).is_empty());
    }
}
