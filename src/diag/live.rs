//! The diagnostic node's work without DDS: messages in (state, tacho, accel with their
//! publisher), events and output messages out. The ROS adapter (`ros::diag`) only moves
//! messages between this and the topics.

use super::assembler::{Continuity, StreamAssembler, Window, WindowError, WindowSpec};
use super::input::{Assembled, InputError, check_baseline};
use super::speed::SpeedEstimator;
use super::{AlarmState, Analysis, Analyzer, Monitor, Signal, Thresholds, Verdict, compare};
use crate::config::RigConfig;
use crate::dsp::DspError;
use crate::dsp::db::power_db;
use crate::machine::Machine;
use crate::msgs::{
    AccelBlock, BearingAlarm, DiagnosticArray, DiagnosticStatus, Header, KeyValue, RigState,
    SpectralSlice, TachoBlock, Time,
};

/// What the node reports to its caller (one line of JSON each on stdout from the CLI).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum DiagEvent {
    Alarm {
        verdict: Verdict,
        level: u8,
        /// stream time of the end of the window, s
        t_s: f64,
        reason: String,
    },
    Gap {
        expected: u64,
        got: u64,
    },
    Restart {
        expected: u64,
        got: u64,
    },
    Duplicate {
        first_sample_index: u64,
    },
    Analysis {
        verdict: Verdict,
        t_s: f64,
        /// dB against the baseline at alpha = shaft speed, residual, below / above 5 kHz
        #[serde(skip_serializing_if = "Option::is_none")]
        residual_shaft_db: Option<[f64; 2]>,
    },
    Baseline {
        source: String,
    },
    /// the baseline is of another operating point than the stream: not compared with
    BaselineRejected {
        reason: String,
    },
    /// a window that cannot be diagnosed (non-finite, stuck or clipped samples)
    InvalidData {
        t_s: f64,
        reason: String,
    },
    /// a window's worth of signal arrived but neither a RigState nor enough tacho pulses to
    /// know the shaft speed: nothing is analysed until one comes (said once)
    NoSpeed {
        received_s: f64,
    },
    /// blocks of an earlier publisher still arrive and are ignored (two simulators on one
    /// namespace?); said once per publisher
    IgnoredPublisher {
        first_sample_index: u64,
    },
    /// sensors of the rig that are not analysed, and why (said once)
    SensorsIgnored {
        sensors: Vec<String>,
        reason: String,
    },
    /// the rig's state carries a machine description that cannot be used: the machine
    /// known before stands (said once per state)
    MachineRejected {
        reason: String,
    },
    /// a localized spall's size interval reached `--size-limit-mm` (said once)
    SizeLimit {
        t_s: f64,
        message: String,
    },
}

impl From<Continuity> for DiagEvent {
    fn from(c: Continuity) -> Self {
        match c {
            Continuity::Gap { expected, got } => DiagEvent::Gap { expected, got },
            Continuity::Restart { expected, got } => DiagEvent::Restart { expected, got },
            Continuity::Duplicate { first_sample_index } => {
                DiagEvent::Duplicate { first_sample_index }
            }
            Continuity::Ignored { first_sample_index } => {
                DiagEvent::IgnoredPublisher { first_sample_index }
            }
        }
    }
}

/// How the live diagnosis is set up.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    pub window: WindowSpec,
    pub hysteresis: u32,
    /// the first this many seconds of the stream are healthy and become the baseline
    pub healthy_s: Option<f64>,
    /// `hardware_id` prefix of /diagnostics (the namespace)
    pub hardware_prefix: String,
    /// warn once a localized spall's size interval reaches this width, m
    pub size_limit_m: Option<f64>,
}

impl LiveOptions {
    pub fn new(window_s: f64, hop_s: f64) -> Result<Self, WindowError> {
        Ok(LiveOptions {
            window: WindowSpec::new(window_s, hop_s)?,
            hysteresis: 2,
            healthy_s: None,
            hardware_prefix: "/rig".into(),
            size_limit_m: None,
        })
    }
}

/// What the analysis of a window found, for comparing channels.
#[derive(Debug, Clone)]
pub struct Analysed {
    pub verdict: Verdict,
    pub reason: String,
    pub findings: Vec<super::LocalFinding>,
    pub indicators: super::Indicators,
    pub gear_masked: Vec<super::MaskedGear>,
}

/// The messages of one analysed window.
#[derive(Debug, Clone)]
pub struct Outputs {
    /// None for a window that could not be analysed
    pub analysed: Option<Analysed>,
    pub events: Vec<DiagEvent>,
    /// the newest hop of the residual (None for a window that could not be analysed)
    pub residual: Option<AccelBlock>,
    pub slice: Option<SpectralSlice>,
    /// the window's squared envelope spectrum, for a live view (None when not analysed)
    pub envelope: Option<EnvelopeView>,
    pub alarm: BearingAlarm,
    pub diagnostics: DiagnosticArray,
    /// the alarm changed with this window (publish it now, whatever the rate limit)
    pub alarm_changed: bool,
}

