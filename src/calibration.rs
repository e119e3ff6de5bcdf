//! The measures a simulated twin is compared with a recording by, pure: what
//! docs/calibration-cwru.md tabulates and the real-data tests hold to their tolerances.

use crate::dsp::Plans;
use crate::dsp::envelope::banded_squared_envelope_spectrum;
use crate::dsp::spectrum::welch_psd;
use crate::dsp::stats::{kurtosis, rms};
use serde::Serialize;

/// A signal's measures (samples in m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Measures {
    pub rms_m_s2: f64,
    pub kurtosis: f64,
    /// the frequency of the PSD's peak above 1 kHz (Welch, 23 Hz bins at 12 kHz, smoothed
    /// over 5 bins so one line cannot make it)
    pub psd_peak_hz: f64,
    /// the fault's line in the squared envelope spectrum of the band 1 kHz - 0.45 fs, over
    /// the spectrum's median up to 500 Hz (None without a fault frequency)
    pub line_ratio: Option<f64>,
}

/// The band the envelope is taken in: above the shaft's and the mains' harmonics, below
/// the anti-alias filter's edge.
pub const ENVELOPE_BAND_LOW_HZ: f64 = 1_000.0;

/// Measures `x` at `fs`; `fault_hz`: the fault's envelope line to read (BPFI, BPFO or
/// 2 x BSF), found within 1.5 % (slip).
pub fn measure(plans: &mut Plans, x: &[f64], fs: f64, fault_hz: Option<f64>) -> Measures {
    let nfft = ((fs / 12_000.0 * 512.0) as usize).next_power_of_two();
    let psd = welch_psd(plans, x, fs, nfft);
    let df = fs / nfft as f64;
    let smooth: Vec<f64> = (0..psd.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(2), (k + 3).min(psd.len()));
            psd[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let lo = (1_000.0 / df).ceil() as usize;
    let hi = ((0.45 * fs / df) as usize).min(smooth.len());
    let peak = (lo..hi)
        .max_by(|&a, &b| smooth[a].total_cmp(&smooth[b]))
        .unwrap_or(lo);
    let line_ratio = fault_hz.map(|f| {
        let ses = banded_squared_envelope_spectrum(plans, x, fs, ENVELOPE_BAND_LOW_HZ, 0.45 * fs);
        crate::diag::analyzer::ses_ratio(&ses, fs / x.len() as f64, f, 0.015)
    });
    Measures {
        rms_m_s2: rms(x),
        kurtosis: kurtosis(x),
        psd_peak_hz: peak as f64 * df,
        line_ratio,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 kHz tone under weaker white noise, amplitude-modulated at 100 Hz: its PSD peak is
    /// the tone's bin, its rms sqrt(1/2 + 1/8 + noise), and the envelope line at 100 Hz
    /// stands far over the median.
    #[test]
    fn the_measures_of_an_analytic_signal() {
        use rand::{Rng, SeedableRng};
        let fs = 12_000.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let x: Vec<f64> = (0..120_000)
            .map(|k| {
                let t = k as f64 / fs;
                let tau = std::f64::consts::TAU;
                (1.0 + 0.5 * (tau * 100.0 * t).cos()) * (tau * 3_000.0 * t).sin()
                    + rng.random_range(-0.1..0.1)
            })
            .collect();
        let m = measure(&mut Plans::new(), &x, fs, Some(100.0));
        // 0.5 (1 + 0.5^2 / 2) = 0.5625 of the tone, 0.2^2 / 12 of the noise
        let want = (0.5625f64 + 0.04 / 12.0).sqrt();
        assert!((m.rms_m_s2 - want).abs() < 0.005, "{m:?}");
        // the 23.4 Hz bins: the tone's bin is within one
        assert!((m.psd_peak_hz - 3_000.0).abs() <= 24.0, "{m:?}");
        assert!(m.line_ratio.unwrap_or(0.0) > 100.0, "{m:?}");
    }
}

/// One recorded condition of the CWRU bench: the record and what its twin simulates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    pub record: u32,
    pub file: &'static str,
    /// `DE` or `FE`: the channel, the bearing under test and the twin's configuration
    pub end: &'static str,
    pub sample_rate_hz: f64,
    pub rpm: f64,
    /// a fault kind name (`none`, `inner-localized`, ...)
    pub fault: &'static str,
    pub size_m: f64,
}

impl Condition {
    /// The channel's variable in the record's file.
    pub fn channel(&self) -> String {
        format!("X{:03}_{}_time", self.record, self.end)
    }
    /// The twin's configuration file (relative to the repository).
    pub fn config_file(&self) -> &'static str {
        if self.end == "FE" {
            "configs/cwru-fan-end.toml"
        } else {
            "configs/cwru-drive-end.toml"
        }
    }
    /// The `--set` overrides of the twin on `seed`.
    pub fn overrides(&self, seed: u64) -> Vec<String> {
        let mut v = vec![
            format!("seed={seed}"),
            format!("fault.kind=\"{}\"", self.fault),
            format!("rig.shaft_speed_hz={}", self.rpm / 60.0),
            format!("daq.sample_rate_hz={}", self.sample_rate_hz),
            format!("daq.block_size={}", (self.sample_rate_hz / 10.0) as usize),
        ];
        if self.size_m > 0.0 {
            v.push(format!("fault.spall_width_m={}", self.size_m));
        }
        v
    }
    /// The fault's envelope line, Hz, for a bearing of these orders.
    pub fn fault_hz(&self, o: &crate::rig::BearingOrders) -> Option<f64> {
        let shaft = self.rpm / 60.0;
        match self.fault {
            "inner-localized" => Some(o.bpfi * shaft),
            "outer-localized" => Some(o.bpfo * shaft),
            "ball-localized" => Some(2.0 * o.bsf * shaft),
            _ => None,
        }
    }
}

