//! The time-stepping pipeline, separate from the model it steps.
//!
//! The state is the deviation d = q - q_eq from the static equilibrium. Splitting (Strang,
//! "kick-drift-kick"): the linear part M d'' + C d' + (K + K_c) d = 0 — the links, the mean
//! mesh stiffness and the Hertz contacts linearized about the equilibrium (K_c, averaged over
//! a ball pass) — is advanced *exactly* by the matrix exponential Phi = exp(A dt) computed
//! once; what the linearization leaves out (the contacts' nonlinearity and time variation,
//! the faults, the mesh stiffness's variation and the transmission error) acts as two
//! half-step velocity kicks. At rest the kick force is exactly zero, so the scheme keeps the
//! equilibrium exactly; it is second order and symmetric, and because the kicked remainder
//! is small, its step is not limited by the 15 kHz resonance nor by the contact stiffness.

use super::model::{BallAngles, Model, STREAM_SLIP};
use super::slip::SlipJitter;
use super::statics::{StaticsError, equilibrium};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The stepper: model, propagator and state.
pub struct Rig {
    model: Model,
    n: usize,
    dt: f64,
    t0: f64,
    step: u64,
    /// exp(A dt), row-major, 2n x 2n
    phi: Vec<f64>,
    minv: Vec<f64>,
    /// state [d; v], d = q - q_eq
    x: Vec<f64>,
    q_eq: Vec<f64>,
    q_now: Vec<f64>,
    /// -f_nl(q_eq, t0): the part of the static load the equilibrium deflection carries
    f_ref: Vec<f64>,
    /// linearized contact stiffness entries (i, j, k) moved into the exact propagator
    k_contact: Vec<(usize, usize, f64)>,
    scratch: Vec<f64>,
    /// static + nonlinear generalized forces at the current time
    f: Vec<f64>,
    balls: BallAngles,
    slip: SlipJitter,
    slip_now: Vec<f64>,
    /// sparse rows of K and C for the sensor DOF
    sensor_dof: usize,
    sensor_k: Vec<(usize, f64)>,
    sensor_c: Vec<(usize, f64)>,
}

#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Statics(#[from] StaticsError),
    #[error("integration step {dt_s} s is not a positive finite number")]
    BadStep { dt_s: f64 },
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
        let minv: Vec<f64> = m.iter().map(|x| 1.0 / x).collect();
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
        let mut f_ref = vec![0.0; n];
        model.add_nonlinear_forces(t0, &q_eq, &vec![0.0; n], &balls, &mut f_ref);
        f_ref.iter_mut().for_each(|x| *x = -*x);
        let k_contact = mean_contact_stiffness(&model, t0, &q_eq);
        for &(i, j, kij) in &k_contact {
            k[(i, j)] += kij;
        }
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..n {
                a[(n + i, j)] = -k[(i, j)] * minv[i];
                a[(n + i, n + j)] = -c[(i, j)] * minv[i];
            }
        }
        let phi_m = (a * dt).exp();
        let mut phi = vec![0.0; 4 * n * n];
        for i in 0..2 * n {
            for j in 0..2 * n {
                phi[i * 2 * n + j] = phi_m[(i, j)];
            }
        }
        let sensor_dof = model.bearings[model.sensor_bearing].yb;
        let row = |mat: &DMatrix<f64>| -> Vec<(usize, f64)> {
            (0..n)
                .filter(|&j| mat[(sensor_dof, j)] != 0.0)
                .map(|j| (j, mat[(sensor_dof, j)]))
                .collect()
        };
        let sensor_k = row(&k);
        let sensor_c = row(&c);
        let x = vec![0.0; 2 * n];
        let mut rig = Rig {
            model,
            n,
            dt,
            t0,
            step: 0,
            phi,
            minv,
            x,
            q_now: q_eq.clone(),
            q_eq,
            f_ref,
            k_contact,
            scratch: vec![0.0; 2 * n],
            f: vec![0.0; n],
            balls,
            slip,
            slip_now,
            sensor_dof,
            sensor_k,
            sensor_c,
        };
        rig.eval_forces();
        Ok(rig)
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
    /// Displacements (from the unloaded geometry), at the current time.
    pub fn q(&self) -> &[f64] {
        &self.q_now
    }
    /// The static equilibrium the run started from.
    pub fn q_static(&self) -> &[f64] {
        &self.q_eq
    }
    pub fn v(&self) -> &[f64] {
        &self.x[self.n..]
    }
    pub fn balls(&self) -> &BallAngles {
        &self.balls
    }

    fn eval_forces(&mut self) {
        let t = self.time();
        self.slip.offsets(t, &mut self.slip_now);
        self.model.ball_angles(t, &self.slip_now, &mut self.balls);
        let (d, v) = self.x.split_at(self.n);
        for ((qn, qe), di) in self.q_now.iter_mut().zip(&self.q_eq).zip(d) {
            *qn = qe + di;
        }
        self.f.copy_from_slice(&self.f_ref);
        self.model
            .add_nonlinear_forces(t, &self.q_now, v, &self.balls, &mut self.f);
        for &(i, j, k) in &self.k_contact {
            self.f[i] += k * d[j];
        }
    }

    #[inline]
    fn kick(&mut self, h: f64) {
        let n = self.n;
        for i in 0..n {
            self.x[n + i] += h * self.minv[i] * self.f[i];
        }
    }

    /// Advances one step of `dt`.
    pub fn step(&mut self) {
        let h = 0.5 * self.dt;
        self.kick(h);
        matvec(&self.phi, &self.x, &mut self.scratch);
        std::mem::swap(&mut self.x, &mut self.scratch);
        self.step += 1;
        self.eval_forces();
        self.kick(h);
    }

    /// Acceleration of the sensor DOF (the sprung mass), m/s^2, at the current time.
    pub fn sensor_accel(&self) -> f64 {
        let (q, v) = self.x.split_at(self.n);
        let mut f = self.f[self.sensor_dof];
        for &(j, k) in &self.sensor_k {
            f -= k * q[j];
        }
        for &(i, j, k) in &self.k_contact {
            if i == self.sensor_dof {
                f -= k * q[j];
            }
        }
        for &(j, c) in &self.sensor_c {
            f -= c * v[j];
        }
        f * self.minv[self.sensor_dof]
    }

    /// Total angle of the tacho shaft (nominal rotation plus torsional vibration), rad.
    pub fn tacho_angle(&self) -> f64 {
        let nominal = self.model.shaft_speed_rad_s * self.time();
        match self.model.tacho_dof {
            Some(d) => nominal + self.q_now[d],
            None => nominal,
        }
    }
}

