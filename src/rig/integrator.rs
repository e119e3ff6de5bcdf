//! The time-stepping pipeline, separate from the model it steps.
//!
//! The state is the deviation x = [d; v], d = q - q_eq, from the static equilibrium. Its
//! linear part — the links, the mean mesh stiffness and the Hertz contacts linearized about
//! the equilibrium (averaged over a ball pass) — is x' = A x + B u(t), where u are the few
//! *channel forces* of [`Model::force_layout`] minus what the linearization already holds
//! (the contacts' nonlinearity and time variation, the faults, the mesh stiffness variation
//! and the transmission error).
//!
//! A is diagonalized once (complex modes; one of each conjugate pair is kept). Each mode is
//! advanced *exactly* over a step h with u taken as linear in time between the step's ends
//! (an exponential integrator with first-order hold):
//!
//! z1 = e^{λh} z0 + h (φ1 − φ2)(λh) w0 + h φ2(λh) w1,   w = modal image of u,
//!
//! with φ1(x) = (e^x − 1)/x and φ2(x) = (e^x − 1 − x)/x². w1 is first extrapolated from the
//! two previous steps (predictor), the forces are evaluated at the predicted state, and the
//! step is corrected with them (PEC). The scheme is second order, keeps the equilibrium
//! exactly (at rest u = 0), and is exact for any forcing linear in time, so a large slowly
//! varying force — a shaft settling into an extended cavity — costs no accuracy; the stiff
//! 15 kHz resonance and the contact stiffness are inside the exact flow and do not limit h.
//! A step costs products with small matrices (modes × (channels + observations)) instead of
//! a dense 2n × 2n propagator.

