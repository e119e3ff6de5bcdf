//! The nominal motion of the rig: the input shaft's angle, speed and acceleration as
//! functions of time, and what follows from them (the output shaft through the gear ratio,
//! each bearing's cage).
//!
//! This is the one place that turns time into rotation. The model, the integrator, the
//! faults, the slip and the sensor chain ask it; none of them multiplies a speed by a time.
//! The speed is a [`Profile`] (piecewise linear, held) with an optional sinusoidal ripple;
//! the angle is its exact integral, so everything that is a function of angle (the mesh,
//! the cage and the balls, an inner-race fault, the slip knots, the tacho) follows a
//! varying speed without drift.
//!
//! ```
//! use rigsim::rig::Kinematics;
//! use rigsim::profile::Profile;
//! let k = Kinematics::constant(10.0);
//! assert!((k.shaft_angle_rad(0.5) - std::f64::consts::PI * 10.0).abs() < 1e-12);
//! assert_eq!(k.shaft_speed_hz(3.0), 10.0);
//! // a run-up from 6 to 18 Hz over 10 s: 120 revolutions
//! let ramp = Profile::new(vec![(0.0, 6.0), (10.0, 18.0)]).expect("valid knots");
//! let k = Kinematics::from_profile(ramp, 0.0, 0.0);
//! let revs = k.shaft_angle_rad(10.0) / (2.0 * std::f64::consts::PI);
//! assert!((revs - 120.0).abs() < 1e-9);
//! ```

use super::bearing::BearingGeometry;
use crate::config::RigConfig;
use crate::profile::Profile;
use std::f64::consts::PI;

/// Sinusoidal speed ripple: speed = profile x (1 + fraction sin(w t)).
#[derive(Debug, Clone, PartialEq)]
struct Ripple {
    fraction: f64,
    w_rad_s: f64,
    /// integral of profile(s) sin(w s) ds from the first knot to each knot, Hz·s
    at_knots: Vec<f64>,
    /// the same to t = 0
    at_zero: f64,
}

/// The input shaft's nominal rotation (the torsional vibration of the DOF comes on top).
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// speed profile, Hz
    speed_hz: Profile,
    ripple: Option<Ripple>,
    /// a constant speed without ripple (the historical fast path, bit for bit): Hz, rad/s
    constant: Option<(f64, f64)>,
    /// the slowest speed the run was built for, rad/s: the slip knots are spaced in shaft
    /// angle by this speed's ball pass
    reference_rad_s: f64,
}

impl Kinematics {
    /// A shaft turning at a constant speed, Hz (revolutions per second).
    pub fn constant(shaft_speed_hz: f64) -> Self {
        Kinematics {
            speed_hz: Profile::constant(shaft_speed_hz),
            ripple: None,
            constant: Some((shaft_speed_hz, 2.0 * PI * shaft_speed_hz)),
            reference_rad_s: 2.0 * PI * shaft_speed_hz,
        }
    }

    /// A shaft following `speed_hz`, with a ripple of `ripple_percent` of the speed at
    /// `ripple_hz` (0 for none).
    pub fn from_profile(speed_hz: Profile, ripple_percent: f64, ripple_hz: f64) -> Self {
        let ripple = (ripple_percent != 0.0 && ripple_hz > 0.0)
            .then(|| Ripple::new(&speed_hz, ripple_percent / 100.0, 2.0 * PI * ripple_hz));
        let (lo, _) = speed_hz.range();
        let reference_rad_s =
            2.0 * PI * lo * (1.0 - ripple.as_ref().map_or(0.0, |r| r.fraction.abs()));
        let constant = (ripple.is_none() && speed_hz.knots().len() == 1).then(|| {
            let hz = speed_hz.value(0.0);
            (hz, 2.0 * PI * hz)
        });
        Kinematics {
            speed_hz,
            ripple,
            constant,
            reference_rad_s,
        }
    }

    /// The speed profile (Hz) without the ripple.
    pub fn profile_hz(&self) -> &Profile {
        &self.speed_hz
    }

    /// True when the speed never changes (no profile, no ripple).
    pub fn is_constant(&self) -> bool {
        self.ripple.is_none() && self.speed_hz.is_constant()
    }

    /// The motion a configuration describes: its speed profile and ripple, or the constant
    /// `rig.shaft_speed_hz` (a validated config has a valid profile; the constant stands in
    /// otherwise).
    pub fn from_config(cfg: &RigConfig) -> Self {
        let r = &cfg.rig;
        if r.speed_profile_hz.is_empty() && r.speed_ripple_percent == 0.0 {
            return Kinematics::constant(r.shaft_speed_hz);
        }
        let profile = cfg
            .speed_profile_hz()
            .unwrap_or_else(|_| Profile::constant(r.shaft_speed_hz));
        Kinematics::from_profile(profile, r.speed_ripple_percent, r.speed_ripple_hz)
    }

