//! `rigsim diag`: the diagnostic node, a thin DDS adapter around [`LiveDiagnosis`]. It
//! subscribes to accel, tacho and state, hands every message to the pure core, and publishes
//! what comes back: residual blocks, spectral slices, alarms (on every change and once a
//! second) and /diagnostics. It waits on the subscriptions (no polling sleep).

use super::{RosError, RosOptions, latched_qos, node, spin, stream_qos, topic};
use crate::diag::live::{Baseline, BaselineError, LiveOptions};
use crate::diag::live_rig::{LiveRig, SensorStream};
use crate::diag::{Analyzer, Thresholds, assembler::WindowError};
use crate::msgs::{AccelBlock, BearingAlarm, DiagnosticArray, RigState, SpectralSlice, TachoBlock};
use crate::stop::Stop;
use crate::stream;
use std::time::{Duration, Instant};

pub use crate::diag::live::DiagEvent;
pub use crate::diag::live_rig::RigEvent;

#[derive(Debug, Clone)]
pub struct DiagOptions {
    /// analysis window, seconds (rounded to whole revolutions)
    pub window_s: f64,
    /// new data between analyses, seconds (at most the window)
    pub hop_s: f64,
    /// consecutive windows a new verdict must hold before the alarm changes
    pub hysteresis: u32,
    /// stop after this many seconds of received signal
    pub seconds: Option<f64>,
    /// stop when nothing arrived for this long after data started
    pub idle_timeout_s: f64,
    /// a recording of the good rig to compare with
    pub baseline_bag: Option<std::path::PathBuf>,
    /// or: the first this many seconds of the stream are healthy and become the baseline
    pub healthy_s: Option<f64>,
    pub ros: RosOptions,
    /// record what the node publishes (residual, sc_slice, alarm, /diagnostics) to this bag
    pub record: Option<std::path::PathBuf>,
    /// overwrite an existing recording
    pub force: bool,
    /// analyse only this sensor (by name); None: every sensor of the rig
    pub sensor: Option<String>,
    /// niceness added to the analysis thread (0 to 19; 0 = as the process). The analysis
    /// is the part that may wait: a node that falls behind skips to the newest window,
    /// while a simulator beside it on the machine has deadlines.
    pub analysis_nice: u8,
    /// warn once a localized spall's size interval reaches this width, mm
    pub size_limit_mm: Option<f64>,
}