use super::model::{BallAngles, ForceLayout, Model, STREAM_SLIP};
use super::slip::SlipJitter;
use super::statics::{StaticsError, equilibrium};
use nalgebra::{Complex, DMatrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A complex vector as separate real and imaginary parts (so the loops vectorize).
#[derive(Debug, Clone)]
struct CVec {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl CVec {
    fn zeros(m: usize) -> CVec {
        CVec {
            re: vec![0.0; m],
            im: vec![0.0; m],
        }
    }
    fn from_fn(m: usize, f: impl Fn(usize) -> Complex<f64>) -> CVec {
        let v: Vec<Complex<f64>> = (0..m).map(f).collect();
        CVec {
            re: v.iter().map(|c| c.re).collect(),
            im: v.iter().map(|c| c.im).collect(),
        }
    }
    /// Re(sum self_k z_k)
    #[inline]
    fn real_dot(&self, z: &CVec) -> f64 {
        let mut acc = [0.0f64; 4];
        let (ar, ai) = (self.re.chunks_exact(4), self.im.chunks_exact(4));
        let (zr, zi) = (z.re.chunks_exact(4), z.im.chunks_exact(4));
        let tail: f64 = ar
            .remainder()
            .iter()
            .zip(ai.remainder())
            .zip(zr.remainder().iter().zip(zi.remainder()))
            .map(|((a, b), (c, d))| a * c - b * d)
            .sum();
        for ((a, b), (c, d)) in ar.zip(ai).zip(zr.zip(zi)) {
            for l in 0..4 {
                acc[l] += a[l] * c[l] - b[l] * d[l];
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
    }
}

/// The diagonalized linear part, prepared once for one step length.
struct Modal {
    /// e^{λh}
    decay: CVec,
    /// weight of the forcing at the step's start, h (φ1 − φ2)(λh)
    g0: CVec,
    /// weight of the forcing at the step's end, h φ2(λh)
    g1: CVec,
    /// per channel: the modal image of its unit force
    input: Vec<CVec>,
    /// per observation: the row giving its deviation as Re(row · z)
    observe: Vec<CVec>,
    /// the sensor DOF's acceleration row, and its direct channel terms
    sensor: CVec,
    sensor_direct: Vec<(usize, f64)>,
    tacho: Option<CVec>,
    /// rows for the full displacement and velocity (on demand only)
    disp: Vec<CVec>,
    vel: Vec<CVec>,
}

/// The stepper: model, propagator and state.
pub struct Rig {
    model: Model,
    n: usize,
    dt: f64,
    t0: f64,
    step: u64,
    modal: Modal,
    /// modal coordinates of the deviation
    z: CVec,
    /// modal forcing now, one step ago, and the predicted one
    w0: CVec,
    w_prev: CVec,
    w_pred: CVec,
    /// observations now and at the equilibrium
    y: Vec<f64>,
    y_eq: Vec<f64>,
    /// channel forces now (beyond the linearized part) and at the equilibrium
    u: Vec<f64>,
    u_eq: Vec<f64>,
    /// linearized contact stiffness moved into A: (channel, observation, N/m)
    lin: Vec<(usize, usize, f64)>,
    q_eq: Vec<f64>,
    balls: BallAngles,
    slip: SlipJitter,
    slip_now: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Statics(#[from] StaticsError),
    #[error("integration step {dt_s} s is not a positive finite number")]
    BadStep { dt_s: f64 },
    #[error(
        "the linearized model cannot be split into modes accurately ({what}); \
         it may have undamped or repeated modes that are not independent — give every link \
         some damping, or make the repeated parts slightly different"
    )]
    Modes { what: String },
}

impl Rig {
    /// Prepares the propagator and starts at the static equilibrium at time `t0`.
    pub fn new(model: Model, dt: f64, t0: f64, seed: u64) -> Result<Rig, RigError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RigError::BadStep { dt_s: dt });
        }
        let n = model.n();
        let (mut k, c) = model.linear_kc();
        let m = model.masses();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STREAM_SLIP);
        let knot_s = {
            // of the order of a ball-pass period, but incommensurate with the ball passes (the
            // golden ratio), so that impacts sample the knot interval uniformly
            let g = model.bearings[0].geometry;
            0.618_034 * g.ball_spacing_rad() / g.cage_speed_rad_s(model.shaft_speed_rad_s)
        };
        let nb = model.balls_total();
        let mut slip = SlipJitter::new(nb, knot_s, model.slip_sigma_rad, t0, rng);
        let mut slip_now = vec![0.0; nb];
        slip.offsets(t0, &mut slip_now);
        let mut balls = model.new_ball_angles();
        model.ball_angles(t0, &slip_now, &mut balls);
        let q_eq = equilibrium(&model, t0, &balls)?;
        let layout = model.force_layout();
        let zeros = vec![0.0; n];
        let y_eq: Vec<f64> = layout
            .observations
            .iter()
            .map(|o| o.value(&q_eq, &zeros))
            .collect();
        let mut u_eq = vec![0.0; layout.inputs.len()];
        model.channel_forces(t0, &y_eq, &balls, &mut u_eq);
        let lin = mean_contact_stiffness(&model, t0, &y_eq);
        // K - B L O: the linearized contacts join the exact flow
        for &(ch, ob, l) in &lin {
            for &(i, bi) in &layout.inputs[ch] {
                for &(j, oj) in &layout.observations[ob].terms {
                    k[(i, j)] -= bi * l * oj;
                }
            }
        }
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..n {
                a[(n + i, j)] = -k[(i, j)] / m[i];
                a[(n + i, n + j)] = -c[(i, j)] / m[i];
            }
        }
        let sensor_dof = model.bearings[model.sensor_bearing].yb;
        let modal = Modal::new(&a, dt, &m, &layout, sensor_dof, model.tacho_dof)?;
        let modes = modal.decay.re.len();
        let channels = layout.inputs.len();
        Ok(Rig {
            n,
            dt,
            t0,
            step: 0,
            modal,
            z: CVec::zeros(modes),
            w0: CVec::zeros(modes),
            w_prev: CVec::zeros(modes),
            w_pred: CVec::zeros(modes),
            y: y_eq.clone(),
            y_eq,
            u: vec![0.0; channels],
            u_eq,
            lin,
            q_eq,
            balls,
            slip,
            slip_now,
            model,
        })
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn dt(&self) -> f64 {
        self.dt
    }
    pub fn time(&self) -> f64 {
        self.t0 + self.step as f64 * self.dt
    }
    /// Displacements (from the unloaded geometry) at the current time; assembled on demand.
    pub fn displacements(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| self.q_eq[i] + self.modal.disp[i].real_dot(&self.z))
            .collect()
    }
    /// Velocities at the current time; assembled on demand.
    pub fn velocities(&self) -> Vec<f64> {
        self.modal.vel.iter().map(|r| r.real_dot(&self.z)).collect()
    }
    /// The static equilibrium the run started from.
    pub fn q_static(&self) -> &[f64] {
        &self.q_eq
    }
    pub fn balls(&self) -> &BallAngles {
        &self.balls
    }
    /// Number of modal coordinates the propagator carries.
    pub fn modes(&self) -> usize {
        self.z.re.len()
    }

    /// Advances one step of `dt`.
    pub fn step(&mut self) {
        let md = &self.modal;
        predict(&mut self.z, &self.w0, &self.w_prev, &mut self.w_pred, md);
        self.step += 1;
        let t = self.time();
        self.slip.offsets(t, &mut self.slip_now);
        self.model.ball_angles(t, &self.slip_now, &mut self.balls);
        for ((y, ye), row) in self.y.iter_mut().zip(&self.y_eq).zip(&md.observe) {
            *y = ye + row.real_dot(&self.z);
        }
        self.model
            .channel_forces(t, &self.y, &self.balls, &mut self.u);
        for (u, ue) in self.u.iter_mut().zip(&self.u_eq) {
            *u -= ue;
        }
        for &(ch, ob, l) in &self.lin {
            self.u[ch] -= l * (self.y[ob] - self.y_eq[ob]);
        }
        // the forcing at the step's end replaces the older one; the step is corrected by
        // its difference from the prediction
        std::mem::swap(&mut self.w_prev, &mut self.w0);
        let w1 = &mut self.w0;
        w1.re.fill(0.0);
        w1.im.fill(0.0);
        for (&uc, input) in self.u.iter().zip(&md.input) {
            for (w, i) in w1.re.iter_mut().zip(&input.re) {
                *w += uc * i;
            }
            for (w, i) in w1.im.iter_mut().zip(&input.im) {
                *w += uc * i;
            }
        }
        correct(&mut self.z, w1, &self.w_pred, &md.g1);
    }

    /// Acceleration of the sensor DOF (the sprung mass), m/s^2, at the current time.
    pub fn sensor_accel(&self) -> f64 {
        let mut a = self.modal.sensor.real_dot(&self.z);
        for &(ch, b) in &self.modal.sensor_direct {
            a += b * self.u[ch];
        }
        a
    }

    /// Total angle of the tacho shaft (nominal rotation plus torsional vibration), rad.
    pub fn tacho_angle(&self) -> f64 {
        let nominal = self.model.shaft_speed_rad_s * self.time();
        match (self.model.tacho_dof, &self.modal.tacho) {
            (Some(d), Some(row)) => nominal + self.q_eq[d] + row.real_dot(&self.z),
            _ => nominal,
        }
    }
}