    /// The motion of a running rig after a change whose configuration is `cfg`: this run's
    /// speed history continued by the change's profile, which carries only its future
    /// ([`Profile::continued_by`]), so the shaft's angle goes on as if the configuration
    /// held the whole history.
    pub fn continued(&self, cfg: &RigConfig) -> Self {
        let r = &cfg.rig;
        let next = if r.speed_profile_hz.is_empty() && r.speed_ripple_percent == 0.0 {
            Kinematics::constant(r.shaft_speed_hz)
        } else {
            let profile = cfg.speed_profile_hz().map_or_else(
                |_| Profile::constant(r.shaft_speed_hz),
                |p| self.speed_hz.continued_by(&p),
            );
            Kinematics::from_profile(profile, r.speed_ripple_percent, r.speed_ripple_hz)
        };
        self.rebuilt(&next)
    }

    /// `next` as the continuation of this motion in a running rig: unchanged if it is the
    /// same motion, else `next` with this run's slip reference (the slip knots stay where
    /// they are in shaft angle).
    pub fn rebuilt(&self, next: &Kinematics) -> Self {
        if next.speed_hz == self.speed_hz && next.ripple == self.ripple {
            return self.clone();
        }
        let mut k = next.clone();
        k.constant = None;
        k.reference_rad_s = self.reference_rad_s;
        k
    }

    /// Nominal angle of the input shaft at time `t_s`, rad (0 at t = 0).
    #[inline]
    pub fn shaft_angle_rad(&self, t_s: f64) -> f64 {
        if let Some((_, w)) = self.constant {
            return w * t_s;
        }
        let mut revs = self.speed_hz.integral(t_s);
        if let Some(r) = &self.ripple {
            revs += r.fraction * r.integral(&self.speed_hz, t_s);
        }
        2.0 * PI * revs
    }

    /// Nominal speed of the input shaft at time `t_s`, Hz.
    #[inline]
    pub fn shaft_speed_hz(&self, t_s: f64) -> f64 {
        if let Some((hz, _)) = self.constant {
            return hz;
        }
        let v = self.speed_hz.value(t_s);
        match &self.ripple {
            Some(r) => v * (1.0 + r.fraction * (r.w_rad_s * t_s).sin()),
            None => v,
        }
    }

    /// Nominal speed of the input shaft at time `t_s`, rad/s.
    #[inline]
    pub fn shaft_speed_rad_s(&self, t_s: f64) -> f64 {
        match self.constant {
            Some((_, w)) => w,
            None => 2.0 * PI * self.shaft_speed_hz(t_s),
        }
    }

    /// Nominal angular acceleration of the input shaft at time `t_s`, rad/s^2.
    #[inline]
    pub fn shaft_accel_rad_s2(&self, t_s: f64) -> f64 {
        if self.constant.is_some() {
            return 0.0;
        }
        let c = self.speed_hz.slope(t_s);
        let hz_per_s = match &self.ripple {
            Some(r) => {
                let (s, co) = (r.w_rad_s * t_s).sin_cos();
                c * (1.0 + r.fraction * s) + self.speed_hz.value(t_s) * r.fraction * r.w_rad_s * co
            }
            None => c,
        };
        2.0 * PI * hz_per_s
    }

    /// The slowest nominal speed the run was built for, Hz: it sets the longest period the
    /// model must resolve (the slip knots, the contact averaging).
    pub fn slowest_shaft_speed_hz(&self) -> f64 {
        self.reference_rad_s / (2.0 * PI)
    }

    /// The slip jitter's clock, s: the time the shaft would take at the slowest speed to
    /// turn to its angle at `t_s`. Slip is a function of shaft angle (it varies from one ball
    /// pass to the next), and at a constant speed this clock is the time itself.
    #[inline]
    pub fn slip_clock_s(&self, t_s: f64) -> f64 {
        if self.constant.is_some() {
            return t_s;
        }
        self.shaft_angle_rad(t_s) / self.reference_rad_s
    }

