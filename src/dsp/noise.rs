//! Coloured noise sources.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::{PI, SQRT_2};

/// Pink (1/f) noise: one white noise through a cascade of first-order sections, each a pole
/// with a zero half an octave above it, the poles an octave apart from the lowest corner up
/// to half the sample rate. Each section steps the response down by 20 log10 √2 = 3 dB an
/// octave, so the cascade falls 3 dB per octave, the 1/f law, with a ripple of 0.1 dB
/// peak to peak over 40 Hz – 5 kHz (0.4 dB over 20 Hz – 10 kHz for 5 Hz at 48 kHz, from the
/// response). One random number per sample, and a linear time-invariant filter, so the
/// noise is stationary (not cyclostationary) at every frequency.
#[derive(Debug, Clone)]
pub struct PinkNoise {
    /// per section: its pole and its zero (z-plane, real)
    sections: Vec<(f64, f64)>,
    /// per section: its state (transposed direct form II)
    state: Vec<f64>,
    /// scales the white input to unit output variance
    gain: f64,
    rng: ChaCha8Rng,
}

impl PinkNoise {
    pub fn new(sample_rate_hz: f64, lowest_hz: f64, rng: ChaCha8Rng) -> Self {
        let mut sections = Vec::new();
        let mut f = lowest_hz;
        while f < 0.5 * sample_rate_hz {
            let pole = (-2.0 * PI * f / sample_rate_hz).exp();
            let zero = (-2.0 * PI * SQRT_2 * f / sample_rate_hz).exp();
            sections.push((pole, zero));
            f *= 2.0;
        }
        let n = sections.len();
        let mut p = PinkNoise {
            sections,
            state: vec![0.0; n],
            gain: 1.0,
            rng,
        };
        p.gain = 1.0 / p.impulse_response_energy().sqrt();
        p.state.fill(0.0);
        // start in the stationary distribution: run the slowest section's time constant 20
        // times over (its variance then short by e^-40)
        let warm_up = (20.0 / (1.0 - p.slowest_pole()).max(1e-9)).ceil().min(1e7) as usize;
        for _ in 0..warm_up {
            p.next_sample();
        }
        p
    }

    /// The pole nearest the unit circle: the section whose response lasts longest.
    fn slowest_pole(&self) -> f64 {
        self.sections.iter().map(|s| s.0).fold(0.0, f64::max)
    }

    /// The filter's output for white input x (before the gain).
    #[inline]
    fn filter(&mut self, mut x: f64) -> f64 {
        for (s, &(pole, zero)) in self.state.iter_mut().zip(&self.sections) {
            let y = x + *s;
            *s = pole * y - zero * x;
            x = y;
        }
        x
    }

    /// Σ h_n² of the unit-gain filter, summed until the tail (dominated by the slowest pole,
    /// h_n ~ C p^n, so what is left is below h_n² / (1 - p²)) is below 1e-12 of the sum.
    fn impulse_response_energy(&mut self) -> f64 {
        self.state.fill(0.0);
        let slowest = self.slowest_pole();
        let tail = 1.0 / (1.0 - slowest * slowest).max(1e-18);
        let mut energy = 0.0;
        let mut x = 1.0;
        for k in 0..100_000_000usize {
            let h = self.filter(x);
            x = 0.0;
            energy += h * h;
            if k > self.sections.len() && h * h * tail < 1e-12 * energy {
                break;
            }
        }
        energy
    }

    /// Next sample, unit variance.
    pub fn next_sample(&mut self) -> f64 {
        let w = self.gain * self.rng.sample::<f64, _>(StandardNormal);
        self.filter(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn pink_noise_falls_10_db_per_decade() {
        let fs = 48_000.0;
        let mut p = PinkNoise::new(fs, 5.0, ChaCha8Rng::seed_from_u64(5));
        let n = 1 << 20;
        let x: Vec<f64> = (0..n).map(|_| p.next_sample()).collect();
        let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.1, "variance {var}");
        let psd = crate::dsp::spectrum::welch_psd(&mut crate::dsp::Plans::new(), &x, fs, 8192);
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

    /// |H(e^{j 2π f / fs})|² of the unit-gain cascade, dB.
    fn response_db(p: &PinkNoise, f_hz: f64, fs: f64) -> f64 {
        let z = nalgebra::Complex::from_polar(1.0, 2.0 * PI * f_hz / fs);
        let one = nalgebra::Complex::new(1.0, 0.0);
        let h = p.sections.iter().fold(one, |h, &(pole, zero)| {
            h * (one - zero / z) / (one - pole / z)
        });
        20.0 * h.norm().log10()
    }

    #[test]
    fn the_cascade_follows_one_over_f_closely() {
        let fs = 48_000.0;
        let p = PinkNoise::new(fs, 5.0, ChaCha8Rng::seed_from_u64(1));
        // the response times f is flat where the law holds; the ripple of poles an octave
        // apart with zeros half way is 0.11 dB over 40 Hz - 5 kHz and 0.43 dB over
        // 20 Hz - 10 kHz (the corners and the frequency warping near fs / 2 add to it)
        for (lo, hi, ripple) in [(40.0f64, 5000.0, 0.15), (20.0, 10_000.0, 0.5)] {
            let flat: Vec<f64> = (0..=400)
                .map(|i| {
                    let f = lo * (hi / lo).powf(i as f64 / 400.0);
                    response_db(&p, f, fs) + 10.0 * f.log10()
                })
                .collect();
            let spread = flat.iter().cloned().fold(f64::MIN, f64::max)
                - flat.iter().cloned().fold(f64::MAX, f64::min);
            assert!(spread < ripple, "{lo}-{hi} Hz: {spread} dB");
        }
    }

    #[test]
    fn pink_noise_starts_in_its_stationary_distribution() {
        // the first sample over 400 seeds: E x^2 = 1, with a standard error of
        // sqrt(2 / 400) = 0.07 for a normal x; 0.25 is 3.5 of them. Started from rest
        // instead of warmed up, the first sample would be the white input times the gain,
        // whose variance is 1 / sum h^2, far below 1.
        let fs = 48_000.0;
        let n = 400;
        let mean_sq = (0..n)
            .map(|seed| {
                let x = PinkNoise::new(fs, 5.0, ChaCha8Rng::seed_from_u64(seed)).next_sample();
                x * x
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean_sq - 1.0).abs() < 0.25, "E x0^2 = {mean_sq}");
    }
}
