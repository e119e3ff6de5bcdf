//! Computed order tracking: a signal sampled in time resampled to uniform shaft angle from
//! its tacho pulses, so that at a varying speed a shaft order (a mesh harmonic, a bearing's
//! fault order) is one line again. The angle between pulses is a monotone cubic (PCHIP,
//! Fritsch–Carlson) through the pulses' angles; the signal is read between its samples by a
//! Kaiser-windowed sinc (32 taps), which keeps the band to 0.42 fs within 0.1 %. The output
//! has at least as many samples per revolution as the input has at the lowest speed, so
//! resampling never folds content (it only interpolates).
//!
//! ```
//! use rigsim::dsp::order::OrderResampler;
//! // 10 Hz at 48 kHz: a pulse every 4800 samples
//! let pulses: Vec<f64> = (0..6).map(|k| 100.0 + 4800.0 * k as f64).collect();
//! let x: Vec<f64> = (0..30_000).map(|n| (2.0 * std::f64::consts::PI * n as f64 / 4800.0).sin()).collect();
//! let r = OrderResampler::new();
//! let a = r.resample(&x, &pulses, 1, 4800).expect("six pulses");
//! assert_eq!(a.samples.len(), 5 * 4800);
//! assert!((a.mean_speed_hz(48_000.0) - 10.0).abs() < 1e-9);
//! ```

use super::DspError;
use super::filter::bessel_i0;
use std::f64::consts::PI;

/// Taps each side of the interpolation point.
const HALF_TAPS: usize = 16;
/// Fractional positions the kernel is tabulated at (linear between them).
const PHASES: usize = 1024;
/// Kaiser beta of the kernel's window: ~80 dB side lobes.
const BETA: f64 = 8.0;

/// A signal at uniform angle.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleSignal {
    /// the samples, `samples_per_rev` per revolution, from the first pulse's angle on
    pub samples: Vec<f64>,
    pub samples_per_rev: usize,
    /// time of each revolution's start, in input samples (revolution k starts at sample
    /// k * samples_per_rev of `samples`)
    pub rev_start_sample: Vec<f64>,
}

impl AngleSignal {
    /// Mean shaft speed over the resampled span, Hz.
    pub fn mean_speed_hz(&self, sample_rate_hz: f64) -> f64 {
        let n = self.rev_start_sample.len();
        if n < 2 {
            return 0.0;
        }
        (n - 1) as f64 * sample_rate_hz / (self.rev_start_sample[n - 1] - self.rev_start_sample[0])
    }
}

/// The resampler, its interpolation kernel prepared once.
#[derive(Debug, Clone)]
pub struct OrderResampler {
    /// kernel at (phase p / PHASES + tap offset), PHASES + 1 rows of 2 HALF_TAPS
    table: Vec<f64>,
}

impl Default for OrderResampler {
    fn default() -> Self {
        Self::new()
    }
}

impl OrderResampler {
    pub fn new() -> Self {
        let taps = 2 * HALF_TAPS;
        let i0b = bessel_i0(BETA);
        let mut table = Vec::with_capacity((PHASES + 1) * taps);
        for p in 0..=PHASES {
            let frac = p as f64 / PHASES as f64;
            for k in 0..taps {
                // distance from the point to tap k (taps at -15..=16 around floor)
                let u = (k as f64 - (HALF_TAPS as f64 - 1.0)) - frac;
                let w = 1.0 - (u / HALF_TAPS as f64).powi(2);
                let win = if w > 0.0 {
                    bessel_i0(BETA * w.sqrt()) / i0b
                } else {
                    0.0
                };
                let sinc = if u.abs() < 1e-12 {
                    1.0
                } else {
                    (PI * u).sin() / (PI * u)
                };
                table.push(sinc * win);
            }
        }
        OrderResampler { table }
    }

