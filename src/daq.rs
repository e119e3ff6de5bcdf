//! The sensor chain: the sprung-mass acceleration at the internal step rate, anti-alias
//! filtered and decimated to the output rate, pink noise at a set SNR, tacho pulses from the
//! shaft angle, cut into blocks. Pure: no clocks are read; stamps come from one anchor.

use crate::config::RigConfig;
use crate::rig::model::STREAM_NOISE;
use crate::rig::{Model, Rig, RigError};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// One block of the output stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Index of `samples[0]` since the stream started.
    pub first_sample_index: u64,
    /// Acceleration with sensor noise, m/s^2.
    pub samples: Vec<f32>,
    /// The same without noise (ground truth for labelled data and tests).
    pub clean: Vec<f32>,
    /// Tacho pulses inside [first, first + len) as fractional sample indices of the stream.
    pub tacho_positions: Vec<f64>,
}

/// Stamp of sample `index` for a stream whose sample 0 is at `anchor_ns`.
pub fn stamp_ns(anchor_ns: u64, index: u64, sample_rate_hz: f64) -> u64 {
    anchor_ns + (index as f64 / sample_rate_hz * 1e9).round() as u64
}

/// Zeroth-order modified Bessel function of the first kind (series; converges fast for the
/// Kaiser beta values used here).
fn bessel_i0(x: f64) -> f64 {
    let mut sum = 1.0;
    let mut term = 1.0;
    let q = x * x / 4.0;
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// Linear-phase low-pass FIR by the Kaiser window method.
///
/// `pass_hz` and `stop_hz` are the band edges, `atten_db` the stop-band attenuation.
pub fn kaiser_lowpass(fs_hz: f64, pass_hz: f64, stop_hz: f64, atten_db: f64) -> Vec<f64> {
    let dw = 2.0 * PI * (stop_hz - pass_hz) / fs_hz;
    let mut n = ((atten_db - 7.95) / (2.285 * dw)).ceil() as usize + 1;
    if n.is_multiple_of(2) {
        n += 1;
    }
    let beta = if atten_db > 50.0 {
        0.1102 * (atten_db - 8.7)
    } else if atten_db >= 21.0 {
        0.5842 * (atten_db - 21.0).powf(0.4) + 0.07886 * (atten_db - 21.0)
    } else {
        0.0
    };
    let fc = 0.5 * (pass_hz + stop_hz) / fs_hz; // cycles per sample
    let mid = (n - 1) as f64 / 2.0;
    let i0b = bessel_i0(beta);
    let mut h: Vec<f64> = (0..n)
        .map(|i| {
            let x = i as f64 - mid;
            let sinc = if x == 0.0 {
                2.0 * fc
            } else {
                (2.0 * PI * fc * x).sin() / (PI * x)
            };
            let r = x / mid;
            sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0b
        })
        .collect();
    let dc: f64 = h.iter().sum();
    h.iter_mut().for_each(|x| *x /= dc);
    h
}

/// Streaming decimator by an integer factor with a zero-delay (centred) linear-phase FIR:
/// output m is the filtered value at input index m * factor.
#[derive(Debug, Clone)]
pub struct Decimator {
    taps: Vec<f64>,
    factor: usize,
    buf: VecDeque<f64>,
    /// input index of buf[0]
    first: i64,
}

impl Decimator {
    pub fn new(taps: Vec<f64>, factor: usize, first_input_index: i64) -> Self {
        Decimator {
            buf: VecDeque::with_capacity(taps.len() + 1),
            taps,
            factor,
            first: first_input_index,
        }
    }

    /// Half the filter length: how far the output lags the input, in input samples.
    pub fn delay(&self) -> usize {
        (self.taps.len() - 1) / 2
    }

    /// Pushes one input; returns (output index, value) when one is complete.
    pub fn push(&mut self, x: f64) -> Option<(i64, f64)> {
        self.buf.push_back(x);
        if self.buf.len() > self.taps.len() {
            self.buf.pop_front();
            self.first += 1;
        }
        if self.buf.len() < self.taps.len() {
            return None;
        }
        let centre = self.first + self.delay() as i64;
        if centre.rem_euclid(self.factor as i64) != 0 {
            return None;
        }
        let y = self
            .taps
            .iter()
            .zip(self.buf.iter().rev())
            .map(|(h, x)| h * x)
            .sum();
        Some((centre.div_euclid(self.factor as i64), y))
    }
}

/// Pink (1/f) noise: the sum of one-pole low-passes of independent white noises with corner
/// frequencies an octave apart. Equal variance per pole gives equal power per octave, which
/// is the 1/f law between the lowest and highest corner.
#[derive(Debug, Clone)]
pub struct PinkNoise {
    poles: Vec<(f64, f64)>,
    state: Vec<f64>,
    norm: f64,
    rng: ChaCha8Rng,
}

impl PinkNoise {
    pub fn new(sample_rate_hz: f64, lowest_hz: f64, rng: ChaCha8Rng) -> Self {
        let mut poles = Vec::new();
        let mut f = lowest_hz;
        while f < 0.5 * sample_rate_hz {
            let a = (-2.0 * PI * f / sample_rate_hz).exp();
            poles.push((a, (1.0 - a * a).sqrt()));
            f *= 2.0;
        }
        let n = poles.len();
        let mut p = PinkNoise {
            poles,
            state: vec![0.0; n],
            norm: 1.0 / (n as f64).sqrt(),
            rng,
        };
        // start every pole in its stationary distribution
        for s in p.state.iter_mut() {
            *s = p.rng.sample::<f64, _>(StandardNormal);
        }
        p
    }

    /// Next sample, unit variance.
    pub fn next_sample(&mut self) -> f64 {
        let mut sum = 0.0;
        for (s, &(a, b)) in self.state.iter_mut().zip(&self.poles) {
            *s = a * *s + b * self.rng.sample::<f64, _>(StandardNormal);
            sum += *s;
        }
        sum * self.norm
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DaqError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(
        "daq.sample_rate_hz x daq.substeps = {rate} Hz gives an integration step of {dt:.3e} s; \
         the step must be below {max:.3e} s for the contact stiffness; raise daq.substeps"
    )]
    StepTooLong { rate: f64, dt: f64, max: f64 },
}

/// The data-acquisition chain around a running rig.
pub struct Daq {
    rig: Rig,
    decimator: Option<Decimator>,
    sample_rate_hz: f64,
    substeps: usize,
    block_size: usize,
    pulses_per_rev: u32,
    noise: PinkNoise,
    noise_rms: f64,
    /// internal step index (0 at t = 0)
    internal: i64,
    ready: VecDeque<(i64, f64)>,
    tacho: VecDeque<f64>,
    last_pulse_count: i64,
    next_index: u64,
    signal_power: f64,
}

impl Daq {
    /// Builds the model and the chain, runs the warm-up and calibrates the noise.
    pub fn new(cfg: &RigConfig) -> Result<Daq, DaqError> {
        cfg_checks(cfg)?;
        let fs = cfg.daq.sample_rate_hz;
        let substeps = cfg.daq.substeps as usize;
        let dt = 1.0 / (fs * substeps as f64);
        let warm_steps = (cfg.daq.warmup_s / dt).round() as i64;
        let model = Model::from_config(cfg);
        let rig = Rig::new(model, dt, -(warm_steps as f64) * dt, cfg.seed)?;
        let decimator = (substeps > 1).then(|| {
            let taps = kaiser_lowpass(fs * substeps as f64, 0.4167 * fs, 0.5833 * fs, 80.0);
            Decimator::new(taps, substeps, -warm_steps + 1)
        });
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(STREAM_NOISE);
        let mut daq = Daq {
            rig,
            decimator,
            sample_rate_hz: fs,
            substeps,
            block_size: cfg.daq.block_size,
            pulses_per_rev: cfg.daq.tacho_pulses_per_rev,
            noise: PinkNoise::new(fs, 5.0, rng),
            noise_rms: 0.0,
            internal: -warm_steps,
            ready: VecDeque::new(),
            tacho: VecDeque::new(),
            last_pulse_count: 0,
            next_index: 0,
            signal_power: 0.0,
        };
        daq.last_pulse_count = daq.pulse_count();
        // warm-up: run up to t = 0, measuring the signal power over the last revolution
        let rev = (fs / cfg.rig.shaft_speed_hz).round() as i64;
        let (mut acc, mut cnt) = (0.0, 0usize);
        while daq.internal < 0 {
            daq.advance();
            while let Some(&(m, y)) = daq.ready.front() {
                if m >= 0 {
                    break;
                }
                if m >= -rev {
                    acc += y * y;
                    cnt += 1;
                }
                daq.ready.pop_front();
            }
        }
        daq.tacho.retain(|&p| p >= 0.0);
        daq.signal_power = if cnt > 0 { acc / cnt as f64 } else { 0.0 };
        daq.noise_rms = if cfg.daq.noise_rms_m_s2 > 0.0 {
            cfg.daq.noise_rms_m_s2
        } else {
            (daq.signal_power / 10f64.powf(cfg.daq.snr_db / 10.0)).sqrt()
        };
        Ok(daq)
    }

    fn pulse_count(&self) -> i64 {
        (self.rig.tacho_angle() * self.pulses_per_rev as f64 / (2.0 * PI)).floor() as i64
    }

    /// One internal step: integrate, detect tacho edges, feed the decimator.
    fn advance(&mut self) {
        let a0 = self.rig.tacho_angle();
        self.rig.step();
        self.internal += 1;
        let a1 = self.rig.tacho_angle();
        let count = self.pulse_count();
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
        let a = self.rig.sensor_accel();
        match &mut self.decimator {
            Some(d) => {
                if let Some(out) = d.push(a) {
                    self.ready.push_back(out);
                }
            }
            None => self.ready.push_back((self.internal, a)),
        }
    }

    /// The rig being sampled.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
    pub fn noise_rms(&self) -> f64 {
        self.noise_rms
    }
    /// Mean-square signal of the warm-up revolution, (m/s^2)^2.
    pub fn warmup_signal_power(&self) -> f64 {
        self.signal_power
    }
    /// Index of the next sample to be produced.
    pub fn next_sample_index(&self) -> u64 {
        self.next_index
    }

    /// Simulates and returns the next block.
    pub fn next_block(&mut self) -> Block {
        let first = self.next_index;
        let n = self.block_size;
        let mut samples = Vec::with_capacity(n);
        let mut clean = Vec::with_capacity(n);
        while clean.len() < n {
            match self.ready.pop_front() {
                Some((m, y)) => {
                    debug_assert_eq!(m as u64, first + clean.len() as u64);
                    clean.push(y as f32);
                    samples.push((y + self.noise_rms * self.noise.next_sample()) as f32);
                }
                None => self.advance(),
            }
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
        Block {
            first_sample_index: first,
            samples,
            clean,
            tacho_positions,
        }
    }
}

fn cfg_checks(cfg: &RigConfig) -> Result<(), DaqError> {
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kaiser_filter_meets_its_specification() {
        let fs = 192_000.0;
        let h = kaiser_lowpass(fs, 20_000.0, 28_000.0, 80.0);
        assert!(h.len() % 2 == 1);
        let resp = |f: f64| -> f64 {
            let (mut re, mut im) = (0.0, 0.0);
            for (n, x) in h.iter().enumerate() {
                let w = 2.0 * PI * f / fs * n as f64;
                re += x * w.cos();
                im -= x * w.sin();
            }
            (re * re + im * im).sqrt()
        };
        for f in [0.0, 1000.0, 10_000.0, 15_000.0, 19_900.0] {
            assert!((resp(f) - 1.0).abs() < 1e-3, "passband at {f}: {}", resp(f));
        }
        for f in [28_100.0, 40_000.0, 60_000.0, 95_000.0] {
            // Kaiser's formula is an estimate; allow 3 dB on the 80 dB design
            assert!(
                resp(f) < 10f64.powf(-77.0 / 20.0),
                "stopband at {f}: {}",
                resp(f)
            );
        }
    }

    #[test]
    fn decimator_is_aligned_with_the_input_time() {
        // a slow sine through the decimator must come out at the same phase
        let fs = 192_000.0;
        let h = kaiser_lowpass(fs, 20_000.0, 28_000.0, 80.0);
        let mut d = Decimator::new(h, 4, -1000);
        let f0 = 1234.5;
        let mut worst: f64 = 0.0;
        for i in -1000..20_000i64 {
            let x = (2.0 * PI * f0 * i as f64 / fs).sin();
            if let Some((m, y)) = d.push(x) {
                let expect = (2.0 * PI * f0 * (m * 4) as f64 / fs).sin();
                if m > 0 {
                    worst = worst.max((y - expect).abs());
                }
            }
        }
        assert!(worst < 2e-3, "{worst}");
    }

    #[test]
    fn pink_noise_falls_10_db_per_decade() {
        let fs = 48_000.0;
        let mut p = PinkNoise::new(fs, 5.0, ChaCha8Rng::seed_from_u64(5));
        let n = 1 << 20;
        let x: Vec<f64> = (0..n).map(|_| p.next_sample()).collect();
        let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.1, "variance {var}");
        let psd = crate::dsp::spectrum::welch_psd(&x, fs, 8192);
        let band = |lo: f64, hi: f64| -> f64 {
            let df = fs / 8192.0;
            let (a, b) = ((lo / df) as usize, (hi / df) as usize);
            psd[a..b].iter().sum::<f64>() / (b - a) as f64
        };
        // one decade apart: 10 dB down within 1.5 dB (the octave-spaced poles ripple by less)
        for (f1, f2) in [(100.0, 1000.0), (1000.0, 10_000.0)] {
            let drop = 10.0 * (band(f1 * 0.9, f1 * 1.1) / band(f2 * 0.9, f2 * 1.1)).log10();
            assert!((drop - 10.0).abs() < 1.5, "{f1}->{f2}: {drop} dB");
        }
    }

    #[test]
    fn stamps_come_from_the_anchor() {
        assert_eq!(stamp_ns(1_000, 48_000, 48_000.0), 1_000_001_000);
        assert_eq!(
            stamp_ns(0, 4_800 * 1_000_000, 48_000.0),
            100_000 * 1_000_000_000
        );
    }
}
