//! The time-stepping pipeline, separate from the model it steps.
//!
//! The state is the deviation x = [d; v], d = q - q_eq, from the static equilibrium. Its
//! linear part — the links, the mean mesh stiffness and the Hertz contacts linearized about
//! the equilibrium (averaged over a ball pass) — is x' = A x + B u(t), where u are the few
//! *channel forces* of [`Model::force_layout`] minus what the linearization already holds
//! (the contacts' nonlinearity and time variation, the faults, the mesh stiffness variation
//! and the transmission error).
//!
//! A is diagonalized when the rig is built, and again when its bearing faults change
//! ([`Rig::follow_faults`]; complex modes, one of each conjugate pair is kept). Each mode is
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
//!
//! Where the forces are smooth, two output steps are taken as one of 2 dt
//! ([`Rig::step_pair`]): the first step's end is the exact flow to the middle under the
//! pair's linear forcing, so it costs no force evaluation. A pair is refused, and the two
//! steps go one by one, when the pair's own refinement test fails, when a ball is about to
//! meet a spall (an entry or an impact could fall wholly inside it), or when a bearing's
//! contacts depart far from their linearization (an extended cavity in the load zone,
//! where the forcing varies within a pair more than its linear hold follows: the balls
//! cross the cavity's roughness).
//!
//! Refused pairs and refined steps come in runs, and each costs a trial for nothing. So
//! after steps taken one by one the next pair is tried only once their own test passes
//! with room to spare, and a base step after a refined one is split straight away until
//! its halves do ([`RETRY_MARGIN`]).

use super::fault::BearingFault;
use super::kernels::{CVec, ChunkMajor, Kernels, MODE_CHUNK, ModeMajor, StepFactors};
use super::model::{BallAngles, ForceLayout, Model};
use super::slip::SlipJitter;
use super::statics::{StaticsError, equilibrium};
use super::streams::STREAM_SLIP;
use nalgebra::{Complex, DMatrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

mod linearization;
mod modal;
use linearization::{Linearization, faults_present, linearize, load_scales, next_onset_s};
use modal::{Modal, read_rows};

/// Step levels: level 0 is a pair of steps (2 dt, taken by [`Rig::step_pair`] where the
/// forces allow), level 1 the step dt, the deepest 2 dt / 2^MAX_LEVEL = dt / 8.
const MAX_LEVEL: usize = 4;

/// The level of one step of `dt`.
const BASE_LEVEL: usize = 1;

/// Two steps are not taken as one while a bearing's contact forces depart from their
/// linearization by more than this many times its static load (an extended cavity in the
/// load zone). There the forcing carries the stiffness the linearization holds and the
/// contacts have not (unloaded balls), times a deflection that oscillates at the contact
/// resonance: faster than a pair's straight line follows. Solving the corrector to
/// convergence (or implicitly in those contacts) does not change what a pair misses; a
/// linearization nearer the contacts' mean does (FAULT_PHASES). With the good race's
/// linearization, pairing changes the extended fault's output by 0.16-0.19 % rms (tuning
/// seeds 6902/6903/6905, 0.5 s, noise-free), about half of what halving the step does;
/// without the rule by 0.6-0.8 %.
const PAIR_DEPARTURE: f64 = 2.0;

/// [`PAIR_DEPARTURE`] for a bearing linearized with its fault (FAULT_PHASES), whose
/// departures are smaller for the same error: set on the same seeds so that the paired
/// output is as near the converged one (4x finer steps) as with the good race's
/// linearization and the rule at 2 (0.51-0.59 % against 0.51-0.57 %); pairing then changes
/// the output by 0.20-0.24 % and leaves 76 % of the steps paired instead of 66 %.
const PAIR_DEPARTURE_WITH_FAULT: f64 = 3.5;

/// Shaft angles at which a faulty bearing's contact stiffness is averaged for its
/// linearization (with the ball positions over a ball pass): an inner-race fault turns with
/// the shaft, in and out of the load zone. At each, the tangent is taken where the shaft
/// sits when the faulty race carries the bearing's static load (sunk into a cavity in the
/// load zone). The linearization is what the exact flow carries; what differs from it is
/// forcing, which a step follows only as a straight line. Linearized about the good race, a
/// rig whose extended cavity sits in the load zone has its balls there unloaded, and the
/// forcing then carries the stiffness those balls lost, oscillating at the contact
/// resonance, faster than a pair of steps follows. Tuning seeds 6902/6903/6905, 0.5 s: the
/// single steps' error against 4x finer ones 0.43-0.49 % -> 0.40-0.45 %; a cavity all
/// round the race (seed 6902, 0.3 s), whose shaft sinks onto balls that carry it again,
/// 0.35 % -> 0.20 % (the tangent at the unsunk shaft would have been near zero there).
const FAULT_PHASES: usize = 32;

/// A step is split in two when the channel forces at its end differ from their linear
/// extrapolation by more than this fraction of the static load (the predictor-corrector
/// difference, which measures the step's local error): contact impacts and losses get fine
/// steps, the smooth rest keeps the base step.
const REFINE_TOLERANCE: f64 = 1e-2;

/// After a step was taken as its parts (a pair as two base steps, a base step as two
/// halves), the next is tried whole only if the parts' largest miss was below this fraction
/// of [`REFINE_TOLERANCE`]: a whole step's miss is 2-4 times its parts' (first to second
/// order in the step), and a refused trial costs a trial for nothing. Refusals come in runs
/// (on a tuning seed, good bearings, 10 s: 68 % of refused pairs are followed by another,
/// 4 % of accepted ones), so this skips most of the refused trials for a few whole steps
/// not taken.
const RETRY_MARGIN: f64 = 0.5;

/// Where a trial step has taken the rig, to be committed if the step is accepted.
#[derive(Debug, Clone, Copy)]
struct Pending {
    level: usize,
    ticks: u64,
}

/// What a step leaves to read: each sensor's acceleration, m/s^2, and the tacho shaft's
/// total angle, rad.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    pub accel: Vec<f64>,
    pub tacho_angle_rad: f64,
}