/// How far up a live view's envelope spectrum goes, Hz: the bearing and gear lines and
/// their first harmonics.
pub const ENVELOPE_VIEW_HZ: f64 = 1000.0;

/// A window's squared envelope spectrum (of the residual, in the band the analysis chose),
/// dB, from 0 Hz in steps of `df_hz` up to [`ENVELOPE_VIEW_HZ`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeView {
    pub stamp: Time,
    pub df_hz: f64,
    pub level_db: Vec<f32>,
}

/// A baseline recording, assembled and analysed, waiting to be checked against the stream.
#[derive(Debug, Clone)]
pub struct Baseline {
    pub source: String,
    pub signal: Signal,
    pub analysis: Analysis,
}

/// A baseline that cannot be used, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error("baseline {path}: {source}")]
    Bag {
        path: String,
        source: crate::bag::BagError,
    },
    #[error("baseline: {0}")]
    Input(#[from] InputError),
    #[error("baseline {path}: analysis failed: {source}")]
    Analysis { path: String, source: DspError },
}

/// The machine a state describes: its description, else its simulator configuration's;
/// None when it holds neither (the caller keeps what it had), and an error naming why when
/// its description cannot be used.
pub fn machine_of_state(st: &RigState) -> Result<Option<Machine>, String> {
    if !st.machine_toml.is_empty() {
        return Machine::from_toml(&st.machine_toml)
            .map(Some)
            .map_err(|e| e.to_string());
    }
    Ok(toml::from_str::<RigConfig>(&st.config_toml)
        .ok()
        .map(|c| Machine::of_config(&c)))
}

impl Baseline {
    /// Reads and analyses a baseline bag with the checks `diagnose` applies.
    pub fn from_bag(
        path: &std::path::Path,
        analyzer: &mut Analyzer,
    ) -> Result<Self, BaselineError> {
        let what = path.display().to_string();
        let limits = crate::bag::read::ReadLimits {
            max_accel_s: Some(super::pipeline::MAX_DIAGNOSE_S),
        };
        let rec = crate::bag::read::read_recording_with(path, limits).map_err(|source| {
            BaselineError::Bag {
                path: what.clone(),
                source,
            }
        })?;
        let Assembled {
            signal, problem, ..
        } = super::input::assemble(&rec, &what, super::min_samples)?;
        if let Some(problem) = problem {
            return Err(InputError::InvalidBaseline { what, problem }.into());
        }
        let analysis = analyzer
            .analyse(&signal)
            .map_err(|source| BaselineError::Analysis {
                path: what.clone(),
                source,
            })?;
        Ok(Baseline {
            source: what,
            signal,
            analysis,
        })
    }
}

/// The live diagnosis of one stream. `S` identifies a publisher.
pub struct LiveDiagnosis<S> {
    opts: LiveOptions,
    assembler: StreamAssembler<S>,
    speed: SpeedEstimator,
    analyzer: Analyzer,
    monitor: Monitor,
    baseline: Option<Baseline>,
    /// a baseline not yet checked against the stream's operating point
    baseline_checked: bool,
    /// the machine its state described (the UNSW rig until a state comes)
    machine: Machine,
    /// the speed an imported recording declared: used while no tacho says it
    declared_speed_hz: Option<f64>,
    /// the stream is a measured recording's (its state says `import`): no spall size
    measured: bool,
    bearing: u8,
    /// the sensor's name and its bearing (None: the casing), when the caller set them
    sensor: Option<(String, Option<usize>)>,
    frame_id: String,
    last_stamp: Time,
    no_speed_reported: bool,
    /// tacho pulses from the oldest window still to come on, for the angle-domain path
    pulses: std::collections::VecDeque<f64>,
    pulses_per_rev: u32,
    /// one resampler, prepared once
    order: crate::dsp::order::OrderResampler,
    /// the spall's size over the windows
    size_trend: super::size_trend::SizeTrend,
}

impl<S: Clone + Eq + std::hash::Hash> LiveDiagnosis<S> {
    pub fn new(opts: LiveOptions, baseline: Option<Baseline>) -> Self {
        let th = Thresholds::default();
        LiveDiagnosis {
            assembler: StreamAssembler::new(opts.window),
            monitor: Monitor::new(opts.hysteresis, th),
            analyzer: Analyzer::new(th),
            speed: SpeedEstimator::new(),
            baseline,
            baseline_checked: false,
            machine: Machine::of_config(&RigConfig::default()),
            declared_speed_hz: None,
            measured: false,
            bearing: 1,
            sensor: None,
            frame_id: String::new(),
            last_stamp: Time::default(),
            no_speed_reported: false,
            pulses: Default::default(),
            pulses_per_rev: 1,
            order: crate::dsp::order::OrderResampler::new(),
            size_trend: super::size_trend::SizeTrend::new(
                opts.size_limit_m,
                opts.window.window_s(),
                opts.window.hop_s(),
            ),
            opts,
        }
    }

    /// Seconds of signal accepted so far.
    pub fn received_s(&self) -> f64 {
        let fs = self.assembler.sample_rate_hz();
        if fs > 0.0 {
            self.assembler.received() as f64 / fs
        } else {
            0.0
        }
    }
    pub fn received_samples(&self) -> u64 {
        self.assembler.received()
    }