/// Contact tangent stiffness at the equilibrium, averaged over one ball spacing of cage
/// rotation (16 positions), as (row, column, value) entries on the shaft/pedestal DOF.
fn mean_contact_stiffness(model: &Model, t0: f64, q: &[f64]) -> Vec<(usize, usize, f64)> {
    let mut balls = model.new_ball_angles();
    let zeros = vec![0.0; model.balls_total()];
    let mut out = Vec::new();
    let positions = 16;
    let mut acc: Vec<[[f64; 2]; 2]> = vec![[[0.0; 2]; 2]; model.bearings.len()];
    for p in 0..positions {
        let g = model.bearings[0].geometry;
        let period = g.ball_spacing_rad() / g.cage_speed_rad_s(model.shaft_speed_rad_s);
        model.ball_angles(
            t0 + period * p as f64 / positions as f64,
            &zeros,
            &mut balls,
        );
        let mut first = 0;
        for (bi, b) in model.bearings.iter().enumerate() {
            let kb = model.bearing_tangent(b, q[b.xs] - q[b.xp], q[b.ys] - q[b.yp], &balls, first);
            for r in 0..2 {
                for c in 0..2 {
                    acc[bi][r][c] += kb[r][c] / positions as f64;
                }
            }
            first += b.geometry.balls as usize;
        }
    }
    for (b, kb) in model.bearings.iter().zip(&acc) {
        let s = [b.xs, b.ys];
        let p = [b.xp, b.yp];
        for r in 0..2 {
            for c in 0..2 {
                let k = kb[r][c];
                if k != 0.0 {
                    out.push((s[r], s[c], k));
                    out.push((p[r], p[c], k));
                    out.push((s[r], p[c], -k));
                    out.push((p[r], s[c], -k));
                }
            }
        }
    }
    out
}

/// out = Phi x for a square row-major Phi; uses AVX2+FMA when the CPU has them.
fn matvec(phi: &[f64], x: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { matvec_avx2(phi, x, out) };
            return;
        }
    }
    let m = x.len();
    for (i, o) in out.iter_mut().enumerate() {
        *o = dot(&phi[i * m..(i + 1) * m], x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn matvec_avx2(phi: &[f64], x: &[f64], out: &mut [f64]) {
    use std::arch::x86_64::*;
    let m = x.len();
    let full = m / 4 * 4;
    let rows4 = m / 4 * 4;
    // Four rows at a time, two accumulators each: eight independent FMA chains hide the FMA
    // latency, and each load of x serves four rows.
    let mut i = 0;
    while i < rows4 {
        let r = [
            &phi[i * m..],
            &phi[(i + 1) * m..],
            &phi[(i + 2) * m..],
            &phi[(i + 3) * m..],
        ];
        let mut acc = [_mm256_setzero_pd(); 8];
        let mut j = 0;
        while j + 8 <= full {
            // SAFETY: j + 8 <= m, so every 4-wide load stays inside its row and inside x.
            unsafe {
                let x0 = _mm256_loadu_pd(x.as_ptr().add(j));
                let x1 = _mm256_loadu_pd(x.as_ptr().add(j + 4));
                for k in 0..4 {
                    acc[2 * k] =
                        _mm256_fmadd_pd(_mm256_loadu_pd(r[k].as_ptr().add(j)), x0, acc[2 * k]);
                    acc[2 * k + 1] = _mm256_fmadd_pd(
                        _mm256_loadu_pd(r[k].as_ptr().add(j + 4)),
                        x1,
                        acc[2 * k + 1],
                    );
                }
            }
            j += 8;
        }
        while j + 4 <= full {
            // SAFETY: as above, j + 4 <= m.
            unsafe {
                let x0 = _mm256_loadu_pd(x.as_ptr().add(j));
                for k in 0..4 {
                    acc[2 * k] =
                        _mm256_fmadd_pd(_mm256_loadu_pd(r[k].as_ptr().add(j)), x0, acc[2 * k]);
                }
            }
            j += 4;
        }
        for k in 0..4 {
            let mut lanes = [0.0f64; 4];
            // SAFETY: `lanes` holds 4 f64.
            unsafe {
                _mm256_storeu_pd(
                    lanes.as_mut_ptr(),
                    _mm256_add_pd(acc[2 * k], acc[2 * k + 1]),
                )
            };
            let mut sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
            for jj in full..m {
                sum = r[k][jj].mul_add(x[jj], sum);
            }
            out[i + k] = sum;
        }
        i += 4;
    }
    for (ii, o) in out.iter_mut().enumerate().skip(rows4) {
        *o = dot(&phi[ii * m..(ii + 1) * m], x);
    }
}

/// Dot product with independent partial sums, so the compiler can use SIMD lanes.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = acc.iter().sum::<f64>();
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}