/// Why a twin could not be simulated.
#[derive(Debug, thiserror::Error)]
pub enum TwinError {
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    #[error(transparent)]
    Daq(#[from] crate::daq::DaqError),
}

/// `seconds` of the twin of `c` on `seed` (its first sensor, m/s²), from the configuration
/// file under `root` with `extra` settings laid over; with the configuration used.
pub fn twin_signal(
    c: &Condition,
    seed: u64,
    seconds: f64,
    root: &std::path::Path,
    extra: &[String],
) -> Result<(Vec<f64>, crate::config::RigConfig), TwinError> {
    let mut sets = c.overrides(seed);
    sets.extend(extra.iter().cloned());
    let cfg = crate::config::RigConfig::from_file(&root.join(c.config_file()), &sets)?;
    let x = crate::daq::Daq::new(&cfg)?.first_sensor_samples(seconds)?;
    Ok((x, cfg))
}

/// The development records of the CWRU bench (the hold-out ones are not for tuning).
pub const CWRU_DEVELOPMENT: &[Condition] = &[
    Condition {
        record: 97,
        file: "normal_0_97.mat",
        end: "DE",
        sample_rate_hz: 48_000.0,
        rpm: 1796.0,
        fault: "none",
        size_m: 0.0,
    },
    Condition {
        record: 105,
        file: "12k_Drive_End_IR007_0_105.mat",
        end: "DE",
        sample_rate_hz: 12_000.0,
        rpm: 1797.0,
        fault: "inner-localized",
        size_m: 0.178e-3,
    },
    Condition {
        record: 109,
        file: "48k_Drive_End_IR007_0_109.mat",
        end: "DE",
        sample_rate_hz: 48_000.0,
        rpm: 1796.0,
        fault: "inner-localized",
        size_m: 0.178e-3,
    },
    Condition {
        record: 130,
        file: "12k_Drive_End_OR007@6_0_130.mat",
        end: "DE",
        sample_rate_hz: 12_000.0,
        rpm: 1796.0,
        fault: "outer-localized",
        size_m: 0.178e-3,
    },
    Condition {
        record: 135,
        file: "48k_Drive_End_OR007@6_0_135.mat",
        end: "DE",
        sample_rate_hz: 48_000.0,
        rpm: 1796.0,
        fault: "outer-localized",
        size_m: 0.178e-3,
    },
    Condition {
        record: 197,
        file: "12k_Drive_End_OR014@6_0_197.mat",
        end: "DE",
        sample_rate_hz: 12_000.0,
        rpm: 1796.0,
        fault: "outer-localized",
        size_m: 0.356e-3,
    },
    Condition {
        record: 118,
        file: "12k_Drive_End_B007_0_118.mat",
        end: "DE",
        sample_rate_hz: 12_000.0,
        rpm: 1796.0,
        fault: "ball-localized",
        size_m: 0.178e-3,
    },
    Condition {
        record: 223,
        file: "12k_Drive_End_B021_1_223.mat",
        end: "DE",
        sample_rate_hz: 12_000.0,
        rpm: 1774.0,
        fault: "ball-localized",
        size_m: 0.533e-3,
    },
    Condition {
        record: 294,
        file: "12k_Fan_End_OR007@6_0_294.mat",
        end: "FE",
        sample_rate_hz: 12_000.0,
        rpm: 1797.0,
        fault: "outer-localized",
        size_m: 0.178e-3,
    },
];

#[cfg(test)]
mod strike_tests {
    /// The CWRU configurations take a ball spall's strike probability by its rule
    /// (`"contact-share"`), so it follows the width a twin or a user sets: at the drive end
    /// 0.168, 0.190 and 0.211 for 0.007, 0.014 and 0.021 in, at the fan end 0.190 for
    /// 0.007 in (the values docs/calibration-cwru.md and the configurations' comments give).
    #[test]
    fn the_cwru_configurations_strike_by_the_rule_at_the_width_set() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let share = |file: &str, w: f64| {
            let sets = vec![format!("fault.spall_width_m={w}")];
            let cfg = crate::config::RigConfig::from_file(&root.join(file), &sets)
                .unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(
                cfg.fault.ball_strike_probability,
                crate::config::StrikeProbability::ContactShare,
                "{file}"
            );
            let g = crate::rig::BearingGeometry::from_config(&cfg.bearing);
            g.ball_strike_share(crate::rig::bearing::bench_max_ball_load_n(&cfg), w)
        };
        let de = "configs/cwru-drive-end.toml";
        for (file, w, want) in [
            (de, 0.178e-3, 0.168),
            (de, 0.356e-3, 0.190),
            (de, 0.533e-3, 0.211),
            ("configs/cwru-fan-end.toml", 0.178e-3, 0.190),
        ] {
            let got = share(file, w);
            // the documents give three decimals
            assert!(
                (got - want).abs() <= 5e-4,
                "{file} at {w} m: {got} against {want}"
            );
        }
    }
}
