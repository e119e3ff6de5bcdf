//! The lumped-parameter model, assembled from a connectivity description: degrees of
//! freedom with their masses, linear links (springs and dampers between linear combinations
//! of DOF), Hertzian bearings and the gear mesh. M, C and K come out of this list, so the
//! DOF partition can change without touching the integrator.

use super::bearing::{BearingGeometry, hertz_force, hertz_stiffness};
use super::fault::BearingFault;
use super::gear::{MeshStiffness, ToothDeviation, TransmissionError};
use super::kernels::{BallPlacement, Contacts, Kernels};
use super::kinematics::Kinematics;
use super::tooth::ToothFault;
use crate::config::{GearSide, Preset, RigConfig, SensorLocation};
use crate::profile::Profile;
use nalgebra::DMatrix;
use std::f64::consts::PI;

mod assembly;
use assembly::faults_of;

/// What kind of coordinate a DOF is (for gravity, documentation and plots).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    /// rotation about the shaft axis, rad (the nominal rotation removed)
    Torsion,
    /// horizontal translation (perpendicular to the line of action), m
    X,
    /// vertical translation (along the line of action), m
    Y,
    /// modal coordinate of the casing, m at unit shape
    CasingMode,
}

#[derive(Debug, Clone)]
pub struct Dof {
    pub name: String,
    pub kind: DofKind,
    /// kg, or kg m^2 for torsion
    pub mass: f64,
}

/// A spring and damper acting on the combination s = sum(c_i q_i): energy k s^2 / 2.
#[derive(Debug, Clone)]
pub struct Link {
    pub name: String,
    pub terms: Vec<(usize, f64)>,
    pub stiffness: f64,
    pub damping: f64,
}

/// A bearing's contact set between its shaft (inner race) and pedestal (outer race) DOF.
#[derive(Debug, Clone)]
pub struct BearingContact {
    pub name: String,
    pub xs: usize,
    pub ys: usize,
    pub xp: usize,
    pub yp: usize,
    /// the sprung resonance mass on the pedestal
    pub yb: usize,
    pub geometry: BearingGeometry,
    pub hertz_n_per_m1_5: f64,
    /// the radial clearance, or less the preload approach (negative: every ball pressed in)
    pub clearance_m: f64,
}

/// The gear mesh along the line of action.
#[derive(Debug, Clone)]
pub struct GearMesh {
    /// d(delta)/dq: the mesh deflection is delta = sum(c_i q_i) - e(t)
    pub terms: Vec<(usize, f64)>,
    pub stiffness: MeshStiffness,
    pub damping_n_s_per_m: f64,
    pub ste: TransmissionError,
    pub pinion_dof: usize,
    pub gear_dof: usize,
    pub pinion_teeth: u32,
    /// gear speed / pinion speed
    pub speed_ratio: f64,
}

/// A linear combination of displacements (or of velocities) that a nonlinear force reads.
#[derive(Debug, Clone)]
pub struct Observation {
    pub terms: Vec<(usize, f64)>,
    pub velocity: bool,
}

impl Observation {
    pub fn value(&self, q: &[f64], v: &[f64]) -> f64 {
        let x = if self.velocity { v } else { q };
        self.terms.iter().map(|&(i, c)| c * x[i]).sum()
    }
}

/// Where the nonlinear forces read the state and where they act: the generalized force is
/// sum over channels c of u_c * inputs[c], with u computed from the observations.
///
/// Index layout (the one home of it: [`ForceLayout::bearing`], [`ForceLayout::mesh`]):
/// bearing b reads observations (dx, dy) at 2b, 2b + 1 and drives channels (fx, fy) at the
/// same indices; after the bearings the mesh reads (deflection, its rate, pinion angle, gear
/// angle) and drives one channel.
#[derive(Debug, Clone)]
pub struct ForceLayout {
    pub observations: Vec<Observation>,
    pub inputs: Vec<Vec<(usize, f64)>>,
}

