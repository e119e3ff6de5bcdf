//! Gear mesh: time-varying mesh stiffness (periodic cubic spline over one mesh period) and
//! the static transmission error.

use std::f64::consts::PI;

/// A periodic cubic spline through equally spaced samples of one period [0, 1).
#[derive(Debug, Clone)]
pub struct PeriodicSpline {
    y: Vec<f64>,
    /// Each interval's cubic in its own coordinate t in [0, 1): c0 + c1 t + c2 t^2 + c3 t^3
    /// (from the knots and the second derivatives at them), so that a value is three
    /// multiply-adds on one cache line.
    cubic: Vec<[f64; 4]>,
}

impl PeriodicSpline {
    /// Fits the periodic interpolating spline (cyclic tridiagonal system, solved by the
    /// Sherman-Morrison correction of the Thomas algorithm).
    pub fn new(y: Vec<f64>) -> Self {
        let n = y.len();
        assert!(n >= 3, "a periodic spline needs at least 3 knots");
        // With unit knot spacing: m[i-1] + 4 m[i] + m[i+1] = 6 (y[i+1] - 2 y[i] + y[i-1]).
        let rhs: Vec<f64> = (0..n)
            .map(|i| 6.0 * (y[(i + 1) % n] - 2.0 * y[i] + y[(i + n - 1) % n]))
            .collect();
        // second derivatives at the knots, in units of 1/h^2 with h = 1/n
        let m = solve_cyclic(1.0, 4.0, 1.0, &rhs);
        // a y0 + t y1 + ((a^3 - a) m0 + (t^3 - t) m1) / 6 with a = 1 - t, in powers of t
        let cubic = (0..n)
            .map(|i| {
                let j = (i + 1) % n;
                let (y0, y1, m0, m1) = (y[i], y[j], m[i], m[j]);
                [
                    y0,
                    y1 - y0 - (2.0 * m0 + m1) / 6.0,
                    m0 / 2.0,
                    (m1 - m0) / 6.0,
                ]
            })
            .collect();
        PeriodicSpline { y, cubic }
    }

    /// Value at phase `u` (any real; wrapped to one period).
    #[inline]
    pub fn eval(&self, u: f64) -> f64 {
        let n = self.cubic.len();
        let f = u - (u as i64 as f64);
        let f = if f < 0.0 { f + 1.0 } else { f };
        let x = f * n as f64;
        let i = (x as usize).min(n - 1);
        let t = x - i as f64;
        let [c0, c1, c2, c3] = self.cubic[i];
        c0 + t * (c1 + t * (c2 + t * c3))
    }

    pub fn knots(&self) -> &[f64] {
        &self.y
    }
}

/// Solves the cyclic tridiagonal system with constant bands (a below, b diagonal, c above).
fn solve_cyclic(a: f64, b: f64, c: f64, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let gamma = -b;
    let mut diag = vec![b; n];
    diag[0] = b - gamma;
    diag[n - 1] = b - a * c / gamma;
    let x = thomas(a, &diag, c, r);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = c;
    let z = thomas(a, &diag, c, &u);
    let fact = (x[0] + a * x[n - 1] / gamma) / (1.0 + z[0] + a * z[n - 1] / gamma);
    x.iter().zip(&z).map(|(xi, zi)| xi - fact * zi).collect()
}

fn thomas(a: f64, diag: &[f64], c: f64, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let mut cp = vec![0.0; n];
    let mut dp = vec![0.0; n];
    cp[0] = c / diag[0];
    dp[0] = r[0] / diag[0];
    for i in 1..n {
        let den = diag[i] - a * cp[i - 1];
        cp[i] = c / den;
        dp[i] = (r[i] - a * dp[i - 1]) / den;
    }
    let mut x = vec![0.0; n];
    x[n - 1] = dp[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = dp[i] - cp[i] * x[i + 1];
    }
    x
}

/// Mesh stiffness as a function of the mesh phase (0..1 over one tooth pitch).
#[derive(Debug, Clone)]
pub struct MeshStiffness {
    spline: PeriodicSpline,
    mean_n_per_m: f64,
}

