//! The live diagnosis of a rig's every accelerometer, pure: one [`LiveDiagnosis`] per
//! sensor (its own windows, analysis and /diagnostics status), the channels compared
//! ([`localize`]) into one alarm that names the failing component. The sensors come from
//! the rig's state; before one arrives the first sensor's stream is analysed alone.

use super::findings::{ChannelAnalysis, Finding, localize, masked};
use super::live::{Baseline, DiagEvent, LiveDiagnosis, LiveOptions, Outputs};
use super::{Indicators, Monitor, Thresholds, Verdict};
use crate::dsp::DspError;
use crate::msgs::{AccelBlock, BearingAlarm, DiagnosticArray, DiagnosticStatus, RigState};
use crate::msgs::{SpectralSlice, TachoBlock};

/// Rounds of analyses the rig's alarm waits for a sensor's first window (a sensor whose
/// subscription was matched later, or whose stream never comes) before it compares the
/// channels it has.
pub const WAIT_ROUNDS: u32 = 3;

/// More sensors than this in a rig's state are not analysed (said once): each costs an
/// analysis per hop.
pub const MAX_SENSORS: usize = 16;

/// An event of the live diagnosis with the sensor it concerns (None: the whole rig) and,
/// for an alarm, the component it names.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RigEvent {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    #[serde(flatten)]
    pub event: DiagEvent,
}

/// A sensor that the node analyses: its channel in the rig's sensor list and its topic.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorStream {
    pub channel: usize,
    pub name: String,
    /// relative to the namespace: `accel` for the first sensor, `accel/<name>` after
    pub accel_topic: String,
}

struct Channel<S> {
    stream: SensorStream,
    bearing: Option<usize>,
    diag: LiveDiagnosis<S>,
    /// the newest window's outputs: what it found and its /diagnostics status
    latest: Option<Latest>,
}

struct Latest {
    /// stream time of the window's end, s
    t_end_s: f64,
    analysed: Option<super::live::Analysed>,
    status: DiagnosticStatus,
    alarm: BearingAlarm,
}

/// One sensor's outputs of a round: the newest hop of its residual (none on the angle-domain
/// path) and its spectral slice (none for a window that could not be analysed).
#[derive(Debug)]
pub struct SensorOutputs {
    pub channel: usize,
    pub residual: Option<AccelBlock>,
    pub slice: Option<SpectralSlice>,
    pub envelope: Option<super::live::EnvelopeView>,
}

/// What one round of analyses produced.
#[derive(Debug)]
pub struct RigOutputs {
    pub events: Vec<RigEvent>,
    /// what each sensor analysed in this round publishes on its own topics
    pub sensors: Vec<SensorOutputs>,
    /// the rig's alarm: the most severe finding over every channel, with hysteresis, and
    /// /diagnostics with one status per analysed sensor, in channel order. None while a
    /// sensor has not had its first window analysed yet (its stream started later), for
    /// at most [`WAIT_ROUNDS`] rounds: the channels are compared once all are in.
    pub alarm: Option<(BearingAlarm, DiagnosticArray)>,
    pub alarm_changed: bool,
    /// the components found faulty, most severe first
    pub findings: Vec<Finding>,
    /// windows whose analysis failed, with the sensor
    pub skipped: Vec<(String, DspError)>,
}

/// The live diagnosis of every sensor of a rig. `S` identifies a publisher.
pub struct LiveRig<S> {
    opts: LiveOptions,
    /// analyse only this sensor (None: every one)
    only: Option<String>,
    channels: Vec<Channel<S>>,
    /// a baseline waiting for the first sensor's channel (it is that sensor's)
    baseline: Option<Baseline>,
    monitor: Monitor,
    machine: Option<crate::machine::Machine>,
    state_seen: bool,
    said_missing: bool,
    said_over: bool,
    /// rounds the alarm has waited for a sensor's first window
    waited: u32,
}

/// A sensor of the machine: its name and the index of the bearing under it.
struct Spec {
    name: String,
    bearing: Option<usize>,
}