impl ForceLayout {
    /// First observation and channel of bearing `b` (its x; y follows).
    #[inline]
    pub const fn bearing(b: usize) -> usize {
        2 * b
    }
    /// First observation and the channel of the mesh, after `bearings` bearings.
    #[inline]
    pub const fn mesh(bearings: usize) -> usize {
        2 * bearings
    }
    /// The drive's two channels (inertial, load), after the mesh's one.
    #[inline]
    pub const fn drive(bearings: usize) -> usize {
        2 * bearings + 1
    }
}

/// An accelerometer of the model: the combination of DOF whose acceleration it measures
/// (one DOF on a bearing housing; the casing modes' shapes at a point of the casing).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorPoint {
    pub name: String,
    pub terms: Vec<(usize, f64)>,
    /// the bearing whose housing carries it, if any
    pub bearing: Option<usize>,
}

/// The assembled model: pure data, no state.
#[derive(Debug, Clone)]
pub struct Model {
    pub dofs: Vec<Dof>,
    pub links: Vec<Link>,
    pub bearings: Vec<BearingContact>,
    pub mesh: Option<GearMesh>,
    /// constant generalized forces: gravity, drive and load torques, bench load
    pub static_force: Vec<f64>,
    /// the nominal rotation: every angle that turns with time comes from it
    pub kinematics: Kinematics,
    /// the bearing faults, each with its bearing (`[fault]` and `[[faults]]`)
    pub faults: Vec<(usize, BearingFault)>,
    /// the gear tooth faults
    pub tooth_faults: Vec<ToothFault>,
    /// the accelerometers, in the order of the output channels
    pub sensors: Vec<SensorPoint>,
    /// links the static load does not go through: unstressed at the equilibrium, they act
    /// on the motion about it only (the bench's shaft support, so that the stated radial
    /// load goes through the bearing)
    pub unloaded_links: Vec<usize>,
    /// DOF whose angle the tacho reads (plus the nominal rotation); none on the bench
    pub tacho_dof: Option<usize>,
    pub slip_sigma_rad: f64,
    /// the load torque over time, N m, and the part of it the static equilibrium holds
    pub load_nm: Profile,
    pub load_static_nm: f64,
    /// where the drive's varying torques act (gearbox only): see [`DriveInputs`]
    pub drive: Option<DriveInputs>,
    /// the compiled version of the contact sums this CPU runs
    kernels: Kernels,
}

/// The drive's time-varying torques, as two force channels after the mesh's. The torsional
/// DOFs are deviations from the nominal rotation, so a changing speed puts the inertial
/// torque -J r a on each (r: its speed ratio to the input shaft, a: the nominal angular
/// acceleration); a load different from the static one acts as the static torques do.
#[derive(Debug, Clone)]
pub struct DriveInputs {
    /// (DOF, -J r): times the acceleration, rad/s^2
    pub inertial: Vec<(usize, f64)>,
    /// (DOF, torque per N m of load): times the load beyond the static one
    pub load: Vec<(usize, f64)>,
}

impl Model {
    /// Takes what a running rig can change from `cfg` (see
    /// [`crate::config::CHANGEABLE_KEYS`]): the fault, the speed profile and the load
    /// profile. The slip reference and the static load stay, so the motion is continuous.
    pub fn apply_changes(&mut self, cfg: &RigConfig) {
        let geometry = BearingGeometry::from_config(&cfg.bearing);
        (self.faults, self.tooth_faults) = faults_of(cfg, &geometry);
        self.kinematics = self.kinematics.continued(cfg);
        if let Ok(load) = cfg.load_profile_nm() {
            self.load_nm = self.load_nm.continued_by(&load);
        }
    }

    /// True when the drive's torques change over time (a speed or load profile).
    pub fn drive_varies(&self) -> bool {
        self.drive.is_some()
            && !(self.kinematics.is_constant()
                && self.load_nm.value(f64::NEG_INFINITY) == self.load_static_nm
                && self.load_nm.is_constant())
    }

