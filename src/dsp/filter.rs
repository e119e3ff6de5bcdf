//! FIR design and streaming decimation: a linear-phase low-pass by the Kaiser window
//! method and a zero-delay (centred) decimator by an integer factor.

use std::f64::consts::PI;

/// Zeroth-order modified Bessel function of the first kind (series; converges fast for the
/// Kaiser beta values used here).
pub(crate) fn bessel_i0(x: f64) -> f64 {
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
    /// the taps, last first: output = reversed taps . the window, oldest first
    reversed: Vec<f64>,
    factor: usize,
    /// the last taps.len() inputs, stored twice over (at i and i + len), so that the window
    /// is always one contiguous slice
    buf: Vec<f64>,
    /// where the next input goes, 0..len
    pos: usize,
    /// inputs held, up to len
    filled: usize,
    /// input index of the window's oldest input
    first: i64,
}

impl Decimator {
    pub fn new(taps: Vec<f64>, factor: usize, first_input_index: i64) -> Self {
        let len = taps.len();
        Decimator {
            reversed: taps.into_iter().rev().collect(),
            factor,
            buf: vec![0.0; 2 * len],
            pos: 0,
            filled: 0,
            first: first_input_index,
        }
    }

    /// Half the filter length: how far the output lags the input, in input samples.
    pub fn delay(&self) -> usize {
        self.reversed.len().saturating_sub(1) / 2
    }

    /// Pushes one input; returns (output index, value) when one is complete.
    pub fn push(&mut self, x: f64) -> Option<(i64, f64)> {
        let len = self.reversed.len();
        if len == 0 {
            return None;
        }
        self.buf[self.pos] = x;
        self.buf[self.pos + len] = x;
        self.pos = if self.pos + 1 == len { 0 } else { self.pos + 1 };
        if self.filled < len {
            self.filled += 1;
            if self.filled < len {
                return None;
            }
        } else {
            self.first += 1;
        }
        let centre = self.first + self.delay() as i64;
        if centre.rem_euclid(self.factor as i64) != 0 {
            return None;
        }
        let window = &self.buf[self.pos..self.pos + len];
        Some((
            centre.div_euclid(self.factor as i64),
            dot(&self.reversed, window),
        ))
    }
}

/// a . b over four partial sums (independent chains, so the adds overlap).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (aq, bq) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = aq
        .remainder()
        .iter()
        .zip(bq.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (a4, b4) in aq.zip(bq) {
        for l in 0..4 {
            acc[l] += a4[l] * b4[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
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
        let mut compared = 0;
        for i in -1000..20_000i64 {
            let x = (2.0 * PI * f0 * i as f64 / fs).sin();
            if let Some((m, y)) = d.push(x) {
                let expect = (2.0 * PI * f0 * (m * 4) as f64 / fs).sin();
                // outputs before 0 still see the filter's zero start-up
                if m > 0 {
                    worst = worst.max((y - expect).abs());
                    compared += 1;
                }
            }
        }
        // every fourth input from index 0 until the filter's half length before the end
        let expect = (20_000 - d.delay() as i64) / 4 - 1;
        assert!(
            (compared as i64 - expect).abs() <= 1,
            "{compared} outputs compared, {expect} expected"
        );
        assert!(worst < 2e-3, "{worst}");
    }

    #[test]
    fn decimator_output_is_the_centred_convolution() {
        // output m = sum_k h[k] x[m f + delay - k] over inputs that exist, for an input that
        // is no special function (a deterministic pseudo-random sequence); the sum's order
        // differs, so rounding only: 1e-14 of the output's scale
        let h = kaiser_lowpass(96_000.0, 20_000.0, 28_000.0, 80.0);
        let (f, start) = (2usize, -37i64);
        let x: Vec<f64> = (0..3000u64)
            .map(|i| ((i.wrapping_mul(2_654_435_761) % 1000) as f64 / 500.0) - 1.0)
            .collect();
        let mut d = Decimator::new(h.clone(), f, start);
        let delay = d.delay() as i64;
        let mut outputs = 0;
        for &xi in &x {
            if let Some((m, y)) = d.push(xi) {
                let centre = m * f as i64 + delay - start;
                let want: f64 = h
                    .iter()
                    .enumerate()
                    .map(|(k, hk)| hk * x[(centre - k as i64) as usize])
                    .sum();
                assert!((y - want).abs() < 1e-14, "output {m}: {y} vs {want}");
                outputs += 1;
            }
        }
        assert!(outputs > 1000, "{outputs} outputs");
    }
}
