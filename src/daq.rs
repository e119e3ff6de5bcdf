//! The sensor chain: each accelerometer's acceleration at the internal step rate,
//! anti-alias filtered and decimated to the output rate, with its own pink noise at a set
//! SNR; tacho pulses from the shaft angle; all cut into blocks of one length. Pure: no
//! clocks are read (stamps are the stream's business, see [`crate::stream`]).

use crate::config::RigConfig;
use crate::dsp::filter::{Decimator, kaiser_lowpass};
use crate::dsp::noise::PinkNoise;
use crate::rig::streams::STREAM_NOISE;

/// Mixed into a channel's noise stream for its background (a stream of its own).
const STREAM_BACKGROUND: u64 = 1 << 40;
use crate::rig::{Model, Outputs, Rig, RigError};
use crate::timeline::{Cause, Change};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// One channel's samples of a block.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelBlock {
    /// Acceleration with sensor noise, m/s^2.
    pub samples: Vec<f32>,
    /// The same without noise (ground truth for labelled data and tests).
    pub clean: Vec<f32>,
}

/// One block of the output stream: every channel over the same samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Index of the first sample since the stream started.
    pub first_sample_index: u64,
    /// One entry per sensor, in the order of [`RigConfig::sensors`].
    pub channels: Vec<ChannelBlock>,
    /// Tacho pulses inside [first, first + len) as fractional sample indices of the stream.
    pub tacho_positions: Vec<f64>,
    /// The changes (timeline events, live parameters) that took effect at a sample of this
    /// block, in order: what the stream announces after it.
    pub changes: Vec<Change>,
}

#[derive(Debug, thiserror::Error)]
pub enum DaqError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Timeline(#[from] crate::config::ConfigError),
    #[error(
        "a change at sample {sample_index} comes too late: the model has already simulated up \
         to sample {reached}; schedule it at sample {reached} or later"
    )]
    ChangeInThePast { sample_index: u64, reached: u64 },
    #[error(
        "stopped (SIGINT / SIGTERM) during the warm-up, before the first sample: nothing recorded"
    )]
    Stopped,
    #[error(
        "daq.sample_rate_hz x daq.substeps = {rate} Hz gives an integration step of {dt:.3e} s; \
         the step must be below {max:.3e} s for the contact stiffness; raise daq.substeps"
    )]
    StepTooLong { rate: f64, dt: f64, max: f64 },
    #[error(
        "sensor {channel} sample {sample_index} is {value} (not finite): the model diverged or a \
         setting overflowed (daq.noise_rms_m_s2, the stiffnesses or the loads); nothing \
         non-finite is ever written"
    )]
    NonFinite {
        channel: usize,
        sample_index: u64,
        value: f32,
    },
    #[error(
        "rig.bench_radial_load_n = {} N with the shaft's weight ({} N){} puts {} N on the most \
         loaded ball, {} MPa at its contact: beyond ISO 76's static load rating, \
         {MAX_CONTACT_PRESSURE_MPA} MPa, at which the races take a permanent dent of 1e-4 of the \
         ball's diameter; lower the load, rig.gravity_m_s2 or bearing.shaft_mass_kg{}",
        crate::config::Shown(*.load_n),
        crate::config::Shown(*.weight_n),
        if *.preloaded { " and the preload" } else { "" },
        crate::config::Shown(.ball_load_n.round()),
        crate::config::Shown(.pressure_mpa.round()),
        if *.preloaded { " (or bearing.preload_m)" } else { "" }
    )]
    Overloaded {
        load_n: f64,
        weight_n: f64,
        preloaded: bool,
        ball_load_n: f64,
        pressure_mpa: f64,
    },
    #[error("{cause}: {source}")]
    InChange {
        cause: String,
        #[source]
        source: Box<DaqError>,
    },
    #[error(
        "{at}.spall_shape = \"round-pit\" on an unloaded bench (no radial load, weight or \
         preload): a round pit takes its share of a contact, and no ball is in contact; load \
         the bench or use a slot"
    )]
    PitWithoutContact { at: String },
    #[error(
        "{key} = {} m: a round pit must be narrower than the contact ellipse across the track, \
         {:.3} mm on the {race} race at the most loaded ball's {ball_load_n:.1} N; a wider \
         spall is a slot ({at}.spall_shape = \"slot\")",
        crate::config::Shown(*.width_m),
        .across_m * 1e3
    )]
    PitWiderThanContact {
        key: String,
        at: String,
        width_m: f64,
        across_m: f64,
        race: &'static str,
        ball_load_n: f64,
    },
}