    /// Writes the drive channels' forces at time `t` (nothing on the bench).
    #[inline]
    pub fn drive_forces(&self, t: f64, u: &mut [f64]) {
        if self.drive.is_some() {
            let c = ForceLayout::drive(self.bearings.len());
            u[c] = self.kinematics.shaft_accel_rad_s2(t);
            u[c + 1] = self.load_nm.value(t) - self.load_static_nm;
        }
    }

    pub fn n(&self) -> usize {
        self.dofs.len()
    }

    pub fn masses(&self) -> Vec<f64> {
        self.dofs.iter().map(|d| d.mass).collect()
    }

    /// Linear stiffness and damping matrices from the links, plus the mean mesh stiffness
    /// and the mesh damping (tooth contact assumed, as in the paper).
    pub fn linear_kc(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        self.linear_kc_without(&[])
    }

    /// The stiffness that carries the static load: without [`Model::unloaded_links`].
    pub fn static_stiffness(&self) -> DMatrix<f64> {
        self.linear_kc_without(&self.unloaded_links).0
    }

    fn linear_kc_without(&self, skip: &[usize]) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n();
        let mut k = DMatrix::zeros(n, n);
        let mut c = DMatrix::zeros(n, n);
        let mut add = |terms: &[(usize, f64)], ks: f64, cs: f64| {
            for &(i, ai) in terms {
                for &(j, aj) in terms {
                    k[(i, j)] += ks * ai * aj;
                    c[(i, j)] += cs * ai * aj;
                }
            }
        };
        for (i, l) in self.links.iter().enumerate() {
            if !skip.contains(&i) {
                add(&l.terms, l.stiffness, l.damping);
            }
        }
        if let Some(m) = &self.mesh {
            add(&m.terms, m.stiffness.mean_n_per_m(), m.damping_n_s_per_m);
        }
        (k, c)
    }

    /// Index of a DOF by name.
    pub fn dof(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d.name == name)
    }
}

/// Ball angles of every bearing at one instant, as angle, cosine and sine.
#[derive(Debug, Clone)]
pub struct BallAngles {
    pub phi: Vec<f64>,
    pub cos: Vec<f64>,
    pub sin: Vec<f64>,
    /// cosine and sine of each ball's fixed offset in the cage
    off_cos: Vec<f64>,
    off_sin: Vec<f64>,
    /// per bearing, where its balls' angles are: bearings whose balls do not slip and that
    /// share one geometry share one set (not copied: it is filled at every force evaluation)
    start: Vec<usize>,
}

impl BallAngles {
    /// The index of bearing `bearing`'s first ball in `phi`, `cos` and `sin`.
    pub fn start(&self, bearing: usize) -> usize {
        self.start[bearing]
    }
}

impl Model {
    /// The balls of every bearing (the length of a [`BallAngles`] set: bearing b's ball j
    /// at its own place, though one that shares another's angles reads them there).
    pub fn balls_total(&self) -> usize {
        self.bearings
            .iter()
            .map(|b| b.geometry.balls as usize)
            .sum()
    }

    /// Whether bearing `bi`'s balls slip: those of a faulty bearing and of one that carries
    /// a sensor. The others get no slip (it only smears their varying-compliance lines).
    fn slips(&self, bi: usize) -> bool {
        self.sensors.iter().any(|s| s.bearing == Some(bi))
            || self.faults.iter().any(|(fb, _)| *fb == bi)
    }

    /// The balls whose slip [`Model::ball_angles`] reads, as index ranges over all balls.
    pub fn slipping_balls(&self) -> Vec<std::ops::Range<usize>> {
        let mut first = 0;
        let mut out = Vec::new();
        for (bi, b) in self.bearings.iter().enumerate() {
            let z = b.geometry.balls as usize;
            if self.slips(bi) {
                out.push(first..first + z);
            }
            first += z;
        }
        out
    }

