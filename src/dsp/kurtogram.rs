//! Spectral kurtosis and the kurtogram: the kurtosis of the complex envelope in every band of
//! a dyadic (and 1/3-dyadic) split of 0..fs/2, after Antoni (2007). The bands are cut in the
//! frequency domain (one FFT of the signal, one small inverse FFT per band), which gives the
//! same quantity as Antoni's filter-bank tree.

use super::DspError;
use super::Plans;
use rustfft::{FftPlanner, num_complex::Complex};

/// One band of the kurtogram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// 0, 1, 1.6, 2, 2.6, ... (k.6 = the 1/3 split between levels k and k+1)
    pub level: f64,
    pub index: usize,
    pub f_low_hz: f64,
    pub f_high_hz: f64,
    /// E|c|^4 / (E|c|^2)^2 - 2 of the band's complex envelope (0 for Gaussian noise)
    pub kurtosis: f64,
}

impl Band {
    pub fn centre_hz(&self) -> f64 {
        0.5 * (self.f_low_hz + self.f_high_hz)
    }
}

impl Kurtogram {
    /// The most impulsive band among those `allowed` accepts.
    pub fn best_where(&self, allowed: impl Fn(&Band) -> bool) -> Option<Band> {
        self.rows
            .iter()
            .flatten()
            .filter(|b| allowed(b))
            .copied()
            .max_by(|a, b| a.kurtosis.total_cmp(&b.kurtosis))
    }
}

#[derive(Debug, Clone)]
pub struct Kurtogram {
    /// Rows by level; each row the bands of that level from low to high frequency.
    pub rows: Vec<Vec<Band>>,
    pub best: Band,
}

/// Kurtosis of a complex envelope, clipped at 0 as in the kurtogram.
pub fn complex_kurtosis(c: &[Complex<f64>]) -> f64 {
    let n = c.len() as f64;
    let m = c.iter().sum::<Complex<f64>>() / n;
    let (mut m2, mut m4) = (0.0, 0.0);
    for v in c {
        let p = (v - m).norm_sqr();
        m2 += p;
        m4 += p * p;
    }
    if m2 == 0.0 {
        return 0.0;
    }
    ((m4 / n) / (m2 / n).powi(2) - 2.0).max(0.0)
}

/// The kurtogram of `x` up to `max_level` (at most log2(len) - 7, Antoni's limit).
pub fn kurtogram(
    plans: &mut Plans,
    x: &[f64],
    fs: f64,
    max_level: usize,
) -> Result<Kurtogram, DspError> {
    let n = x.len();
    if n < 1024 {
        return Err(DspError::TooShort {
            method: "kurtogram",
            need: 1024,
            have: n,
        });
    }
    let limit = ((n as f64).log2() as usize).saturating_sub(7).max(1);
    let levels = max_level.min(limit);
    let planner = &mut plans.complex;
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut spec: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v - mean, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut spec);
    // the mean is removed: DC is rounding only, and keeping the bin keeps the bands of a
    // row one length (a length divisible by 3 x 2^(levels + 1) cuts every band exactly)
    spec[0] = Complex::new(0.0, 0.0);
    let half = n / 2;
    let band_k = |lo: f64, hi: f64, planner: &mut FftPlanner<f64>| -> f64 {
        let a = (lo / fs * n as f64).round() as usize;
        let b = ((hi / fs * n as f64).round() as usize).min(half);
        if b <= a + 8 {
            return 0.0;
        }
        let mut c: Vec<Complex<f64>> = spec[a..b].to_vec();
        let len = c.len();
        planner.plan_fft_inverse(len).process(&mut c);
        complex_kurtosis(&c)
    };
    let mut rows = Vec::new();
    let nyq = fs / 2.0;
    for k in 0..=levels {
        let count = 1usize << k;
        let width = nyq / count as f64;
        rows.push(
            (0..count)
                .map(|i| Band {
                    level: k as f64,
                    index: i,
                    f_low_hz: i as f64 * width,
                    f_high_hz: (i + 1) as f64 * width,
                    kurtosis: band_k(i as f64 * width, (i + 1) as f64 * width, planner),
                })
                .collect(),
        );
        if k < levels {
            let count = 3 * (1usize << k);
            let width = nyq / count as f64;
            rows.push(
                (0..count)
                    .map(|i| Band {
                        level: k as f64 + 0.6,
                        index: i,
                        f_low_hz: i as f64 * width,
                        f_high_hz: (i + 1) as f64 * width,
                        kurtosis: band_k(i as f64 * width, (i + 1) as f64 * width, planner),
                    })
                    .collect(),
            );
        }
    }
    let best = rows
        .iter()
        .flatten()
        .cloned()
        .max_by(|a: &Band, b: &Band| a.kurtosis.total_cmp(&b.kurtosis))
        .ok_or(DspError::Parameter("empty kurtogram".into()))?;
    Ok(Kurtogram { rows, best })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;

    /// An impulse train exciting a 9 kHz resonance, buried in white noise: the best band
    /// must contain 9 kHz and be narrow (level >= 2).
    #[test]
    fn picks_the_band_of_a_resonance_excited_by_impulses() {
        let fs = 48_000.0;
        let n = 1 << 17;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut x: Vec<f64> = (0..n)
            .map(|_| {
                0.5 * {
                    let v: f64 = StandardNormal.sample(&mut rng);
                    v
                }
            })
            .collect();
        let period = (fs / 71.2) as usize;
        let fr = 9_000.0;
        let decay = 2.0 * PI * fr * 0.03;
        for start in (100..n).step_by(period) {
            for k in 0..400.min(n - start) {
                let t = k as f64 / fs;
                x[start + k] += 3.0 * (-decay * t).exp() * (2.0 * PI * fr * t).sin();
            }
        }
        let kg = kurtogram(&mut Plans::new(), &x, fs, 6).unwrap();
        let b = kg.best;
        assert!(b.f_low_hz <= fr && b.f_high_hz >= fr, "best band {b:?}");
        assert!(b.level >= 2.0, "{b:?}");
        assert!(b.kurtosis > 2.0, "{b:?}");
        // noise alone: every band near 0
        let noise: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let kn = kurtogram(&mut Plans::new(), &noise, fs, 6).unwrap();
        assert!(kn.best.kurtosis < 0.3, "{:?}", kn.best);
    }
}