impl Default for DiagOptions {
    fn default() -> Self {
        DiagOptions {
            window_s: 5.0,
            hop_s: 1.0,
            hysteresis: 2,
            seconds: None,
            idle_timeout_s: f64::INFINITY,
            baseline_bag: None,
            healthy_s: None,
            ros: RosOptions::new("rigsim_diag"),
            record: None,
            force: false,
            sensor: None,
            analysis_nice: 0,
            size_limit_mm: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DiagError {
    #[error(transparent)]
    Window(#[from] WindowError),
    #[error("size limit {0} mm: a spall width must be finite and above 0 mm")]
    SizeLimit(f64),
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error(transparent)]
    Publish(#[from] super::PublishError),
    #[error("waiting on the subscriptions failed: {0}")]
    Wait(std::io::Error),
    #[error(transparent)]
    Record(#[from] crate::bag::BagError),
    #[error(transparent)]
    Foxglove(#[from] super::foxglove::FoxgloveError),
    #[error(
        "{0:.1} s of blocks arrived and not one could be analysed (every block was dropped, \
         as said above): --seconds counts analysable signal, so the run ends here"
    )]
    NothingAnalysable(f64),
}

/// The bag of what the node publishes, one channel per output topic (the sensors'
/// residual and slice topics are added as the sensors appear).
struct OutputBag {
    bag: crate::bag::BagWriter,
    namespace: String,
    depth: u32,
    /// (sensor's channel, residual channel, slice channel)
    per_sensor: Vec<(usize, u16, u16)>,
    alarm: u16,
    diagnostics: u16,
}

impl OutputBag {
    /// The alarm and /diagnostics, then a flush: a chunk a second, so a crash loses at most
    /// about that.
    fn write_alarm(
        &mut self,
        alarm: &BearingAlarm,
        diagnostics: &DiagnosticArray,
    ) -> Result<(), DiagError> {
        self.write(self.alarm, alarm.header.stamp, alarm)?;
        self.write(self.diagnostics, diagnostics.header.stamp, diagnostics)?;
        self.bag.flush()?;
        Ok(())
    }

    fn create(path: &std::path::Path, force: bool, opts: &RosOptions) -> Result<Self, DiagError> {
        use crate::bag::{BagWriter, QosProfile};
        let mut bag = BagWriter::create(path, force)?;
        let ns = &opts.namespace;
        Ok(OutputBag {
            alarm: bag
                .add_topic::<BearingAlarm>(&stream::topic(ns, "alarm"), QosProfile::latched())?,
            diagnostics: bag.add_topic::<DiagnosticArray>(
                "/diagnostics",
                QosProfile::stream(opts.depth as u32),
            )?,
            bag,
            namespace: ns.clone(),
            depth: opts.depth as u32,
            per_sensor: Vec::new(),
        })
    }

    fn add_sensor(&mut self, s: &SensorStream) -> Result<(), DiagError> {
        use crate::bag::QosProfile;
        let t = |base: &str| {
            stream::topic(
                &self.namespace,
                &stream::channel_topic(base, s.channel, &s.name),
            )
        };
        let (tr, ts) = (t("residual"), t("sc_slice"));
        let r = self
            .bag
            .add_topic::<AccelBlock>(&tr, QosProfile::stream(self.depth))?;
        let sl = self
            .bag
            .add_topic::<SpectralSlice>(&ts, QosProfile::stream(self.depth))?;
        self.per_sensor.push((s.channel, r, sl));
        Ok(())
    }

    fn of(&self, channel: usize) -> Option<(u16, u16)> {
        self.per_sensor
            .iter()
            .find(|p| p.0 == channel)
            .map(|p| (p.1, p.2))
    }

    /// Records a message at its header's stamp (the data's time, as the simulator's bags do).
    fn write<T: serde::Serialize>(
        &mut self,
        channel: u16,
        stamp: crate::msgs::Time,
        m: &T,
    ) -> Result<(), DiagError> {
        let t = stamp.to_nanos().max(0) as u64;
        Ok(self.bag.write(channel, t, t, m)?)
    }
}

/// One analysed sensor's subscription and publishers.
struct SensorPorts {
    channel: usize,
    accel_topic: String,
    /// a block with an impossible sample rate was reported (once per topic)
    bad_rate_said: bool,
    accel: ros2_client::Subscription<AccelBlock>,
    residual: ros2_client::Publisher<AccelBlock>,
    slice: ros2_client::Publisher<SpectralSlice>,
    topics: (String, String),
}

fn published<T: std::fmt::Debug>(
    r: Result<(), ros2_client::WriteError<T>>,
    topic: &str,
) -> Result<(), DiagError> {
    r.map_err(|e| {
        DiagError::Publish(super::PublishError {
            topic: topic.into(),
            message: format!("{e:?}"),
        })
    })
}

/// What of the events goes to /rosout, and at which level (analyses are too frequent; the
/// alarm and /diagnostics carry them).
/// Why a block's sample rate cannot be analysed, or None for a rate a DAQ can have (finite,
/// above 0, at most [`crate::config::MAX_SAMPLE_RATE_HZ`]).
fn bad_rate(sample_rate_hz: f64) -> Option<String> {
    let max = crate::config::MAX_SAMPLE_RATE_HZ;
    (!(sample_rate_hz.is_finite() && sample_rate_hz > 0.0 && sample_rate_hz <= max)).then(|| {
        format!(
            "sample_rate_hz = {sample_rate_hz}: a sample rate is a finite number above 0 and at \
             most {max} Hz"
        )
    })
}

/// The event that says, once, that blocks on `topic` are dropped for their sample rate.
fn dropped_for_rate(topic: &str, why: String) -> RigEvent {
    RigEvent {
        sensor: None,
        component: None,
        event: DiagEvent::SensorsIgnored {
            sensors: vec![topic.to_string()],
            reason: format!("blocks on {topic} are dropped, never analysed: {why}"),
        },
    }
}

fn rosout_line(e: &RigEvent) -> Option<(ros2_client::ros2::LogLevel, String)> {
    use ros2_client::ros2::LogLevel::{Info, Warn};
    Some(match &e.event {
        DiagEvent::Alarm {
            verdict,
            level,
            t_s,
            reason,
        } => (
            if *level == 0 { Info } else { Warn },
            match &e.component {
                Some(c) => {
                    format!("alarm {verdict} on {c} (level {level}) at t = {t_s:.1} s: {reason}")
                }
                None => format!("alarm {verdict} (level {level}) at t = {t_s:.1} s: {reason}"),
            },
        ),
        DiagEvent::Analysis { .. } => return None,
        DiagEvent::Baseline { source } => (Info, format!("baseline: {source}")),
        _ => (
            Warn,
            serde_json::to_string(e).unwrap_or_else(|_| format!("{e:?}")),
        ),
    })
}

/// Runs until `stop`, `seconds` of signal, or the idle timeout; calls `events` for each event.
/// Returns the number of samples received (of the first analysed sensor).
pub fn run(
    opts: &DiagOptions,
    stop: &Stop,
    mut events: impl FnMut(&RigEvent),
) -> Result<u64, DiagError> {
    // everything that can be checked without DDS first
    let live_opts = live_options(opts)?;
    let baseline = baseline_of(opts, &mut events)?;
    let mut core = LiveRig::<ros2_client::gid::Gid>::new(live_opts, baseline, opts.sensor.clone());
    // the recording exists (or its path fails) before the node does, and so does the view
    let (mut recorder, view) = outputs(opts)?;

    let ctx = super::context(&opts.ros)?;
    let mut n = node(&ctx, &opts.ros)?;
    let sq = stream_qos(&opts.ros);
    let Endpoints {
        mut s_tacho,
        s_state,
        p_alarm,
        p_diag,
        mut poll,
    } = Endpoints::create(&mut n, &sq)?;
    let mut wake = mio::Events::with_capacity(8);
    // the sensors' ports: the first sensor's now (unless one sensor is asked for), the
    // others as the rig's state names them
    let mut ports = Ports {
        ports: Vec::new(),
        registry: poll.registry().try_clone().map_err(DiagError::Wait)?,
        qos: sq,
    };
    for s in core.streams() {
        ports.open(&mut n, &mut recorder, &view, &s)?;
    }
    spin(&mut n)?;
    // from here this thread analyses; DDS's own threads, spawned above, keep their priority
    // and go on receiving and acknowledging while it waits for a core
    if let Err(e) = super::lower_thread_priority(opts.analysis_nice) {
        eprintln!(
            "rigsim diag: WARNING: the analysis keeps its priority (niceness +{} refused: {e})",
            opts.analysis_nice
        );
    }

    let mut last_alarm: Option<Instant> = None;
    let mut input = Input::default();
    let result: Result<(), DiagError> = (|| {
        loop {
            if stop.is_requested() || opts.seconds.is_some_and(|s| core.received_s() >= s) {
                break;
            }
            if let (Some(s), Some(t)) = (opts.seconds, input.dropped_since)
                && core.received_samples() == 0
                && t.elapsed().as_secs_f64() >= s
            {
                return Err(DiagError::NothingAnalysable(t.elapsed().as_secs_f64()));
            }
            wait_for_input(&mut poll, &mut wake)?;
            // readiness is edge-triggered: drain every reader, whichever woke us
            let mut said: Vec<RigEvent> = Vec::new();
            while let Ok(Some((st, _))) = s_state.take() {
                let (new, ev) = core.on_state(&st);
                said.extend(ev);
                for s in &new {
                    ports.open(&mut n, &mut recorder, &view, s)?;
                }
            }
            input.drain_tacho(&mut s_tacho, &mut core, &mut said);
            input.drain_accel(&mut ports.ports, &mut core, &view, &mut said);
            for e in &said {
                say(&n, &mut events, e);
            }
            // idleness is judged once the readers are drained: an analysis that waited long
            // for a core (a fleet's diags at a lower priority) must not read as a silent
            // stream while its blocks sit in the readers
            if input
                .last_data
                .is_some_and(|t| t.elapsed().as_secs_f64() > opts.idle_timeout_s)
            {
                break;
            }
            // one analysis round per wake-up: a node that fell behind analyses the newest
            // windows and skips the hops in between rather than falling further behind
            let Some(o) = core.poll() else { continue };
            for (sensor, e) in &o.skipped {
                eprintln!("rigsim diag: analysis of sensor {sensor} skipped: {e}");
            }
            for e in &o.events {
                say(&n, &mut events, e);
            }
            publish_sensor_outputs(o.sensors, &ports.ports, &mut recorder, &view)?;
            let Some((alarm, diagnostics)) = o.alarm else {
                continue;
            };
            // on every change, and once a second
            if o.alarm_changed || last_alarm.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                if let Some(rec) = recorder.as_mut() {
                    rec.write_alarm(&alarm, &diagnostics)?;
                }
                if let Some(v) = &view {
                    v.alarm(&alarm, &diagnostics);
                }
                published(p_alarm.publish(alarm), "alarm")?;
                published(p_diag.publish(diagnostics), "/diagnostics")?;
                last_alarm = Some(Instant::now());
            }
        }
        Ok(())
    })();
    // the recording is finished whatever ended the loop
    let finished = recorder.map(|r| r.bag.finish()).transpose();
    result?;
    finished?;
    std::thread::sleep(Duration::from_millis(200));
    Ok(core.received_samples())
}

/// The recording of what the node publishes and the Foxglove view, as asked for.
fn outputs(
    opts: &DiagOptions,
) -> Result<(Option<OutputBag>, Option<super::foxglove::DiagView>), DiagError> {
    let recorder = match &opts.record {
        Some(p) => Some(OutputBag::create(p, opts.force, &opts.ros)?),
        None => None,
    };
    let view = match opts.ros.foxglove {
        Some(addr) => {
            let v = super::foxglove::DiagView::start(addr, "rigsim diag", &opts.ros.namespace)?;
            super::foxglove::announce("diag", v.addr());
            Some(v)
        }
        None => None,
    };
    Ok((recorder, view))
}

/// Waits up to 100 ms for a reader to have data (then the loop checks stop and idleness).
fn wait_for_input(poll: &mut mio::Poll, wake: &mut mio::Events) -> Result<(), DiagError> {
    match poll.poll(wake, Some(Duration::from_millis(100))) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
        Err(e) => Err(DiagError::Wait(e)),
    }
}

/// An event to /rosout (those that say something there) and to the caller.
fn say(n: &ros2_client::Node, events: &mut impl FnMut(&RigEvent), e: &RigEvent) {
    if let Some((level, line)) = rosout_line(e) {
        super::log(n, level, &line);
    }
    events(e);
}

/// A baseline bag, read and analysed, said as an event.
fn baseline_of(
    opts: &DiagOptions,
    events: &mut impl FnMut(&RigEvent),
) -> Result<Option<Baseline>, DiagError> {
    let Some(p) = &opts.baseline_bag else {
        return Ok(None);
    };
    let b = Baseline::from_bag(p, &mut Analyzer::new(Thresholds::default()))?;
    events(&RigEvent {
        sensor: None,
        component: None,
        event: DiagEvent::Baseline {
            source: b.source.clone(),
        },
    });
    Ok(Some(b))
}

/// The node's own readers (tacho, state) and publishers (alarm, /diagnostics), and the
/// poll that wakes the loop on any reader (the readers registered as tokens 0 and 1; the
/// sensors' take 2 on).
struct Endpoints {
    s_tacho: ros2_client::Subscription<TachoBlock>,
    s_state: ros2_client::Subscription<RigState>,
    p_alarm: ros2_client::Publisher<BearingAlarm>,
    p_diag: ros2_client::Publisher<DiagnosticArray>,
    poll: mio::Poll,
}

impl Endpoints {
    fn create(
        n: &mut ros2_client::Node,
        sq: &ros2_client::QosProfile,
    ) -> Result<Endpoints, DiagError> {
        let t_tacho = topic::<TachoBlock>(n, stream::TACHO, sq)?;
        let t_state = topic::<RigState>(n, stream::STATE, &latched_qos())?;
        let mut s_tacho = n
            .create_subscription::<TachoBlock>(&t_tacho, None)
            .map_err(dds)?;
        let mut s_state = n
            .create_subscription::<RigState>(&t_state, None)
            .map_err(dds)?;
        let t_alarm = topic::<BearingAlarm>(n, "alarm", &latched_qos())?;
        let t_diag = topic::<DiagnosticArray>(n, "/diagnostics", sq)?;
        let p_alarm = n
            .create_publisher::<BearingAlarm>(&t_alarm, None)
            .map_err(dds)?;
        let p_diag = n
            .create_publisher::<DiagnosticArray>(&t_diag, None)
            .map_err(dds)?;
        // wake on any reader, or every 100 ms to check stop and idleness
        let poll = mio::Poll::new().map_err(DiagError::Wait)?;
        for (k, s) in [&mut s_tacho as &mut dyn mio::event::Source, &mut s_state]
            .into_iter()
            .enumerate()
        {
            poll.registry()
                .register(s, mio::Token(k), mio::Interest::READABLE)
                .map_err(DiagError::Wait)?;
        }
        Ok(Endpoints {
            s_tacho,
            s_state,
            p_alarm,
            p_diag,
            poll,
        })
    }
}

fn dds(e: ros2_client::CreateError) -> RosError {
    RosError::Dds(format!("{e:?}"))
}

/// The live diagnosis's options from the node's, checked.
fn live_options(opts: &DiagOptions) -> Result<LiveOptions, DiagError> {
    let mut live_opts = LiveOptions::new(opts.window_s, opts.hop_s)?;
    live_opts.hysteresis = opts.hysteresis;
    live_opts.healthy_s = opts.healthy_s;
    live_opts.hardware_prefix = opts.ros.namespace.clone();
    live_opts.size_limit_m = match opts.size_limit_mm {
        Some(l) if !(l.is_finite() && l > 0.0) => {
            return Err(DiagError::SizeLimit(l));
        }
        l => l.map(|mm| mm * 1e-3),
    };
    Ok(live_opts)
}

/// The sensors' ports: each sensor's accel reader (registered to wake the loop) and its
/// residual and slice publishers.
struct Ports {
    ports: Vec<SensorPorts>,
    registry: mio::Registry,
    qos: ros2_client::QosProfile,
}

impl Ports {
    /// Opens the ports of sensor `s`, its recording channels and its view channels.
    fn open(
        &mut self,
        n: &mut ros2_client::Node,
        recorder: &mut Option<OutputBag>,
        view: &Option<super::foxglove::DiagView>,
        s: &SensorStream,
    ) -> Result<(), DiagError> {
        let sq = &self.qos;
        let t = |base: &str| stream::channel_topic(base, s.channel, &s.name);
        let (tr, ts) = (t("residual"), t("sc_slice"));
        let t_accel = topic::<AccelBlock>(n, &s.accel_topic, sq)?;
        let t_res = topic::<AccelBlock>(n, &tr, sq)?;
        let t_slice = topic::<SpectralSlice>(n, &ts, sq)?;
        let mut accel = n
            .create_subscription::<AccelBlock>(&t_accel, None)
            .map_err(dds)?;
        self.registry
            .register(
                &mut accel,
                mio::Token(2 + self.ports.len()),
                mio::Interest::READABLE,
            )
            .map_err(DiagError::Wait)?;
        self.ports.push(SensorPorts {
            channel: s.channel,
            accel_topic: s.accel_topic.clone(),
            bad_rate_said: false,
            accel,
            residual: n
                .create_publisher::<AccelBlock>(&t_res, None)
                .map_err(dds)?,
            slice: n
                .create_publisher::<SpectralSlice>(&t_slice, None)
                .map_err(dds)?,
            topics: (tr, ts),
        });
        if let Some(rec) = recorder.as_mut() {
            rec.add_sensor(s)?;
        }
        if let Some(v) = view {
            v.add_sensor(s.channel, &s.name);
        }
        Ok(())
    }
}

/// What the loop knows of its input: when data last came, whether the tacho's bad rate
/// was said, and when the first dropped block came while nothing analysable has (a
/// stream of nothing but dropped blocks ends after --seconds of them, wall time: their
/// rate is unknown).
#[derive(Default)]
struct Input {
    last_data: Option<Instant>,
    tacho_bad_rate_said: bool,
    dropped_since: Option<Instant>,
}

impl Input {
    fn drain_tacho(
        &mut self,
        s_tacho: &mut ros2_client::Subscription<TachoBlock>,
        core: &mut LiveRig<ros2_client::gid::Gid>,
        said: &mut Vec<RigEvent>,
    ) {
        while let Ok(Some((t, _))) = s_tacho.take() {
            if let Some(why) = bad_rate(t.sample_rate_hz) {
                self.dropped_since.get_or_insert_with(Instant::now);
                if !self.tacho_bad_rate_said {
                    self.tacho_bad_rate_said = true;
                    said.push(dropped_for_rate(stream::TACHO, why));
                }
                continue;
            }
            core.on_tacho(&t);
        }
    }

    fn drain_accel(
        &mut self,
        ports: &mut [SensorPorts],
        core: &mut LiveRig<ros2_client::gid::Gid>,
        view: &Option<super::foxglove::DiagView>,
        said: &mut Vec<RigEvent>,
    ) {
        for p in ports {
            while let Ok(Some((a, info))) = p.accel.take() {
                self.last_data = Some(Instant::now());
                if let Some(why) = bad_rate(a.sample_rate_hz) {
                    self.dropped_since.get_or_insert_with(Instant::now);
                    if !p.bad_rate_said {
                        p.bad_rate_said = true;
                        said.push(dropped_for_rate(&p.accel_topic, why));
                    }
                    continue;
                }
                if let Some(v) = view {
                    v.accel(p.channel, &a);
                }
                said.extend(core.on_accel(p.channel, info.publisher_gid(), &a));
                said.extend(core.waiting_for_speed());
            }
        }
    }
}

/// Each sensor's residual and slice: shown, recorded, then published on its topics.
fn publish_sensor_outputs(
    sensors: Vec<crate::diag::live_rig::SensorOutputs>,
    ports: &[SensorPorts],
    recorder: &mut Option<OutputBag>,
    view: &Option<super::foxglove::DiagView>,
) -> Result<(), DiagError> {
    for out in sensors {
        let Some(p) = ports.iter().find(|p| p.channel == out.channel) else {
            continue;
        };
        let channels = recorder.as_ref().and_then(|r| r.of(out.channel));
        if let Some(v) = &view {
            if let Some(r) = &out.residual {
                v.residual(out.channel, r);
            }
            if let Some(sl) = &out.slice {
                v.slice(out.channel, sl);
            }
            if let Some(e) = &out.envelope {
                let t = e.stamp.to_nanos().max(0) as u64;
                v.envelope_spectrum(out.channel, t, e.df_hz, &e.level_db);
            }
        }
        if let Some(r) = out.residual {
            if let (Some(rec), Some((c, _))) = (recorder.as_mut(), channels) {
                rec.write(c, r.header.stamp, &r)?;
            }
            published(p.residual.publish(r), &p.topics.0)?;
        }
        if let Some(sl) = out.slice {
            if let (Some(rec), Some((_, c))) = (recorder.as_mut(), channels) {
                rec.write(c, sl.header.stamp, &sl)?;
            }
            published(p.slice.publish(sl), &p.topics.1)?;
        }
    }
    Ok(())
}