    /// The signal at time `t` (input samples), windowed-sinc interpolated (0 outside).
    #[inline]
    fn at(&self, x: &[f64], t: f64) -> f64 {
        let base = t.floor();
        let frac = t - base;
        let pf = frac * PHASES as f64;
        let p = (pf as usize).min(PHASES - 1);
        let g = pf - p as f64;
        let taps = 2 * HALF_TAPS;
        let (r0, r1) = (
            &self.table[p * taps..(p + 1) * taps],
            &self.table[(p + 1) * taps..(p + 2) * taps],
        );
        let first = base as i64 - (HALF_TAPS as i64 - 1);
        let mut acc = 0.0;
        for k in 0..taps {
            let i = first + k as i64;
            if i >= 0 && (i as usize) < x.len() {
                acc += x[i as usize] * (r0[k] + g * (r1[k] - r0[k]));
            }
        }
        acc
    }

    /// `x` resampled to `samples_per_rev` samples per revolution between its first and
    /// last tacho pulse (`pulses`: fractional sample indices, `pulses_per_rev` per
    /// revolution). Needs at least two revolutions of strictly increasing pulses.
    pub fn resample(
        &self,
        x: &[f64],
        pulses: &[f64],
        pulses_per_rev: u32,
        samples_per_rev: usize,
    ) -> Result<AngleSignal, DspError> {
        let ppr = pulses_per_rev.max(1) as usize;
        if pulses.len() < 2 * ppr + 1 {
            return Err(DspError::TooShort {
                method: "order tracking (tacho pulses)",
                need: 2 * ppr + 1,
                have: pulses.len(),
            });
        }
        if let Some(k) = (1..pulses.len()).find(|&k| {
            !(pulses[k].is_finite() && pulses[k - 1].is_finite() && pulses[k] > pulses[k - 1])
        }) {
            return Err(DspError::Parameter(format!(
                "order tracking: tacho pulse {k} at {} does not follow pulse {} at {}: pulses \
                 must be finite and strictly increasing",
                pulses[k],
                k - 1,
                pulses[k - 1]
            )));
        }
        if samples_per_rev < 4 {
            return Err(DspError::Parameter(format!(
                "order tracking: {samples_per_rev} samples per revolution, need at least 4"
            )));
        }
        // whole revolutions only
        let revs = (pulses.len() - 1) / ppr;
        let knots = &pulses[..revs * ppr + 1];
        let slopes = pchip_slopes(knots);
        let step = 1.0 / samples_per_rev as f64; // revolutions
        let n = revs * samples_per_rev;
        let mut samples = Vec::with_capacity(n);
        for j in 0..n {
            // angle in pulse intervals
            let a = j as f64 * step * ppr as f64;
            let k = (a.floor() as usize).min(knots.len() - 2);
            let t = hermite(
                knots[k],
                knots[k + 1],
                slopes[k],
                slopes[k + 1],
                a - k as f64,
            );
            samples.push(self.at(x, t));
        }
        Ok(AngleSignal {
            samples,
            samples_per_rev,
            rev_start_sample: (0..=revs).map(|r| knots[r * ppr]).collect(),
        })
    }
}

/// Fritsch–Carlson slopes of t over unit angle steps: monotone, so the angle never runs
/// backwards between pulses.
fn pchip_slopes(t: &[f64]) -> Vec<f64> {
    let n = t.len();
    let d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for k in 1..n - 1 {
        let (a, b) = (d[k - 1], d[k]);
        // harmonic mean of positive neighbours (equal spacing in angle)
        m[k] = 2.0 * a * b / (a + b);
    }
    m
}