    /// Ball angles at time `t` given the slip offsets of the balls that slip
    /// ([`Model::slipping_balls`]).
    pub fn ball_angles(&self, t: f64, slip: &[f64], out: &mut BallAngles) {
        let mut idx = 0;
        let mut last: Option<(f64, f64, f64, f64)> = None;
        // bearings whose balls do not slip, sharing one geometry, share one set of angles
        let mut shared: Option<(usize, BearingGeometry)> = None;
        for (bi, b) in self.bearings.iter().enumerate() {
            let g = &b.geometry;
            let z = g.balls as usize;
            let slips = self.slips(bi);
            if !slips {
                if let Some((from, geo)) = shared
                    && geo == *g
                {
                    out.start[bi] = from;
                    idx += z;
                    continue;
                }
                shared = Some((idx, *g));
            }
            out.start[bi] = idx;
            let cage_speed = self.kinematics.cage_speed_rad_s(g, t);
            let cage = self.kinematics.cage_angle_rad(g, t);
            // bearings of one geometry share the cage angle: one sin/cos per step
            let (sc, cc) = match last {
                Some((w, _, s, c)) if w == cage_speed => (s, c),
                _ => cage.sin_cos(),
            };
            last = Some((cage_speed, cage, sc, cc));
            let r = idx..idx + z;
            let psi = if slips {
                &slip[r.clone()]
            } else {
                &[0.0; 64][..z]
            };
            self.kernels.place_balls(
                BallPlacement {
                    cage_rad: cage,
                    cage_cos: cc,
                    cage_sin: sc,
                    spacing_rad: g.ball_spacing_rad(),
                },
                (&out.off_cos[r.clone()], &out.off_sin[r.clone()]),
                psi,
                (
                    &mut out.cos[r.clone()],
                    &mut out.sin[r.clone()],
                    &mut out.phi[r],
                ),
            );
            idx += z;
        }
    }

    /// Whether a ball is on, or within `span_s` of reaching, a localized spall at time
    /// `t`: where an entry or an impact can fall wholly inside a long step (the ball's
    /// travel against either race is below the shaft's, and twice that is the margin).
    pub fn near_spall(&self, t: f64, balls: &BallAngles, span_s: f64) -> bool {
        // an extended fault's slow cavity never counts: without a spall nothing to look at
        if !self.faults.iter().any(|(_, f)| f.is_localized()) {
            return false;
        }
        let shaft = self.kinematics.shaft_angle_rad(t);
        let margin_rad = 2.0 * 2.0 * PI * self.kinematics.shaft_speed_hz(t).abs() * span_s;
        self.bearings.iter().enumerate().any(|(bi, b)| {
            let z = b.geometry.balls as usize;
            let first = balls.start(bi);
            let phi = &balls.phi[first..first + z];
            self.faults
                .iter()
                .filter(|(fb, _)| *fb == bi)
                .any(|(_, f)| {
                    let now = f.at(&b.geometry, t, shaft);
                    phi.iter()
                        .enumerate()
                        .any(|(j, &p)| f.near_spall(&now, j, p, margin_rad))
                })
        })
    }

    /// The few linear combinations of the state the nonlinear forces read, and the generalized
    /// force directions they act along. Layout: per bearing the relative shaft-pedestal
    /// displacements (dx, dy) and the contact force channels (fx, fy), acting as
    /// -f on the shaft and +f on the pedestal; then for the mesh the deflection, its rate and
    /// the pinion and gear angles, and one channel (the force beyond the mean-stiffness
    /// spring already in K and C), acting along -d(delta)/dq.
    pub fn force_layout(&self) -> ForceLayout {
        let mut observations = Vec::new();
        let mut inputs = Vec::new();
        for b in &self.bearings {
            for (s, p) in [(b.xs, b.xp), (b.ys, b.yp)] {
                observations.push(Observation {
                    terms: vec![(s, 1.0), (p, -1.0)],
                    velocity: false,
                });
                inputs.push(vec![(s, -1.0), (p, 1.0)]);
            }
        }
        if let Some(m) = &self.mesh {
            let pos = |terms: Vec<(usize, f64)>| Observation {
                terms,
                velocity: false,
            };
            observations.push(pos(m.terms.clone()));
            observations.push(Observation {
                terms: m.terms.clone(),
                velocity: true,
            });
            observations.push(pos(vec![(m.pinion_dof, 1.0)]));
            observations.push(pos(vec![(m.gear_dof, 1.0)]));
            inputs.push(m.terms.iter().map(|&(i, a)| (i, -a)).collect());
        }
        if let Some(d) = &self.drive {
            inputs.push(d.inertial.clone());
            inputs.push(d.load.clone());
        }
        ForceLayout {
            observations,
            inputs,
        }
    }