/// z <- e^{λh} z + g0 w0 + g1 w_pred, with w_pred = 2 w0 - w_prev.
fn predict(z: &mut CVec, w0: &CVec, w_prev: &CVec, w_pred: &mut CVec, md: &Modal) {
    let m = z.re.len();
    let (zr, zi) = (&mut z.re[..m], &mut z.im[..m]);
    let (w0r, w0i) = (&w0.re[..m], &w0.im[..m]);
    let (wpr, wpi) = (&w_prev.re[..m], &w_prev.im[..m]);
    let (wqr, wqi) = (&mut w_pred.re[..m], &mut w_pred.im[..m]);
    let (er, ei) = (&md.decay.re[..m], &md.decay.im[..m]);
    let (ar, ai) = (&md.g0.re[..m], &md.g0.im[..m]);
    let (br, bi) = (&md.g1.re[..m], &md.g1.im[..m]);
    for k in 0..m {
        let (qr, qi) = (2.0 * w0r[k] - wpr[k], 2.0 * w0i[k] - wpi[k]);
        wqr[k] = qr;
        wqi[k] = qi;
        let (xr, xi) = (zr[k], zi[k]);
        zr[k] = er[k] * xr - ei[k] * xi + ar[k] * w0r[k] - ai[k] * w0i[k] + br[k] * qr - bi[k] * qi;
        zi[k] = er[k] * xi + ei[k] * xr + ar[k] * w0i[k] + ai[k] * w0r[k] + br[k] * qi + bi[k] * qr;
    }
}

/// z <- z + g1 (w1 - w_pred)
fn correct(z: &mut CVec, w1: &CVec, w_pred: &CVec, g1: &CVec) {
    let m = z.re.len();
    let (zr, zi) = (&mut z.re[..m], &mut z.im[..m]);
    let (w1r, w1i) = (&w1.re[..m], &w1.im[..m]);
    let (wqr, wqi) = (&w_pred.re[..m], &w_pred.im[..m]);
    let (br, bi) = (&g1.re[..m], &g1.im[..m]);
    for k in 0..m {
        let (dr, di) = (w1r[k] - wqr[k], w1i[k] - wqi[k]);
        zr[k] += br[k] * dr - bi[k] * di;
        zi[k] += br[k] * di + bi[k] * dr;
    }
}