impl<S: Clone + Eq + std::hash::Hash> LiveRig<S> {
    /// `only`: the one sensor to analyse (by name), or every sensor. Before the rig's state
    /// names the sensors, the first sensor's stream (`accel`) is analysed, as bearing 1's,
    /// unless `only` is given: then nothing is analysed until the state shows which topic
    /// carries it.
    pub fn new(opts: LiveOptions, baseline: Option<Baseline>, only: Option<String>) -> Self {
        let mut rig = LiveRig {
            monitor: Monitor::new(opts.hysteresis, Thresholds::default()),
            opts,
            only,
            channels: Vec::new(),
            baseline,
            machine: None,
            state_seen: false,
            said_missing: false,
            said_over: false,
            waited: 0,
        };
        if rig.only.is_none() {
            rig.add(0, "bearing1", Some(1));
        }
        rig
    }

    fn add(&mut self, channel: usize, name: &str, bearing: Option<usize>) {
        let baseline = if channel == 0 {
            self.baseline.take()
        } else {
            None
        };
        let mut diag = LiveDiagnosis::new(self.opts.clone(), baseline);
        diag.set_sensor(name, bearing);
        if let Some(m) = &self.machine {
            diag.on_machine(m);
        }
        self.channels.push(Channel {
            stream: SensorStream {
                channel,
                name: name.to_string(),
                accel_topic: crate::stream::accel_topic(channel, name),
            },
            bearing,
            diag,
            latest: None,
        });
    }

    /// The sensors analysed now.
    pub fn streams(&self) -> Vec<SensorStream> {
        self.channels.iter().map(|c| c.stream.clone()).collect()
    }

    /// The rig's state: the sensors it lists (returned: the ones new to the node, whose
    /// topics the caller must now subscribe to), the bearing geometry and the gears.
    pub fn on_state(&mut self, st: &RigState) -> (Vec<SensorStream>, Vec<RigEvent>) {
        let mut events = Vec::new();
        for c in &mut self.channels {
            c.diag.on_state(st);
        }
        let machine = match super::live::machine_of_state(st) {
            Ok(Some(m)) => m,
            Ok(None) => return (Vec::new(), events),
            Err(reason) => {
                events.push(RigEvent {
                    sensor: None,
                    component: None,
                    event: DiagEvent::MachineRejected { reason },
                });
                return (Vec::new(), events);
            }
        };
        self.state_seen = true;
        self.machine = Some(machine.clone());
        let sensors: Vec<Spec> = machine
            .sensors
            .iter()
            .map(|s| Spec {
                name: s.name.clone(),
                bearing: s.bearing.as_deref().and_then(|b| machine.bearing_index(b)),
            })
            .collect();
        // the first channel, analysed before the state came, learns its real name
        if let (Some(c), Some(s)) = (self.channels.first_mut(), sensors.first())
            && c.stream.channel == 0
            && c.stream.name != s.name
        {
            c.stream.name = s.name.clone();
            c.bearing = s.bearing;
            c.diag.set_sensor(&s.name, c.bearing);
        }
        for c in &mut self.channels {
            c.diag.on_machine(&machine);
        }
        let wanted: Vec<(usize, &Spec)> = sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| self.only.as_ref().is_none_or(|o| *o == s.name))
            .collect();
        if let Some(o) = &self.only
            && wanted.is_empty()
            && !self.said_missing
        {
            self.said_missing = true;
            events.push(RigEvent {
                sensor: Some(o.clone()),
                component: None,
                event: DiagEvent::SensorsIgnored {
                    sensors: vec![o.clone()],
                    reason: format!(
                        "the rig has no sensor `{o}` (its sensors: {})",
                        sensors
                            .iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                },
            });
        }
        let mut new = Vec::new();
        let mut over = Vec::new();
        for (k, s) in wanted {
            if self.channels.iter().any(|c| c.stream.channel == k) {
                continue;
            }
            if self.channels.len() >= MAX_SENSORS {
                over.push(s.name.clone());
                continue;
            }
            self.add(k, &s.name, s.bearing);
            if let Some(c) = self.channels.last() {
                new.push(c.stream.clone());
            }
        }
        self.channels.sort_by_key(|c| c.stream.channel);
        if !over.is_empty() && !self.said_over {
            self.said_over = true;
            events.push(RigEvent {
                sensor: None,
                component: None,
                event: DiagEvent::SensorsIgnored {
                    reason: format!("at most {MAX_SENSORS} sensors are analysed"),
                    sensors: over,
                },
            });
        }
        (new, events)
    }