    /// The channel forces of [`Model::force_layout`] from the observed values `y` at time `t`.
    pub fn channel_forces(&self, t: f64, y: &[f64], balls: &BallAngles, u: &mut [f64]) {
        let shaft = self.kinematics.shaft_angle_rad(t);
        for (bi, b) in self.bearings.iter().enumerate() {
            let o = ForceLayout::bearing(bi);
            let (dx, dy) = (y[o], y[o + 1]);
            let z = b.geometry.balls as usize;
            let idx = balls.start(bi);
            // a bearing carries at most a few faults; the deepest at a ball's angle counts
            let mut on_this = self
                .faults
                .iter()
                .filter(|(fb, _)| *fb == bi)
                .map(|(_, fault)| (fault, fault.at(&b.geometry, t, shaft)));
            let fault = on_this.next();
            let second = on_this.next();
            // a third and further faults on one bearing are rare: kept apart, so the common
            // cases allocate nothing
            let more: Vec<_> = on_this.collect();
            let (cs, sn) = (&balls.cos[idx..idx + z], &balls.sin[idx..idx + z]);
            let contacts = Contacts {
                dx_m: dx,
                dy_m: dy,
                clearance_m: b.clearance_m,
                hertz_n_per_m1_5: b.hertz_n_per_m1_5,
            };
            let [fx, fy] = match &fault {
                Some((fault, now)) => {
                    // the race's depth under each ball (at most 64 balls, validated)
                    let mut depth = [0.0f64; 64];
                    for (j, d) in depth[..z].iter_mut().enumerate() {
                        let phi = balls.phi[idx + j];
                        // the ball's deflection without the fault: a pit's footprint takes
                        // its share of it
                        let defl = dx * cs[j] + dy * sn[j] - b.clearance_m;
                        *d = fault.depth_at(now, j, phi, defl);
                        if let Some((f2, n2)) = &second {
                            *d = d.max(f2.depth_at(n2, j, phi, defl));
                        }
                        for (f, n) in &more {
                            *d = d.max(f.depth_at(n, j, phi, defl));
                        }
                    }
                    self.kernels.contacts(&contacts, cs, sn, &depth[..z])
                }
                None => self.kernels.contacts(&contacts, cs, sn, &[0.0; 64][..z]),
            };
            u[o] = fx;
            u[o + 1] = fy;
        }
        if let Some(m) = &self.mesh {
            let o = ForceLayout::mesh(self.bearings.len());
            let (geo, rate) = (y[o], y[o + 1]);
            let nominal = shaft;
            let th1 = nominal + y[o + 2];
            let th2 = nominal * m.speed_ratio + y[o + 3];
            let (ste, env) = m.ste.with_envelope(th1, th2);
            let delta = geo - ste;
            let u_mesh = m.pinion_teeth as f64 * th1 / (2.0 * PI);
            let k_mean = m.stiffness.mean_n_per_m();
            let mut k_now = k_mean + (m.stiffness.at_phase(u_mesh) - k_mean) * env;
            for tf in &self.tooth_faults {
                let u_own = match tf.side {
                    GearSide::Pinion => u_mesh,
                    GearSide::Gear => tf.teeth as f64 * th2 / (2.0 * PI),
                };
                k_now *= tf.stiffness_factor(t, u_own, u_mesh);
            }
            // actual force minus the linear part already in K and C
            let actual = if delta > 0.0 {
                k_now * delta + m.damping_n_s_per_m * rate
            } else {
                0.0
            };
            u[o] = actual - (k_mean * geo + m.damping_n_s_per_m * rate);
        }
    }