/// ISO 76's static load rating of a ball bearing: the contact pressure, MPa, at which its
/// races take a permanent dent of 1e-4 of the ball's diameter. Unpreloaded, under Stribeck's
/// 5 F_r / Z, the 6205 reaches it between 7.9 and 8.0 kN (its published C0: 7.8 kN);
/// preloaded, the load is shared by the exact equilibrium, about 4.3 F_r / Z at heavy loads
/// (between 9.2 and 9.3 kN with the
/// CWRU bench's preload).
pub const MAX_CONTACT_PRESSURE_MPA: f64 = 4_200.0;

/// Upper edge of the anti-alias filter's passband, as a fraction of the output sample rate:
/// above it the signal is the filter's transition band (typical DAQs: 0.40-0.45).
pub const ANTI_ALIAS_PASSBAND: f64 = 0.4167;

/// The RNG stream of a channel's noise: the first channel keeps the historical stream;
/// the others are keyed by the sensor name, so adding a sensor leaves the others' noise as
/// it was.
fn noise_stream(channel: usize, name: &str) -> u64 {
    if channel == 0 {
        return STREAM_NOISE;
    }
    // FNV-1a: stable across platforms and releases (std's hasher is not)
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    h | (1 << 63)
}

/// The chain of one accelerometer.
struct Channel {
    decimator: Option<Decimator>,
    /// decimated outputs not yet delivered: (output index, value)
    ready: VecDeque<(i64, f64)>,
    noise: PinkNoise,
    noise_rms: f64,
    /// the machine's own vibration, added with the noise
    background: Option<crate::background::Background>,
    /// mean-square signal of the warm-up revolution, (m/s^2)^2
    signal_power: f64,
}

/// The data-acquisition chain around a running rig.
pub struct Daq {
    rig: Rig,
    channels: Vec<Channel>,
    sample_rate_hz: f64,
    substeps: usize,
    block_size: usize,
    pulses_per_rev: u32,
    /// internal step index (0 at t = 0)
    internal: i64,
    tacho: VecDeque<f64>,
    last_pulse_count: i64,
    next_index: u64,
    /// changes not yet delivered in a block, in sample order; the first `applied` of them
    /// the model has already taken
    changes: VecDeque<Change>,
    applied: usize,
    /// the configuration in force after the last change the model took
    in_force: RigConfig,
    /// the outputs of a pair of steps' first half, and of its end
    mid: Outputs,
    end: Vec<f64>,
    /// whether two steps may be taken as one (see [`Rig::step_pair`])
    step_pairs: bool,
}

impl Daq {
    /// Builds the model and the chain, runs the warm-up and calibrates the noise.
    pub fn new(cfg: &RigConfig) -> Result<Daq, DaqError> {
        Self::build(cfg, true)
    }

    /// [`Daq::new`] with every internal step taken on its own, never two as one (see
    /// [`Rig::step_pair`]): slower, and different from the default by less than the step's
    /// own error, which is what the tests check.
    pub fn without_step_pairs(cfg: &RigConfig) -> Result<Daq, DaqError> {
        Self::build(cfg, false)
    }