    pub fn on_tacho(&mut self, t: &TachoBlock) {
        for c in &mut self.channels {
            c.diag.on_tacho(t);
        }
    }

    /// One block of sensor `channel` from publisher `source`.
    pub fn on_accel(&mut self, channel: usize, source: S, a: &AccelBlock) -> Option<RigEvent> {
        let c = self
            .channels
            .iter_mut()
            .find(|c| c.stream.channel == channel)?;
        let e = c.diag.on_accel(source, a)?;
        Some(RigEvent {
            sensor: Some(c.stream.name.clone()),
            component: None,
            event: e,
        })
    }

    /// Once, when a window's worth of the first analysed sensor has come without a speed.
    pub fn waiting_for_speed(&mut self) -> Option<RigEvent> {
        let c = self.channels.first_mut()?;
        let e = c.diag.waiting_for_speed()?;
        Some(RigEvent {
            sensor: Some(c.stream.name.clone()),
            component: None,
            event: e,
        })
    }

    /// Seconds of signal accepted on the first analysed sensor.
    pub fn received_s(&self) -> f64 {
        self.channels.first().map_or(0.0, |c| c.diag.received_s())
    }
    pub fn received_samples(&self) -> u64 {
        self.channels
            .first()
            .map_or(0, |c| c.diag.received_samples())
    }

    /// Analyses the next window of every sensor that has one; None when none had.
    pub fn poll(&mut self) -> Option<RigOutputs> {
        let mut events = Vec::new();
        let (mut sensors, mut skipped) = (Vec::new(), Vec::new());
        let mut any = false;
        for c in &mut self.channels {
            let Some(r) = c.diag.poll() else { continue };
            any = true;
            let name = c.stream.name.clone();
            let o: Outputs = match r {
                Ok(o) => o,
                Err(e) => {
                    skipped.push((name, e));
                    continue;
                }
            };
            let t_end_s = o
                .events
                .iter()
                .find_map(|e| match e {
                    DiagEvent::Analysis { t_s, .. } | DiagEvent::InvalidData { t_s, .. } => {
                        Some(*t_s)
                    }
                    _ => None,
                })
                .unwrap_or(0.0);
            // the channels' own alarms are their statuses; the rig's alarm is below
            events.extend(
                o.events
                    .into_iter()
                    .filter(|e| !matches!(e, DiagEvent::Alarm { .. }))
                    .map(|event| RigEvent {
                        sensor: Some(name.clone()),
                        component: None,
                        event,
                    }),
            );
            sensors.push(SensorOutputs {
                channel: c.stream.channel,
                residual: o.residual,
                slice: o.slice,
                envelope: o.envelope,
            });
            let status = o.diagnostics.status.into_iter().next().unwrap_or_default();
            c.latest = Some(Latest {
                t_end_s,
                analysed: o.analysed,
                status,
                alarm: o.alarm,
            });
        }
        if !any {
            return None;
        }
        let waiting = self.channels.iter().any(|c| c.latest.is_none());
        let compared = if waiting && self.waited < WAIT_ROUNDS {
            self.waited += 1;
            None
        } else {
            self.rig_alarm(&mut events)
        };
        let (alarm, alarm_changed, findings) = match compared {
            Some((a, d, changed, f)) => (Some((a, d)), changed, f),
            None => (None, false, Vec::new()),
        };
        Some(RigOutputs {
            events,
            sensors,
            alarm,
            alarm_changed,
            findings,
            skipped,
        })
    }