    /// The rig's state: its machine (the bearings' orders, the gears) and the sensor's
    /// bearing; the speed only where an imported recording declared it (a simulator's
    /// set point is never used: its speed comes from the tacho).
    pub fn on_state(&mut self, st: &RigState) {
        self.declared_speed_hz = super::input::declared_speed_hz(st);
        self.measured = st.cause == super::input::IMPORT_CAUSE;
        match machine_of_state(st) {
            Ok(Some(m)) => self.on_machine(&m),
            Ok(None) => self.bearing = st.fault_bearing,
            // the rig's node says so (LiveRig::on_state); the machine known before stands
            Err(_) => {}
        }
    }

    /// The machine (from the rig's state).
    pub fn on_machine(&mut self, m: &Machine) {
        self.machine = m.clone();
        let first = m.sensors.first().map(|s| s.name.as_str()).unwrap_or("");
        self.bearing = m.sensor_bearing(first) as u8;
        if let Some((_, Some(b))) = &self.sensor {
            self.bearing = *b as u8;
        }
    }

    /// Names the stream's sensor and the bearing it sits on (None: the casing): its
    /// /diagnostics status is then `rigsim_diag: <name>` with hardware id `<ns>/<name>`.
    pub fn set_sensor(&mut self, name: &str, bearing: Option<usize>) {
        if let Some(b) = bearing {
            self.bearing = b as u8;
        }
        self.sensor = Some((name.to_string(), bearing));
    }

    pub fn on_tacho(&mut self, t: &TachoBlock) {
        if t.pulses_per_rev != self.pulses_per_rev {
            self.pulses.clear();
            self.pulses_per_rev = t.pulses_per_rev.max(1);
        }
        let last = self.pulses.back().copied().unwrap_or(f64::NEG_INFINITY);
        self.pulses.extend(
            t.pulse_sample_positions
                .iter()
                .copied()
                .filter(|p| p.is_finite() && *p > last),
        );
        // bounded whatever the stream does: an hour of pulses at 60 Hz
        while self.pulses.len() > 216_000 {
            self.pulses.pop_front();
        }
        self.speed.push_tacho(
            t.sample_rate_hz,
            t.pulses_per_rev,
            &t.pulse_sample_positions,
        );
    }

    /// One accel block from publisher `source`; returns a break in continuity, if any.
    pub fn on_accel(&mut self, source: S, a: &AccelBlock) -> Option<DiagEvent> {
        let accepted = self.assembler.accepts(&source);
        let c = self
            .assembler
            .push(source, a.first_sample_index, a.sample_rate_hz, &a.samples);
        if matches!(c, Some(Continuity::Restart { .. })) {
            self.speed.restart();
            self.pulses.clear();
        }
        if accepted && !matches!(c, Some(Continuity::Duplicate { .. })) {
            self.frame_id = a.header.frame_id.clone();
            self.last_stamp = a.header.stamp;
        }
        c.map(DiagEvent::from)
    }

    /// Once, when a window's worth of signal has come without any way to know the speed.
    pub fn waiting_for_speed(&mut self) -> Option<DiagEvent> {
        let waiting =
            self.shaft_speed_hz().is_none() && self.received_s() >= self.opts.window.window_s();
        if waiting && !self.no_speed_reported {
            self.no_speed_reported = true;
            return Some(DiagEvent::NoSpeed {
                received_s: self.received_s(),
            });
        }
        None
    }

    /// The tacho's recent speed, else the declared one.
    fn shaft_speed_hz(&self) -> Option<f64> {
        self.speed.shaft_speed_hz().or(self.declared_speed_hz)
    }

    /// Analyses the next window when one is ready.
    pub fn poll(&mut self) -> Option<Result<Outputs, DspError>> {
        let shaft = self.shaft_speed_hz()?;
        let w = self.assembler.next_window(shaft)?;
        Some(self.analyse(w, shaft))
    }

    /// The alarm and the /diagnostics status of a window, with its key/values.
    fn alarm_messages(
        &self,
        st: &super::AlarmState,
        (first_sample_index, samples): (u64, usize),
        values: Vec<KeyValue>,
    ) -> (BearingAlarm, DiagnosticArray) {
        let header = Header {
            stamp: self.last_stamp,
            frame_id: self.frame_id.clone(),
        };
        let (level, bearing) = (st.verdict.alarm_level(), self.bearing);
        let alarm = BearingAlarm {
            header: header.clone(),
            level,
            bearing,
            fault_class: st.verdict.class().as_str().into(),
            verdict: st.verdict.as_str().into(),
            indicator_db: st.indicator_db,
            threshold_db: st.threshold_db,
            window_first_sample_index: first_sample_index,
            window_samples: samples as u64,
            message: st.message.clone(),
        };
        let diagnostics = DiagnosticArray {
            header,
            status: vec![DiagnosticStatus {
                level,
                name: match &self.sensor {
                    Some((s, _)) => format!("rigsim_diag: {s}"),
                    None => format!("rigsim_diag: bearing {bearing}"),
                },
                message: format!("{}: {}", st.verdict, st.message),
                hardware_id: match &self.sensor {
                    Some((s, _)) => format!("{}/{s}", self.opts.hardware_prefix),
                    None => format!("{}/bearing{bearing}", self.opts.hardware_prefix),
                },
                values,
            }],
        };
        (alarm, diagnostics)
    }

