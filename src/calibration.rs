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
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    pub record: u32,
    pub file: String,
    /// `DE` or `FE`: the channel, the bearing under test and the twin's configuration
    pub end: &'static str,
    pub sample_rate_hz: f64,
    pub rpm: f64,
    /// a fault kind name (`none`, `inner-localized`, ...)
    pub fault: &'static str,
    pub size_m: f64,
    /// an outer-race fault's place, as `fault.position_deg` (the load along -y: 6 o'clock
    /// is 270 deg)
    pub position_deg: Option<f64>,
}

/// Why a file name names no CWRU condition.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConditionError {
    #[error(
        "`{name}` is not a CWRU record's name: {rule} (e.g. 12k_Drive_End_IR007_1_106.mat, 12k_Fan_End_OR007@6_0_294.mat, normal_0_97.mat)"
    )]
    Name { name: String, rule: &'static str },
    #[error(
        "`{name}`: the 0.028 in faults were seeded in NTN bearings whose geometry is not published; no twin"
    )]
    NoGeometry { name: String },
}

/// The motor's speed at each load, 0-3 hp, rpm (CWRU's table): a twin's speed when its
/// record holds no measured one.
pub const CWRU_NOMINAL_RPM: [f64; 4] = [1797.0, 1772.0, 1750.0, 1730.0];

impl Condition {
    /// The condition a CWRU record's file name gives (`12k_Drive_End_IR007_1_106.mat`: 12
    /// kHz, the drive end's bearing, an inner-race fault of 0.007 in, 1 hp, record 106;
    /// `OR007@6`: an outer-race fault at 6 o'clock, `B`: a ball; `normal_0_97.mat`: healthy,
    /// which the bench recorded at 48 kHz), at the nominal speed of its motor load (take
    /// the record's measured speed with [`Condition::at_rpm`]).
    pub fn from_cwru_file_name(file: &str) -> Result<Condition, ConditionError> {
        let bad = |rule| ConditionError::Name {
            name: file.to_string(),
            rule,
        };
        let stem = file
            .strip_suffix(".mat")
            .ok_or_else(|| bad("it must end in .mat"))?;
        let parts: Vec<&str> = stem.split('_').collect();
        let number = |s: &str, rule| s.parse::<u32>().map_err(|_| bad(rule));
        let (sample_rate_hz, end, code, load, record) = match parts.as_slice() {
            ["normal", load, record] => (48_000.0, "DE", None, *load, *record),
            [rate, side, "End", code, load, record] => {
                let rate = match *rate {
                    "12k" => 12_000.0,
                    "48k" => 48_000.0,
                    _ => return Err(bad("the sample rate is 12k or 48k")),
                };
                let end = match *side {
                    "Drive" => "DE",
                    "Fan" => "FE",
                    _ => return Err(bad("the bearing is Drive_End or Fan_End")),
                };
                (rate, end, Some(*code), *load, *record)
            }
            _ => {
                return Err(bad(
                    "RATE_Drive_End|Fan_End_FAULT_LOAD_RECORD.mat or normal_LOAD_RECORD.mat",
                ));
            }
        };
        let load = number(load, "the motor load is 0-3 hp")? as usize;
        let rpm = *CWRU_NOMINAL_RPM
            .get(load)
            .ok_or_else(|| bad("the motor load is 0-3 hp"))?;
        let record = number(record, "the record is a number")?;
        let (fault, size_m, position_deg) = match code {
            None => ("none", 0.0, None),
            Some(code) => {
                let (kind, rest) = [
                    ("IR", "inner-localized"),
                    ("OR", "outer-localized"),
                    ("B", "ball-localized"),
                ]
                .iter()
                .find_map(|(p, k)| code.strip_prefix(p).map(|r| (*k, r)))
                .ok_or_else(|| bad("the fault is IR, OR@CLOCK or B with its size in mils"))?;
                let (mils, clock) = match rest.split_once('@') {
                    Some((m, c)) => (m, Some(c)),
                    None => (rest, None),
                };
                let position_deg = match (kind, clock) {
                    // the load along -y: 6 o'clock at 270 deg, 3 o'clock at 0, 12 at 90
                    ("outer-localized", Some("6")) => Some(270.0),
                    ("outer-localized", Some("3")) => Some(0.0),
                    ("outer-localized", Some("12")) => Some(90.0),
                    ("outer-localized", _) => {
                        return Err(bad("an outer-race fault is at @3, @6 or @12 o'clock"));
                    }
                    (_, None) => None,
                    (_, Some(_)) => return Err(bad("only an outer-race fault has a clock place")),
                };
                let size_m = match mils {
                    "007" => 0.178e-3,
                    "014" => 0.356e-3,
                    "021" => 0.533e-3,
                    "028" => {
                        return Err(ConditionError::NoGeometry {
                            name: file.to_string(),
                        });
                    }
                    _ => return Err(bad("the fault's size is 007, 014 or 021 (mils)")),
                };
                (kind, size_m, position_deg)
            }
        };
        Ok(Condition {
            record,
            file: file.to_string(),
            end,
            sample_rate_hz,
            rpm,
            fault,
            size_m,
            position_deg,
        })
    }

