//! `rigsim diag`: the diagnostic node. Subscribes to accel, tacho and state; keeps a window
//! of whole revolutions, checks continuity by first_sample_index, runs the diagnosis on each
//! new hop of data and publishes residual blocks, spectral slices, alarms (with hysteresis)
//! and /diagnostics.

use super::{RosError, RosOptions, latched_qos, node, spin, stream_qos, topic};
use crate::diag::{Signal, Thresholds, analyse};
use crate::msgs::{
    AccelBlock, BearingAlarm, DiagnosticArray, DiagnosticStatus, Header, KeyValue, RigState,
    SpectralSlice, TachoBlock, Time,
};
use crate::rig::BearingGeometry;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct DiagOptions {
    /// analysis window, seconds (rounded to whole revolutions)
    pub window_s: f64,
    /// new data between analyses, seconds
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
        }
    }
}

/// What the node reports to its caller (one line of JSON each on stdout from the CLI).
#[derive(Debug, Clone, serde::Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum DiagEvent {
    Alarm {
        verdict: String,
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
        verdict: String,
        t_s: f64,
        /// dB against the baseline at alpha = shaft speed, residual, below / above 5 kHz
        #[serde(skip_serializing_if = "Option::is_none")]
        residual_shaft_db: Option<[f64; 2]>,
    },
    Baseline {
        source: String,
    },
}

/// Verdict with hysteresis: a new verdict must repeat `n` times before it is adopted.
#[derive(Debug, Clone)]
pub struct Hysteresis {
    pub current: String,
    pending: Option<(String, u32)>,
    n: u32,
}

impl Hysteresis {
    pub fn new(n: u32) -> Self {
        Hysteresis {
            current: "good".into(),
            pending: None,
            n: n.max(1),
        }
    }
    /// Feeds one verdict; returns true when the adopted verdict changed.
    pub fn feed(&mut self, v: &str) -> bool {
        if v == self.current {
            self.pending = None;
            return false;
        }
        let count = match &self.pending {
            Some((p, c)) if p == v => c + 1,
            _ => 1,
        };
        if count >= self.n {
            self.current = v.to_string();
            self.pending = None;
            true
        } else {
            self.pending = Some((v.to_string(), count));
            false
        }
    }
}

fn class_of(v: &str) -> &'static str {
    match v {
        "inner-localized" | "outer-localized" => "localized",
        "inner-extended" => "extended",
        _ => "none",
    }
}

