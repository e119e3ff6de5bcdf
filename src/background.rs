//! A machine's own vibration besides its bearings, added at the sensor: what a real record
//! holds on a healthy machine (CWRU's record 97) and the bearing model alone does not.
//! Shaft harmonics (unbalance, misalignment), mains harmonics (the motor's magnetic
//! forces) and broadband vibration shaped by one structural resonance. Pure: a seeded
//! generator, one sample at a time.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// `[background]`: absent, the sensor hears the model and its noise only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackgroundSection {
    /// amplitudes of the shaft speed's harmonics 1, 2, ..., m/s² (phases from the seed)
    #[serde(default)]
    pub shaft_harmonics_m_s2: Vec<f64>,
    /// the mains frequency, Hz
    #[serde(default = "default_mains_hz")]
    pub mains_hz: f64,
    /// amplitudes of the mains harmonics 1, 2, ..., m/s²
    #[serde(default)]
    pub mains_harmonics_m_s2: Vec<f64>,
    /// rms of the broadband vibration, m/s²: white noise through a resonance
    #[serde(default)]
    pub broadband_rms_m_s2: f64,
    /// that resonance's frequency, Hz, and damping ratio
    #[serde(default = "default_resonance_hz")]
    pub broadband_resonance_hz: f64,
    #[serde(default = "default_damping")]
    pub broadband_damping_ratio: f64,
}

fn default_mains_hz() -> f64 {
    60.0
}
fn default_resonance_hz() -> f64 {
    4_000.0
}
fn default_damping() -> f64 {
    0.1
}

impl BackgroundSection {
    /// The rule each value breaks, if any: (key, value, rule).
    pub fn problem(&self, fs: f64) -> Option<(String, f64, String)> {
        let amps = self
            .shaft_harmonics_m_s2
            .iter()
            .map(|a| ("background.shaft_harmonics_m_s2", *a))
            .chain(
                self.mains_harmonics_m_s2
                    .iter()
                    .map(|a| ("background.mains_harmonics_m_s2", *a)),
            )
            .chain([("background.broadband_rms_m_s2", self.broadband_rms_m_s2)]);
        for (k, a) in amps {
            if !(a.is_finite() && (0.0..=1e4).contains(&a)) {
                return Some((k.into(), a, "must be 0 to 1e4 m/s^2".into()));
            }
        }
        for (k, list) in [
            (
                "background.shaft_harmonics_m_s2",
                &self.shaft_harmonics_m_s2,
            ),
            (
                "background.mains_harmonics_m_s2",
                &self.mains_harmonics_m_s2,
            ),
        ] {
            if list.len() > MAX_HARMONICS {
                return Some((
                    k.into(),
                    list.len() as f64,
                    format!("holds that many harmonics: at most {MAX_HARMONICS}"),
                ));
            }
        }
        if !(self.mains_hz > 0.0 && self.mains_hz < 0.5 * fs) {
            return Some((
                "background.mains_hz".into(),
                self.mains_hz,
                "must be above 0 and below half the sample rate".into(),
            ));
        }
        let f = self.broadband_resonance_hz;
        if !(f >= MIN_RESONANCE_HZ && f < 0.45 * fs) {
            return Some((
                "background.broadband_resonance_hz".into(),
                f,
                format!("must be {MIN_RESONANCE_HZ} Hz or more and below 0.45 x the sample rate"),
            ));
        }
        let z = self.broadband_damping_ratio;
        if !(MIN_DAMPING..=1.0).contains(&z) {
            return Some((
                "background.broadband_damping_ratio".into(),
                z,
                format!("must be in [{MIN_DAMPING}, 1]"),
            ));
        }
        None
    }

    /// The broadband resonator at `fs`: y[n] = g x[n] + a1 y[n-1] + a2 y[n-2], and its
    /// output's variance for unit white input (the AR(2) process's), so that its rms is
    /// the set one.
    fn resonator(&self, fs: f64) -> (f64, f64, f64) {
        let w = TAU * self.broadband_resonance_hz / fs;
        let r = (-self.broadband_damping_ratio * w).exp();
        let (a1, a2) = (2.0 * r * w.cos(), -r * r);
        let var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1));
        (a1, a2, var)
    }
}