    /// The channels' newest windows compared into the rig's alarm and /diagnostics. A
    /// sensor whose newest window is more than [`WAIT_ROUNDS`] hops older than the newest
    /// of any (its stream stopped) is left out of the comparison, and its status says STALE.
    fn rig_alarm(
        &mut self,
        events: &mut Vec<RigEvent>,
    ) -> Option<(BearingAlarm, DiagnosticArray, bool, Vec<Finding>)> {
        let newest = self
            .channels
            .iter()
            .filter_map(|c| c.latest.as_ref())
            .max_by(|a, b| a.t_end_s.total_cmp(&b.t_end_s))?;
        let newest_t = newest.t_end_s;
        let newest = newest.alarm.clone();
        let late = WAIT_ROUNDS as f64 * self.opts.window.hop_s() + 1e-6;
        let is_stale = |l: &Latest| newest_t - l.t_end_s > late;
        let with: Vec<&Channel<S>> = self
            .channels
            .iter()
            .filter(|c| c.latest.as_ref().is_some_and(|l| !is_stale(l)))
            .collect();
        let compared: Vec<ChannelAnalysis<'_>> = with
            .iter()
            .filter_map(|c| {
                let a = c.latest.as_ref()?.analysed.as_ref()?;
                Some(ChannelAnalysis {
                    sensor: &c.stream.name,
                    bearing: c.bearing,
                    findings: &a.findings,
                    indicators: &a.indicators,
                    masked: &a.gear_masked,
                })
            })
            .collect();
        let names: Vec<String> = self
            .machine
            .as_ref()
            .map(|m| m.bearings.iter().map(|b| b.name.clone()).collect())
            .unwrap_or_default();
        let findings = localize(&compared, &names);
        let invalid: Vec<String> = with
            .iter()
            .filter(|c| c.latest.as_ref().is_some_and(|l| l.analysed.is_none()))
            .map(|c| {
                let msg = c.latest.as_ref().map_or("", |l| l.alarm.message.as_str());
                format!("sensor {}: {msg}", c.stream.name)
            })
            .collect();
        let indicators_of = |sensor: &str| -> Option<&Indicators> {
            compared
                .iter()
                .find(|c| c.sensor == sensor)
                .map(|c| c.indicators)
        };
        let (st, top) = match findings.first() {
            Some(top) => {
                let mut reason = describe(top);
                for f in &findings[1..] {
                    reason += "; also ";
                    reason += &describe(f);
                }
                for m in masked(&compared, &findings, self.monitor.thresholds()) {
                    reason += &format!("; {m}");
                }
                let i = indicators_of(&top.sensor)?.clone();
                (self.monitor.feed_verdict(top.fault, &i, &reason), Some(top))
            }
            None if !invalid.is_empty() => (self.monitor.feed_invalid(&invalid.join("; ")), None),
            None => {
                let (verdict, reason, i) = without_findings(&with, compared.first()?);
                (self.monitor.feed_verdict(verdict, &i, &reason), None)
            }
        };
        let mut alarm = newest;
        alarm.level = st.verdict.alarm_level();
        alarm.verdict = st.verdict.as_str().into();
        alarm.fault_class = st.verdict.class().as_str().into();
        alarm.indicator_db = st.indicator_db;
        alarm.threshold_db = st.threshold_db;
        alarm.message = st.message.clone();
        if let Some(b) = top
            .and_then(|t| t.component.strip_prefix("bearing"))
            .and_then(|b| b.parse::<u8>().ok())
        {
            alarm.bearing = b;
        }
        if st.changed {
            events.push(RigEvent {
                sensor: top.map(|t| t.sensor.clone()),
                component: top.map(|t| t.component.clone()),
                event: DiagEvent::Alarm {
                    verdict: st.verdict,
                    level: alarm.level,
                    t_s: newest_t,
                    reason: st.message.clone(),
                },
            });
        }
        let diagnostics = DiagnosticArray {
            header: alarm.header.clone(),
            status: self.statuses(newest_t, &is_stale),
        };
        Some((alarm, diagnostics, st.changed, findings))
    }

