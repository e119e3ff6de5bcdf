//! `[bearing]`: the rolling-element bearings' geometry, contact and supports.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingSection {
    pub balls: u32,
    pub ball_diameter_m: f64,
    pub pitch_diameter_m: f64,
    pub contact_angle_deg: f64,
    pub hertz_constant_n_per_m1_5: f64,
    pub clearance_m: f64,
    /// the balls' preload approach, m (>= 0): each ball's contact deflection with the shaft
    /// centred, as a deep-groove bearing held by an axial spring has it, seen in the radial
    /// plane (it takes up the radial clearance, which must then be 0). 0 (the default): none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub preload_m: f64,
    pub slip_percent: f64,
    pub shaft_mass_kg: f64,
    pub pedestal_mass_kg: f64,
    pub shaft_stiffness_n_per_m: f64,
    pub shaft_damping_n_s_per_m: f64,
    pub pedestal_stiffness_n_per_m: f64,
    pub pedestal_damping_n_s_per_m: f64,
    /// gearbox only: the housing's seat in the casing (both directions; along y it joins
    /// the casing modes). None (recordings from before the seat) is the pedestal support.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing_seat_stiffness_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing_seat_damping_n_s_per_m: Option<f64>,
    pub resonance_mass_kg: f64,
    pub resonance_frequency_hz: f64,
    pub resonance_damping_ratio: f64,
    /// bearing bench only: a second sprung resonance on the pedestal's x (horizontal), of the
    /// resonance mass and damping ratio, whose motion the bearing's accelerometer also reads:
    /// the housing's horizontal mode, which forces across the sensor's axis excite. None (the
    /// default): the vertical resonance alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_resonance_frequency_hz: Option<f64>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl RigConfig {
    pub(super) fn check_bearing(&self, v: &mut Validator) {
        let b = &self.bearing;
        if b.balls < 3 || b.balls > 64 {
            v.fail("bearing.balls", b.balls, "must be between 3 and 64");
        }
        v.positive("bearing.ball_diameter_m", b.ball_diameter_m);
        v.positive("bearing.pitch_diameter_m", b.pitch_diameter_m);
        if b.ball_diameter_m >= b.pitch_diameter_m {
            v.fail(
                "bearing.ball_diameter_m",
                b.ball_diameter_m,
                &format!(
                    "must be smaller than bearing.pitch_diameter_m ({})",
                    b.pitch_diameter_m
                ),
            );
        }
        v.range("bearing.contact_angle_deg", b.contact_angle_deg, 0.0, 45.0);
        v.positive(
            "bearing.hertz_constant_n_per_m1_5",
            b.hertz_constant_n_per_m1_5,
        );
        v.range("bearing.clearance_m", b.clearance_m, 0.0, 1e-3);
        v.range("bearing.preload_m", b.preload_m, 0.0, 50e-6);
        if b.preload_m > 0.0 && b.clearance_m > 0.0 {
            v.fail(
                "bearing.preload_m",
                b.preload_m,
                &format!(
                    "a preload takes up the clearance: bearing.clearance_m ({}) must be 0",
                    b.clearance_m
                ),
            );
        }
        if let Some(f) = b.cross_resonance_frequency_hz {
            v.range("bearing.cross_resonance_frequency_hz", f, 100.0, 50_000.0);
            if self.rig.preset != Preset::BearingBench {
                v.fail(
                    "bearing.cross_resonance_frequency_hz",
                    f,
                    "needs rig.preset = \"bearing-bench\"",
                );
            }
        }
        v.range("bearing.slip_percent", b.slip_percent, 0.0, 10.0);
        for (f, x) in [
            ("bearing.shaft_mass_kg", b.shaft_mass_kg),
            ("bearing.pedestal_mass_kg", b.pedestal_mass_kg),
            ("bearing.shaft_stiffness_n_per_m", b.shaft_stiffness_n_per_m),
            (
                "bearing.pedestal_stiffness_n_per_m",
                b.pedestal_stiffness_n_per_m,
            ),
            ("bearing.resonance_mass_kg", b.resonance_mass_kg),
            ("bearing.resonance_frequency_hz", b.resonance_frequency_hz),
        ] {
            v.positive(f, x);
        }
        v.non_negative("bearing.shaft_damping_n_s_per_m", b.shaft_damping_n_s_per_m);
        v.non_negative(
            "bearing.pedestal_damping_n_s_per_m",
            b.pedestal_damping_n_s_per_m,
        );
        if let Some(k) = b.housing_seat_stiffness_n_per_m {
            v.range("bearing.housing_seat_stiffness_n_per_m", k, 1e5, 1e12);
        }
        if let Some(c) = b.housing_seat_damping_n_s_per_m {
            v.range("bearing.housing_seat_damping_n_s_per_m", c, 0.0, 1e7);
        }
        v.range(
            "bearing.resonance_damping_ratio",
            b.resonance_damping_ratio,
            0.0,
            1.0,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::error_of;

    /// The preload and the cross resonance: off by default and left out of a recorded
    /// configuration, checked by name and rule.
    #[test]
    fn preload_and_cross_resonance_are_defaulted_and_checked() {
        let c = RigConfig::default();
        assert_eq!(c.bearing.preload_m, 0.0);
        assert_eq!(c.bearing.cross_resonance_frequency_hz, None);
        let text = c.to_toml();
        assert!(!text.contains("preload_m") && !text.contains("cross_resonance"));
        let bench = [
            "rig.preset=\"bearing-bench\"",
            "fault.bearing=0",
            "daq.sensor_bearing=0",
            "bearing.preload_m=5e-6",
            "bearing.cross_resonance_frequency_hz=2700",
        ];
        let sets: Vec<String> = bench.iter().map(|s| s.to_string()).collect();
        let c = RigConfig::from_layers(None, &sets).unwrap_or_else(|e| panic!("{e}"));
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, back);
        for bad in ["-1e-6", "1e-4", "nan"] {
            let e = error_of(&[&format!("bearing.preload_m={bad}")]);
            assert!(
                e.contains("bearing.preload_m") && e.contains("between"),
                "{e}"
            );
        }
        let e = error_of(&["bearing.preload_m=5e-6", "bearing.clearance_m=2e-6"]);
        assert!(
            e.contains("bearing.preload_m") && e.contains("clearance_m"),
            "{e}"
        );
        let e = error_of(&["bearing.cross_resonance_frequency_hz=2700"]);
        assert!(
            e.contains("bearing.cross_resonance_frequency_hz") && e.contains("bearing-bench"),
            "{e}"
        );
        let e = error_of(&[
            bench[0],
            bench[1],
            bench[2],
            "bearing.cross_resonance_frequency_hz=10",
        ]);
        assert!(
            e.contains("bearing.cross_resonance_frequency_hz") && e.contains("between"),
            "{e}"
        );
        // above the Nyquist frequency the mode would be filtered away unseen: the sample
        // rate's rule names it
        let e = error_of(&[
            bench[0],
            bench[1],
            bench[2],
            "daq.sample_rate_hz=12000",
            "bearing.resonance_frequency_hz=3500",
            "bearing.cross_resonance_frequency_hz=7000",
        ]);
        assert!(
            e.contains("daq.sample_rate_hz")
                && e.contains("bearing.cross_resonance_frequency_hz = 7000"),
            "{e}"
        );
    }
}
