//! `[drive]`: the motor, couplings and speed control, and what the motor can deliver.

use super::validate::Validator;
use super::*;
use crate::profile::Profile;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSection {
    pub motor_inertia_kg_m2: f64,
    pub hub_inertia_kg_m2: f64,
    pub flywheel_inertia_kg_m2: f64,
    pub load_inertia_kg_m2: f64,
    pub motor_shaft_stiffness_nm_per_rad: f64,
    pub coupling_stiffness_nm_per_rad: f64,
    pub coupling_damping_nm_s_per_rad: f64,
    pub shaft_torsion_stiffness_nm_per_rad: f64,
    pub shaft_torsion_damping_nm_s_per_rad: f64,
    pub speed_control_stiffness_nm_per_rad: f64,
    pub speed_control_damping_nm_s_per_rad: f64,
    /// the most torque the motor delivers: load plus the torque that accelerates the train
    #[serde(default = "default_max_motor_torque")]
    pub max_motor_torque_nm: f64,
    /// a changed speed set point (timeline event, live parameter) is approached at this rate
    #[serde(default = "default_speed_ramp")]
    pub speed_ramp_hz_per_s: f64,
    /// a changed load set point is approached at this rate
    #[serde(default = "default_load_ramp")]
    pub load_ramp_nm_per_s: f64,
}

// the defaults of fields added after recordings existed, so that an older recording's
// configuration still reads (the embedded file sets the same values)
fn default_max_motor_torque() -> f64 {
    250.0
}
fn default_speed_ramp() -> f64 {
    2.0
}
fn default_load_ramp() -> f64 {
    500.0
}

impl DriveSection {
    /// Moment of inertia of the whole train seen at the input shaft, kg m^2: the output
    /// side's inertias count with the square of the speed ratio.
    pub fn reflected_inertia_kg_m2(&self, gear: &GearSection) -> f64 {
        let ratio = gear.pinion_teeth as f64 / gear.gear_teeth as f64;
        let input = self.motor_inertia_kg_m2
            + self.hub_inertia_kg_m2
            + self.flywheel_inertia_kg_m2
            + gear.pinion_inertia_kg_m2;
        let output = gear.gear_inertia_kg_m2
            + self.flywheel_inertia_kg_m2
            + self.hub_inertia_kg_m2
            + self.load_inertia_kg_m2;
        input + output * ratio * ratio
    }
}

impl RigConfig {
    pub(super) fn check_drive_values(&self, v: &mut Validator) {
        let d = &self.drive;
        for (f, x) in [
            ("drive.motor_inertia_kg_m2", d.motor_inertia_kg_m2),
            ("drive.hub_inertia_kg_m2", d.hub_inertia_kg_m2),
            ("drive.flywheel_inertia_kg_m2", d.flywheel_inertia_kg_m2),
            ("drive.load_inertia_kg_m2", d.load_inertia_kg_m2),
            (
                "drive.motor_shaft_stiffness_nm_per_rad",
                d.motor_shaft_stiffness_nm_per_rad,
            ),
            (
                "drive.coupling_stiffness_nm_per_rad",
                d.coupling_stiffness_nm_per_rad,
            ),
            (
                "drive.shaft_torsion_stiffness_nm_per_rad",
                d.shaft_torsion_stiffness_nm_per_rad,
            ),
            (
                "drive.speed_control_stiffness_nm_per_rad",
                d.speed_control_stiffness_nm_per_rad,
            ),
        ] {
            v.positive(f, x);
        }
        for (f, x) in [
            (
                "drive.coupling_damping_nm_s_per_rad",
                d.coupling_damping_nm_s_per_rad,
            ),
            (
                "drive.shaft_torsion_damping_nm_s_per_rad",
                d.shaft_torsion_damping_nm_s_per_rad,
            ),
            (
                "drive.speed_control_damping_nm_s_per_rad",
                d.speed_control_damping_nm_s_per_rad,
            ),
        ] {
            v.non_negative(f, x);
        }
    }