    /// Every channel's newest status; a stale one's says so.
    fn statuses(&self, newest_t: f64, is_stale: &dyn Fn(&Latest) -> bool) -> Vec<DiagnosticStatus> {
        self.channels
            .iter()
            .filter_map(|c| {
                let l = c.latest.as_ref()?;
                let mut st = l.status.clone();
                if is_stale(l) {
                    st.level = DiagnosticStatus::STALE;
                    st.message = format!(
                        "stale: no window since t = {:.1} s (newest {newest_t:.1} s); last: {}",
                        l.t_end_s, st.message
                    );
                }
                Some(st)
            })
            .collect()
    }
}

/// The rig's verdict when no channel found a fault: an abnormality on any channel, else
/// good, with its reason and indicators.
fn without_findings<S>(
    with: &[&Channel<S>],
    first: &ChannelAnalysis<'_>,
) -> (Verdict, String, Indicators) {
    let analysed = || {
        with.iter()
            .filter_map(|c| Some((c, c.latest.as_ref()?.analysed.as_ref()?)))
    };
    match analysed().find(|(_, a)| a.verdict == Verdict::Abnormal) {
        Some((c, a)) => (
            Verdict::Abnormal,
            format!("sensor {}: {}", c.stream.name, a.reason),
            a.indicators.clone(),
        ),
        None => (
            Verdict::Good,
            analysed()
                .next()
                .map_or(String::new(), |(_, a)| a.reason.clone()),
            first.indicators.clone(),
        ),
    }
}