impl MeshStiffness {
    /// Knots of the table; 64 per mesh period resolve the smoothed pair changes.
    pub const TABLE_POINTS: usize = 64;

    /// Builds the table for a spur pair: the single-pair stiffness, and the double-pair one
    /// where [`double_contact`] says two pairs are in contact.
    pub fn from_contact_ratio(
        contact_ratio: f64,
        single_n_per_m: f64,
        double_n_per_m: f64,
    ) -> Self {
        let n = Self::TABLE_POINTS;
        let y = (0..n)
            .map(|i| {
                let w = double_contact(i as f64 / n as f64, contact_ratio);
                single_n_per_m + (double_n_per_m - single_n_per_m) * w
            })
            .collect();
        Self::from_table(y)
    }

    /// Builds from an explicit table over one mesh period (equally spaced, periodic).
    pub fn from_table(table_n_per_m: Vec<f64>) -> Self {
        let mean_n_per_m = table_n_per_m.iter().sum::<f64>() / table_n_per_m.len() as f64;
        MeshStiffness {
            spline: PeriodicSpline::new(table_n_per_m),
            mean_n_per_m,
        }
    }

    #[inline]
    pub fn at_phase(&self, u: f64) -> f64 {
        self.spline.eval(u)
    }

    /// Mean over one period (exact for the knots; the spline adds no mean of its own to
    /// first order, and 64 knots make the difference negligible). Kept: the step reads it.
    #[inline]
    pub fn mean_n_per_m(&self) -> f64 {
        self.mean_n_per_m
    }
}

/// How much of the mesh is in double contact at mesh phase `u` (0: one tooth pair, 1: two;
/// a tooth enters at whole `u`): two pairs for the fraction (contact_ratio - 1) of the mesh
/// period from u = 0, with smooth changes over 6 % of the period (tip relief and tooth
/// compliance round the switch in FE tables).
#[inline]
pub fn double_contact(u: f64, contact_ratio: f64) -> f64 {
    smooth_box(
        u,
        (contact_ratio - 1.0).clamp(0.0, 1.0),
        DOUBLE_CONTACT_RAMP,
    )
}

/// Width of the pair changes in [`double_contact`], in mesh periods.
pub const DOUBLE_CONTACT_RAMP: f64 = 0.06;

/// 1 on [0, width), 0 elsewhere on the unit circle, with raised-cosine edges of width `ramp`.
fn smooth_box(u: f64, width: f64, ramp: f64) -> f64 {
    let u = u.rem_euclid(1.0);
    let edge = |d: f64| -> f64 {
        // d: signed distance from the edge into the box
        if d >= ramp / 2.0 {
            1.0
        } else if d <= -ramp / 2.0 {
            0.0
        } else {
            0.5 * (1.0 + (PI * d / ramp).sin())
        }
    };
    let d_start = if u > 0.5 + width / 2.0 { u - 1.0 } else { u };
    let d_end = width - u;
    let d_end = if d_end < -0.5 { d_end + 1.0 } else { d_end };
    edge(d_start).min(edge(d_end))
}

/// Static transmission error along the line of action, as a function of the pinion and
/// gear angles: the meshing (harmonics of the tooth pitch) under a shaft-rate envelope,
/// plus each gear's runout.
///
/// The envelope,
/// `1 + m_p cos(theta_p + phi_p) + m_g cos(theta_g + phi_g) + t_p(theta_p) + t_g(theta_g)`,
/// holds the eccentricity of each gear (a once-per-revolution change of the
/// working centre distance, so of the tooth load and deflection) and the tooth-to-tooth
/// variation, a periodic spline through one zero-mean random value per tooth (each tooth's
/// profile and spacing deviations). Both give the shaft-order sidebands of the mesh
/// harmonics that every measured gear signal has. The same envelope scales the mesh
/// stiffness's variation about its mean (the parametric excitation of the higher
/// harmonics): a tooth that deflects more under the eccentric load varies more.
#[derive(Debug, Clone, PartialEq)]
pub struct TransmissionError {
    pub mesh_harmonics_m: Vec<f64>,
    pub pinion_runout_m: f64,
    pub gear_runout_m: f64,
    pub pinion_teeth: u32,
    pub pinion_modulation: f64,
    pub gear_modulation: f64,
    /// per-tooth envelope deviations of the pinion and the gear (none: no variation)
    pub pinion_tooth_deviation: Option<ToothDeviation>,
    pub gear_tooth_deviation: Option<ToothDeviation>,
}

