//! The nominal motion of the rig: the input shaft's angle and speed as functions of time, and
//! what follows from them (the output shaft through the gear ratio, each bearing's cage).
//!
//! This is the one place that turns time into rotation. The model, the integrator, the
//! faults, the slip and the sensor chain ask it; none of them multiplies a speed by a time.
//! Today the speed is constant; a speed profile changes this type and nothing else.
//!
//! ```
//! use rigsim::rig::Kinematics;
//! let k = Kinematics::constant(10.0);
//! assert!((k.shaft_angle_rad(0.5) - std::f64::consts::PI * 10.0).abs() < 1e-12);
//! assert_eq!(k.shaft_speed_hz(3.0), 10.0);
//! ```

use super::bearing::BearingGeometry;
use std::f64::consts::PI;

/// The input shaft's nominal rotation (the torsional vibration of the DOF comes on top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    shaft_speed_hz: f64,
    shaft_speed_rad_s: f64,
}

impl Kinematics {
    /// A shaft turning at a constant speed, Hz (revolutions per second).
    pub fn constant(shaft_speed_hz: f64) -> Self {
        Kinematics {
            shaft_speed_hz,
            shaft_speed_rad_s: 2.0 * PI * shaft_speed_hz,
        }
    }

    /// Nominal angle of the input shaft at time `t_s`, rad (0 at t = 0).
    #[inline]
    pub fn shaft_angle_rad(&self, t_s: f64) -> f64 {
        self.shaft_speed_rad_s * t_s
    }

    /// Nominal speed of the input shaft at time `t_s`, rad/s.
    #[inline]
    pub fn shaft_speed_rad_s(&self, _t_s: f64) -> f64 {
        self.shaft_speed_rad_s
    }

    /// Nominal speed of the input shaft at time `t_s`, Hz.
    pub fn shaft_speed_hz(&self, _t_s: f64) -> f64 {
        self.shaft_speed_hz
    }

    /// The lowest nominal speed over the run, Hz: it sets the longest period the model must
    /// resolve (the warm-up revolution, the slip knots, the contact averaging).
    pub fn slowest_shaft_speed_hz(&self) -> f64 {
        self.shaft_speed_hz
    }

    /// Cage angle of a bearing on the input shaft at time `t_s`, rad (0 at t = 0).
    #[inline]
    pub fn cage_angle_rad(&self, geometry: &BearingGeometry, t_s: f64) -> f64 {
        self.cage_speed_rad_s(geometry, t_s) * t_s
    }

    /// Cage speed of a bearing on the input shaft at time `t_s`, rad/s.
    #[inline]
    pub fn cage_speed_rad_s(&self, geometry: &BearingGeometry, t_s: f64) -> f64 {
        geometry.cage_speed_rad_s(self.shaft_speed_rad_s(t_s))
    }

    /// The lowest cage speed of a bearing on the input shaft over the run, rad/s.
    pub fn slowest_cage_speed_rad_s(&self, geometry: &BearingGeometry) -> f64 {
        geometry.cage_speed_rad_s(2.0 * PI * self.slowest_shaft_speed_hz())
    }

    /// Time one ball takes to move one ball spacing at the slowest speed, s.
    pub fn longest_ball_pass_s(&self, geometry: &BearingGeometry) -> f64 {
        geometry.ball_spacing_rad() / self.slowest_cage_speed_rad_s(geometry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cage_turns_at_the_fundamental_train_order() {
        let g = BearingGeometry::koyo_1205();
        let k = Kinematics::constant(10.0);
        // one second: the cage has turned FTF revolutions
        let revs = k.cage_angle_rad(&g, 1.0) / (2.0 * PI);
        assert!((revs - 10.0 * g.orders().ftf).abs() < 1e-12, "{revs}");
        // the ball-pass time is 1 / BPFO
        let pass = k.longest_ball_pass_s(&g);
        assert!((pass * 10.0 * g.orders().bpfo - 1.0).abs() < 1e-12);
    }
}