    /// Adds the nonlinear generalized forces (contacts, and the mesh beyond its mean
    /// stiffness) at displacements `q` and velocities `v` to `f`.
    pub fn add_nonlinear_forces(
        &self,
        t: f64,
        q: &[f64],
        v: &[f64],
        balls: &BallAngles,
        f: &mut [f64],
    ) {
        let layout = self.force_layout();
        let y: Vec<f64> = layout.observations.iter().map(|o| o.value(q, v)).collect();
        let mut u = vec![0.0; layout.inputs.len()];
        self.channel_forces(t, &y, balls, &mut u);
        for (input, uc) in layout.inputs.iter().zip(&u) {
            for &(i, b) in input {
                f[i] += b * uc;
            }
        }
    }

    /// Tangent stiffness of the nonlinear forces, -d(f_nl)/dq, by central differences with
    /// steps sized to each coordinate (used for statics and modes, not in the time loop).
    pub fn nonlinear_tangent(&self, t: f64, q: &[f64], balls: &BallAngles) -> DMatrix<f64> {
        let n = self.n();
        let mut kt = DMatrix::zeros(n, n);
        let v = vec![0.0; n];
        let mut qp = q.to_vec();
        let mut fp = vec![0.0; n];
        let mut fm = vec![0.0; n];
        for j in 0..n {
            let h = match self.dofs[j].kind {
                DofKind::Torsion => 1e-9,
                _ => 1e-9,
            };
            qp[j] = q[j] + h;
            fp.iter_mut().for_each(|x| *x = 0.0);
            self.add_nonlinear_forces(t, &qp, &v, balls, &mut fp);
            qp[j] = q[j] - h;
            fm.iter_mut().for_each(|x| *x = 0.0);
            self.add_nonlinear_forces(t, &qp, &v, balls, &mut fm);
            qp[j] = q[j];
            for i in 0..n {
                kt[(i, j)] = -(fp[i] - fm[i]) / (2.0 * h);
            }
        }
        kt
    }

    /// The contact force of one bearing's balls summed, (f_x, f_y) in N, at a relative
    /// displacement, with the race lowered by `depth_m[j]` under ball j (empty: a good race).
    pub fn bearing_force(
        &self,
        b: &BearingContact,
        (dx, dy): (f64, f64),
        balls: &BallAngles,
        first: usize,
        depth_m: &[f64],
    ) -> [f64; 2] {
        let mut f = [0.0; 2];
        for (c, s, delta) in ball_deflections(b, (dx, dy), balls, first, depth_m) {
            let fj = hertz_force(b.hertz_n_per_m1_5, delta);
            f[0] += fj * c;
            f[1] += fj * s;
        }
        f
    }

    /// Linearized contact stiffness of one bearing at a relative displacement, analytic,
    /// with the race lowered by `depth_m[j]` under ball j (empty: a good race).
    pub fn bearing_tangent(
        &self,
        b: &BearingContact,
        (dx, dy): (f64, f64),
        balls: &BallAngles,
        first: usize,
        depth_m: &[f64],
    ) -> [[f64; 2]; 2] {
        let mut k = [[0.0; 2]; 2];
        for (c, s, delta) in ball_deflections(b, (dx, dy), balls, first, depth_m) {
            let kj = hertz_stiffness(b.hertz_n_per_m1_5, delta);
            k[0][0] += kj * c * c;
            k[0][1] += kj * c * s;
            k[1][0] += kj * c * s;
            k[1][1] += kj * s * s;
        }
        k
    }

    pub fn new_ball_angles(&self) -> BallAngles {
        let n = self.balls_total();
        let start = self
            .bearings
            .iter()
            .scan(0, |first, b| {
                let here = *first;
                *first += b.geometry.balls as usize;
                Some(here)
            })
            .collect();
        let mut off_cos = Vec::with_capacity(n);
        let mut off_sin = Vec::with_capacity(n);
        for b in &self.bearings {
            for j in 0..b.geometry.balls as usize {
                let (s, c) = (j as f64 * b.geometry.ball_spacing_rad()).sin_cos();
                off_cos.push(c);
                off_sin.push(s);
            }
        }
        BallAngles {
            phi: vec![0.0; n],
            cos: vec![0.0; n],
            sin: vec![0.0; n],
            off_cos,
            off_sin,
            start,
        }
    }
}