/// One value per tooth of a gear, as a periodic spline over the revolution (tooth i is at
/// phase i / teeth, the tooth in mesh at angle 0 being tooth 0).
#[derive(Debug, Clone)]
pub struct ToothDeviation {
    spline: PeriodicSpline,
}

impl PartialEq for ToothDeviation {
    fn eq(&self, other: &Self) -> bool {
        self.spline.knots() == other.spline.knots()
    }
}

impl ToothDeviation {
    /// `rms` times zero-mean standard normal values, one per tooth, from `rng`; none for
    /// `rms` = 0 or fewer than 3 teeth.
    pub fn random(teeth: u32, rms: f64, rng: &mut impl rand::Rng) -> Option<ToothDeviation> {
        if rms <= 0.0 || teeth < 3 {
            return None;
        }
        let normal = rand_distr::StandardNormal;
        let mut v: Vec<f64> = (0..teeth)
            .map(|_| rms * rng.sample::<f64, _>(normal))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter_mut().for_each(|x| *x -= mean);
        Some(ToothDeviation {
            spline: PeriodicSpline::new(v),
        })
    }

    /// The deviation at gear angle `theta`, rad.
    #[inline]
    pub fn at(&self, theta: f64) -> f64 {
        self.spline.eval(theta / (2.0 * PI))
    }

    pub fn per_tooth(&self) -> &[f64] {
        self.spline.knots()
    }
}

/// Fixed, arbitrary phases: of the mesh harmonics (0.7 per order, so that they do not all
/// peak together), the gear's runout, and the gears' eccentricities.
#[cfg(test)]
const MESH_PHASE_PER_ORDER: f64 = 0.7;
#[cfg(test)]
const GEAR_RUNOUT_PHASE: f64 = 1.3;
#[cfg(test)]
const PINION_MODULATION_PHASE: f64 = 0.4;
#[cfg(test)]
const GEAR_MODULATION_PHASE: f64 = 2.1;

/// (cos, sin) of those phases, written out because the library's sine is not `const` (a
/// test checks them against the phases).
const GEAR_RUNOUT_ROTATION: (f64, f64) = (0.26749882862458735, 0.963558185417193);
const PINION_MODULATION_ROTATION: (f64, f64) = (0.9210609940028851, 0.3894183423086505);
const GEAR_MODULATION_ROTATION: (f64, f64) = (-0.5048461045998576, 0.8632093666488737);
const MESH_PHASE_ROTATION: (f64, f64) = (0.7648421872844885, 0.644217687237691);

/// The product of two rotations (cos, sin).
#[inline]
fn turn((c, s): (f64, f64), (cr, sr): (f64, f64)) -> (f64, f64) {
    (c * cr - s * sr, s * cr + c * sr)
}

/// (cos, sin) of `n` times an angle from (cos, sin) of the angle, by squaring: a few
/// products instead of a sine and cosine of an angle n times as large (its rounding, n
/// times the angle's, is the same either way).
#[inline]
fn times(mut base: (f64, f64), mut n: u32) -> (f64, f64) {
    let mut acc = (1.0, 0.0);
    while n > 0 {
        if n & 1 == 1 {
            acc = turn(acc, base);
        }
        base = turn(base, base);
        n >>= 1;
    }
    acc
}

/// (cos, sin) of the angle `theta` near `theta_near`, whose (cos, sin) is `near`: turned by
/// the difference with its Taylor series where the difference is small (a 1:1 pair's two
/// gears differ by their torsional deviations only, ~1e-4 rad; the series' first omitted
/// term is then below 1e-20), else from the angle itself.
#[inline]
fn cos_sin_near(theta: f64, theta_near: f64, near: (f64, f64)) -> (f64, f64) {
    let d = theta - theta_near;
    if d.abs() >= 1e-2 {
        return cos_sin(theta);
    }
    let d2 = d * d;
    let c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
    let s = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    turn(near, (c, s))
}

