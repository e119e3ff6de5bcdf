//! `[rig]`: the preset, the speed and the load, with their profiles and ripple.

use super::validate::Validator;
use super::*;
use crate::profile::Profile;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    Gearbox,
    BearingBench,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    pub preset: Preset,
    pub shaft_speed_hz: f64,
    pub load_torque_nm: f64,
    pub gravity_m_s2: f64,
    pub bench_radial_load_n: f64,
    /// `[[t_s, hz], ...]`: the input shaft's speed, piecewise linear in time, held before
    /// the first and after the last point; empty: the constant `shaft_speed_hz`
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_profile_hz: Vec<[f64; 2]>,
    /// `[[t_s, nm], ...]`: the load torque, likewise; empty: the constant `load_torque_nm`
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub load_profile_nm: Vec<[f64; 2]>,
    /// sinusoidal speed ripple, % of the speed (0: none)
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_ripple_percent: f64,
    /// frequency of the speed ripple, Hz
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_ripple_hz: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The largest `rig.bench_radial_load_n`, N.
pub const MAX_BENCH_RADIAL_LOAD_N: f64 = 1e7;

/// The largest `rig.gravity_m_s2`, m/s² (some 100 g).
pub const MAX_GRAVITY_M_S2: f64 = 1_000.0;

/// The speeds the model is valid for, Hz (see docs/model.md, "Varying speed").
pub const SPEED_RANGE_HZ: (f64, f64) = (1.0, 60.0);

impl RigConfig {
    pub(super) fn check_rig(&self, v: &mut Validator) {
        let r = &self.rig;
        let (lo_hz, hi_hz) = SPEED_RANGE_HZ;
        v.range("rig.shaft_speed_hz", r.shaft_speed_hz, lo_hz, hi_hz);
        v.non_negative("rig.load_torque_nm", r.load_torque_nm);
        // up to a centrifuge's, not a number the statics cannot carry
        v.range("rig.gravity_m_s2", r.gravity_m_s2, 0.0, MAX_GRAVITY_M_S2);
        // far beyond any bench bearing's rating (the run's own check holds the contacts to
        // ISO 76), short of where the statics overflow
        v.range(
            "rig.bench_radial_load_n",
            r.bench_radial_load_n,
            0.0,
            MAX_BENCH_RADIAL_LOAD_N,
        );
    }

    /// The speed and load as profiles (a constant one where no profile is given).
    pub fn speed_profile_hz(&self) -> Result<Profile, ConfigError> {
        profile_of(
            "rig.speed_profile_hz",
            &self.rig.speed_profile_hz,
            self.rig.shaft_speed_hz,
        )
    }

    /// See [`RigConfig::speed_profile_hz`].
    pub fn load_profile_nm(&self) -> Result<Profile, ConfigError> {
        profile_of(
            "rig.load_profile_nm",
            &self.rig.load_profile_nm,
            self.rig.load_torque_nm,
        )
    }
    /// Bearings of the preset: four on the gearbox, one on the bench.
    pub fn bearing_count(&self) -> usize {
        match self.rig.preset {
            Preset::Gearbox => 4,
            Preset::BearingBench => 1,
        }
    }
}

/// A profile from its config points, or the constant `value` when there are none.
fn profile_of(field: &str, points: &[[f64; 2]], value: f64) -> Result<Profile, ConfigError> {
    if points.is_empty() {
        return Ok(Profile::constant(value));
    }
    Profile::new(points.iter().map(|p| (p[0], p[1])).collect())
        .map_err(|e| invalid(field, format!("{points:?}"), &e.to_string()))
}
