//! FIR design and streaming decimation: a linear-phase low-pass by the Kaiser window
//! method and a zero-delay (centred) decimator by an integer factor.

use std::collections::VecDeque;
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
}