    /// The alarm and /diagnostics of a window that cannot be analysed.
    fn invalid(&mut self, w: &Window, problem: super::quality::Problem) -> Outputs {
        let reason = problem.to_string();
        let st = self.monitor.feed_invalid(&reason);
        let mut events = vec![DiagEvent::InvalidData {
            t_s: w.end_s(),
            reason,
        }];
        if st.changed {
            events.push(DiagEvent::Alarm {
                verdict: st.verdict,
                level: st.verdict.alarm_level(),
                t_s: w.end_s(),
                reason: st.message.clone(),
            });
        }
        let values = vec![KeyValue {
            key: "verdict".into(),
            value: st.verdict.as_str().into(),
        }];
        let (alarm, diagnostics) =
            self.alarm_messages(&st, (w.first_sample_index, w.samples.len()), values);
        Outputs {
            analysed: None,
            events,
            residual: None,
            slice: None,
            envelope: None,
            alarm,
            diagnostics,
            alarm_changed: st.changed,
        }
    }

    /// The spall size key/values of analysis `a` (of a signal at `rate` Hz, the shaft at
    /// `shaft` Hz) of the window ending at `t_end`: the window's estimate, and the trend
    /// over the windows. Returns the limit warning when this window gives it.
    fn size_values(
        &mut self,
        a: &Analysis,
        (rate, shaft): (f64, f64),
        t_end: f64,
        values: &mut Vec<KeyValue>,
    ) -> Option<String> {
        if !matches!(
            a.verdict,
            Verdict::InnerLocalized | Verdict::OuterLocalized | Verdict::BallLocalized
        ) {
            return None;
        }
        let g = super::size::geometry_of(&self.machine, self.bearing as usize);
        let res = &a.separation.residual[a.separation.valid_from..];
        let window_s = res.len() as f64 / rate;
        let s = super::size::estimate(
            self.analyzer.plans(),
            res,
            rate,
            shaft * g.as_ref().map_or(1.0, |g| g.1),
            a.verdict,
            g.as_ref().map(|g| &g.0),
        )
        .withheld_if_measured(self.measured);
        let mm = |v: f64| format!("{:.3}", v * 1e3);
        match (s.size_m, s.size_interval_m) {
            (Some(w), Some([lo, hi])) => {
                values.push(kv("spall_size_mm", mm(w)));
                values.push(kv("spall_size_low_mm", mm(lo)));
                values.push(kv("spall_size_high_mm", mm(hi)));
            }
            _ => {
                values.push(kv("spall_size_mm", "none".into()));
                values.push(kv(
                    "spall_size_reason",
                    s.reason.clone().unwrap_or_default(),
                ));
            }
        }
        let u = self.size_trend.push(t_end, window_s, &s);
        if let Some(t) = u.trend {
            let per_h = |v: f64| format!("{:.3}", v * 1e3 * 3600.0);
            values.push(kv("spall_growth_mm_per_h", per_h(t.rate_m_per_s)));
            values.push(kv(
                "spall_growth_low_mm_per_h",
                per_h(t.rate_interval_m_per_s[0]),
            ));
            values.push(kv(
                "spall_growth_high_mm_per_h",
                per_h(t.rate_interval_m_per_s[1]),
            ));
            values.push(kv("spall_size_trend_mm", mm(t.size_now_m)));
            if let Some(l) = self.opts.size_limit_m {
                values.push(kv("spall_size_limit_mm", mm(l)));
                values.push(kv(
                    "spall_time_to_limit_s",
                    t.time_to_limit_s
                        .map_or("never (not growing)".into(), |v| format!("{v:.1}")),
                ));
            }
        }
        u.warning
    }