/// The most harmonics a list holds.
pub const MAX_HARMONICS: usize = 64;
/// The lowest broadband resonance, Hz, and its lightest damping: the resonator's variance
/// stays finite (a structure's modes lie far above, and ring with more damping).
pub const MIN_RESONANCE_HZ: f64 = 10.0;
pub const MIN_DAMPING: f64 = 1e-3;

/// The background's generator for one sensor.
#[derive(Debug, Clone)]
pub struct Background {
    tones: Vec<(f64, f64, f64)>, // (rad per sample, amplitude, phase)
    rng: ChaCha8Rng,
    // a two-pole resonator: y[n] = g x[n] + a1 y[n-1] + a2 y[n-2]
    a1: f64,
    a2: f64,
    gain: f64,
    y1: f64,
    y2: f64,
    n: u64,
}

impl Background {
    /// For a sensor at `fs` on a shaft at `shaft_hz`, from the RNG stream `rng`.
    pub fn new(b: &BackgroundSection, fs: f64, shaft_hz: f64, mut rng: ChaCha8Rng) -> Self {
        use rand::Rng;
        let mut tones = Vec::new();
        for (base, amps) in [
            (shaft_hz, &b.shaft_harmonics_m_s2),
            (b.mains_hz, &b.mains_harmonics_m_s2),
        ] {
            for (k, &a) in amps.iter().enumerate() {
                let f = base * (k + 1) as f64;
                let phase = rng.random_range(0.0..TAU);
                if a > 0.0 && f < 0.5 * fs {
                    tones.push((TAU * f / fs, a, phase));
                }
            }
        }
        let (a1, a2, var) = b.resonator(fs);
        let gain = if var > 0.0 {
            b.broadband_rms_m_s2 / var.sqrt()
        } else {
            0.0
        };
        let noise = ChaCha8Rng::from_rng(&mut rng);
        // the resonator starts in its stationary state, not at rest: a lightly damped low
        // one would take many seconds to reach its level. Two consecutive outputs: each of
        // variance rms^2, correlated a1 / (1 - a2); drawn after the noise's stream is split
        // off, so the noise is the same.
        let (y1, y2) = if gain > 0.0 {
            let sd = b.broadband_rms_m_s2;
            let rho = (a1 / (1.0 - a2)).clamp(-1.0, 1.0);
            let z1: f64 = StandardNormal.sample(&mut rng);
            let z2: f64 = StandardNormal.sample(&mut rng);
            let older = sd * z1;
            (rho * older + sd * (1.0 - rho * rho).sqrt() * z2, older)
        } else {
            (0.0, 0.0)
        };
        Background {
            tones,
            rng: noise,
            a1,
            a2,
            gain,
            y1,
            y2,
            n: 0,
        }
    }