impl Modal {
    fn new(
        a: &DMatrix<f64>,
        h: f64,
        masses: &[f64],
        layout: &ForceLayout,
        sensor_dof: usize,
        tacho_dof: Option<usize>,
    ) -> Result<Modal, RigError> {
        let s = a.nrows();
        let n = s / 2;
        let fa = faer::Mat::<f64>::from_fn(s, s, |i, j| a[(i, j)]);
        let eig = faer::linalg::solvers::Eigen::new_from_real(fa.as_ref()).map_err(|e| {
            RigError::Modes {
                what: format!("eigendecomposition failed: {e:?}"),
            }
        })?;
        let lambda: Vec<Complex<f64>> = (0..s)
            .map(|i| {
                let c = eig.S().column_vector()[i];
                Complex::new(c.re, c.im)
            })
            .collect();
        let u = DMatrix::from_fn(s, s, |i, j| {
            let c = eig.U()[(i, j)];
            Complex::new(c.re, c.im)
        });
        let uinv = u.clone().try_inverse().ok_or_else(|| RigError::Modes {
            what: "the mode shapes are linearly dependent".into(),
        })?;
        // one of each conjugate pair (weight 2: x = 2 Re(u z)), real modes once
        let kept: Vec<(usize, f64)> = (0..s)
            .filter_map(|i| match lambda[i].im {
                im if im > 0.0 => Some((i, 2.0)),
                0.0 => Some((i, 1.0)),
                _ => None,
            })
            .collect();
        let pairs = kept.iter().filter(|&&(_, w)| w == 2.0).count();
        let lower = (0..s).filter(|&i| lambda[i].im < 0.0).count();
        if pairs != lower {
            return Err(RigError::Modes {
                what: format!("{pairs} upper but {lower} lower complex eigenvalues"),
            });
        }
        check_reconstruction(a, h, &u, &uinv, &lambda, &kept)?;
        let mm = kept.len();
        let decay = CVec::from_fn(mm, |k| (lambda[kept[k].0] * h).exp());
        let (g0, g1) = {
            let g: Vec<(Complex<f64>, Complex<f64>)> = (0..mm)
                .map(|k| {
                    let (p1, p2) = phi12(lambda[kept[k].0] * h);
                    ((p1 - p2) * h, p2 * h)
                })
                .collect();
            (CVec::from_fn(mm, |k| g[k].0), CVec::from_fn(mm, |k| g[k].1))
        };
        // z_k = (U^-1 x)_k; a unit channel force enters the velocity rows as M^-1 b
        let input = layout
            .inputs
            .iter()
            .map(|b| {
                CVec::from_fn(mm, |k| {
                    b.iter()
                        .map(|&(i, bi)| uinv[(kept[k].0, n + i)] * (bi / masses[i]))
                        .sum()
                })
            })
            .collect();
        let row = |coeffs: &[(usize, f64)]| -> CVec {
            CVec::from_fn(mm, |k| {
                let (col, w) = kept[k];
                coeffs
                    .iter()
                    .map(|&(r, c)| u[(r, col)] * (c * w))
                    .sum::<Complex<f64>>()
            })
        };
        let observe = layout
            .observations
            .iter()
            .map(|o| {
                let off = if o.velocity { n } else { 0 };
                let shifted: Vec<(usize, f64)> =
                    o.terms.iter().map(|&(i, c)| (i + off, c)).collect();
                row(&shifted)
            })
            .collect();
        let sensor = CVec::from_fn(mm, |k| {
            let (col, w) = kept[k];
            u[(n + sensor_dof, col)] * lambda[col] * w
        });
        let sensor_direct = layout
            .inputs
            .iter()
            .enumerate()
            .filter_map(|(ch, b)| {
                b.iter()
                    .find(|&&(i, _)| i == sensor_dof)
                    .map(|&(_, bi)| (ch, bi / masses[sensor_dof]))
            })
            .collect();
        let tacho = tacho_dof.map(|d| row(&[(d, 1.0)]));
        let disp = (0..n).map(|i| row(&[(i, 1.0)])).collect();
        let vel = (0..n).map(|i| row(&[(n + i, 1.0)])).collect();
        Ok(Modal {
            decay,
            g0,
            g1,
            input,
            observe,
            sensor,
            sensor_direct,
            tacho,
            disp,
            vel,
        })
    }
}