    fn analyse(&mut self, w: Window, shaft: f64) -> Result<Outputs, DspError> {
        let speed_source = if self.speed.shaft_speed_hz().is_some() {
            "tacho"
        } else {
            "declared speed"
        };
        let fs = w.sample_rate_hz;
        let t_end = w.end_s();
        if let Some(p) = super::quality::assess(&w.samples, w.first_sample_index, fs) {
            return Ok(self.invalid(&w, p));
        }
        let (first_index, hop, window_len) = (w.first_sample_index, w.hop, w.samples.len());
        let (sig, angle) = self.window_signal(w.samples, first_index, fs, shaft);
        let (rate, shaft) = (sig.sample_rate_hz, sig.shaft_speed_hz);
        let mut events = Vec::new();
        self.check_baseline_once(&sig, &mut events);
        let a = self.analyzer.analyse(&sig)?;
        self.take_healthy_baseline(&sig, &a, t_end, &mut events);
        let base = self.baseline.as_ref().map(|b| &b.analysis);
        let cmp = base.map(|b| compare(&a, b, fs));
        events.push(DiagEvent::Analysis {
            verdict: a.verdict,
            t_s: t_end,
            residual_shaft_db: cmp.as_ref().map(|c| {
                [
                    c.residual_shaft_below_5khz_db,
                    c.residual_shaft_above_5khz_db,
                ]
            }),
        });
        let alarm_state = self.monitor.feed(&a);
        let level = alarm_state.verdict.alarm_level();
        if alarm_state.changed {
            events.push(DiagEvent::Alarm {
                verdict: alarm_state.verdict,
                level,
                t_s: t_end,
                reason: a.reason.clone(),
            });
        }
        let header = Header {
            stamp: self.last_stamp,
            frame_id: self.frame_id.clone(),
        };
        let r = &a.separation.residual;
        let hop = hop.min(r.len());
        // the residual block is a stretch of the time stream: on the angle path there is none
        let residual = (!angle).then(|| AccelBlock {
            header: header.clone(),
            first_sample_index: first_index + (r.len() - hop) as u64,
            sample_rate_hz: fs,
            unit: crate::stream::ACCEL_UNIT.into(),
            samples: r[r.len() - hop..].iter().map(|&v| v as f32).collect(),
        });
        let slice = sc_slice(header, &a, base);
        let window_s = window_len as f64 / fs;
        let mut values =
            self.indicator_values(&a, &alarm_state, (window_s, shaft, angle), speed_source);
        if let Some(c) = &cmp {
            values.extend(baseline_values(c));
        }
        let size_warning = self.size_values(&a, (rate, shaft), t_end, &mut values);
        if let Some(m) = &size_warning {
            events.push(DiagEvent::SizeLimit {
                t_s: t_end,
                message: m.clone(),
            });
        }
        let (mut alarm, mut diagnostics) =
            self.alarm_messages(&alarm_state, (first_index, window_len), values);
        if self.size_trend.warned() {
            for st in &mut diagnostics.status {
                st.level = st.level.max(DiagnosticStatus::WARN);
                st.message += "; WARN: the spall's size interval reached the size limit";
            }
        }
        alarm.message = format!(
            "{}; shaft {shaft:.2} Hz from the {speed_source}, {} path",
            alarm.message,
            if angle { "angle-domain" } else { "stationary" }
        );
        Ok(Outputs {
            analysed: Some(Analysed {
                verdict: a.verdict,
                reason: a.reason.clone(),
                findings: a.findings.clone(),
                indicators: a.indicators.clone(),
                gear_masked: a.gear_masked.clone(),
            }),
            events,
            residual,
            slice: Some(slice),
            envelope: (a.ses_df_hz > 0.0).then(|| EnvelopeView {
                stamp: self.last_stamp,
                df_hz: a.ses_df_hz,
                level_db: a
                    .ses
                    .iter()
                    .take((ENVELOPE_VIEW_HZ / a.ses_df_hz) as usize + 1)
                    .map(|&v| power_db(v) as f32)
                    .collect(),
            }),
            alarm,
            diagnostics,
            alarm_changed: alarm_state.changed,
        })
    }

    /// The window's signal at its speed, from its own tacho pulses; where the speed varies,
    /// resampled to uniform shaft angle (as `diagnose` does). True on the angle path.
    fn window_signal(
        &mut self,
        samples: Vec<f64>,
        first_index: u64,
        fs: f64,
        shaft: f64,
    ) -> (Signal, bool) {
        let first = first_index as f64;
        let end = first + samples.len() as f64;
        while self.pulses.front().is_some_and(|&p| p < first) {
            self.pulses.pop_front();
        }
        let pulses: Vec<f64> = self
            .pulses
            .iter()
            .take_while(|&&p| p < end)
            .map(|p| p - first)
            .collect();
        let prepared =
            super::speed::prepare(samples, &pulses, fs, self.pulses_per_rev, &self.order);
        let (samples, rate, shaft, band_top, angle) = match prepared {
            Ok(p) => (
                p.samples,
                p.sample_rate_hz,
                p.shaft_speed_hz,
                p.band_top_hz,
                p.report.path == super::speed::SpeedPath::AngleDomain,
            ),
            // too few pulses in the window: the stream's recent speed, in time
            Err(samples) => (samples, fs, shaft, None, false),
        };
        let sig = Signal {
            samples,
            sample_rate_hz: rate,
            shaft_speed_hz: shaft,
            band_top_hz: band_top,
            orders: self.machine.bearing_orders(self.bearing as usize),
            gears: self.machine.gears(),
        };
        (sig, angle)
    }

    /// A baseline given at the start is checked against the first window once; one that
    /// does not match is said and dropped.
    fn check_baseline_once(&mut self, sig: &Signal, events: &mut Vec<DiagEvent>) {
        if self.baseline_checked {
            return;
        }
        self.baseline_checked = true;
        if let Some(b) = &self.baseline
            && let Err(e) = check_baseline(sig, &b.signal)
        {
            events.push(DiagEvent::BaselineRejected {
                reason: format!("{}: {e}", b.source),
            });
            self.baseline = None;
        }
    }