    fn build(cfg: &RigConfig, step_pairs: bool) -> Result<Daq, DaqError> {
        check_config(cfg)?;
        let fs = cfg.daq.sample_rate_hz;
        let substeps = cfg.daq.substeps as usize;
        let dt = 1.0 / (fs * substeps as f64);
        let warm_steps = (cfg.daq.warmup_s / dt).round() as i64;
        let model = Model::from_config(cfg);
        let rev = (fs / model.kinematics.shaft_speed_hz(0.0)).round() as i64;
        // a long timeline ends on a stop request, as the warm-up does
        let changes = crate::timeline::events_or_stop(cfg, &crate::stop::Stop::process())?
            .ok_or(DaqError::Stopped)?;
        check_changes(&changes)?;
        let changes = changes.into();
        let rig = Rig::new(model, dt, -(warm_steps as f64) * dt, cfg.seed)?;
        let taps = (substeps > 1).then(|| {
            kaiser_lowpass(
                fs * substeps as f64,
                ANTI_ALIAS_PASSBAND * fs,
                0.5833 * fs, // the stop band mirrors the passband about fs / 2
                80.0,
            )
        });
        let channels = cfg
            .sensors()
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
                rng.set_stream(noise_stream(k, &s.name));
                Channel {
                    decimator: taps
                        .as_ref()
                        .map(|t| Decimator::new(t.clone(), substeps, -warm_steps + 1)),
                    ready: VecDeque::new(),
                    background: cfg.background.as_ref().map(|b| {
                        let mut r = ChaCha8Rng::seed_from_u64(cfg.seed);
                        r.set_stream(noise_stream(k, &s.name) ^ STREAM_BACKGROUND);
                        crate::background::Background::new(b, fs, cfg.rig.shaft_speed_hz, r)
                    }),
                    noise: PinkNoise::new(fs, 5.0, rng),
                    noise_rms: 0.0,
                    signal_power: 0.0,
                }
            })
            .collect();
        let mut daq = Daq {
            rig,
            channels,
            sample_rate_hz: fs,
            substeps,
            block_size: cfg.daq.block_size,
            pulses_per_rev: cfg.daq.tacho_pulses_per_rev,
            internal: -warm_steps,
            tacho: VecDeque::new(),
            last_pulse_count: 0,
            next_index: 0,
            changes,
            applied: 0,
            in_force: cfg.clone(),
            mid: Outputs::default(),
            end: Vec::new(),
            step_pairs,
        };
        daq.last_pulse_count = daq.pulse_count();
        // warm-up: run until every output before sample 0 has left the decimators (the
        // centred filter delivers output m half a filter length after input m * substeps),
        // measuring each channel's power over the last revolution before it
        let mut acc = vec![(0.0, 0usize); daq.channels.len()];
        // a long warm-up (up to a minute of signal at many substeps) ends on a stop request
        let stop = crate::stop::Stop::process();
        let mut steps: u64 = 0;
        loop {
            steps += 1;
            if steps.is_multiple_of(4096) && stop.is_requested() {
                return Err(DaqError::Stopped);
            }
            for (ch, (sum, cnt)) in daq.channels.iter_mut().zip(acc.iter_mut()) {
                while let Some(&(m, y)) = ch.ready.front() {
                    if m >= 0 {
                        break;
                    }
                    if m >= -rev {
                        *sum += y * y;
                        *cnt += 1;
                    }
                    ch.ready.pop_front();
                }
            }
            if daq.channels[0].ready.front().is_some_and(|&(m, _)| m >= 0) {
                break;
            }
            daq.advance();
        }
        daq.tacho.retain(|&p| p >= 0.0);
        for (ch, &(sum, cnt)) in daq.channels.iter_mut().zip(&acc) {
            ch.signal_power = if cnt > 0 { sum / cnt as f64 } else { 0.0 };
            ch.noise_rms = if cfg.daq.noise_rms_m_s2 > 0.0 {
                cfg.daq.noise_rms_m_s2
            } else {
                (ch.signal_power / 10f64.powf(cfg.daq.snr_db / 10.0)).sqrt()
            };
        }
        Ok(daq)
    }

    fn pulse_count(&self) -> i64 {
        self.pulses_at(self.rig.tacho_angle())
    }

    fn pulses_at(&self, angle_rad: f64) -> i64 {
        crate::rig::fault::floor_i64(angle_rad * self.pulses_per_rev as f64 / (2.0 * PI))
    }

    /// Whether a change takes effect at the start of internal step `internal`.
    fn change_due(&self, internal: i64) -> bool {
        self.changes
            .get(self.applied)
            .is_some_and(|c| c.sample_index as i128 * self.substeps as i128 <= internal as i128)
    }

    /// One or two internal steps: integrate (two steps as one where no change falls between
    /// them and the forces allow), detect tacho edges, feed the decimators.
    fn advance(&mut self) {
        // a change holds from its sample on: the model takes it at that sample's time
        while self.change_due(self.internal) {
            let c = &self.changes[self.applied];
            self.rig.apply_changes(&c.config);
            self.in_force = c.config.clone();
            self.applied += 1;
        }
        let mut a0 = self.rig.tacho_angle();
        if !self.step_pairs || self.change_due(self.internal + 1) {
            self.rig.step();
        } else {
            let mut mid = std::mem::take(&mut self.mid);
            self.rig.step_pair(&mut mid);
            self.take_step(a0, mid.tacho_angle_rad, &mid.accel);
            a0 = mid.tacho_angle_rad;
            self.mid = mid;
        }
        let mut end = std::mem::take(&mut self.end);
        end.clear();
        end.extend((0..self.channels.len()).map(|c| self.rig.sensor_accel(c)));
        self.take_step(a0, self.rig.tacho_angle(), &end);
        self.end = end;
    }

    /// The outputs of one internal step that went from tacho angle `a0` to `a1`.
    fn take_step(&mut self, a0: f64, a1: f64, accel: &[f64]) {
        self.internal += 1;
        let count = self.pulses_at(a1);
        let per = 2.0 * PI / self.pulses_per_rev as f64;
        for k in (self.last_pulse_count + 1)..=count {
            let target = k as f64 * per;
            let frac = if a1 > a0 {
                (target - a0) / (a1 - a0)
            } else {
                1.0
            };
            let internal_pos = (self.internal - 1) as f64 + frac.clamp(0.0, 1.0);
            self.tacho.push_back(internal_pos / self.substeps as f64);
        }
        self.last_pulse_count = count;
        for (ch, &a) in self.channels.iter_mut().zip(accel) {
            match &mut ch.decimator {
                Some(d) => {
                    if let Some(out) = d.push(a) {
                        ch.ready.push_back(out);
                    }
                }
                None => ch.ready.push_back((self.internal, a)),
            }
        }
    }

    /// The rig being sampled.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
    /// Number of channels (sensors).
    pub fn channels(&self) -> usize {
        self.channels.len()
    }
    /// Noise rms of each channel, m/s^2.
    pub fn noise_rms(&self) -> Vec<f64> {
        self.channels.iter().map(|c| c.noise_rms).collect()
    }
    /// Mean-square signal of channel `channel` over the warm-up revolution, (m/s^2)^2.
    pub fn warmup_signal_power(&self, channel: usize) -> f64 {
        self.channels.get(channel).map_or(0.0, |c| c.signal_power)
    }
    /// Index of the next sample to be produced.
    pub fn next_sample_index(&self) -> u64 {
        self.next_index
    }

    /// The first sample the model has not simulated past: the earliest a change can take
    /// effect (the model runs ahead of the delivered samples by the anti-alias filter's delay).
    pub fn first_open_sample(&self) -> u64 {
        (self.internal.max(0) as u64).div_ceil(self.substeps as u64)
    }

    /// Schedules a live change of `set` (changeable keys, as [`RigConfig::with_changes`]
    /// takes them) at the first block boundary the model has not reached, on top of what is
    /// in force there; the timeline's later events are rebased on it (they keep their own
    /// keys and times). Returns the change as scheduled.
    pub fn schedule_live(&mut self, set: Vec<(String, toml::Value)>) -> Result<Change, DaqError> {
        let block = self.block_size as u64;
        let index = self.first_open_sample().div_ceil(block) * block;
        let at = self.changes.partition_point(|c| c.sample_index <= index);
        let before = match at {
            0 => &self.in_force,
            k => &self.changes[k - 1].config,
        };
        let checked = |c: crate::timeline::Change| -> Result<_, DaqError> {
            check_config(&c.config).map_err(|e| DaqError::InChange {
                cause: c.cause.to_string(),
                source: Box::new(e),
            })?;
            Ok(c)
        };
        let change = checked(crate::timeline::change(
            before,
            set,
            index,
            Cause::Parameter,
        )?)?;
        // the later ones, rebuilt in order on the new state, each meeting the rules; the
        // timeline is replaced only when all do, so a refused set loses no event
        let mut prev = change.config.clone();
        let mut later = Vec::new();
        for c in self.changes.iter().skip(at) {
            let next = checked(crate::timeline::change(
                &prev,
                c.set.clone(),
                c.sample_index,
                c.cause.clone(),
            )?)?;
            prev = next.config.clone();
            later.push(next);
        }
        self.changes.truncate(at);
        self.changes.push_back(change.clone());
        self.changes.extend(later);
        Ok(change)
    }

    /// The first sensor's next `seconds` of signal at least, in whole blocks, m/s^2: what a
    /// tool that studies one channel wants.
    pub fn first_sensor_samples(&mut self, seconds: f64) -> Result<Vec<f64>, DaqError> {
        let n = (seconds * self.sample_rate_hz()) as usize;
        let mut x = Vec::with_capacity(n);
        while x.len() < n {
            x.extend(
                self.next_block()?.channels[0]
                    .samples
                    .iter()
                    .map(|&v| v as f64),
            );
        }
        Ok(x)
    }

    /// Simulates and returns the next block; a non-finite sample is an error, never data.
    pub fn next_block(&mut self) -> Result<Block, DaqError> {
        let first = self.next_index;
        let n = self.block_size;
        let mut out: Vec<ChannelBlock> = (0..self.channels.len())
            .map(|_| ChannelBlock {
                samples: Vec::with_capacity(n),
                clean: Vec::with_capacity(n),
            })
            .collect();
        let mut produced = 0;
        while produced < n {
            // the channels are decimated in lockstep: all have an output or none has
            if self.channels[0].ready.is_empty() {
                self.advance();
                continue;
            }
            for (ch, o) in self.channels.iter_mut().zip(out.iter_mut()) {
                if let Some((m, y)) = ch.ready.pop_front() {
                    // sample k is the sensor at t = k / fs (the release-mode test of this is
                    // `accel_and_tacho_share_sample_zero_for_every_substep_count`)
                    debug_assert_eq!(m as u64, first + produced as u64);
                    o.clean.push(y as f32);
                    let machine = ch.background.as_mut().map_or(0.0, |b| b.next_sample());
                    o.samples
                        .push((y + machine + ch.noise_rms * ch.noise.next_sample()) as f32);
                }
            }
            produced += 1;
        }
        self.next_index = first + n as u64;
        let end = self.next_index as f64;
        let mut tacho_positions = Vec::new();
        while let Some(&p) = self.tacho.front() {
            if p >= end {
                break;
            }
            tacho_positions.push(p);
            self.tacho.pop_front();
        }
        let mut changes = Vec::new();
        while self.applied > 0
            && self
                .changes
                .front()
                .is_some_and(|c| (c.sample_index as f64) < end)
        {
            if let Some(c) = self.changes.pop_front() {
                changes.push(c);
            }
            self.applied -= 1;
        }
        for (channel, o) in out.iter().enumerate() {
            let bad = o
                .samples
                .iter()
                .chain(&o.clean)
                .position(|v| !v.is_finite());
            if let Some(i) = bad {
                let i = i % n;
                return Err(DaqError::NonFinite {
                    channel,
                    sample_index: first + i as u64,
                    value: if o.samples[i].is_finite() {
                        o.clean[i]
                    } else {
                        o.samples[i]
                    },
                });
            }
        }
        Ok(Block {
            first_sample_index: first,
            channels: out,
            tacho_positions,
            changes,
        })
    }
}