/// (cos, sin) of an angle, wrapped to one turn first: the angles here grow without bound,
/// and the library's cosine of a large argument is slow.
#[inline]
fn cos_sin(angle_rad: f64) -> (f64, f64) {
    let (s, c) = super::fault::wrap_2pi(angle_rad).sin_cos();
    (c, s)
}

/// cos(a + phase) from (cos a, sin a) and (cos phase, sin phase).
#[inline]
fn shifted((c, s): (f64, f64), (cp, sp): (f64, f64)) -> f64 {
    c * cp - s * sp
}

impl TransmissionError {
    /// e(theta_pinion, theta_gear) in metres.
    #[inline]
    pub fn at(&self, theta_pinion: f64, theta_gear: f64) -> f64 {
        self.with_envelope(theta_pinion, theta_gear).0
    }

    /// The meshing's shaft-rate envelope (1 without modulation).
    #[inline]
    pub fn envelope(&self, theta_pinion: f64, theta_gear: f64) -> f64 {
        self.with_envelope(theta_pinion, theta_gear).1
    }

    /// (e in metres, the envelope) at once: the mesh stiffness shares the envelope. One sine
    /// and cosine per angle; the mesh harmonics by the angle-addition recurrence.
    #[inline]
    pub fn with_envelope(&self, theta_pinion: f64, theta_gear: f64) -> (f64, f64) {
        let pinion = cos_sin(theta_pinion);
        let gear = cos_sin_near(theta_gear, theta_pinion, pinion);
        let mut envelope = 1.0;
        if self.pinion_modulation != 0.0 {
            envelope += self.pinion_modulation * shifted(pinion, PINION_MODULATION_ROTATION);
        }
        if self.gear_modulation != 0.0 {
            envelope += self.gear_modulation * shifted(gear, GEAR_MODULATION_ROTATION);
        }
        if let Some(d) = &self.pinion_tooth_deviation {
            envelope += d.at(theta_pinion);
        }
        if let Some(d) = &self.gear_tooth_deviation {
            envelope += d.at(theta_gear);
        }
        // harmonic h is cos(h (z theta + phase)): the h-th power of the first's rotation
        let (c1, s1) = turn(times(pinion, self.pinion_teeth), MESH_PHASE_ROTATION);
        let (mut ck, mut sk) = (c1, s1);
        let mut e = 0.0;
        for a in &self.mesh_harmonics_m {
            e += a * ck;
            (ck, sk) = (ck * c1 - sk * s1, sk * c1 + ck * s1);
        }
        let e = e * envelope
            + self.pinion_runout_m * pinion.0
            + self.gear_runout_m * shifted(gear, GEAR_RUNOUT_ROTATION);
        (e, envelope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn spline_interpolates_and_reproduces_a_sine() {
        let n = 32;
        let y: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * i as f64 / n as f64).sin())
            .collect();
        let s = PeriodicSpline::new(y.clone());
        for (i, yi) in y.iter().enumerate() {
            assert!((s.eval(i as f64 / n as f64) - yi).abs() < 1e-12);
        }
        // cubic spline error for a smooth periodic function ~ h^4 |f''''| / 384 (tiny here)
        for k in 0..1000 {
            let u = k as f64 / 1000.0;
            assert!((s.eval(u) - (2.0 * PI * u).sin()).abs() < 1e-5);
        }
        assert!((s.eval(1.25) - s.eval(0.25)).abs() < 1e-15);
    }