    /// The first window that ends within the healthy span becomes the baseline.
    fn take_healthy_baseline(
        &mut self,
        sig: &Signal,
        a: &Analysis,
        t_end: f64,
        events: &mut Vec<DiagEvent>,
    ) {
        if self.baseline.is_none() && self.opts.healthy_s.is_some_and(|h| t_end <= h) {
            let source = format!("stream up to {t_end:.1} s");
            events.push(DiagEvent::Baseline {
                source: source.clone(),
            });
            self.baseline = Some(Baseline {
                source,
                signal: sig.clone(),
                analysis: a.clone(),
            });
        }
    }

    /// The window's indicators as /diagnostics key/values: (window_s, shaft Hz, angle path).
    fn indicator_values(
        &self,
        a: &Analysis,
        alarm_state: &AlarmState,
        (window_s, shaft, angle): (f64, f64, bool),
        speed_source: &str,
    ) -> Vec<KeyValue> {
        let ind = &a.indicators;
        let mut values = vec![
            kv("verdict", alarm_state.verdict.as_str().into()),
            kv(
                "residual_kurtosis",
                format!("{:.3}", ind.residual_local_kurtosis),
            ),
            kv("ses_ratio_bpfi", format!("{:.2}", ind.ses_ratio_bpfi)),
            kv("ses_ratio_bpfo", format!("{:.2}", ind.ses_ratio_bpfo)),
            kv("ses_ratio_2bsf", format!("{:.2}", ind.ses_ratio_2bsf)),
            kv("coherence_ratio", format!("{:.2}", ind.coherence_ratio)),
            kv(
                "confidence",
                super::confidence(a.verdict, ind, self.analyzer.thresholds())
                    .level
                    .into(),
            ),
            kv("window_s", format!("{window_s:.2}")),
            kv("shaft_speed_hz", format!("{shaft:.3}")),
            kv("speed_source", speed_source.into()),
            kv(
                "speed_path",
                if angle { "angle-domain" } else { "stationary" }.into(),
            ),
        ];
        if ind.pinion.is_some() {
            // whether the gears could be checked beside this window's bearing finding
            let check = if a.gear_masked.is_empty() {
                "checked".to_string()
            } else {
                a.gear_masked
                    .iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join("; ")
            };
            values.push(kv("gear_check", check));
        } else if self.machine.gears().is_none() {
            values.push(kv("gear_check", "the machine has no gears".into()));
        }
        values
    }
}

fn kv(key: &str, value: String) -> KeyValue {
    KeyValue {
        key: key.into(),
        value,
    }
}

/// The residual's spectral correlation at the shaft speed, dB, with the baseline's and the
/// difference where the baseline has the same bins.
fn sc_slice(header: Header, a: &Analysis, base: Option<&Analysis>) -> SpectralSlice {
    let sl = &a.residual_shaft;
    let levels = |s: &[nalgebra::Complex<f64>]| -> Vec<f32> {
        s.iter().map(|c| power_db(c.norm()) as f32).collect()
    };
    let same_bins = base.filter(|b| b.residual_shaft.s.len() == sl.s.len());
    SpectralSlice {
        header,
        signal: "residual".into(),
        alpha_hz: sl.alpha_hz,
        f0_hz: 0.0,
        df_hz: sl.df_hz,
        level_db: levels(&sl.s),
        baseline_db: same_bins
            .map(|b| levels(&b.residual_shaft.s))
            .unwrap_or_default(),
        difference_db: same_bins
            .map(|b| {
                crate::dsp::scf::db_difference(&sl.s, &b.residual_shaft.s)
                    .iter()
                    .map(|v| *v as f32)
                    .collect()
            })
            .unwrap_or_default(),
    }
}