    /// Cage angle of a bearing on the input shaft at time `t_s`, rad (0 at t = 0).
    #[inline]
    pub fn cage_angle_rad(&self, geometry: &BearingGeometry, t_s: f64) -> f64 {
        match self.constant {
            Some(_) => self.cage_speed_rad_s(geometry, t_s) * t_s,
            // the cage speed is a fixed fraction of the shaft speed, so its angle is that
            // fraction of the shaft angle
            None => geometry.cage_speed_rad_s(self.shaft_angle_rad(t_s)),
        }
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

impl Ripple {
    fn new(speed_hz: &Profile, fraction: f64, w_rad_s: f64) -> Ripple {
        let knots = speed_hz.knots();
        let mut at_knots = Vec::with_capacity(knots.len());
        let mut acc = 0.0;
        for (k, &(t, _)) in knots.iter().enumerate() {
            at_knots.push(acc);
            if let Some(&(t1, _)) = knots.get(k + 1) {
                acc += piece_integral(speed_hz, k, w_rad_s, t, t1);
            }
        }
        let mut r = Ripple {
            fraction,
            w_rad_s,
            at_knots,
            at_zero: 0.0,
        };
        r.at_zero = r.since_first_knot(speed_hz, 0.0);
        r
    }

    fn since_first_knot(&self, speed_hz: &Profile, t: f64) -> f64 {
        let knots = speed_hz.knots();
        let k = knots.partition_point(|k| k.0 <= t).saturating_sub(1);
        let start = knots[k].0;
        if t < start {
            // held before the first knot
            let v = knots[0].1;
            let w = self.w_rad_s;
            return -v * ((w * t).cos() - (w * start).cos()) / w;
        }
        self.at_knots[k] + piece_integral(speed_hz, k, self.w_rad_s, start, t)
    }

    /// integral of profile(s) sin(w s) ds from 0 to t, Hz·s
    fn integral(&self, speed_hz: &Profile, t: f64) -> f64 {
        self.since_first_knot(speed_hz, t) - self.at_zero
    }
}

/// integral of (v + c (s - a)) sin(w s) ds over [a, b] on piece `k` (value v, slope c).
fn piece_integral(p: &Profile, k: usize, w: f64, a: f64, b: f64) -> f64 {
    let (t0, v) = p.knots()[k];
    let c = p.slope(t0);
    let g = |s: f64| {
        let (sn, cs) = (w * s).sin_cos();
        -(v + c * (s - t0)) * cs / w + c * sn / (w * w)
    };
    g(b) - g(a)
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

    /// The angle must be the integral of the speed: checked against a fine trapezoid sum of
    /// the speed itself (step 1e-5 s; the rule's error on this smooth ripple is ~1e-10 rad),
    /// and the acceleration against a central difference of the speed.
    #[test]
    fn angle_is_the_integral_of_a_rippled_ramp() {
        let p = Profile::new(vec![(0.5, 6.0), (4.0, 18.0), (5.0, 12.0)])
            .unwrap_or_else(|e| panic!("{e}"));
        let k = Kinematics::from_profile(p, 2.0, 7.0);
        assert_eq!(k.shaft_angle_rad(0.0), 0.0);
        let h = 1e-5;
        let mut sum = 0.0;
        let mut t = 0.0;
        while t < 6.0 - 1e-12 {
            sum += 0.5 * h * (k.shaft_speed_rad_s(t) + k.shaft_speed_rad_s(t + h));
            t += h;
            if (t * 2.0).fract().abs() < 1e-9 || t > 6.0 - 1e-12 {
                let a = k.shaft_angle_rad(t);
                assert!((a - sum).abs() < 1e-7 * a.max(1.0), "t {t}: {a} vs {sum}");
            }
        }
        // backwards into the warm-up: the first speed is held
        let back = k.shaft_angle_rad(-1.0);
        let s: f64 = (0..100_000)
            .map(|i| {
                let t = -1.0 + i as f64 * h;
                0.5 * h * (k.shaft_speed_rad_s(t) + k.shaft_speed_rad_s(t + h))
            })
            .sum();
        assert!((back + s).abs() < 1e-7, "{back} vs {}", -s);
        for t in [1.0, 2.3, 4.5] {
            let d = (k.shaft_speed_rad_s(t + 1e-6) - k.shaft_speed_rad_s(t - 1e-6)) / 2e-6;
            let a = k.shaft_accel_rad_s2(t);
            assert!((a - d).abs() < 1e-4 * a.abs().max(1.0), "{t}: {a} vs {d}");
        }
    }

    #[test]
    fn a_new_set_point_keeps_the_angle_continuous() {
        let k = Kinematics::constant(10.0);
        let ramp = Profile::constant(10.0).ramp_from(2.0, 14.0, 2.0);
        let r = k.rebuilt(&Kinematics::from_profile(ramp, 0.0, 0.0));
        assert!(!r.is_constant());
        for t in [-0.5, 0.0, 1.0, 2.0] {
            assert!((r.shaft_angle_rad(t) - k.shaft_angle_rad(t)).abs() < 1e-9);
        }
        assert!((r.shaft_speed_hz(3.0) - 12.0).abs() < 1e-12);
        assert!((r.shaft_speed_hz(5.0) - 14.0).abs() < 1e-12);
        // 2 s at 10, then 2 s averaging 12, then 1 s at 14
        let revs = r.shaft_angle_rad(5.0) / (2.0 * PI);
        assert!((revs - (20.0 + 24.0 + 14.0)).abs() < 1e-9, "{revs}");
        assert_eq!(r.slowest_shaft_speed_hz(), 10.0);
        assert!((r.slip_clock_s(1.0) - 1.0).abs() < 1e-12);
        // the same motion again is the same motion, bit for bit
        assert_eq!(k.rebuilt(&Kinematics::constant(10.0)), k);
    }
}