fn describe(f: &Finding) -> String {
    format!(
        "{} on {} (sensor {}): {}",
        f.fault, f.component, f.sensor, f.reason
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{FaultKind, RigConfig, SensorSection};
    use crate::daq::Daq;

    /// A rig with the default sensor (bearing 1) and the other three housings, its state and
    /// every block's messages.
    fn four_housings(kind: FaultKind, bearing: usize, seed: u64, seconds: f64) -> Recorded {
        let mut cfg = RigConfig::default();
        cfg.fault.kind = kind;
        cfg.fault.bearing = bearing;
        cfg.seed = seed;
        for b in [0, 2, 3] {
            cfg.sensor.push(SensorSection {
                name: format!("bearing{b}"),
                location: format!("bearing{b}"),
                frame_id: format!("bearing{b}_accel"),
            });
        }
        let mut daq = Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}"));
        let n = (seconds * cfg.daq.sample_rate_hz / cfg.daq.block_size as f64) as usize;
        let mut blocks = Vec::new();
        for _ in 0..n {
            let b = daq.next_block().unwrap_or_else(|e| panic!("{e}"));
            let m = crate::stream::block_messages(&cfg, 0, &b);
            blocks.push((m.tacho, m.accel));
        }
        Recorded {
            state: crate::stream::rig_state(&cfg, 0),
            blocks,
        }
    }

    struct Recorded {
        state: RigState,
        blocks: Vec<(TachoBlock, Vec<AccelBlock>)>,
    }

    fn rig(only: Option<&str>) -> LiveRig<u8> {
        let mut o = LiveOptions::new(3.0, 1.0).unwrap_or_else(|e| panic!("{e}"));
        o.hysteresis = 1;
        LiveRig::new(o, None, only.map(String::from))
    }

    /// Feeds every block of every sensor the rig subscribed to; returns each round's outputs.
    fn feed(r: &mut LiveRig<u8>, rec: &Recorded) -> Vec<RigOutputs> {
        feed_where(r, rec, |_, _| true)
    }

    /// [`feed`] of the blocks `arrives(block, channel)` lets through (the tacho always).
    fn feed_where(
        r: &mut LiveRig<u8>,
        rec: &Recorded,
        arrives: impl Fn(usize, usize) -> bool,
    ) -> Vec<RigOutputs> {
        let mut outs = Vec::new();
        for (k, (t, accel)) in rec.blocks.iter().enumerate() {
            r.on_tacho(t);
            for (c, a) in accel.iter().enumerate() {
                if arrives(k, c) {
                    r.on_accel(c, 1, a);
                }
            }
            outs.extend(r.poll());
        }
        outs
    }

    /// Four housings with an inner-race spall on bearing 2 (a seed the thresholds were not
    /// set on): every sensor has a status, and the rig's alarm names bearing 2.
    #[test]
    fn every_sensor_reports_and_the_alarm_names_the_faulty_bearing() {
        let rec = four_housings(FaultKind::InnerLocalized, 2, 7211, 5.0);
        let mut r = rig(None);
        let (new, said) = r.on_state(&rec.state);
        assert!(said.is_empty(), "{said:?}");
        let topics: Vec<&str> = new.iter().map(|s| s.accel_topic.as_str()).collect();
        assert_eq!(
            topics,
            ["accel/bearing0", "accel/bearing2", "accel/bearing3"]
        );
        let outs = feed(&mut r, &rec);
        assert_eq!(outs.len(), 3, "windows end at 3, 4 and 5 s");
        for o in &outs {
            let (alarm, diagnostics) = o.alarm.as_ref().unwrap_or_else(|| panic!("compared"));
            let names: Vec<&str> = diagnostics.status.iter().map(|s| s.name.as_str()).collect();
            assert_eq!(
                names,
                [
                    "rigsim_diag: bearing1",
                    "rigsim_diag: bearing0",
                    "rigsim_diag: bearing2",
                    "rigsim_diag: bearing3"
                ]
            );
            assert_eq!(diagnostics.status[2].hardware_id, "/rig/bearing2");
            // every channel sees the fault (it reaches every housing) ...
            assert!(
                diagnostics.status.iter().all(|s| s.level > 0),
                "{:?}",
                diagnostics.status
            );
            // ... and the rig's alarm names the housing that shows it the strongest
            assert_eq!(alarm.verdict, "inner-localized", "{}", alarm.message);
            assert_eq!(alarm.bearing, 2, "{}", alarm.message);
            assert!(
                alarm.message.contains("on bearing2 (sensor bearing2)"),
                "{}",
                alarm.message
            );
            assert!(o.sensors.iter().all(|x| x.residual.is_some()));
            assert_eq!(o.sensors.len(), 4);
            assert_eq!(o.findings.len(), 1, "{:?}", o.findings);
        }
        let alarms: Vec<&RigEvent> = outs
            .iter()
            .flat_map(|o| &o.events)
            .filter(|e| matches!(e.event, DiagEvent::Alarm { .. }))
            .collect();
        assert_eq!(alarms.len(), 1, "one alarm change: {alarms:?}");
        assert_eq!(alarms[0].component.as_deref(), Some("bearing2"));
        assert!(
            matches!(alarms[0].event, DiagEvent::Alarm { t_s, .. } if (t_s - 3.0).abs() < 1e-9)
        );
        // each sensor's analyses are reported under its name
        for name in ["bearing0", "bearing1", "bearing2", "bearing3"] {
            let n = outs
                .iter()
                .flat_map(|o| &o.events)
                .filter(|e| {
                    e.sensor.as_deref() == Some(name)
                        && matches!(e.event, DiagEvent::Analysis { .. })
                })
                .count();
            assert_eq!(n, 3, "{name}");
        }
    }

    /// The further sensors' streams start 1 s late (their subscriptions are matched after
    /// the state came): the rig's alarm waits for their first windows instead of naming the
    /// bearing of the only channel analysed so far.
    #[test]
    fn the_alarm_waits_for_every_sensors_first_window() {
        let rec = four_housings(FaultKind::InnerLocalized, 2, 7214, 5.0);
        let mut r = rig(None);
        r.on_state(&rec.state);
        let outs = feed_where(&mut r, &rec, |k, c| c == 0 || k >= 10);
        // windows of the first sensor end at 3, 4 and 5 s, the others' at 4 and 5 s
        assert_eq!(outs.len(), 3);
        assert!(outs[0].alarm.is_none() && !outs[0].alarm_changed);
        assert_eq!(
            outs[0]
                .sensors
                .iter()
                .filter(|x| x.residual.is_some())
                .count(),
            1,
            "the first sensor's outputs still go out"
        );
        for o in &outs[1..] {
            let (alarm, diagnostics) = o.alarm.as_ref().unwrap_or_else(|| panic!("compared"));
            assert_eq!(diagnostics.status.len(), 4);
            assert_eq!(alarm.bearing, 2, "{}", alarm.message);
        }
        assert!(outs[1].alarm_changed);
    }

    /// A sensor whose stream stops after 3 s: its last window leaves the comparison once it
    /// is more than three hops old, and its status says STALE instead of its old verdict.
    #[test]
    fn a_sensor_that_stops_goes_stale() {
        let rec = four_housings(FaultKind::None, 1, 7215, 8.0);
        let mut r = rig(None);
        r.on_state(&rec.state);
        let outs = feed_where(&mut r, &rec, |k, c| c != 3 || k < 30);
        // windows end at 3..8 s; bearing3's last one at 3 s is stale from 7 s on
        let levels: Vec<u8> = outs
            .iter()
            .map(|o| o.alarm.as_ref().map_or(99, |(_, d)| d.status[3].level))
            .collect();
        assert_eq!(levels.len(), 6, "{levels:?}");
        assert!(levels[..4].iter().all(|&l| l == 0), "{levels:?}");
        assert!(
            levels[4..].iter().all(|&l| l == DiagnosticStatus::STALE),
            "{levels:?}"
        );
        let (alarm, d) = outs[5].alarm.as_ref().unwrap_or_else(|| panic!("compared"));
        assert!(
            d.status[3].message.starts_with("stale"),
            "{}",
            d.status[3].message
        );
        assert_eq!(alarm.verdict, "good", "{}", alarm.message);
    }

    #[test]
    fn one_sensor_is_analysed_when_asked_and_a_missing_one_is_said() {
        let rec = four_housings(FaultKind::None, 1, 7212, 4.0);
        let mut r = rig(Some("bearing3"));
        assert!(r.streams().is_empty(), "nothing before the state names it");
        let (new, _) = r.on_state(&rec.state);
        assert_eq!(new.len(), 1);
        assert_eq!(
            (new[0].channel, new[0].accel_topic.as_str()),
            (3, "accel/bearing3")
        );
        let outs = feed(&mut r, &rec);
        assert_eq!(outs.len(), 2);
        for o in &outs {
            let (alarm, diagnostics) = o.alarm.as_ref().unwrap_or_else(|| panic!("compared"));
            assert_eq!(diagnostics.status.len(), 1);
            assert_eq!(diagnostics.status[0].name, "rigsim_diag: bearing3");
            assert_eq!(alarm.verdict, "good", "{}", alarm.message);
        }
        let mut missing = rig(Some("casing"));
        let (new, said) = missing.on_state(&rec.state);
        assert!(new.is_empty());
        assert!(
            matches!(&said[..], [RigEvent { event: DiagEvent::SensorsIgnored { reason, .. }, .. }]
                if reason.contains("no sensor `casing`") && reason.contains("bearing0")),
            "{said:?}"
        );
        assert!(feed(&mut missing, &rec).is_empty());
        // said once, however often the state comes
        assert!(missing.on_state(&rec.state).1.is_empty());
    }

    /// A state whose machine description cannot be used is said, and the machine known
    /// before stands: the default sensor keeps being analysed as bearing 1's.
    #[test]
    fn a_broken_machine_description_is_said_not_taken() {
        let mut r = rig(None);
        let st = crate::msgs::RigState {
            machine_toml: "name = \"m\"\n[[shaft]]\n".into(),
            ..Default::default()
        };
        let (new, events) = r.on_state(&st);
        assert!(new.is_empty());
        match events.as_slice() {
            [
                RigEvent {
                    event: DiagEvent::MachineRejected { reason },
                    ..
                },
            ] => assert!(reason.contains("machine description"), "{reason}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(r.streams().len(), 1);
        assert_eq!(r.streams()[0].name, "bearing1");
    }
}