/// The stepper: model, propagator and state.
pub struct Rig {
    model: Model,
    n: usize,
    dt: f64,
    t0: f64,
    /// time since t0 in units of dt / 2^MAX_LEVEL
    ticks: u64,
    modal: Modal,
    kern: Kernels,
    /// sensor accelerations (without direct terms) and tacho deviation after the last step
    sensor_out: Vec<f64>,
    tacho_out: f64,
    /// modal state at the middle of an accepted pair of steps
    z_mid: CVec,
    w_scratch: CVec,
    /// modal coordinates of the deviation
    z: CVec,
    /// modal forcing now, one step ago, and the predicted one
    w0: CVec,
    w_prev: CVec,
    w_pred: CVec,
    /// a trial step's state, forcing and channel forces at its end: written by
    /// [`Rig::trial`], they become the rig's own by swapping buffers when the step is
    /// accepted, and a refused step leaves the rig as it was (nothing to restore)
    z_next: CVec,
    w_next: CVec,
    u_next: Vec<f64>,
    pending: Pending,
    /// observations now (those the channel forces were evaluated at: a step's predicted
    /// end), one step ago, a trial's, and at the equilibrium
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_next: Vec<f64>,
    y_eq: Vec<f64>,
    /// channel forces now (beyond the linearized part), one step ago, and at the equilibrium
    u: Vec<f64>,
    u_prev: Vec<f64>,
    u_eq: Vec<f64>,
    /// refinement level of the last step taken
    level_prev: usize,
    /// per channel: the static load the refinement tolerance is relative to, N
    load_scale: Vec<f64>,
    /// steps taken at each level (statistics)
    steps_at_level: [u64; MAX_LEVEL + 1],
    /// linearized contact stiffness moved into A: (channel, observation, N/m)
    lin: Vec<(usize, usize, f64)>,
    /// per bearing channel: the departure from the linearization, in static loads, beyond
    /// which steps are not paired
    departure_limit: Vec<f64>,
    /// the bearing faults the linearization holds, and when the next one begins (then the
    /// rig is linearized again, see [`Rig::follow_faults`])
    lin_faults: Vec<(usize, BearingFault)>,
    relinearize_at_s: f64,
    q_eq: Vec<f64>,
    balls: BallAngles,
    slip: SlipJitter,
    slip_now: Vec<f64>,
    /// the balls whose slip is read
    slipping: Vec<std::ops::Range<usize>>,
    /// the largest miss of the single steps taken since the last pair was refused or not
    /// tried, and whether to try the next pair
    single_miss: f64,
    try_pair: bool,
    /// the same for half steps: their largest miss since the last split, and whether to
    /// split the next base step without trying it whole
    half_miss: f64,
    split_next: bool,
    /// channels that can carry a force: all, or all but the drive's while it is steady
    /// (their forces are exactly zero then, and skipping them saves their products)
    active_channels: usize,
}