    /// The profiles, the ripple and the drive's limits: every speed inside
    /// [`SPEED_RANGE_HZ`], and the motor able to deliver the load plus the torque that
    /// accelerates the train, `J a`, at every point (bounded above on each piece).
    pub(super) fn check_drive(&self, v: &mut Validator) {
        let r = &self.rig;
        let d = &self.drive;
        v.range(
            "rig.speed_ripple_percent",
            r.speed_ripple_percent,
            0.0,
            20.0,
        );
        v.range("rig.speed_ripple_hz", r.speed_ripple_hz, 0.0, 1000.0);
        if r.speed_ripple_percent > 0.0 && r.speed_ripple_hz == 0.0 {
            v.fail(
                "rig.speed_ripple_hz",
                r.speed_ripple_hz,
                "must be > 0 when rig.speed_ripple_percent is set",
            );
        }
        v.positive("drive.max_motor_torque_nm", d.max_motor_torque_nm);
        v.positive("drive.speed_ramp_hz_per_s", d.speed_ramp_hz_per_s);
        v.positive("drive.load_ramp_nm_per_s", d.load_ramp_nm_per_s);
        let (speed, load) = match (self.speed_profile_hz(), self.load_profile_nm()) {
            (Ok(s), Ok(l)) => (s, l),
            (
                Err(ConfigError::Invalid {
                    field,
                    value,
                    allowed,
                }),
                _,
            )
            | (
                _,
                Err(ConfigError::Invalid {
                    field,
                    value,
                    allowed,
                }),
            ) => {
                return v.fail(&field, value, &allowed);
            }
            _ => return,
        };
        let (lo_hz, hi_hz) = SPEED_RANGE_HZ;
        let ripple = r.speed_ripple_percent / 100.0;
        for (field, knots) in [
            ("rig.speed_profile_hz", &r.speed_profile_hz),
            ("rig.load_profile_nm", &r.load_profile_nm),
        ] {
            if let Some((i, k)) = knots.iter().enumerate().find(|(_, k)| k[0] < 0.0) {
                v.fail(
                    &format!("{field}[{i}]"),
                    format!("[{}, {}]", k[0], k[1]),
                    "times must be >= 0 (the run starts at t = 0 s)",
                );
            }
        }
        for (i, k) in r.speed_profile_hz.iter().enumerate() {
            let (lo, hi) = (k[1] * (1.0 - ripple), k[1] * (1.0 + ripple));
            if lo < lo_hz || hi > hi_hz {
                v.fail(
                    &format!("rig.speed_profile_hz[{i}]"),
                    format!("[{}, {}]", k[0], k[1]),
                    &format!(
                        "speeds (with the ripple) must stay within {lo_hz}-{hi_hz} Hz, \
                         the range the model is valid for"
                    ),
                );
            }
        }
        if self.rig.preset == Preset::BearingBench && !r.load_profile_nm.is_empty() {
            v.fail(
                "rig.load_profile_nm",
                format!("{} points", r.load_profile_nm.len()),
                "the bearing bench has no torque path; its load is rig.bench_radial_load_n",
            );
        }
        if self.rig.preset == Preset::Gearbox {
            self.check_motor_torque(v, &speed, &load);
        }
    }

    /// The gearbox's motor delivers the load and the torque that accelerates the train.
    fn check_motor_torque(&self, v: &mut Validator, speed: &Profile, load: &Profile) {
        let r = &self.rig;
        let d = &self.drive;
        let ripple = r.speed_ripple_percent / 100.0;
        let (low_load, top_load) = load.range();
        if low_load < 0.0 || top_load > d.max_motor_torque_nm {
            v.fail(
                if r.load_profile_nm.is_empty() {
                    "rig.load_torque_nm"
                } else {
                    "rig.load_profile_nm"
                },
                if low_load < 0.0 { low_load } else { top_load },
                &format!(
                    "load torques must be between 0 and drive.max_motor_torque_nm = {} N m",
                    d.max_motor_torque_nm
                ),
            );
        }
        let inertia = d.reflected_inertia_kg_m2(&self.gear);
        let (_, top_hz) = speed.range();
        let w_r = 2.0 * std::f64::consts::PI * r.speed_ripple_hz;
        // the steepest acceleration on a piece of slope s: 2 pi (s (1 + a) + f a w_r)
        let accel = |slope_hz_per_s: f64| {
            2.0 * std::f64::consts::PI * (slope_hz_per_s * (1.0 + ripple) + top_hz * ripple * w_r)
        };
        let worst = inertia * accel(speed.steepest()) + top_load;
        if worst > d.max_motor_torque_nm {
            v.fail(
                "rig.speed_profile_hz",
                format!("a steepest slope of {:.3} Hz/s", speed.steepest()),
                &format!(
                    "needs up to {worst:.1} N m from the motor (load {top_load} N m + train \
                     inertia {inertia:.4} kg m^2 x acceleration), more than \
                     drive.max_motor_torque_nm = {}; make the ramps gentler or the ripple smaller",
                    d.max_motor_torque_nm
                ),
            );
        }
        let ramp = inertia * accel(d.speed_ramp_hz_per_s) + top_load;
        if ramp > d.max_motor_torque_nm && self.event.iter().any(|e| sets_speed(&e.set)) {
            v.fail(
                "drive.speed_ramp_hz_per_s",
                d.speed_ramp_hz_per_s,
                &format!(
                    "a speed change at this rate needs {ramp:.1} N m, more than \
                     drive.max_motor_torque_nm = {}",
                    d.max_motor_torque_nm
                ),
            );
        }
    }
}