/// φ1(x) = (e^x − 1)/x and φ2(x) = (e^x − 1 − x)/x², by their series near 0 where the
/// closed forms cancel.
fn phi12(x: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    if x.norm() < 0.25 {
        // φ1 = sum x^k/(k+1)!, φ2 = sum x^k/(k+2)!; 0.25^14/15! is far below f64 precision
        let (mut p1, mut p2) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        let mut xk = Complex::new(1.0, 0.0);
        let mut fact = 1.0; // (k+1)!
        for k in 0..14 {
            fact *= (k + 1) as f64;
            p1 += xk / fact;
            p2 += xk / (fact * (k + 2) as f64);
            xk *= x;
        }
        (p1, p2)
    } else {
        let e = x.exp();
        let one = Complex::new(1.0, 0.0);
        ((e - one) / x, (e - one - x) / (x * x))
    }
}

/// Checks the modal propagator against the dense matrix exponential, in units where
/// displacements and velocities / ω_max weigh alike (so neither block hides the other's error).
fn check_reconstruction(
    a: &DMatrix<f64>,
    h: f64,
    u: &DMatrix<Complex<f64>>,
    uinv: &DMatrix<Complex<f64>>,
    lambda: &[Complex<f64>],
    kept: &[(usize, f64)],
) -> Result<(), RigError> {
    let s = a.nrows();
    let n = s / 2;
    let dense = (a * h).exp();
    let w_max = lambda.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let scale = |i: usize| if i < n { w_max } else { 1.0 };
    let mut worst = 0.0f64;
    let mut biggest = 0.0f64;
    for i in 0..s {
        for j in 0..s {
            let mut v = 0.0;
            for &(k, w) in kept {
                v += w * (u[(i, k)] * (lambda[k] * h).exp() * uinv[(k, j)]).re;
            }
            let f = scale(i) / scale(j);
            worst = worst.max((v - dense[(i, j)]).abs() * f);
            biggest = biggest.max(dense[(i, j)].abs() * f);
        }
    }
    // round-off through the mode shapes' conditioning gives ~1e-6 here; a defective or
    // nearly defective A gives errors of order one
    if worst.is_nan() || worst > 1e-4 * biggest {
        return Err(RigError::Modes {
            what: format!(
                "modal propagator differs from exp(A dt) by {:.2e} relative",
                worst / biggest
            ),
        });
    }
    Ok(())
}

/// Contact tangent stiffness at the equilibrium, averaged over one ball spacing of cage
/// rotation (16 positions), as (channel, observation, N/m) entries of the bearings' 2 x 2
/// blocks.
fn mean_contact_stiffness(model: &Model, t0: f64, y_eq: &[f64]) -> Vec<(usize, usize, f64)> {
    let mut balls = model.new_ball_angles();
    let zeros = vec![0.0; model.balls_total()];
    let positions = 16;
    let mut acc: Vec<[[f64; 2]; 2]> = vec![[[0.0; 2]; 2]; model.bearings.len()];
    let g = model.bearings[0].geometry;
    let period = g.ball_spacing_rad() / g.cage_speed_rad_s(model.shaft_speed_rad_s);
    for p in 0..positions {
        model.ball_angles(
            t0 + period * p as f64 / positions as f64,
            &zeros,
            &mut balls,
        );
        let mut first = 0;
        for (bi, b) in model.bearings.iter().enumerate() {
            let kb = model.bearing_tangent(b, y_eq[2 * bi], y_eq[2 * bi + 1], &balls, first);
            for r in 0..2 {
                for c in 0..2 {
                    acc[bi][r][c] += kb[r][c] / positions as f64;
                }
            }
            first += b.geometry.balls as usize;
        }
    }
    let mut out = Vec::new();
    for (bi, kb) in acc.iter().enumerate() {
        for (r, row) in kb.iter().enumerate() {
            for (c, &k) in row.iter().enumerate() {
                if k != 0.0 {
                    out.push((2 * bi + r, 2 * bi + c, k));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_functions_match_their_closed_forms_on_both_sides_of_the_switch() {
        for x in [
            Complex::new(0.2499, 0.0),
            Complex::new(-0.1, 0.2),
            Complex::new(0.0, 0.249),
        ] {
            let (s1, s2) = phi12(x);
            let e = x.exp();
            let one = Complex::new(1.0, 0.0);
            let (c1, c2) = ((e - one) / x, (e - one - x) / (x * x));
            // the closed form loses ~|1/x|^2 * eps near 0; at |x| = 0.25 that is ~1e-14
            assert!((s1 - c1).norm() < 1e-13, "{x}: {s1} vs {c1}");
            assert!((s2 - c2).norm() < 1e-13, "{x}: {s2} vs {c2}");
        }
        let (p1, p2) = phi12(Complex::new(0.0, 0.0));
        assert_eq!((p1.re, p2.re), (1.0, 0.5));
    }
}