fn active_channels(model: &Model, channels: usize) -> usize {
    match model.drive {
        Some(_) if !model.drive_varies() => ForceLayout::drive(model.bearings.len()),
        _ => channels,
    }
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
    #[error("the model has no accelerometer; configure at least one sensor")]
    NoSensor,
}

impl Rig {
    /// Prepares the propagator and starts at the static equilibrium at time `t0`.
    pub fn new(model: Model, dt: f64, t0: f64, seed: u64) -> Result<Rig, RigError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RigError::BadStep { dt_s: dt });
        }
        if model.sensors.is_empty() {
            return Err(RigError::NoSensor);
        }
        let n = model.n();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STREAM_SLIP);
        let knot_s = {
            // of the order of a ball-pass period, but incommensurate with the ball passes (the
            // golden ratio), so that impacts sample the knot interval uniformly
            let g = model.bearings[0].geometry;
            0.618_034 * g.ball_spacing_rad() / model.kinematics.slowest_cage_speed_rad_s(&g)
        };
        let nb = model.balls_total();
        let clock0 = model.kinematics.slip_clock_s(t0);
        let mut slip = SlipJitter::new(nb, knot_s, model.slip_sigma_rad, clock0, rng);
        let mut slip_now = vec![0.0; nb];
        slip.offsets(clock0, &mut slip_now);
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
        let Linearization {
            lin,
            departure_limit,
            modal,
            faults: lin_faults,
        } = linearize(&model, dt, t0, &y_eq)?;
        let relinearize_at_s = next_onset_s(&model, t0);
        let sensors = model.sensors.len();
        let modes = modal.levels[0].decay.re.len();
        let load_scale = load_scales(&model, &u_eq, &y_eq);
        let channels = layout.inputs.len();
        let active_channels = active_channels(&model, channels);
        Ok(Rig {
            n,
            dt,
            t0,
            ticks: 0,
            modal,
            kern: Kernels::detect(),
            sensor_out: vec![0.0; sensors],
            tacho_out: 0.0,
            z: CVec::zeros(modes),
            z_mid: CVec::zeros(modes),
            w_scratch: CVec::zeros(modes),
            z_next: CVec::zeros(modes),
            w_next: CVec::zeros(modes),
            u_next: vec![0.0; channels],
            pending: Pending {
                level: BASE_LEVEL,
                ticks: 0,
            },
            w0: CVec::zeros(modes),
            w_prev: CVec::zeros(modes),
            w_pred: CVec::zeros(modes),
            y: y_eq.clone(),
            y_prev: y_eq.clone(),
            y_next: y_eq.clone(),
            y_eq,
            u: vec![0.0; channels],
            u_prev: vec![0.0; channels],
            load_scale,
            u_eq,
            level_prev: BASE_LEVEL,
            steps_at_level: [0; MAX_LEVEL + 1],
            lin,
            departure_limit,
            lin_faults,
            relinearize_at_s,
            q_eq,
            balls,
            slip,
            slip_now,
            slipping: model.slipping_balls(),
            single_miss: 0.0,
            try_pair: true,
            half_miss: 0.0,
            split_next: false,
            active_channels,
            model,
        })
    }

    /// Takes what a running rig can change from `cfg` (the fault, the speed and load
    /// profiles; see [`Model::apply_changes`]), from the next step on.
    pub fn apply_changes(&mut self, cfg: &crate::config::RigConfig) {
        self.model.apply_changes(cfg);
        self.active_channels = active_channels(&self.model, self.u.len());
        self.slipping = self.model.slipping_balls();
        // the faults may have changed: compared at the next step
        self.relinearize_at_s = f64::NEG_INFINITY;
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn dt(&self) -> f64 {
        self.dt
    }
    pub fn time(&self) -> f64 {
        self.time_at(self.ticks)
    }
    fn time_at(&self, ticks: u64) -> f64 {
        self.t0 + ticks as f64 * (2.0 * self.dt / (1u64 << MAX_LEVEL) as f64)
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

    /// Advances one step of `dt` (internally split where the forces change sharply).
    pub fn step(&mut self) {
        self.follow_faults();
        self.advance(BASE_LEVEL);
        self.read_outputs();
    }

    /// Advances two steps of `dt`, as one step of 2 dt where the forces are smooth enough
    /// (the same refinement test as any step), and returns the outputs at the first step's
    /// end in `mid`; the rig's own outputs are then those at the second's.
    ///
    /// The middle of an accepted pair is exact for the pair's forcing: the flow over the
    /// first half with the forcing linear between the pair's ends, so it costs no force
    /// evaluation.
    pub fn step_pair(&mut self, mid: &mut Outputs) {
        self.follow_faults();
        // one by one where a pair could miss what the step's end does not show: a ball
        // about to meet a spall (its entry or impact can begin and end inside the pair), or
        // contacts far from their linearization (see PAIR_DEPARTURE)
        let bearing_channels = 2 * self.model.bearings.len();
        let departure = self.u[..bearing_channels]
            .iter()
            .zip(&self.load_scale)
            .zip(&self.departure_limit)
            .map(|((u, scale), limit)| u.abs() / (scale * limit))
            .fold(0.0, f64::max);
        let near = departure > 1.0
            || self
                .model
                .near_spall(self.time(), &self.balls, 2.0 * self.dt);
        let miss = if near || !self.try_pair {
            f64::INFINITY
        } else {
            self.trial(0)
        };
        if miss > REFINE_TOLERANCE {
            self.single_miss = 0.0;
            self.step();
            mid.accel.clear();
            mid.accel
                .extend((0..self.sensors()).map(|c| self.sensor_accel(c)));
            mid.tacho_angle_rad = self.tacho_angle();
            self.step();
            self.try_pair = self.single_miss < RETRY_MARGIN * REFINE_TOLERANCE;
            return;
        }
        self.try_pair = true;
        self.commit();
        self.steps_at_level[0] += 1;
        self.read_outputs();
        // z(dt) = e^{λ dt} z0 + dt (φ1 - φ2) w0 + dt φ2 (w0 + w1) / 2: the predictor's form
        // with w_prev = w1 and r = -1/2; z0, the pair's start, is in the buffer the commit
        // swapped out
        let md = &self.modal;
        self.kern.predict(
            (&self.z_next, &mut self.z_mid),
            &self.w_prev,
            &self.w0,
            &mut self.w_scratch,
            &md.levels[BASE_LEVEL],
            -0.5,
        );
        mid.accel.resize(md.sensors.len(), 0.0);
        let tacho = read_rows(self.kern, md, &self.z_mid, &mut mid.accel);
        for (a, direct) in mid.accel.iter_mut().zip(&md.sensor_direct) {
            for &(ch, b) in direct {
                *a += b * 0.5 * (self.u[ch] + self.u_prev[ch]);
            }
        }
        let t_mid = self.time() - self.dt;
        let nominal = self.model.kinematics.shaft_angle_rad(t_mid);
        mid.tacho_angle_rad = match self.model.tacho_dof {
            Some(d) => nominal + self.q_eq[d] + tacho,
            None => nominal,
        };
    }

    fn read_outputs(&mut self) {
        self.tacho_out = read_rows(self.kern, &self.modal, &self.z, &mut self.sensor_out);
    }

    /// Linearizes the rig again where its bearing faults have changed since it was last
    /// (a fault's onset, or a change applied while running), so that a fault that starts
    /// later is carried by the exact flow from its onset on as one there from the start is
    /// (FAULT_PHASES). The switch itself changes nothing but rounding: the state and the
    /// forcing history are carried into the new modes. Should the new linear part not split
    /// into modes, the rig keeps the one it has (it is exact too, only slower).
    #[inline]
    fn follow_faults(&mut self) {
        if self.time() < self.relinearize_at_s {
            return;
        }
        let now = self.time();
        let present = faults_present(&self.model, now);
        if present != self.lin_faults {
            if let Ok(next) = linearize(&self.model, self.dt, now, &self.y_eq) {
                self.switch_to(next);
            }
            self.lin_faults = present;
        }
        self.relinearize_at_s = next_onset_s(&self.model, now);
    }

    /// Takes `next` as the rig's linear part: the state now and one step ago into its
    /// modes, the channel forces (beyond the linearized part) and their modal images with
    /// the contact stiffness it moved into the flow instead of the old.
    fn switch_to(&mut self, next: Linearization) {
        let n = self.n;
        let physical = |md: &Modal, z: &CVec| -> nalgebra::DVector<Complex<f64>> {
            nalgebra::DVector::from_fn(2 * n, |i, _| {
                let row = if i < n { &md.disp[i] } else { &md.vel[i - n] };
                Complex::new(row.real_dot(z), 0.0)
            })
        };
        // after a commit z_next holds the state one step ago (see Rig::commit)
        let (x_now, x_prev) = (
            physical(&self.modal, &self.z),
            physical(&self.modal, &self.z_next),
        );
        let into = |z: &mut CVec, x: &nalgebra::DVector<Complex<f64>>| {
            let c = &next.modal.project * x;
            for (k, v) in c.iter().enumerate() {
                z.re[k] = v.re;
                z.im[k] = v.im;
            }
        };
        into(&mut self.z, &x_now);
        into(&mut self.z_next, &x_prev);
        // u = f(y) - u_eq - L (y - y_eq): the old L added back, the new one taken away
        for (u, y) in [(&mut self.u, &self.y), (&mut self.u_prev, &self.y_prev)] {
            for &(ch, ob, l) in &self.lin {
                u[ch] += l * (y[ob] - self.y_eq[ob]);
            }
            for &(ch, ob, l) in &next.lin {
                u[ch] -= l * (y[ob] - self.y_eq[ob]);
            }
        }
        let active = self.active_channels;
        let md = &next.modal;
        self.kern
            .accumulate(&md.input, &self.u[..active], &mut self.w0);
        self.kern
            .accumulate(&md.input, &self.u_prev[..active], &mut self.w_prev);
        self.modal = next.modal;
        self.lin = next.lin;
        self.departure_limit = next.departure_limit;
        self.read_outputs();
    }

    /// How many steps were taken at 2 dt (pairs), dt, dt/2, ... so far.
    pub fn steps_at_level(&self) -> &[u64] {
        &self.steps_at_level
    }

    fn advance(&mut self, level: usize) {
        if level == BASE_LEVEL && self.split_next {
            // a step refined just before: its halves straight away, the whole step is tried
            // again once they pass with room to spare (as pairs are)
            self.split(level);
            self.single_miss = f64::INFINITY;
            return;
        }
        let miss = self.trial(level);
        if level == BASE_LEVEL {
            self.single_miss = self.single_miss.max(miss);
        } else if level == BASE_LEVEL + 1 {
            self.half_miss = self.half_miss.max(miss);
        }
        if level < MAX_LEVEL && miss > REFINE_TOLERANCE {
            if level == BASE_LEVEL {
                self.split(level);
            } else {
                self.advance(level + 1);
                self.advance(level + 1);
            }
        } else {
            self.commit();
            self.steps_at_level[level] += 1;
        }
    }

    /// A base step as its two halves (each refined as needed); notes whether the next base
    /// step should be split too.
    fn split(&mut self, level: usize) {
        self.half_miss = 0.0;
        self.advance(level + 1);
        self.advance(level + 1);
        self.split_next = self.half_miss >= RETRY_MARGIN * REFINE_TOLERANCE;
    }

    /// Makes the last trial step the rig's state: its end becomes now, now becomes one step
    /// ago (the older forcing's buffer is the next trial's).
    fn commit(&mut self) {
        std::mem::swap(&mut self.z, &mut self.z_next);
        std::mem::swap(&mut self.w_prev, &mut self.w0);
        std::mem::swap(&mut self.w0, &mut self.w_next);
        std::mem::swap(&mut self.u_prev, &mut self.u);
        std::mem::swap(&mut self.u, &mut self.u_next);
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_next);
        self.level_prev = self.pending.level;
        self.ticks = self.pending.ticks;
    }

    /// One predictor-corrector step at `level`; returns the largest miss of the predicted
    /// channel forces, relative to the static load.
    fn trial(&mut self, level: usize) -> f64 {
        let md = &self.modal;
        let coeffs = &md.levels[level];
        // ratio of this step to the previous one, for the linear extrapolation
        let r = (1u64 << self.level_prev) as f64 / (1u64 << level) as f64;
        let kern = self.kern;
        kern.predict(
            (&self.z, &mut self.z_next),
            &self.w0,
            &self.w_prev,
            &mut self.w_pred,
            coeffs,
            r,
        );
        self.pending = Pending {
            level,
            ticks: self.ticks + (1u64 << (MAX_LEVEL - level)),
        };
        let t = self.time_at(self.pending.ticks);
        self.slip.offsets_of(
            self.model.kinematics.slip_clock_s(t),
            &mut self.slip_now,
            &self.slipping,
        );
        self.model.ball_angles(t, &self.slip_now, &mut self.balls);
        kern.observe(&md.observe, &self.z_next, &self.y_eq, &mut self.y_next);
        let u1 = &mut self.u_next;
        self.model.channel_forces(t, &self.y_next, &self.balls, u1);
        // a steady drive's channels stay zero and are not accumulated: not evaluated either
        if self.active_channels == u1.len() {
            self.model.drive_forces(t, u1);
        } else {
            u1[self.active_channels..].fill(0.0);
        }
        for (u, ue) in u1.iter_mut().zip(&self.u_eq) {
            *u -= ue;
        }
        for &(ch, ob, l) in &self.lin {
            u1[ch] -= l * (self.y_next[ob] - self.y_eq[ob]);
        }
        // the prediction was u0 + r (u0 - u_{-1}) (w_pred in modal form); its miss, relative to
        // the static load, is the step's local error
        let miss = if level < MAX_LEVEL {
            u1.iter()
                .zip(&self.u)
                .zip(&self.u_prev)
                .zip(&self.load_scale)
                .map(|(((u1, u0), um), sc)| (u1 - (u0 + r * (u0 - um))).abs() / sc)
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        // the step is corrected by the forcing at its end's difference from the prediction
        let active = self.active_channels;
        kern.accumulate(&md.input, &u1[..active], &mut self.w_next);
        kern.correct(&mut self.z_next, &self.w_next, &self.w_pred, &coeffs.g1);
        miss
    }

    /// Number of sensors (output channels).
    pub fn sensors(&self) -> usize {
        self.sensor_out.len()
    }

    /// Acceleration of sensor `channel`'s DOF, m/s^2, at the current time (0 for a channel
    /// the model does not have).
    pub fn sensor_accel(&self, channel: usize) -> f64 {
        let (Some(&out), Some(direct)) = (
            self.sensor_out.get(channel),
            self.modal.sensor_direct.get(channel),
        ) else {
            return 0.0;
        };
        let mut a = out;
        for &(ch, b) in direct {
            a += b * self.u[ch];
        }
        a
    }

    /// Total angle of the tacho shaft (nominal rotation plus torsional vibration), rad.
    pub fn tacho_angle(&self) -> f64 {
        let nominal = self.model.kinematics.shaft_angle_rad(self.time());
        match self.model.tacho_dof {
            Some(d) => nominal + self.q_eq[d] + self.tacho_out,
            None => nominal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::linearization::carrying;
    use super::modal::phi12;
    use super::*;

    #[test]
    fn a_race_lowered_all_round_carries_the_load_with_the_shaft_sunk() {
        // a bearing of the default rig loaded downwards; its race lowered by 20 um under
        // every ball: at the start no ball touches (no tangent), so the solve must find its
        // way by the good race's tangent, and end where the balls carry the same load again,
        // about 20 um lower, with a stiffness like the good race's
        let model = Model::from_config(&crate::config::RigConfig::default());
        let mut balls = model.new_ball_angles();
        model.ball_angles(0.0, &vec![0.0; model.balls_total()], &mut balls);
        let first = balls.start(1);
        let b = &model.bearings[1];
        let start = (0.3e-6, -b.clearance_m - 4e-6);
        let target = model.bearing_force(b, start, &balls, first, &[]);
        assert!(target[1] < -100.0, "a loaded bearing: {target:?}");
        let depth = vec![20e-6; b.geometry.balls as usize];
        assert_eq!(
            model.bearing_force(b, start, &balls, first, &depth),
            [0.0, 0.0]
        );
        let sunk = carrying(&model, b, start, target, &balls, first, &depth);
        let f = model.bearing_force(b, sunk, &balls, first, &depth);
        let miss = (f[0] - target[0]).hypot(f[1] - target[1]) / target[1].abs();
        assert!(miss < 1e-8, "force {f:?} against {target:?}");
        let drop = start.1 - sunk.1;
        // the ball under the load line needs the shaft 20 um lower to touch as before; one
        // at angle a off it needs 20 um / cos a, so the shaft sinks somewhat more (the load
        // zone's balls within about 35 degrees of the line: up to 25 um)
        assert!(drop > 20e-6 && drop < 25e-6, "sank {drop} m");
        let k_good = model.bearing_tangent(b, start, &balls, first, &[]);
        let k_sunk = model.bearing_tangent(b, sunk, &balls, first, &depth);
        // along the load the sunk bearing is nearly as stiff as the good one (the same load
        // on fewer balls, each deflected more: a Hertz contact's stiffness grows as the cube
        // root of its load), not near zero as at the unsunk shaft
        let ratio = k_sunk[1][1] / k_good[1][1];
        assert!(ratio > 0.8 && ratio < 1.0, "{k_sunk:?} vs {k_good:?}");
    }

    #[test]
    fn a_fault_that_begins_later_is_linearized_at_its_onset_keeping_the_state() {
        let mut cfg = crate::config::RigConfig::default();
        cfg.fault.kind = crate::config::FaultKind::InnerExtended;
        cfg.fault.onset_s = 0.004;
        let model = Model::from_config(&cfg);
        let faulty = 2 * cfg.fault.bearing;
        let dt = 1.0 / 96_000.0;
        let mut rig = Rig::new(model, dt, -0.002, 3).unwrap_or_else(|e| panic!("{e}"));
        assert!(rig.lin_faults.is_empty());
        assert_eq!(rig.departure_limit[faulty], PAIR_DEPARTURE);
        let mut mid = Outputs::default();
        // up to the onset; the switch comes at the start of the next step
        while rig.time() < 0.004 {
            rig.step_pair(&mut mid);
        }
        assert!(rig.lin_faults.is_empty());
        let total = |r: &Rig, u: &[f64], y: &[f64]| -> Vec<f64> {
            let mut f = u.to_vec();
            for &(ch, ob, l) in &r.lin {
                f[ch] += l * (y[ob] - r.y_eq[ob]);
            }
            f
        };
        let before = (
            rig.displacements(),
            rig.velocities(),
            rig.sensor_accel(0),
            total(&rig, &rig.u, &rig.y),
            total(&rig, &rig.u_prev, &rig.y_prev),
        );
        let lin_before = rig.lin.clone();
        rig.follow_faults();
        assert_eq!(rig.lin_faults.len(), 1);
        assert_eq!(rig.departure_limit[faulty], PAIR_DEPARTURE_WITH_FAULT);
        assert_ne!(
            rig.lin, lin_before,
            "the faulty bearing's stiffness is another"
        );
        assert_eq!(rig.relinearize_at_s, f64::INFINITY);
        // the state, the sensor and the forces (the linearized part with what rides in the
        // forcing) are the same but for rounding through the mode shapes, whose
        // conditioning gives about 1e-10 of the largest deviation here; 1e-6 leaves room
        let close = |a: &[f64], b: &[f64], what: &str| {
            let scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(scale > 0.0, "{what}: the rig is moving");
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-6 * scale, "{what}: {x} vs {y}");
            }
        };
        let q = rig.q_static().to_vec();
        let dev = |d: &[f64]| -> Vec<f64> { d.iter().zip(&q).map(|(a, b)| a - b).collect() };
        close(&dev(&before.0), &dev(&rig.displacements()), "displacement");
        close(&before.1, &rig.velocities(), "velocity");
        close(&[before.2], &[rig.sensor_accel(0)], "sensor");
        close(&before.3, &total(&rig, &rig.u, &rig.y), "forces now");
        close(
            &before.4,
            &total(&rig, &rig.u_prev, &rig.y_prev),
            "forces before",
        );
        // and the modal forcing is the new modes' image of the new forcing
        let mut w = CVec::zeros(rig.w0.len());
        let active = rig.active_channels;
        rig.kern
            .accumulate(&rig.modal.input, &rig.u[..active], &mut w);
        assert_eq!(w.re, rig.w0.re);
        for _ in 0..200 {
            rig.step_pair(&mut mid);
            assert!(mid.accel.iter().all(|a| a.is_finite()));
        }
    }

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

    /// Steps a damped oscillator m x'' + c x' + k x = u(t) with the modal scheme, the force
    /// given at every step's end (as the rig does), and returns x at each step.
    fn oscillator_response(h: f64, steps: usize, force: impl Fn(f64) -> f64) -> Vec<f64> {
        let (m, k, c) = (2.0, 8.0e6, 40.0);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k / m, -c / m]);
        let layout = ForceLayout {
            observations: vec![crate::rig::model::Observation {
                terms: vec![(0, 1.0)],
                velocity: false,
            }],
            inputs: vec![vec![(0, 1.0)]],
        };
        let md = Modal::new(&a, h, &[m], &layout, &[vec![(0, 1.0)]], None).unwrap();
        let kern = Kernels::detect();
        let mm = md.levels[0].decay.len();
        let (mut z, mut wq) = (CVec::zeros(mm), CVec::zeros(mm));
        let (mut w0, mut wp) = (CVec::zeros(mm), CVec::zeros(mm));
        kern.accumulate(&md.input, &[force(0.0)], &mut w0);
        kern.accumulate(&md.input, &[force(-h)], &mut wp);
        let f = &md.levels[0];
        let mut out = Vec::new();
        for i in 1..=steps {
            let z0 = z.clone();
            kern.predict((&z0, &mut z), &w0, &wp, &mut wq, f, 1.0);
            std::mem::swap(&mut wp, &mut w0);
            kern.accumulate(&md.input, &[force(i as f64 * h)], &mut w0);
            kern.correct(&mut z, &w0, &wq, &f.g1);
            let mut y = [0.0];
            kern.observe(&md.observe, &z, &[0.0], &mut y);
            out.push(y[0]);
        }
        out
    }

    #[test]
    fn forcing_linear_in_time_is_integrated_exactly() {
        // m = 2 kg, k = 8e6 N/m: 318 Hz, zeta = 0.005; a step of a tenth of a period
        let (m, k, c) = (2.0f64, 8.0e6f64, 40.0f64);
        let wn = (k / m).sqrt();
        let zeta = c / (2.0 * (k * m).sqrt());
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let h = 0.1 * 2.0 * std::f64::consts::PI / wn;
        // a constant force from t = 0, the oscillator at rest
        let x = oscillator_response(h, 200, |_| 100.0);
        for (i, xi) in x.iter().enumerate() {
            let t = (i + 1) as f64 * h;
            let e = 100.0 / k
                * (1.0
                    - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin()));
            // exact up to round-off through the mode shapes
            assert!((xi - e).abs() < 1e-9 * 100.0 / k, "step {i}: {xi} vs {e}");
        }
        // a ramp u = r t from rest: x = (r/k)(t - c/k) + e^{-zeta wn t}(A cos wd t + B sin wd t)
        // with x(0) = 0 and x'(0) = 0
        let r = 1.0e4;
        let x = oscillator_response(h, 200, |t| r * t);
        let amp_a = r * c / (k * k);
        let amp_b = (zeta * wn * amp_a - r / k) / wd;
        for (i, xi) in x.iter().enumerate() {
            let t = (i + 1) as f64 * h;
            let e = r / k * (t - c / k)
                + (-zeta * wn * t).exp() * (amp_a * (wd * t).cos() + amp_b * (wd * t).sin());
            assert!(
                (xi - e).abs() < 1e-9 * (r * t / k),
                "ramp step {i}: {xi} vs {e}"
            );
        }
        // a force curved in time is no longer exact, but second order: halving the step
        // divides the error by about four
        let curved = |t: f64| 100.0 * (2000.0 * t).sin();
        let reference = oscillator_response(h / 64.0, 6400, curved);
        let err = |div: usize| -> f64 {
            let x = oscillator_response(h / div as f64, 100 * div, curved);
            (0..100)
                .map(|i| (x[div * i + div - 1] - reference[64 * i + 63]).abs())
                .fold(0.0, f64::max)
        };
        let (e1, e2) = (err(1), err(2));
        assert!(e1 / e2 > 3.0 && e1 / e2 < 5.0, "order: {e1} / {e2}");
    }
}