/// The checks of a configuration that need no model (cheap: a dataset's plan runs them on
/// every item before anything is simulated).
pub fn check_config(cfg: &RigConfig) -> Result<(), DaqError> {
    // stability of the explicitly treated contact remainder: omega dt < ~1 with margin, taking
    // the stiffest plausible loaded contact (all balls of a bearing on the lightest mass)
    let rate = cfg.daq.sample_rate_hz * cfg.daq.substeps as f64;
    let dt = 1.0 / rate;
    let k_contact =
        cfg.bearing.balls as f64 * 1.5 * cfg.bearing.hertz_constant_n_per_m1_5 * (30e-6f64).sqrt()
            / 2.0;
    let m_min = cfg.bearing.shaft_mass_kg.min(cfg.bearing.pedestal_mass_kg);
    let max = 0.5 / (k_contact / m_min).sqrt();
    if dt > max {
        return Err(DaqError::StepTooLong { rate, dt, max });
    }
    if cfg.rig.preset == crate::config::Preset::BearingBench {
        check_bench_contacts(cfg)?;
    }
    Ok(())
}

/// Each change's configuration meets the same physical rules as the start's.
fn check_changes(changes: &[Change]) -> Result<(), DaqError> {
    for c in changes {
        check_config(&c.config).map_err(|e| DaqError::InChange {
            cause: c.cause.to_string(),
            source: Box::new(e),
        })?;
    }
    Ok(())
}

