//! Coloured noise sources.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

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
}
