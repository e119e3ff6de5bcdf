//! `[daq]`: sampling, noise, warm-up, the first sensor and the tacho.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

/// The highest `daq.sample_rate_hz`: an accelerometer DAQ's range (the rigs record at 12 to
/// 48 kHz); above it a second of signal is billions of integration steps.
pub const MAX_SAMPLE_RATE_HZ: f64 = 200_000.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaqSection {
    pub sample_rate_hz: f64,
    pub substeps: u32,
    pub block_size: usize,
    pub snr_db: f64,
    pub noise_rms_m_s2: f64,
    pub warmup_s: f64,
    pub sensor_bearing: usize,
    pub tacho_pulses_per_rev: u32,
    pub frame_id: String,
}

impl RigConfig {
    pub(super) fn check_daq(&self, v: &mut Validator, at_start: bool) {
        let nb = self.bearing_count();
        let q = &self.daq;
        v.positive("daq.sample_rate_hz", q.sample_rate_hz);
        if q.sample_rate_hz > MAX_SAMPLE_RATE_HZ {
            v.fail(
                "daq.sample_rate_hz",
                q.sample_rate_hz,
                &format!(
                    "must be at most {MAX_SAMPLE_RATE_HZ} Hz (an accelerometer DAQ's range; \
                     rigs record at 12 to 48 kHz)"
                ),
            );
        }
        let (top, key) = self.highest_resonance();
        if q.sample_rate_hz < 2.0 * top {
            v.fail(
                "daq.sample_rate_hz",
                q.sample_rate_hz,
                &format!(
                    "must be at least twice the highest modelled resonance ({key} = {top} Hz), i.e. >= {}",
                    2.0 * top
                ),
            );
        }
        if q.substeps == 0 || q.substeps > 64 {
            v.fail("daq.substeps", q.substeps, "must be between 1 and 64");
        }
        if q.block_size == 0 || q.block_size > 10_000_000 {
            v.fail(
                "daq.block_size",
                q.block_size,
                "must be between 1 and 10000000",
            );
        }
        v.range("daq.snr_db", q.snr_db, -40.0, 200.0);
        // 1e6 m/s^2 is 100 000 g, beyond any accelerometer's range
        v.range("daq.noise_rms_m_s2", q.noise_rms_m_s2, 0.0, 1e6);
        if let Some((key, value, rule)) = self
            .background
            .as_ref()
            .and_then(|b| b.problem(q.sample_rate_hz))
        {
            v.fail(&key, value, &rule);
        }
        v.range("daq.warmup_s", q.warmup_s, 0.0, 60.0);
        // the SNR is set against the signal power of the warm-up's last revolution
        let start_hz = self
            .speed_profile_hz()
            .map_or(self.rig.shaft_speed_hz, |p| p.value(0.0));
        let rev_s = 1.0 / start_hz;
        if at_start && q.noise_rms_m_s2 == 0.0 && q.warmup_s < rev_s {
            v.fail(
                "daq.warmup_s",
                q.warmup_s,
                &format!(
                    "must be at least one shaft revolution ({rev_s:.4} s) when daq.snr_db sets the noise; \
                     or set daq.noise_rms_m_s2"
                ),
            );
        }
        if q.sensor_bearing >= nb {
            v.fail(
                "daq.sensor_bearing",
                q.sensor_bearing,
                &format!("must be 0..={} for preset {:?}", nb - 1, self.rig.preset),
            );
        }
        if q.tacho_pulses_per_rev == 0 || q.tacho_pulses_per_rev > 1024 {
            v.fail(
                "daq.tacho_pulses_per_rev",
                q.tacho_pulses_per_rev,
                "must be between 1 and 1024",
            );
        }
    }
}