    #[test]
    fn the_spline_is_twice_continuously_differentiable_through_every_knot() {
        // random knots: each interval's cubic meets the next one's in value, slope and
        // curvature (the defining property of the cubic spline), to rounding of values ~1
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let y: Vec<f64> = (0..17).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s = PeriodicSpline::new(y.clone());
        let n = s.cubic.len();
        for (i, yi) in y.iter().enumerate() {
            let [a0, a1, a2, a3] = s.cubic[i];
            let [b0, b1, b2, _] = s.cubic[(i + 1) % n];
            assert!((a0 - yi).abs() < 1e-15);
            assert!((a0 + a1 + a2 + a3 - b0).abs() < 1e-13, "value at {}", i + 1);
            assert!(
                (a1 + 2.0 * a2 + 3.0 * a3 - b1).abs() < 1e-12,
                "slope at {}",
                i + 1
            );
            assert!(
                (2.0 * a2 + 6.0 * a3 - 2.0 * b2).abs() < 1e-12,
                "curvature at {}",
                i + 1
            );
        }
    }

    #[test]
    fn mesh_table_has_single_and_double_levels() {
        let m = MeshStiffness::from_contact_ratio(1.668, 2.6e8, 3.6e8);
        // middle of the double-contact zone, middle of the single zone
        assert!((m.at_phase(0.334) - 3.6e8).abs() < 1e5);
        assert!((m.at_phase(0.834) - 2.6e8).abs() < 1e5);
        let mean = m.mean_n_per_m();
        let expect = 2.6e8 + 1e8 * 0.668;
        assert!((mean - expect).abs() < 0.01 * expect, "mean {mean}");
    }

    /// Amplitude of shaft order `k` of `f` over one revolution (a DFT of 4096 samples).
    fn order_amplitude(f: impl Fn(f64) -> f64, k: f64) -> f64 {
        let n = 4096;
        let (mut re, mut im) = (0.0, 0.0);
        for i in 0..n {
            let th = 2.0 * PI * i as f64 / n as f64;
            re += f(th) * (k * th).cos();
            im += f(th) * (k * th).sin();
        }
        2.0 * (re * re + im * im).sqrt() / n as f64
    }

    fn ste(pinion_modulation: f64, gear_modulation: f64) -> TransmissionError {
        TransmissionError {
            mesh_harmonics_m: vec![3e-6],
            pinion_runout_m: 0.0,
            gear_runout_m: 0.0,
            pinion_teeth: 32,
            pinion_modulation,
            gear_modulation,
            pinion_tooth_deviation: None,
            gear_tooth_deviation: None,
        }
    }

    #[test]
    fn the_written_out_rotations_are_the_phases() {
        for (phase, (c, s)) in [
            (GEAR_RUNOUT_PHASE, GEAR_RUNOUT_ROTATION),
            (PINION_MODULATION_PHASE, PINION_MODULATION_ROTATION),
            (GEAR_MODULATION_PHASE, GEAR_MODULATION_ROTATION),
            (MESH_PHASE_PER_ORDER, MESH_PHASE_ROTATION),
        ] {
            // to the last bit or one ulp (two libraries' rounding)
            assert!((phase.cos() - c).abs() <= 2e-16, "{phase}");
            assert!((phase.sin() - s).abs() <= 2e-16, "{phase}");
        }
    }