/// Runs until `stop`, `seconds` of signal, or the idle timeout; calls `events` for each event.
pub fn run(
    opts: &DiagOptions,
    stop: &AtomicBool,
    mut events: impl FnMut(&DiagEvent),
) -> Result<u64, RosError> {
    let ctx = super::context(&opts.ros)?;
    let mut n = node(&ctx, &opts.ros)?;
    let sq = stream_qos(&opts.ros);
    let dds = |e: ros2_client::CreateError| RosError::Dds(format!("{e:?}"));
    let t_accel = topic::<AccelBlock>(&mut n, "accel", &sq)?;
    let t_tacho = topic::<TachoBlock>(&mut n, "tacho", &sq)?;
    let t_state = topic::<RigState>(&mut n, "state", &latched_qos())?;
    let s_accel = n
        .create_subscription::<AccelBlock>(&t_accel, None)
        .map_err(dds)?;
    let s_tacho = n
        .create_subscription::<TachoBlock>(&t_tacho, None)
        .map_err(dds)?;
    let s_state = n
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

    let th = Thresholds::default();
    // a baseline bag is analysed once, up front
    let mut baseline: Option<crate::diag::Analysis> = match &opts.baseline_bag {
        Some(p) => {
            let rec = crate::bag::read_recording(p)
                .map_err(|e| RosError::Dds(format!("baseline: {e}")))?;
            let asm = crate::diag::input::assemble(
                &rec,
                &p.display().to_string(),
                crate::diag::min_samples,
            )
            .map_err(|e| RosError::Dds(format!("baseline: {e}")))?;
            let a = analyse(&asm.signal, &th)
                .map_err(|e| RosError::Dds(format!("baseline {}: {e}", p.display())))?;
            events(&DiagEvent::Baseline {
                source: p.display().to_string(),
            });
            Some(a)
        }
        None => None,
    };
    let mut fs = 0.0;
    let mut shaft = 0.0;
    let mut bearing = 1u8;
    let mut geometry = BearingGeometry::koyo_1205();
    let mut buf: VecDeque<f32> = VecDeque::new();
    let mut buf_first: u64 = 0; // stream index of buf[0]
    let mut expected: Option<u64> = None;
    let mut stream_gid: Option<ros2_client::gid::Gid> = None;
    let mut retired: std::collections::HashSet<ros2_client::gid::Gid> =
        std::collections::HashSet::new();
    let mut since_analysis = 0usize;
    let mut received: u64 = 0;
    let mut hyst = Hysteresis::new(opts.hysteresis);
    let mut last_alarm = Instant::now() - Duration::from_secs(10);
    let mut last_data = Instant::now();
    let mut started = false;
    let mut frame_id = String::new();
    let mut last_stamp = Time::default();
    loop {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if started && last_data.elapsed().as_secs_f64() > opts.idle_timeout_s {
            break;
        }
        if opts
            .seconds
            .is_some_and(|s| fs > 0.0 && received as f64 / fs >= s)
        {
            break;
        }
        while let Ok(Some((st, _))) = s_state.take() {
            shaft = st.shaft_speed_hz;
            bearing = st.fault_bearing;
            if let Ok(c) = toml::from_str::<crate::config::RigConfig>(&st.config_toml) {
                geometry = BearingGeometry {
                    balls: c.bearing.balls,
                    ball_diameter_m: c.bearing.ball_diameter_m,
                    pitch_diameter_m: c.bearing.pitch_diameter_m,
                    contact_angle_rad: c.bearing.contact_angle_deg.to_radians(),
                };
                bearing = c.daq.sensor_bearing as u8;
            }
        }
        while let Ok(Some((t, _))) = s_tacho.take() {
            if shaft == 0.0 && t.pulse_sample_positions.len() >= 2 {
                let d = t.pulse_sample_positions[1] - t.pulse_sample_positions[0];
                shaft = t.sample_rate_hz / (d * t.pulses_per_rev.max(1) as f64);
            }
        }
        let mut got_any = false;
        while let Ok(Some((a, info))) = s_accel.take() {
            got_any = true;
            started = true;
            last_data = Instant::now();
            // One publisher is one stream. A new publisher (the simulator restarted) starts a
            // new stream; late samples of a retired one are dropped.
            let gid = info.publisher_gid();
            if retired.contains(&gid) {
                continue;
            }
            if stream_gid.is_some_and(|g| g != gid) {
                if let Some(old) = stream_gid {
                    retired.insert(old);
                }
                events(&DiagEvent::Restart {
                    expected: expected.unwrap_or(0),
                    got: a.first_sample_index,
                });
                buf.clear();
                buf_first = a.first_sample_index;
                since_analysis = 0;
                expected = None;
            }
            stream_gid = Some(gid);
            fs = a.sample_rate_hz;
            frame_id = a.header.frame_id.clone();
            last_stamp = a.header.stamp;
            match expected {
                Some(e) if a.first_sample_index > e => {
                    events(&DiagEvent::Gap {
                        expected: e,
                        got: a.first_sample_index,
                    });
                    buf.clear();
                    buf_first = a.first_sample_index;
                    since_analysis = 0;
                }
                Some(e) if a.first_sample_index < e => {
                    if a.first_sample_index + (opts.window_s * fs) as u64 > e
                        && a.first_sample_index != 0
                    {
                        events(&DiagEvent::Duplicate {
                            first_sample_index: a.first_sample_index,
                        });
                        continue;
                    }
                    events(&DiagEvent::Restart {
                        expected: e,
                        got: a.first_sample_index,
                    });
                    buf.clear();
                    buf_first = a.first_sample_index;
                    since_analysis = 0;
                }
                None => buf_first = a.first_sample_index,
                _ => {}
            }
            expected = Some(a.first_sample_index + a.samples.len() as u64);
            received += a.samples.len() as u64;
            since_analysis += a.samples.len();
            buf.extend(a.samples.iter());
        }
        if !got_any {
            std::thread::sleep(Duration::from_millis(2));
        }
        if fs == 0.0 {
            continue;
        }
        if shaft == 0.0 {
            shaft = 10.0;
        }
        // whole revolutions in the window
        let rev = (fs / shaft).round() as usize;
        let window = ((opts.window_s * shaft).round() as usize).max(1) * rev;
        while buf.len() > window {
            buf.pop_front();
            buf_first += 1;
        }
        let hop = (opts.hop_s * fs) as usize;
        if buf.len() >= window && since_analysis >= hop {
            since_analysis = 0;
            let sig = Signal {
                samples: buf.iter().map(|&v| v as f64).collect(),
                sample_rate_hz: fs,
                shaft_speed_hz: shaft,
                geometry,
            };
            let t_end = (buf_first + buf.len() as u64) as f64 / fs;
            match analyse(&sig, &th) {
                Ok(a) => {
                    // the first window that ends within the healthy span becomes the baseline
                    if baseline.is_none() && opts.healthy_s.is_some_and(|h| t_end <= h) {
                        events(&DiagEvent::Baseline {
                            source: format!("stream up to {t_end:.1} s"),
                        });
                        baseline = Some(a.clone());
                    }
                    let cmp = baseline.as_ref().map(|b| crate::diag::compare(&a, b, fs));
                    events(&DiagEvent::Analysis {
                        verdict: a.verdict.into(),
                        t_s: t_end,
                        residual_shaft_db: cmp.as_ref().map(|c| {
                            [
                                c.residual_shaft_below_5khz_db,
                                c.residual_shaft_above_5khz_db,
                            ]
                        }),
                    });
                    let changed = hyst.feed(a.verdict);
                    let ind = &a.indicators;
                    let (indicator, threshold) = match class_of(&hyst.current) {
                        "localized" => (ind.ses_ratio_bpfi.max(ind.ses_ratio_bpfo), th.ses_ratio),
                        "extended" => (ind.coherence_ratio, th.coherence_ratio),
                        _ => (
                            ind.coherence_ratio
                                .max(ind.ses_ratio_bpfi / th.ses_ratio * th.coherence_ratio),
                            th.coherence_ratio,
                        ),
                    };
                    let last_indicator = (
                        10.0 * indicator.max(1e-12).log10(),
                        10.0 * threshold.log10(),
                        a.reason.clone(),
                    );
                    let header = Header {
                        stamp: last_stamp,
                        frame_id: frame_id.clone(),
                    };
                    // the newest hop of the residual
                    let r = &a.separation.residual;
                    let first = buf_first + (r.len() - hop) as u64;
                    let _ = p_res.publish(AccelBlock {
                        header: header.clone(),
                        first_sample_index: first,
                        sample_rate_hz: fs,
                        unit: crate::offline::ACCEL_UNIT.into(),
                        samples: r[r.len() - hop..].iter().map(|&v| v as f32).collect(),
                    });
                    let sl = &a.residual_shaft;
                    let _ = p_slice.publish(SpectralSlice {
                        header: header.clone(),
                        signal: "residual".into(),
                        alpha_hz: sl.alpha_hz,
                        f0_hz: 0.0,
                        df_hz: sl.df_hz,
                        level_db: sl
                            .s
                            .iter()
                            .map(|c| (10.0 * c.norm().max(1e-30).log10()) as f32)
                            .collect(),
                        baseline_db: baseline
                            .as_ref()
                            .filter(|b| b.residual_shaft.s.len() == sl.s.len())
                            .map(|b| {
                                b.residual_shaft
                                    .s
                                    .iter()
                                    .map(|c| (10.0 * c.norm().max(1e-30).log10()) as f32)
                                    .collect()
                            })
                            .unwrap_or_default(),
                        difference_db: baseline
                            .as_ref()
                            .filter(|b| b.residual_shaft.s.len() == sl.s.len())
                            .map(|b| {
                                crate::dsp::scf::db_difference(&sl.s, &b.residual_shaft.s)
                                    .iter()
                                    .map(|v| *v as f32)
                                    .collect()
                            })
                            .unwrap_or_default(),
                    });
                    if changed || last_alarm.elapsed() >= Duration::from_secs(1) {
                        let level = if hyst.current == "good" {
                            BearingAlarm::OK
                        } else {
                            BearingAlarm::ERROR
                        };
                        let alarm = BearingAlarm {
                            header: header.clone(),
                            level,
                            bearing,
                            fault_class: class_of(&hyst.current).into(),
                            verdict: hyst.current.clone(),
                            indicator_db: last_indicator.0,
                            threshold_db: last_indicator.1,
                            window_first_sample_index: buf_first,
                            window_samples: buf.len() as u64,
                            message: last_indicator.2.clone(),
                        };
                        let _ = p_alarm.publish(alarm);
                        let values = vec![
                            KeyValue {
                                key: "verdict".into(),
                                value: hyst.current.clone(),
                            },
                            KeyValue {
                                key: "residual_kurtosis".into(),
                                value: format!("{:.3}", ind.residual_local_kurtosis),
                            },
                            KeyValue {
                                key: "ses_ratio_bpfi".into(),
                                value: format!("{:.2}", ind.ses_ratio_bpfi),
                            },
                            KeyValue {
                                key: "ses_ratio_bpfo".into(),
                                value: format!("{:.2}", ind.ses_ratio_bpfo),
                            },
                            KeyValue {
                                key: "coherence_ratio".into(),
                                value: format!("{:.2}", ind.coherence_ratio),
                            },
                            KeyValue {
                                key: "window_s".into(),
                                value: format!("{:.2}", buf.len() as f64 / fs),
                            },
                        ];
                        let mut values = values;
                        if let Some(c) = &cmp {
                            for (k, v) in [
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
                            ] {
                                values.push(KeyValue {
                                    key: k.into(),
                                    value: format!("{v:.2}"),
                                });
                            }
                        }
                        let _ = p_diag.publish(DiagnosticArray {
                            header,
                            status: vec![DiagnosticStatus {
                                level,
                                name: format!("rigsim_diag: bearing {bearing}"),
                                message: format!("{}: {}", hyst.current, last_indicator.2),
                                hardware_id: format!("{}/bearing{bearing}", opts.ros.namespace),
                                values,
                            }],
                        });
                        last_alarm = Instant::now();
                        if changed {
                            events(&DiagEvent::Alarm {
                                verdict: hyst.current.clone(),
                                level,
                                t_s: t_end,
                                reason: a.reason.clone(),
                            });
                        }
                    }
                }
                Err(e) => eprintln!("rigsim diag: analysis skipped: {e}"),
            }
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    Ok(received)
}