    pub fn next_sample(&mut self) -> f64 {
        let n = self.n as f64;
        self.n += 1;
        let tones: f64 = self
            .tones
            .iter()
            .map(|(w, a, p)| a * (w * n + p).sin())
            .sum();
        let x: f64 = if self.gain > 0.0 {
            StandardNormal.sample(&mut self.rng)
        } else {
            0.0
        };
        let y = self.gain * x + self.a1 * self.y1 + self.a2 * self.y2;
        self.y2 = self.y1;
        self.y1 = y;
        tones + y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The broadband part has the set rms (the AR(2) variance formula) and its spectrum
    /// peaks at the resonance; a shaft harmonic is a line of the set amplitude.
    #[test]
    fn the_background_has_the_set_levels() {
        let fs = 12_000.0;
        let b = BackgroundSection {
            shaft_harmonics_m_s2: vec![0.0, 0.3],
            mains_hz: 60.0,
            mains_harmonics_m_s2: vec![],
            broadband_rms_m_s2: 0.5,
            broadband_resonance_hz: 3_500.0,
            broadband_damping_ratio: 0.05,
        };
        let mut g = Background::new(&b, fs, 29.95, ChaCha8Rng::seed_from_u64(4));
        let x: Vec<f64> = (0..240_000).map(|_| g.next_sample()).collect();
        // 0.5^2 broadband + 0.3^2 / 2 of the tone
        let want = (0.25f64 + 0.045).sqrt();
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        // 240k samples of a resonance of Q 10: the variance estimate is within 2 %
        assert!((rms - want).abs() < 0.02 * want, "{rms} against {want}");
        let m = crate::calibration::measure(&mut crate::dsp::Plans::new(), &x, fs, None);
        assert!((m.psd_peak_hz - 3_500.0).abs() < 60.0, "{m:?}");
    }

    /// A level the resonator cannot carry (a resonance near 0 Hz, a damping near 0: the
    /// variance overflows and the level came out 0) is refused, naming the key; so is an
    /// over-long harmonic list, by its own key and count. At the bounds the variance stays
    /// finite; near them (1 kHz, damping 0.01) the rms is the set one within 6 %: 400k
    /// samples of a 20 Hz-wide band hold some 1300 independent ones, the rms estimate's
    /// deviation about 2 %.
    #[test]
    fn a_background_it_cannot_make_is_refused_by_key() {
        let fs = 12_000.0;
        let base = BackgroundSection {
            shaft_harmonics_m_s2: vec![],
            mains_hz: 60.0,
            mains_harmonics_m_s2: vec![],
            broadband_rms_m_s2: 1.0,
            broadband_resonance_hz: 3_500.0,
            broadband_damping_ratio: 0.05,
        };
        let key = |b: &BackgroundSection| b.problem(fs).map(|(k, v, _)| (k, v));
        for (f, z, k) in [
            (1e-300, 0.05, "background.broadband_resonance_hz"),
            (5.0, 0.05, "background.broadband_resonance_hz"),
            (3_500.0, 1e-300, "background.broadband_damping_ratio"),
            (3_500.0, 1e-4, "background.broadband_damping_ratio"),
        ] {
            let b = BackgroundSection {
                broadband_resonance_hz: f,
                broadband_damping_ratio: z,
                ..base.clone()
            };
            assert_eq!(key(&b).map(|(k, _)| k).as_deref(), Some(k), "{f} {z}");
        }
        let long = BackgroundSection {
            mains_harmonics_m_s2: vec![0.01; 100],
            ..base.clone()
        };
        assert_eq!(
            key(&long),
            Some(("background.mains_harmonics_m_s2".into(), 100.0))
        );
        let edge = BackgroundSection {
            broadband_resonance_hz: MIN_RESONANCE_HZ * 100.0,
            broadband_damping_ratio: MIN_DAMPING * 10.0,
            ..base.clone()
        };
        assert_eq!(key(&edge), None);
        let mut g = Background::new(&edge, fs, 29.95, ChaCha8Rng::seed_from_u64(4));
        let n = 400_000;
        let ms = (0..n).map(|_| g.next_sample().powi(2)).sum::<f64>() / n as f64;
        assert!((ms.sqrt() - 1.0).abs() < 0.06, "{}", ms.sqrt());
        // at the lowest, slowest bounds (10 Hz, damping 1e-3: 16 s to settle from rest) the
        // level holds from the first sample: over 2000 seeds the mean square of sample 100
        // is the set one within 15 % (its estimate's deviation: sqrt(2 / 2000) = 3.2 %)
        let slow = BackgroundSection {
            broadband_resonance_hz: MIN_RESONANCE_HZ,
            broadband_damping_ratio: MIN_DAMPING,
            ..base.clone()
        };
        let seeds = 2000;
        let ms = (0..seeds)
            .map(|s| {
                let mut g = Background::new(&slow, fs, 29.95, ChaCha8Rng::seed_from_u64(s));
                (0..100).for_each(|_| {
                    g.next_sample();
                });
                g.next_sample().powi(2)
            })
            .sum::<f64>()
            / seeds as f64;
        assert!((ms - 1.0).abs() < 0.15, "{ms}");
        let edge = BackgroundSection {
            broadband_resonance_hz: MIN_RESONANCE_HZ,
            broadband_damping_ratio: MIN_DAMPING,
            ..base
        };
        assert_eq!(key(&edge), None);
        let (_, _, var) = edge.resonator(crate::config::MAX_SAMPLE_RATE_HZ);
        assert!(var.is_finite() && var > 0.0, "{var}");
    }
}