/// [`check_config`] of a run's start and of every `[[event]]` change: what [`Daq::new`]
/// checks before it simulates, for a tool that plans runs (a dataset).
pub fn check_run(cfg: &RigConfig) -> Result<(), DaqError> {
    check_config(cfg)?;
    let changes = crate::timeline::events_or_stop(cfg, &crate::stop::Stop::process())?
        .ok_or(DaqError::Stopped)?;
    check_changes(&changes)
}

/// The bench's bearing under its load, and its round pits in their contacts: the static
/// contact pressure within the races' rating, a pit narrower than the ellipse it lies in.
fn check_bench_contacts(cfg: &RigConfig) -> Result<(), DaqError> {
    use crate::config::{FaultKind, SpallShape};
    let g = crate::rig::BearingGeometry::from_config(&cfg.bearing);
    let q = crate::rig::bearing::bench_max_ball_load_n(cfg);
    let pressure_mpa = |inner: bool| {
        let e = g.contact_ellipse(inner, q);
        let p = 1.5 * q / (std::f64::consts::PI * e.half_across_m * e.half_along_m) * 1e-6;
        // an ellipse that overflowed is no contact this model can carry
        if e.half_across_m.is_finite() && e.half_along_m.is_finite() {
            p
        } else {
            f64::INFINITY
        }
    };
    // an unloaded bench has no contact to press; NaN (an overflowing load) is refused
    let p = if q == 0.0 {
        0.0
    } else {
        pressure_mpa(true).max(pressure_mpa(false))
    };
    if !(q.is_finite() && p <= MAX_CONTACT_PRESSURE_MPA) {
        return Err(DaqError::Overloaded {
            load_n: cfg.rig.bench_radial_load_n,
            weight_n: cfg.bearing.shaft_mass_kg * cfg.rig.gravity_m_s2,
            preloaded: cfg.bearing.preload_m > 0.0,
            ball_load_n: q,
            pressure_mpa: p,
        });
    }
    let sections = std::iter::once(("fault".to_string(), &cfg.fault)).chain(
        cfg.faults
            .iter()
            .enumerate()
            .map(|(i, f)| (format!("faults[{i}]"), f)),
    );
    for (at, f) in sections {
        if f.spall_shape != SpallShape::RoundPit {
            continue;
        }
        let races: &[bool] = match f.kind {
            FaultKind::InnerLocalized => &[true],
            FaultKind::OuterLocalized => &[false],
            FaultKind::BallLocalized => &[true, false],
            _ => &[],
        };
        // a ball's pit meets both races: the narrower contact decides
        if q == 0.0 && !races.is_empty() {
            return Err(DaqError::PitWithoutContact { at });
        }
        let narrowest = races
            .iter()
            .map(|&inner| (2.0 * g.contact_ellipse(inner, q).half_across_m, inner))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((across_m, inner)) = narrowest
            && f.spall_width_m >= across_m
        {
            return Err(DaqError::PitWiderThanContact {
                key: format!("{at}.spall_width_m"),
                at,
                width_m: f.spall_width_m,
                across_m,
                race: if inner { "inner" } else { "outer" },
                ball_load_n: q,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_sample_is_an_error_naming_where_not_data() {
        let mut d = Daq::new(&RigConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(d.next_block().is_ok());
        // what an overflowing noise setting would do
        d.channels[0].noise_rms = f64::INFINITY;
        match d.next_block() {
            Err(DaqError::NonFinite {
                channel: 0,
                sample_index,
                ..
            }) => assert_eq!(sample_index, 4800),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn noise_streams_are_stable_and_distinct() {
        assert_eq!(noise_stream(0, "bearing1"), STREAM_NOISE);
        assert_eq!(noise_stream(1, "bearing2"), noise_stream(3, "bearing2"));
        assert_ne!(noise_stream(1, "bearing2"), noise_stream(1, "bearing3"));
        assert_ne!(noise_stream(1, "x"), STREAM_NOISE);
    }
}

#[cfg(test)]
mod bench_contact_tests {
    use super::*;

    fn cwru(sets: &[&str]) -> RigConfig {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/cwru-drive-end.toml");
        RigConfig::from_file(&file, &sets).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The contact pressure limit is ISO 76's static rating: the 6205's published C0,
    /// 7.8 kN (SKF), is where the bench starts to refuse a radial load (unpreloaded,
    /// weightless, no clearance), within 5 % (Hamrock-Brewe's fits and Stribeck's 5 F_r / Z
    /// against the standard's own factors). 1e300 N is refused too, not left to the statics.
    #[test]
    fn a_radial_load_beyond_the_bearings_static_rating_is_refused() {
        let c0_n = 7_800.0;
        let at = |load: f64| {
            let l = format!("rig.bench_radial_load_n={load:e}");
            let cfg = cwru(&[
                &l,
                "bearing.preload_m=0",
                "rig.gravity_m_s2=0",
                "bearing.clearance_m=0",
            ]);
            check_config(&cfg)
        };
        assert!(at(0.95 * c0_n).is_ok());
        for load in [1.05 * c0_n, 5e6] {
            match at(load) {
                Err(e @ DaqError::Overloaded { .. }) => {
                    assert!(e.to_string().contains("rig.bench_radial_load_n"), "{e}")
                }
                other => panic!("{load} N: {other:?}"),
            }
        }
        assert!(check_config(&cwru(&[])).is_ok());
        // beyond 1e7 N the configuration refuses it, short of where the statics overflow
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/cwru-drive-end.toml");
        for load in ["1e9", "1e300"] {
            let sets = vec![format!("rig.bench_radial_load_n={load}")];
            let e = RigConfig::from_file(&file, &sets)
                .err()
                .map(|e| e.to_string());
            assert!(
                e.as_deref()
                    .is_some_and(|e| e.contains("rig.bench_radial_load_n")),
                "{load}: {e:?}"
            );
        }
        // an unloaded bench presses no contact
        let idle = [
            "rig.bench_radial_load_n=0",
            "rig.gravity_m_s2=0",
            "bearing.preload_m=0",
        ];
        assert!(check_config(&cwru(&idle)).is_ok());
        // preloaded, the exact load sharing carries more: the shipped bench takes 9 kN and
        // refuses 9.5 kN
        assert!(check_config(&cwru(&["rig.bench_radial_load_n=9000"])).is_ok());
        assert!(matches!(
            check_config(&cwru(&["rig.bench_radial_load_n=9500"])),
            Err(DaqError::Overloaded { .. })
        ));
    }

    /// A round pit wider than the contact ellipse it lies in is refused by its key (the
    /// ellipse at the CWRU drive end's most loaded ball, 111 N: 1.04 mm across on the outer
    /// race, 1.28 mm on the inner); a ball's pit meets both, so the narrower decides.
    #[test]
    fn a_round_pit_wider_than_its_contact_is_refused() {
        let ok = |sets: &[&str]| check_config(&cwru(sets));
        assert!(
            ok(&[
                "fault.kind=\"outer-localized\"",
                "fault.spall_width_m=1.0e-3"
            ])
            .is_ok()
        );
        assert!(
            ok(&[
                "fault.kind=\"inner-localized\"",
                "fault.spall_width_m=1.2e-3"
            ])
            .is_ok()
        );
        for (kind, w) in [
            ("outer-localized", "1.1e-3"),
            ("inner-localized", "1.3e-3"),
            ("ball-localized", "1.1e-3"),
        ] {
            let (k, w) = (
                format!("fault.kind=\"{kind}\""),
                format!("fault.spall_width_m={w}"),
            );
            match ok(&[&k, &w]) {
                Err(e @ DaqError::PitWiderThanContact { race, .. }) => {
                    let text = e.to_string();
                    assert!(
                        text.contains("fault.spall_width_m") && text.contains("slot"),
                        "{text}"
                    );
                    // the outer race's contact is the narrower one
                    let want = if kind == "inner-localized" {
                        "inner"
                    } else {
                        "outer"
                    };
                    assert_eq!(race, want, "{text}");
                }
                other => panic!("{kind} {w}: {other:?}"),
            }
        }
        // a change meets the rule as the start does
        let event = "event=[{at_s = 0.5, set = {\"fault.kind\" = \"outer-localized\", \"fault.spall_width_m\" = 5e-3}}]";
        match Daq::new(&cwru(&[event])) {
            Err(e @ DaqError::InChange { .. }) => {
                let text = e.to_string();
                assert!(
                    text.contains("event 0") && text.contains("fault.spall_width_m"),
                    "{text}"
                );
            }
            Err(other) => panic!("{other}"),
            Ok(_) => panic!("a 5 mm round pit was taken in an event"),
        }
        // an unloaded bench has no contact for a pit to take a share of
        let idle = [
            "fault.kind=\"outer-localized\"",
            "rig.bench_radial_load_n=0",
            "rig.gravity_m_s2=0",
            "bearing.preload_m=0",
        ];
        assert!(matches!(ok(&idle), Err(DaqError::PitWithoutContact { .. })));
        // a live set that would make a later event's state break the rule is refused whole:
        // the timeline keeps its event
        let event = "event=[{at_s = 5.0, set = {\"fault.kind\" = \"outer-localized\"}}]";
        let mut daq = Daq::new(&cwru(&[event])).unwrap_or_else(|e| panic!("{e}"));
        let wide = vec![("fault.spall_width_m".to_string(), toml::Value::Float(5e-3))];
        match daq.schedule_live(wide) {
            Err(e @ DaqError::InChange { .. }) => {
                assert!(e.to_string().contains("event 0"), "{e}")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(daq.changes.len(), 1);
        assert_eq!(daq.changes[0].sample_index, 60_000);
        let narrow = vec![(
            "fault.spall_width_m".to_string(),
            toml::Value::Float(0.5e-3),
        )];
        assert!(daq.schedule_live(narrow).is_ok());
        assert_eq!(daq.changes.len(), 2);
        // a dataset's planning checks the events as a run does
        assert!(matches!(
            check_run(&cwru(&[event, "fault.spall_width_m=5e-3"])),
            Err(DaqError::InChange { .. })
        ));
        // a slot of that width is the model's other shape
        assert!(
            ok(&[
                "fault.kind=\"outer-localized\"",
                "fault.spall_width_m=1.1e-3",
                "fault.spall_shape=\"slot\""
            ])
            .is_ok()
        );
    }
}