/// Each ball of one bearing: the cosine and sine of its angle and its contact deflection,
/// m, at the relative displacement (dx, dy) with the race lowered by `depth_m[j]` under
/// ball j (empty: a good race); what the bearing's force and tangent sum over.
fn ball_deflections<'a>(
    b: &'a BearingContact,
    (dx, dy): (f64, f64),
    balls: &'a BallAngles,
    first: usize,
    depth_m: &'a [f64],
) -> impl Iterator<Item = (f64, f64, f64)> + 'a {
    (0..b.geometry.balls as usize).map(move |j| {
        let (c, s) = (balls.cos[first + j], balls.sin[first + j]);
        let depth = depth_m.get(j).copied().unwrap_or(0.0);
        (c, s, dx * c + dy * s - b.clearance_m - depth)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gearbox_has_34_dof_and_symmetric_matrices() {
        let m = Model::from_config(&RigConfig::default());
        assert_eq!(m.n(), 34);
        let (k, c) = m.linear_kc();
        assert!((&k - k.transpose()).abs().max() < 1e-6);
        assert!((&c - c.transpose()).abs().max() < 1e-9);
        // 8 torsional, 4 gear lateral, 20 bearing, 2 casing
        let count = |kind| m.dofs.iter().filter(|d| d.kind == kind).count();
        assert_eq!(count(DofKind::Torsion), 8);
        assert_eq!(count(DofKind::CasingMode), 2);
        assert_eq!(count(DofKind::X) + count(DofKind::Y), 24);
    }

    fn bench(sets: &[&str]) -> RigConfig {
        let mut all = vec![
            "rig.preset=\"bearing-bench\"".to_string(),
            "fault.bearing=0".to_string(),
            "daq.sensor_bearing=0".to_string(),
        ];
        all.extend(sets.iter().map(|s| s.to_string()));
        RigConfig::from_layers(None, &all).unwrap_or_else(|e| panic!("{e}"))
    }

    /// A preload presses every ball in: with the shaft centred each ball's contact has the
    /// tangent 1.5 k c^0.5, and Z equally spaced balls sum cos^2 and sin^2 to Z / 2 each, so
    /// the bearing is isotropic with 0.75 k c^0.5 Z both ways (no preload: no stiffness).
    #[test]
    fn a_preloaded_bearing_is_stiff_with_the_shaft_centred() {
        let k: f64 = 8.0e9;
        let c: f64 = 5e-6;
        for (preload, want) in [(0.0, 0.0), (c, 0.75 * k * c.sqrt() * 12.0)] {
            let cfg = bench(&[
                "bearing.hertz_constant_n_per_m1_5=8e9",
                &format!("bearing.preload_m={preload}"),
            ]);
            let m = Model::from_config(&cfg);
            let b = &m.bearings[0];
            assert_eq!(b.clearance_m, -preload);
            let mut balls = m.new_ball_angles();
            m.ball_angles(0.37, &vec![0.0; m.balls_total()], &mut balls);
            let t = m.bearing_tangent(b, (0.0, 0.0), &balls, balls.start(0), &[]);
            for (got, w) in [(t[0][0], want), (t[1][1], want), (t[0][1], 0.0)] {
                assert!(
                    (got - w).abs() <= 1e-9 * want.max(1.0),
                    "{t:?} against {want}"
                );
            }
        }
    }

    /// The bench's horizontal housing mode: a sprung mass of the resonance mass on the
    /// pedestal's x, k = m (2 pi f)^2 and c = 2 zeta m 2 pi f, added after the bench's five
    /// DOF, which the bearing's sensor reads beside the vertical one; unset, none.
    #[test]
    fn the_cross_resonance_is_a_second_sprung_mass_the_sensor_reads() {
        let plain = Model::from_config(&bench(&[]));
        assert_eq!(plain.n(), 5);
        assert_eq!(plain.sensors[0].terms, vec![(plain.bearings[0].yb, 1.0)]);
        let cfg = bench(&["bearing.cross_resonance_frequency_hz=2700"]);
        let m = Model::from_config(&cfg);
        assert_eq!(m.n(), 6);
        let xb = 5;
        assert_eq!(m.dofs[xb].kind, DofKind::X);
        assert_eq!(m.dofs[xb].mass, cfg.bearing.resonance_mass_kg);
        let link = m
            .links
            .iter()
            .find(|l| l.name == "b0.cross_resonance")
            .unwrap_or_else(|| panic!("no cross resonance link"));
        let w = 2.0 * std::f64::consts::PI * 2700.0;
        let mass = cfg.bearing.resonance_mass_kg;
        assert!((link.stiffness / (mass * w * w) - 1.0).abs() < 1e-12);
        let zeta = cfg.bearing.resonance_damping_ratio;
        assert!((link.damping / (2.0 * zeta * mass * w) - 1.0).abs() < 1e-12);
        assert_eq!(link.terms, vec![(xb, 1.0), (m.bearings[0].xp, -1.0)]);
        assert_eq!(m.sensors[0].terms, vec![(m.bearings[0].yb, 1.0), (xb, 1.0)]);
    }

    /// Three spalls on one bearing: a ball over the third one sees its depth (every fault
    /// on a bearing counts, not only the first two).
    #[test]
    fn every_fault_on_a_bearing_counts() {
        use crate::config::FaultKind;
        let spall = |deg: f64| {
            let mut f = RigConfig::default().fault;
            f.kind = FaultKind::OuterLocalized;
            f.bearing = 1;
            f.position_deg = deg;
            f
        };
        let with = |positions: &[f64]| {
            Model::from_config(&RigConfig {
                fault: spall(positions[0]),
                faults: positions[1..].iter().map(|&d| spall(d)).collect(),
                ..Default::default()
            })
        };
        let force_at = |m: &Model, ball_deg: f64| {
            let mut balls = m.new_ball_angles();
            let slip = vec![0.0; balls.phi.len()];
            m.ball_angles(0.5, &slip, &mut balls);
            // every ball of bearing 1 at one angle, the shaft pressed towards it
            let z = m.bearings[1].geometry.balls as usize;
            let a = ball_deg.to_radians();
            for j in z..2 * z {
                (balls.phi[j], balls.cos[j], balls.sin[j]) = (a, a.cos(), a.sin());
            }
            let layout = m.force_layout();
            let mut y = vec![0.0; layout.observations.len()];
            let o = ForceLayout::bearing(1);
            (y[o], y[o + 1]) = (50e-6 * a.cos(), 50e-6 * a.sin());
            let mut u = vec![0.0; layout.inputs.len()];
            m.channel_forces(0.5, &y, &balls, &mut u);
            u[o].hypot(u[o + 1])
        };
        // a ball 0.5 deg into the spall at 200 deg (the spall spans about 2 deg)
        let three = force_at(&with(&[20.0, 110.0, 200.0]), 200.5);
        let only_third = force_at(&with(&[200.0]), 200.5);
        let first_two = force_at(&with(&[20.0, 110.0]), 200.5);
        assert_eq!(three, only_third);
        assert!(
            three < first_two,
            "{three} vs {first_two}: the ball drops into the spall"
        );
    }

    #[test]
    fn bench_has_5_dof() {
        let mut cfg = RigConfig::default();
        cfg.rig.preset = Preset::BearingBench;
        cfg.fault.bearing = 0;
        cfg.daq.sensor_bearing = 0;
        assert_eq!(Model::from_config(&cfg).sensors[0].bearing, Some(0));
        let m = Model::from_config(&cfg);
        assert_eq!(m.n(), 5);
        assert!(m.mesh.is_none());
    }
}