/// The dB comparison with the baseline as /diagnostics key/values.
fn baseline_values(c: &super::Comparison) -> Vec<KeyValue> {
    [
        (
            "db_residual_shaft_below_5khz",
            c.residual_shaft_below_5khz_db,
        ),
        (
            "db_residual_shaft_above_5khz",
            c.residual_shaft_above_5khz_db,
        ),
        ("db_raw_alpha0_below_5khz", c.raw_alpha0_below_5khz_db),
        ("db_raw_alpha0_above_5khz", c.raw_alpha0_above_5khz_db),
    ]
    .into_iter()
    .map(|(k, v)| kv(k, format!("{v:.2}")))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{FaultKind, RigConfig};
    use crate::daq::Daq;

    fn blocks(kind: FaultKind, seconds: f64) -> (RigState, Vec<AccelBlock>, Vec<TachoBlock>) {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = kind;
        cfg.seed = 901;
        blocks_of(&cfg, seconds)
    }

    fn blocks_of(cfg: &RigConfig, seconds: f64) -> (RigState, Vec<AccelBlock>, Vec<TachoBlock>) {
        let cfg = cfg.clone();
        let mut daq = Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}"));
        let n = (seconds * cfg.daq.sample_rate_hz / cfg.daq.block_size as f64) as usize;
        let (mut a, mut t) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let b = daq.next_block().unwrap_or_else(|e| panic!("{e}"));
            let m = crate::stream::block_messages(&cfg, 0, &b);
            a.extend(m.accel);
            t.push(m.tacho);
        }
        (crate::stream::rig_state(&cfg, 0), a, t)
    }

    /// Every block to `d` (tacho first), with every window's outputs.
    fn feed(d: &mut LiveDiagnosis<u8>, accel: &[AccelBlock], tacho: &[TachoBlock]) -> Vec<Outputs> {
        let mut outs = Vec::new();
        for (a, t) in accel.iter().zip(tacho) {
            d.on_tacho(t);
            d.on_accel(1, a);
            while let Some(o) = d.poll() {
                outs.push(o.unwrap_or_else(|e| panic!("{e}")));
            }
        }
        outs
    }

    fn live(window_s: f64, hop_s: f64) -> LiveDiagnosis<u8> {
        let mut o = LiveOptions::new(window_s, hop_s).unwrap_or_else(|e| panic!("{e}"));
        o.hysteresis = 1;
        LiveDiagnosis::new(o, None)
    }

    #[test]
    fn the_tacho_alone_gives_the_speed_and_a_gap_restarts_the_window() {
        let (_, accel, tacho) = blocks(FaultKind::None, 5.0);
        let mut d = live(2.0, 1.0);
        let (mut outs, mut events) = (Vec::new(), Vec::new());
        for (k, (a, t)) in accel.iter().zip(&tacho).enumerate() {
            if k == 25 {
                continue; // the block at 2.5 s is lost
            }
            d.on_tacho(t);
            events.extend(d.on_accel(1, a));
            while let Some(o) = d.poll() {
                outs.push(o.unwrap_or_else(|e| panic!("{e}")));
            }
        }
        assert_eq!(
            events,
            vec![DiagEvent::Gap {
                expected: 25 * 4800,
                got: 26 * 4800
            }]
        );
        // one window before the gap (0-2 s), one after it refilled (2.6-4.6 s)
        let firsts: Vec<u64> = outs
            .iter()
            .map(|o| o.alarm.window_first_sample_index)
            .collect();
        assert_eq!(firsts, vec![0, 26 * 4800]);
        assert!(outs.iter().all(|o| o.alarm.verdict == "good"));
    }

    #[test]
    fn a_stream_without_state_or_tacho_says_once_that_it_waits_for_the_speed() {
        let (_, accel, _) = blocks(FaultKind::None, 3.0);
        let mut d = live(2.0, 1.0);
        let mut said = Vec::new();
        for a in &accel {
            d.on_accel(1, a);
            said.extend(d.waiting_for_speed());
            assert!(d.poll().is_none(), "nothing is analysed without a speed");
        }
        assert_eq!(said, vec![DiagEvent::NoSpeed { received_s: 2.0 }]);
    }

    /// A cracked tooth raises a gear-tooth alarm in the live windows (3 s, 30 revolutions
    /// each), with FM4 as its indicator; a seed the thresholds were not set on.
    #[test]
    fn a_cracked_tooth_alarms_live() {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = FaultKind::ToothCrack;
        cfg.seed = 7210;
        let (state, accel, tacho) = blocks_of(&cfg, 5.0);
        let mut d = live(3.0, 1.0);
        d.on_state(&state);
        let outs = feed(&mut d, &accel, &tacho);
        assert!(outs.len() >= 2, "{} windows", outs.len());
        for o in &outs {
            assert_eq!(o.alarm.verdict, "gear-tooth", "{}", o.alarm.message);
            assert_eq!(o.alarm.fault_class, "localized");
            // the alarm's indicator is FM4 against its threshold, in dB
            assert!(
                o.alarm.indicator_db > o.alarm.threshold_db,
                "{}",
                o.alarm.message
            );
        }
    }

    /// Through a run-up the live windows are analysed at uniform shaft angle: the inner
    /// spall is found, /diagnostics names the path and the measured speed, and no residual
    /// block (a stretch of the time stream) is published for an angle-domain window.
    #[test]
    fn a_run_up_is_diagnosed_in_the_angle_domain_live() {
        for (kind, want) in [
            (FaultKind::InnerLocalized, "inner-localized"),
            (FaultKind::None, "good"),
        ] {
            run_up_live(kind, want);
        }
    }

    fn run_up_live(kind: FaultKind, want: &str) {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = kind;
        cfg.seed = 902;
        cfg.rig.speed_profile_hz = vec![[0.0, 8.0], [6.0, 14.0]];
        let (state, accel, tacho) = blocks_of(&cfg, 6.0);
        let mut d = live(3.0, 1.0);
        d.on_state(&state);
        let outs = feed(&mut d, &accel, &tacho);
        assert!(outs.len() >= 3, "{} windows", outs.len());
        for o in &outs {
            let v = &o.diagnostics.status[0].values;
            let get = |k: &str| {
                v.iter()
                    .find(|kv| kv.key == k)
                    .map(|kv| kv.value.clone())
                    .unwrap_or_default()
            };
            assert_eq!(get("speed_path"), "angle-domain");
            // beside an inner-race spall the gears are not checked, and /diagnostics says
            // so; a good rig's are
            let check = get("gear_check");
            if want == "good" {
                assert_eq!(check, "checked");
            } else {
                assert!(check.starts_with("pinion-or-gear not checked"), "{check}");
            }
            let hz: f64 = get("shaft_speed_hz").parse().unwrap_or(0.0);
            assert!((8.0..14.0).contains(&hz), "{hz}");
            assert!(o.residual.is_none());
            assert_eq!(o.alarm.verdict, want, "{}", o.alarm.message);
            assert!(
                o.alarm.message.ends_with("angle-domain path"),
                "{}",
                o.alarm.message
            );
        }
    }

    #[test]
    fn a_localized_fault_alarms_once_and_the_outputs_fit_the_window() {
        let (state, accel, tacho) = blocks(FaultKind::InnerLocalized, 5.0);
        let mut d = live(3.0, 1.0);
        d.on_state(&state);
        let outs = feed(&mut d, &accel, &tacho);
        // windows end at 3, 4 and 5 s
        assert_eq!(outs.len(), 3);
        let first = &outs[0];
        assert_eq!(first.alarm.verdict, "inner-localized");
        assert_eq!(first.alarm.fault_class, "localized");
        assert!(first.alarm_changed);
        assert_eq!(first.alarm.window_samples, 3 * 48_000);
        // the residual block is the newest hop of the window
        let residual = first
            .residual
            .as_ref()
            .unwrap_or_else(|| panic!("analysed"));
        assert_eq!(residual.samples.len(), 48_000);
        assert_eq!(residual.first_sample_index, 2 * 48_000);
        assert!(first.events.iter().any(|e| matches!(
            e,
            DiagEvent::Alarm {
                verdict: Verdict::InnerLocalized,
                ..
            }
        )));
        assert!(outs[1..].iter().all(|o| !o.alarm_changed));
        assert!(
            first.diagnostics.status[0]
                .values
                .iter()
                .any(|kv| kv.key == "ses_ratio_bpfi")
        );
    }

    #[test]
    fn a_stuck_window_raises_invalid_data_at_once_never_good() {
        let (state, accel, tacho) = blocks(FaultKind::None, 4.0);
        let mut d = live(2.0, 1.0);
        d.on_state(&state);
        let mut outs = Vec::new();
        for (k, (a, t)) in accel.iter().zip(&tacho).enumerate() {
            d.on_tacho(t);
            let mut a = a.clone();
            if k >= 25 {
                a.samples.fill(0.5); // the sensor sticks at 2.5 s
            }
            d.on_accel(1, &a);
            while let Some(o) = d.poll() {
                outs.push(o.unwrap_or_else(|e| panic!("{e}")));
            }
        }
        let verdicts: Vec<&str> = outs.iter().map(|o| o.alarm.verdict.as_str()).collect();
        // windows end at 2, 3 and 4 s: the first is clean, the next two hold the stuck part
        assert_eq!(verdicts, ["good", "invalid-data", "invalid-data"]);
        assert_eq!(outs[1].alarm.level, BearingAlarm::WARN);
        assert!(outs[1].alarm_changed && outs[1].residual.is_none());
        assert!(
            outs[1]
                .events
                .iter()
                .any(|e| matches!(e, DiagEvent::InvalidData { .. }))
        );
    }

    #[test]
    fn a_baseline_of_another_speed_is_rejected_not_compared() {
        let (state, accel, tacho) = blocks(FaultKind::None, 3.0);
        let mut an = Analyzer::new(Thresholds::default());
        let samples: Vec<f64> = accel
            .iter()
            .flat_map(|a| a.samples.iter().map(|&v| v as f64))
            .collect();
        let signal = Signal {
            samples,
            sample_rate_hz: 48_000.0,
            shaft_speed_hz: 12.0,
            band_top_hz: None,
            orders: crate::rig::BearingGeometry::koyo_1205().orders(),
            gears: Some(crate::diag::GearTeeth::UNSW),
        };
        let analysis = an.analyse(&signal).unwrap_or_else(|e| panic!("{e}"));
        let base = Baseline {
            source: "base.mcap".into(),
            signal,
            analysis,
        };
        let mut o = LiveOptions::new(2.0, 1.0).unwrap_or_else(|e| panic!("{e}"));
        o.hysteresis = 1;
        let mut d = LiveDiagnosis::new(o, Some(base));
        d.on_state(&state);
        let mut events = Vec::new();
        for (a, t) in accel.iter().zip(&tacho) {
            d.on_tacho(t);
            d.on_accel(7u8, a);
            while let Some(out) = d.poll() {
                events.extend(out.unwrap_or_else(|e| panic!("{e}")).events);
            }
        }
        assert!(
            matches!(&events[0], DiagEvent::BaselineRejected { reason } if reason.contains("shaft speed")),
            "{events:?}"
        );
        assert!(events.iter().all(|e| !matches!(
            e,
            DiagEvent::Analysis {
                residual_shaft_db: Some(_),
                ..
            }
        )));
    }
}
