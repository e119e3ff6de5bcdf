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
