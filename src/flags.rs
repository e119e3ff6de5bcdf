//! The values of the flags several subcommands share, each parsed by one function with its
//! rule, so `sim`, `simulate`, `replay`, `demo` and `diag` accept and refuse the same things.

use std::str::FromStr;

/// Pacing: R times real time, or as fast as the consumers take the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rate {
    Factor(f64),
    Max,
}

impl Rate {
    /// Slowest and fastest paced factor. Below 1/1000 a 0.1 s block would take over 100 s;
    /// above 1000x use `max`.
    pub const MIN: f64 = 1e-3;
    pub const MAX: f64 = 1e3;

    /// True unless paced at exactly real time (then stamps are wall-clock time).
    pub fn is_simulated_time(self) -> bool {
        self != Rate::Factor(1.0)
    }

    /// When, after the start, the moment `simulated_s` into the stream is due: None for
    /// `max` (no waiting); `Duration::MAX` if too far to represent.
    pub fn due_after(self, simulated_s: f64) -> Option<std::time::Duration> {
        match self {
            Rate::Max => None,
            Rate::Factor(r) => Some(
                std::time::Duration::try_from_secs_f64((simulated_s / r).max(0.0))
                    .unwrap_or(std::time::Duration::MAX),
            ),
        }
    }
}

impl FromStr for Rate {
    type Err = String;
    fn from_str(s: &str) -> Result<Rate, String> {
        if s == "max" {
            return Ok(Rate::Max);
        }
        match s.parse::<f64>() {
            Ok(r) if r.is_finite() && (Rate::MIN..=Rate::MAX).contains(&r) => Ok(Rate::Factor(r)),
            _ => Err(format!(
                "`{s}`: a number of times real time from {} to {}, or `max`",
                Rate::MIN,
                Rate::MAX
            )),
        }
    }
}

/// Longest run, simulated seconds (about 11.6 days).
pub const MAX_SECONDS: f64 = 1e6;

/// `--seconds`: simulated (or received) seconds, a finite number in (0, 1e6]. A run covers
/// whole blocks, so it is rounded up to the block length.
/// A shaft speed in Hz: positive and finite, at most 1000.
pub fn speed_hz(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1000.0 => Ok(v),
        _ => Err(format!(
            "`{s}`: a shaft speed in Hz, above 0 and at most 1000"
        )),
    }
}

/// `--size-limit-mm`: a spall width in mm, positive and finite, at most 100 (a bearing's
/// race is not much longer).
pub fn size_limit_mm(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 100.0 => Ok(v),
        _ => Err(format!(
            "`{s}`: a spall width in mm, above 0 and at most 100"
        )),
    }
}

pub fn seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= MAX_SECONDS => Ok(v),
        _ => Err(format!(
            "`{s}`: a number of seconds > 0 and at most {MAX_SECONDS:e}"
        )),
    }
}

/// A wait or timeout, seconds: finite, in [0, 86400].
pub fn wait_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=86_400.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "`{s}`: a number of seconds from 0 to 86400 (one day)"
        )),
    }
}

/// How many subscribers to wait for: 1 to 64.
pub fn subscriber_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if (1..=64).contains(&v) => Ok(v),
        _ => Err(format!("`{s}`: a whole number of subscribers from 1 to 64")),
    }
}

/// A time offset into a stream or bag, seconds: finite, >= 0.
pub fn offset_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}`: a number of seconds >= 0")),
    }
}

/// The highest ROS 2 domain id (the port arithmetic of the RTPS spec wraps beyond it).
pub const MAX_DOMAIN_ID: u16 = 232;

/// `--domain-id` and `ROS_DOMAIN_ID`: an integer 0..=232.
pub fn domain_id(s: &str) -> Result<u16, String> {
    s.trim()
        .parse::<u16>()
        .ok()
        .filter(|d| *d <= MAX_DOMAIN_ID)
        .ok_or_else(|| format!("`{s}`: an integer from 0 to {MAX_DOMAIN_ID}"))
}

/// `--seed`: 0..=9223372036854775807 (the run's config, which carries the seed, is TOML,
/// whose integers are 64-bit signed).
pub fn seed(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .ok()
        .filter(|v| *v <= i64::MAX as u64)
        .ok_or_else(|| format!("`{s}`: an integer from 0 to {}", i64::MAX))
}

/// `--sensor`: a sensor's name.
pub fn sensor_name(s: &str) -> Result<String, String> {
    if crate::config::is_sensor_name(s) {
        Ok(s.to_string())
    } else {
        Err(format!("`{s}`: {}", crate::config::SENSOR_NAME_RULE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_refuses_what_it_should() {
        assert_eq!("max".parse::<Rate>(), Ok(Rate::Max));
        assert_eq!("2".parse::<Rate>(), Ok(Rate::Factor(2.0)));
        for bad in ["0", "-1", "1e-20", "1e-300", "nan", "inf", "1e9", "fast"] {
            assert!(bad.parse::<Rate>().is_err(), "rate {bad}");
        }
        for bad in ["0", "-5", "NaN", "inf", "1e300"] {
            assert!(seconds(bad).is_err(), "seconds {bad}");
        }
        assert_eq!(seconds("1e-9"), Ok(1e-9));
        assert!(wait_seconds("1e300").is_err());
        assert!(offset_seconds("-1").is_err());
        assert_eq!(subscriber_count("2"), Ok(2));
        assert!(subscriber_count("0").is_err() && subscriber_count("65").is_err());
        assert_eq!(domain_id("232"), Ok(232));
        assert!(domain_id("300").is_err() && domain_id("-1").is_err());
        assert_eq!(seed("9223372036854775807"), Ok(i64::MAX as u64));
        let e = seed("9223372036854775808").unwrap_err();
        assert!(e.contains("9223372036854775807"), "{e}");
    }
}