    /// This condition at a record's measured speed (its `XnnnRPM`), when the record holds
    /// a plausible one (within 10 % of the nominal).
    pub fn at_rpm(mut self, measured: Option<f64>) -> Condition {
        if let Some(rpm) = measured.filter(|r| (r / self.rpm - 1.0).abs() <= 0.1) {
            self.rpm = rpm;
        }
        self
    }

    /// The record's channel among its file's variable names, and the variable of its
    /// measured speed: `X105_DE_time` and `X105RPM`. A few CWRU files carry another
    /// record's number (174's hold X173's variables, 276's X275's): then the file's only
    /// channel of this end, and the speed of its number. None when neither is there, or
    /// more than one such channel.
    pub fn variables<'a>(
        &self,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Option<(String, String)> {
        let suffix = format!("_{}_time", self.end);
        let own = format!("X{:03}{suffix}", self.record);
        let ours: Vec<&str> = names
            .into_iter()
            .filter(|n| {
                n.strip_prefix('X')
                    .and_then(|r| r.strip_suffix(&suffix))
                    .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            })
            .collect();
        let channel = if ours.contains(&own.as_str()) {
            own
        } else if let [only] = ours.as_slice() {
            only.to_string()
        } else {
            return None;
        };
        let rpm = format!("{}RPM", channel.strip_suffix(&suffix).unwrap_or(&channel));
        Some((channel, rpm))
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
        if let Some(deg) = self.position_deg {
            v.push(format!("fault.position_deg={deg}"));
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
pub const CWRU_DEVELOPMENT: &[&str] = &[
    "normal_0_97.mat",
    "12k_Drive_End_IR007_0_105.mat",
    "48k_Drive_End_IR007_0_109.mat",
    "12k_Drive_End_OR007@6_0_130.mat",
    "48k_Drive_End_OR007@6_0_135.mat",
    "12k_Drive_End_OR014@6_0_197.mat",
    "12k_Drive_End_B007_0_118.mat",
    "12k_Drive_End_B021_1_223.mat",
    "12k_Fan_End_OR007@6_0_294.mat",
];

/// The conditions of [`CWRU_DEVELOPMENT`], at their nominal speeds.
pub fn cwru_development() -> Vec<Condition> {
    CWRU_DEVELOPMENT
        .iter()
        .filter_map(|f| Condition::from_cwru_file_name(f).ok())
        .collect()
}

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

#[cfg(test)]
mod name_tests {
    use super::*;

    /// Each development record's name gives the condition of the shared data's table (its
    /// README): fault, size, bearing, sample rate and motor load.
    #[test]
    fn a_cwru_file_name_gives_its_condition() {
        let want = [
            (97, "DE", 48_000.0, "none", 0.0, None, 1797.0),
            (
                105,
                "DE",
                12_000.0,
                "inner-localized",
                0.178e-3,
                None,
                1797.0,
            ),
            (
                109,
                "DE",
                48_000.0,
                "inner-localized",
                0.178e-3,
                None,
                1797.0,
            ),
            (
                130,
                "DE",
                12_000.0,
                "outer-localized",
                0.178e-3,
                Some(270.0),
                1797.0,
            ),
            (
                135,
                "DE",
                48_000.0,
                "outer-localized",
                0.178e-3,
                Some(270.0),
                1797.0,
            ),
            (
                197,
                "DE",
                12_000.0,
                "outer-localized",
                0.356e-3,
                Some(270.0),
                1797.0,
            ),
            (
                118,
                "DE",
                12_000.0,
                "ball-localized",
                0.178e-3,
                None,
                1797.0,
            ),
            (
                223,
                "DE",
                12_000.0,
                "ball-localized",
                0.533e-3,
                None,
                1772.0,
            ),
            (
                294,
                "FE",
                12_000.0,
                "outer-localized",
                0.178e-3,
                Some(270.0),
                1797.0,
            ),
        ];
        let got = cwru_development();
        assert_eq!(got.len(), CWRU_DEVELOPMENT.len());
        for (c, (record, end, fs, fault, size, pos, rpm)) in got.iter().zip(want) {
            assert_eq!(
                (
                    c.record,
                    c.end,
                    c.sample_rate_hz,
                    c.fault,
                    c.size_m,
                    c.position_deg,
                    c.rpm
                ),
                (record, end, fs, fault, size, pos, rpm),
                "{}",
                c.file
            );
        }
        let c = Condition::from_cwru_file_name("12k_Drive_End_OR021@3_2_246.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (c.position_deg, c.rpm, c.size_m),
            (Some(0.0), 1750.0, 0.533e-3)
        );
        let c = Condition::from_cwru_file_name("12k_Drive_End_OR007@12_3_160.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((c.position_deg, c.rpm), (Some(90.0), 1730.0));
        assert_eq!(
            c.overrides(1).last().map(String::as_str),
            Some("fault.position_deg=90")
        );
    }

    /// A name outside the grammar is refused with the rule it breaks, never guessed.
    #[test]
    fn a_name_that_is_no_cwru_condition_is_refused_with_its_rule() {
        for (name, rule) in [
            ("105.mat", "RATE_Drive_End"),
            ("12k_Drive_End_IR007_0_105.csv", ".mat"),
            ("24k_Drive_End_IR007_0_105.mat", "12k or 48k"),
            ("12k_Base_End_IR007_0_105.mat", "Drive_End or Fan_End"),
            ("12k_Drive_End_IR007_4_105.mat", "0-3 hp"),
            ("12k_Drive_End_IR007_x_105.mat", "0-3 hp"),
            ("12k_Drive_End_IR007_0_r.mat", "a number"),
            ("12k_Drive_End_XX007_0_105.mat", "IR, OR@CLOCK or B"),
            ("12k_Drive_End_OR007_0_130.mat", "@3, @6 or @12"),
            ("12k_Drive_End_OR007@9_0_130.mat", "@3, @6 or @12"),
            ("12k_Drive_End_IR007@6_0_105.mat", "only an outer-race"),
            ("12k_Drive_End_IR010_0_105.mat", "007, 014 or 021"),
        ] {
            match Condition::from_cwru_file_name(name) {
                Err(e @ ConditionError::Name { .. }) => {
                    let text = e.to_string();
                    assert!(text.contains(name) && text.contains(rule), "{text}");
                }
                other => panic!("{name}: {other:?}"),
            }
        }
        assert!(matches!(
            Condition::from_cwru_file_name("12k_Drive_End_IR028_0_3001.mat"),
            Err(ConditionError::NoGeometry { .. })
        ));
    }

    /// The channel is the record's own, or a file's only one of that end when its
    /// variables carry another number (CWRU's 174 holds X173's); the speed follows it.
    #[test]
    fn a_records_channel_is_found_under_its_own_number_or_its_files_only_one() {
        let c = Condition::from_cwru_file_name("12k_Drive_End_IR007_0_105.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        let names = ["X105_BA_time", "X105_DE_time", "X105_FE_time"];
        assert_eq!(
            c.variables(names),
            Some(("X105_DE_time".into(), "X105RPM".into()))
        );
        let c = Condition::from_cwru_file_name("48k_Drive_End_IR014_0_174.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            c.variables(["X173_DE_time", "X173_FE_time"]),
            Some(("X173_DE_time".into(), "X173RPM".into()))
        );
        // two candidates and none of them its own: no guess
        assert_eq!(c.variables(["X173_DE_time", "X175_DE_time"]), None);
        assert_eq!(
            c.variables(["X174_FE_time", "Y174_DE_time", "X_DE_time"]),
            None
        );
        let fe = Condition::from_cwru_file_name("12k_Fan_End_OR007@6_0_294.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            fe.variables(["X294_DE_time", "X294_FE_time"]).map(|v| v.0),
            Some("X294_FE_time".into())
        );
    }

    /// The record's measured speed is taken when it is the motor's (within 10 % of the
    /// load's nominal speed), not a stray value.
    #[test]
    fn a_measured_speed_replaces_the_nominal_one_when_plausible() {
        let c = Condition::from_cwru_file_name("12k_Drive_End_B021_1_223.mat")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.clone().at_rpm(Some(1774.0)).rpm, 1774.0);
        assert_eq!(c.clone().at_rpm(None).rpm, 1772.0);
        assert_eq!(c.clone().at_rpm(Some(0.0)).rpm, 1772.0);
        assert_eq!(c.at_rpm(Some(f64::NAN)).rpm, 1772.0);
    }
}