    #[test]
    fn rotations_by_powers_and_by_small_turns_are_the_angles() {
        for i in 0..500 {
            let a = 2.0 * PI * 1000.0 * i as f64 / 499.0 + 0.37;
            let base = cos_sin(a);
            for n in [1u32, 2, 31, 32, 40, 97] {
                // both carry the rounding of an angle of n a (about 1e-16 n a rad: the
                // product's, or n times the angle's), plus a few ulp per product
                let (c, s) = times(base, n);
                let want = cos_sin(n as f64 * a);
                let tol = 1e-15 * n as f64 * a;
                assert!((c - want.0).abs() < tol, "{a} x {n}");
                assert!((s - want.1).abs() < tol, "{a} x {n}");
            }
            for d in [0.0, 1e-9, -3e-5, 4e-4, -9.9e-3, 1.5e-2, -2.0] {
                // each side carries its own angle's rounding: ulp(6283 rad) ~ 1e-12
                let (c, s) = cos_sin_near(a + d, a, base);
                let want = cos_sin(a + d);
                assert!(
                    (c - want.0).abs() < 2e-12 && (s - want.1).abs() < 2e-12,
                    "{a} + {d}: {c} {s} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn the_recurrences_give_the_closed_form_at_any_angle() {
        // the closed form, term by term with the library's cosine of the unwrapped angles;
        // after 1000 turns the angles carry about 1e-13 rad of rounding, so the two agree
        // to about 1e-13 of the amplitudes (3e-19 m here), far below 1e-16 m
        let mut e = ste(0.06, 0.04);
        e.mesh_harmonics_m = vec![3e-6, 1e-6, 0.3e-6];
        e.pinion_runout_m = 1e-6;
        e.gear_runout_m = 0.5e-6;
        for i in 0..200 {
            let th1 = 2.0 * PI * 1000.0 * i as f64 / 199.0 + 0.37;
            let th2 = 0.9 * th1 - 1.1;
            let env = 1.0 + 0.06 * (th1 + 0.4).cos() + 0.04 * (th2 + 2.1).cos();
            let mesh: f64 = e
                .mesh_harmonics_m
                .iter()
                .enumerate()
                .map(|(k, a)| {
                    let h = (k + 1) as f64;
                    a * (h * 32.0 * th1 + 0.7 * h).cos()
                })
                .sum();
            let want = mesh * env + 1e-6 * th1.cos() + 0.5e-6 * (th2 + 1.3).cos();
            let (got, got_env) = e.with_envelope(th1, th2);
            assert!((got - want).abs() < 1e-16, "at {th1}: {got} vs {want}");
            assert!(
                (got_env - env).abs() < 1e-12,
                "at {th1}: {got_env} vs {env}"
            );
        }
    }

    #[test]
    fn eccentricity_puts_sidebands_of_half_its_depth_beside_the_mesh_harmonic() {
        // a cos(Z th)(1 + m cos(th + p)): orders Z -+ 1 carry a m / 2 each, exactly (the DFT
        // of a trigonometric polynomial on a full period: rounding only)
        let e = ste(0.1, 0.0);
        let carrier = order_amplitude(|th| e.at(th, th), 32.0);
        assert!((carrier - 3e-6).abs() < 1e-15, "{carrier}");
        for k in [31.0, 33.0] {
            let sb = order_amplitude(|th| e.at(th, th), k);
            assert!((sb - 1.5e-7).abs() < 1e-15, "order {k}: {sb}");
        }
        // nothing further out: the envelope is once per revolution
        assert!(order_amplitude(|th| e.at(th, th), 34.0) < 1e-15);
        // without modulation, no sidebands at all
        let flat = ste(0.0, 0.0);
        assert!(order_amplitude(|th| flat.at(th, th), 33.0) < 1e-15);
        // the gear's eccentricity turns with the gear: on a 1:2 pair (gear at half the
        // pinion's speed) its sidebands are half-orders of the pinion
        let g = ste(0.0, 0.1);
        let sb = order_amplitude(|th| g.at(2.0 * th, th), 63.0);
        assert!((sb - 1.5e-7).abs() < 1e-15, "{sb}");
    }

    #[test]
    fn tooth_variation_is_one_zero_mean_value_per_tooth_of_the_asked_rms() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let d = ToothDeviation::random(400, 0.03, &mut rng).expect("some");
        let v = d.per_tooth();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        assert!(mean.abs() < 1e-15, "{mean}");
        // 400 normal draws: the rms is within 4 standard errors (0.03 / sqrt(800) each)
        assert!((rms - 0.03).abs() < 4.0 * 0.03 / 800f64.sqrt(), "{rms}");
        // tooth i is in mesh at angle 2 pi i / teeth, and the spline passes through it
        for i in [0usize, 17, 399] {
            let th = 2.0 * PI * i as f64 / 400.0;
            assert!((d.at(th) - v[i]).abs() < 1e-12);
        }
        assert!(ToothDeviation::random(32, 0.0, &mut rng).is_none());
        // the meshing's envelope takes the deviation of the tooth in mesh
        let mut e = ste(0.0, 0.0);
        e.pinion_tooth_deviation = Some(d.clone());
        assert!((e.envelope(2.0 * PI * 17.0 / 400.0, 0.0) - (1.0 + v[17])).abs() < 1e-12);
    }
}
