//! `rigsim diag`: the diagnostic node, a thin DDS adapter around [`LiveDiagnosis`]. It
//! subscribes to accel, tacho and state, hands every message to the pure core, and publishes
//! what comes back: residual blocks, spectral slices, alarms (on every change and once a
//! second) and /diagnostics. It waits on the subscriptions (no polling sleep).

use super::{RosError, RosOptions, latched_qos, node, spin, stream_qos, topic};
use crate::diag::live::{Baseline, BaselineError, LiveDiagnosis, LiveOptions, Outputs};
use crate::diag::{Analyzer, Thresholds, assembler::WindowError};
use crate::msgs::{AccelBlock, BearingAlarm, DiagnosticArray, RigState, SpectralSlice, TachoBlock};
use crate::stop::Stop;
use crate::stream;
use std::time::{Duration, Instant};

pub use crate::diag::live::DiagEvent;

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
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DiagError {
    #[error(transparent)]
    Window(#[from] WindowError),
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
}

/// The bag of what the node publishes, one channel per output topic.
struct OutputBag {
    bag: crate::bag::BagWriter,
    residual: u16,
    slice: u16,
    alarm: u16,
    diagnostics: u16,
}

impl OutputBag {
    fn create(path: &std::path::Path, force: bool, opts: &RosOptions) -> Result<Self, DiagError> {
        use crate::bag::{BagWriter, QosProfile};
        let mut bag = BagWriter::create(path, force)?;
        let ns = &opts.namespace;
        let depth = opts.depth as u32;
        Ok(OutputBag {
            residual: bag.add_topic::<AccelBlock>(
                &stream::topic(ns, "residual"),
                QosProfile::stream(depth),
            )?,
            slice: bag.add_topic::<SpectralSlice>(
                &stream::topic(ns, "sc_slice"),
                QosProfile::stream(depth),
            )?,
            alarm: bag
                .add_topic::<BearingAlarm>(&stream::topic(ns, "alarm"), QosProfile::latched())?,
            diagnostics: bag
                .add_topic::<DiagnosticArray>("/diagnostics", QosProfile::stream(depth))?,
            bag,
        })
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
fn rosout_line(e: &DiagEvent) -> Option<(ros2_client::ros2::LogLevel, String)> {
    use ros2_client::ros2::LogLevel::{Info, Warn};
    Some(match e {
        DiagEvent::Alarm {
            verdict,
            level,
            t_s,
            reason,
        } => (
            if *level == 0 { Info } else { Warn },
            format!("alarm {verdict} (level {level}) at t = {t_s:.1} s: {reason}"),
        ),
        DiagEvent::Analysis { .. } => return None,
        DiagEvent::Baseline { source } => (Info, format!("baseline: {source}")),
        other => (
            Warn,
            serde_json::to_string(other).unwrap_or_else(|_| format!("{other:?}")),
        ),
    })
}

/// Runs until `stop`, `seconds` of signal, or the idle timeout; calls `events` for each event.
/// Returns the number of samples received.
pub fn run(
    opts: &DiagOptions,
    stop: &Stop,
    mut events: impl FnMut(&DiagEvent),
) -> Result<u64, DiagError> {
    // everything that can be checked without DDS first
    let mut live_opts = LiveOptions::new(opts.window_s, opts.hop_s)?;
    live_opts.hysteresis = opts.hysteresis;
    live_opts.healthy_s = opts.healthy_s;
    live_opts.hardware_prefix = opts.ros.namespace.clone();
    let baseline = match &opts.baseline_bag {
        Some(p) => {
            let b = Baseline::from_bag(p, &mut Analyzer::new(Thresholds::default()))?;
            events(&DiagEvent::Baseline {
                source: b.source.clone(),
            });
            Some(b)
        }
        None => None,
    };
    let mut core = LiveDiagnosis::<ros2_client::gid::Gid>::new(live_opts, baseline);
    // the recording exists (or its path fails) before the node does
    let mut recorder = match &opts.record {
        Some(p) => Some(OutputBag::create(p, opts.force, &opts.ros)?),
        None => None,
    };

    let ctx = super::context(&opts.ros)?;
    let mut n = node(&ctx, &opts.ros)?;
    let sq = stream_qos(&opts.ros);
    let dds = |e: ros2_client::CreateError| RosError::Dds(format!("{e:?}"));
    let t_accel = topic::<AccelBlock>(&mut n, &stream::accel_topic(0, ""), &sq)?;
    let t_tacho = topic::<TachoBlock>(&mut n, stream::TACHO, &sq)?;
    let t_state = topic::<RigState>(&mut n, stream::STATE, &latched_qos())?;
    let mut s_accel = n
        .create_subscription::<AccelBlock>(&t_accel, None)
        .map_err(dds)?;
    let mut s_tacho = n
        .create_subscription::<TachoBlock>(&t_tacho, None)
        .map_err(dds)?;
    let mut s_state = n
        .create_subscription::<RigState>(&t_state, None)
        .map_err(dds)?;
    let t_res = topic::<AccelBlock>(&mut n, "residual", &sq)?;
    let t_slice = topic::<SpectralSlice>(&mut n, "sc_slice", &sq)?;
    let t_alarm = topic::<BearingAlarm>(&mut n, "alarm", &latched_qos())?;
    let t_diag = topic::<DiagnosticArray>(&mut n, "/diagnostics", &sq)?;
    let p_res = n
        .create_publisher::<AccelBlock>(&t_res, None)
        .map_err(dds)?;
    let p_slice = n
        .create_publisher::<SpectralSlice>(&t_slice, None)
        .map_err(dds)?;
    let p_alarm = n
        .create_publisher::<BearingAlarm>(&t_alarm, None)
        .map_err(dds)?;
    let p_diag = n
        .create_publisher::<DiagnosticArray>(&t_diag, None)
        .map_err(dds)?;
    spin(&mut n)?;
    // every event to the caller, and the ones worth a line to /rosout
    let node = &n;
    let mut events = |e: &DiagEvent| {
        if let Some((level, line)) = rosout_line(e) {
            super::log(node, level, &line);
        }
        events(e);
    };

    // wake on any of the three readers, or every 100 ms to check stop and idleness
    let mut poll = mio::Poll::new().map_err(DiagError::Wait)?;
    let mut wake = mio::Events::with_capacity(8);
    for (k, s) in [
        &mut s_accel as &mut dyn mio::event::Source,
        &mut s_tacho,
        &mut s_state,
    ]
    .into_iter()
    .enumerate()
    {
        poll.registry()
            .register(s, mio::Token(k), mio::Interest::READABLE)
            .map_err(DiagError::Wait)?;
    }

    let mut last_alarm: Option<Instant> = None;
    let mut last_data: Option<Instant> = None;
    let mut publish =
        |o: Outputs, core_events: &mut dyn FnMut(&DiagEvent)| -> Result<(), DiagError> {
            for e in &o.events {
                core_events(e);
            }
            if let Some(r) = o.residual {
                if let Some(rec) = recorder.as_mut() {
                    rec.write(rec.residual, r.header.stamp, &r)?;
                }
                published(p_res.publish(r), "residual")?;
            }
            if let Some(s) = o.slice {
                if let Some(rec) = recorder.as_mut() {
                    rec.write(rec.slice, s.header.stamp, &s)?;
                }
                published(p_slice.publish(s), "sc_slice")?;
            }
            if o.alarm_changed || last_alarm.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                if let Some(rec) = recorder.as_mut() {
                    rec.write(rec.alarm, o.alarm.header.stamp, &o.alarm)?;
                    rec.write(rec.diagnostics, o.diagnostics.header.stamp, &o.diagnostics)?;
                    // a chunk a second: a crash loses at most about that
                    rec.bag.flush()?;
                }
                published(p_alarm.publish(o.alarm), "alarm")?;
                published(p_diag.publish(o.diagnostics), "/diagnostics")?;
                last_alarm = Some(Instant::now());
            }
            Ok(())
        };
    let result: Result<(), DiagError> = (|| {
        loop {
            if stop.is_requested()
                || last_data.is_some_and(|t| t.elapsed().as_secs_f64() > opts.idle_timeout_s)
                || opts.seconds.is_some_and(|s| core.received_s() >= s)
            {
                break;
            }
            match poll.poll(&mut wake, Some(Duration::from_millis(100))) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(DiagError::Wait(e)),
            }
            // readiness is edge-triggered: drain every reader, whichever woke us
            while let Ok(Some((st, _))) = s_state.take() {
                core.on_state(&st);
            }
            while let Ok(Some((t, _))) = s_tacho.take() {
                core.on_tacho(&t);
            }
            while let Ok(Some((a, info))) = s_accel.take() {
                last_data = Some(Instant::now());
                if let Some(e) = core.on_accel(info.publisher_gid(), &a) {
                    events(&e);
                }
                if let Some(e) = core.waiting_for_speed() {
                    events(&e);
                }
            }
            // one analysis per wake-up: a node that fell behind analyses the newest window and
            // skips the hops in between rather than falling further behind
            match core.poll() {
                Some(Ok(o)) => publish(o, &mut events)?,
                Some(Err(e)) => eprintln!("rigsim diag: analysis skipped: {e}"),
                None => {}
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