/// Cubic Hermite on [0, 1] between (0, y0) and (1, y1) with slopes m0, m1.
#[inline]
fn hermite(y0: f64, y1: f64, m0: f64, m1: f64, s: f64) -> f64 {
    let s2 = s * s;
    let s3 = s2 * s;
    (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (s3 - 2.0 * s2 + s) * m0
        + (-2.0 * s3 + 3.0 * s2) * y1
        + (s3 - s2) * m1
}

/// Samples per revolution that never fold content: the input's at the lowest speed
/// (the longest pulse interval), rounded up to a multiple of 8.
pub fn samples_per_rev_for(pulses: &[f64], pulses_per_rev: u32) -> usize {
    let longest = pulses.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let n = (longest * pulses_per_rev.max(1) as f64).ceil() as usize;
    n.div_ceil(8) * 8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dsp::Plans;

    /// At a constant speed the angle path reads the signal at its own sample spacing
    /// shifted by the first pulse's fraction: against the analytic signal the windowed sinc's
    /// error is below 1e-3 of the amplitude for content to 0.33 fs (the bearing resonance),
    /// far under the 12 dB SNR's noise (0.25 of the rms).
    #[test]
    fn a_constant_speed_signal_is_unchanged() {
        let fs = 48_000.0;
        let f = [100.0, 1_600.0, 16_000.0];
        let sig = |t: f64| {
            f.iter()
                .map(|&h| (2.0 * PI * h * t / fs).sin())
                .sum::<f64>()
        };
        let x: Vec<f64> = (0..60_000).map(|n| sig(n as f64)).collect();
        let pulses: Vec<f64> = (0..12).map(|k| 17.37 + 4800.0 * k as f64).collect();
        let a = OrderResampler::new()
            .resample(&x, &pulses, 1, 4800)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a.samples.len(), 11 * 4800);
        // away from the ends, where the kernel reaches past the record
        let worst = a.samples[100..a.samples.len() - 100]
            .iter()
            .enumerate()
            .map(|(j, &v)| (v - sig(17.37 + (j + 100) as f64)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3 * 3.0, "worst {worst}");
    }

    /// A pure order through a run-up 6 -> 18 Hz (revolutions 6 t + 0.6 t^2) is a chirp in
    /// time, smeared over many bins; in angle it is one line. 99 % of its energy must fall in
    /// the line's bin and its two neighbours (a sine on a bin with a Hann window puts all
    /// its energy in 3 bins); in time, well under half does.
    #[test]
    fn a_pure_order_in_a_run_up_becomes_one_line() {
        let fs = 48_000.0;
        let order = 30.0;
        let revs = |t: f64| 6.0 * t + 0.6 * t * t;
        let x: Vec<f64> = (0..(4.0 * fs) as usize)
            .map(|n| (2.0 * PI * order * revs(n as f64 / fs)).sin())
            .collect();
        let pulses: Vec<f64> = (0..)
            .map(|k: i32| (-6.0 + (36.0 + 2.4 * k as f64).sqrt()) / 1.2 * fs)
            .take_while(|&p| p < x.len() as f64)
            .collect();
        let n_rev = samples_per_rev_for(&pulses, 1);
        // the first revolution (from 6 Hz) is the longest: ~48000 / 6.1 samples
        assert!((7800..7900).contains(&n_rev), "{n_rev}");
        let a = OrderResampler::new()
            .resample(&x, &pulses, 1, n_rev)
            .unwrap_or_else(|e| panic!("{e}"));
        let share = |y: &[f64], line: usize| {
            let mut plans = Plans::new();
            let w = crate::dsp::window::hann(y.len());
            let mut buf: Vec<rustfft::num_complex::Complex<f64>> = y
                .iter()
                .zip(w.iter())
                .map(|(v, w)| rustfft::num_complex::Complex::new(v * w, 0.0))
                .collect();
            plans.complex.plan_fft_forward(buf.len()).process(&mut buf);
            let p: Vec<f64> = buf[..buf.len() / 2].iter().map(|c| c.norm_sqr()).collect();
            let total: f64 = p.iter().sum();
            let peak = (line.saturating_sub(1)..=line + 1)
                .map(|k| p[k])
                .sum::<f64>();
            peak / total
        };
        let revs_total = a.samples.len() / n_rev;
        let line = (order * revs_total as f64) as usize;
        let in_angle = share(&a.samples, line);
        assert!(in_angle > 0.99, "angle domain: {in_angle}");
        let mid = (order * 12.0 * x.len() as f64 / fs) as usize;
        let in_time = share(&x, mid);
        assert!(in_time < 0.5, "time domain: {in_time}");
    }

    #[test]
    fn bad_pulses_are_named() {
        let r = OrderResampler::new();
        let x = vec![0.0; 1000];
        assert!(matches!(
            r.resample(&x, &[0.0, 100.0], 1, 100),
            Err(DspError::TooShort { .. })
        ));
        let e = r.resample(&x, &[0.0, 100.0, 90.0, 300.0], 1, 100);
        assert!(matches!(e, Err(DspError::Parameter(m)) if m.contains("strictly increasing")));
    }
}
