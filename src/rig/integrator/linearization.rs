//! Linearizing the rig about its equilibrium: the contacts' mean stiffness moved into the
//! exact flow, the faults it holds, and the loads the refinement measures against.

use super::*;

/// Per channel, the static load the refinement tolerance is measured against: a bearing's
/// total contact load for both its channels, the mean mesh force for the mesh; never below
/// a millionth of the largest.
pub(super) fn load_scales(model: &Model, u_eq: &[f64], y_eq: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = (0..u_eq.len())
        .map(|c| {
            let nb = ForceLayout::mesh(model.bearings.len());
            if c < nb {
                let b = ForceLayout::bearing(c / 2);
                u_eq[b].hypot(u_eq[b + 1])
            } else if c > nb {
                0.0
            } else {
                model
                    .mesh
                    .as_ref()
                    .map_or(0.0, |m| (m.stiffness.mean_n_per_m() * y_eq[nb]).abs())
            }
        })
        .collect();
    let top = s.iter().cloned().fold(0.0, f64::max).max(1e-30);
    s.iter_mut().for_each(|x| *x = x.max(1e-6 * top));
    // the drive's torques vary slowly and are linear in time within a step far more closely
    // than the contacts: they never ask for a finer step
    for x in s.iter_mut().skip(ForceLayout::drive(model.bearings.len())) {
        *x = f64::INFINITY;
    }
    s
}

/// The rig's linear part as linearized at one time: the contact stiffness moved into the
/// exact flow, the departure limits that go with it, its modes, and the faults it holds.
pub(super) struct Linearization {
    pub(super) lin: Vec<(usize, usize, f64)>,
    pub(super) departure_limit: Vec<f64>,
    pub(super) modal: Modal,
    pub(super) faults: Vec<(usize, BearingFault)>,
}

/// The bearing faults a linearization at time `t_s` holds: those begun by then, and those
/// that begin with the first sample (time 0; before it is the warm-up). A fault that starts
/// later is taken in at its onset (see [`Rig::follow_faults`]); until then the good race's
/// linearization suits the good rig it runs as.
pub(super) fn faults_present(model: &Model, t_s: f64) -> Vec<(usize, BearingFault)> {
    let by = t_s.max(0.0);
    model
        .faults
        .iter()
        .filter(|(_, f)| f.onset_s <= by)
        .cloned()
        .collect()
}

/// When the next bearing fault after `t_s` begins (never: infinity).
pub(super) fn next_onset_s(model: &Model, t_s: f64) -> f64 {
    let by = t_s.max(0.0);
    model
        .faults
        .iter()
        .map(|(_, f)| f.onset_s)
        .filter(|&onset| onset > by)
        .fold(f64::INFINITY, f64::min)
}

/// Linearizes the rig about its equilibrium observations `y_eq` with the faults present at
/// `t_lin_s` and splits the linear part into modes for the step `dt`.
pub(super) fn linearize(
    model: &Model,
    dt: f64,
    t_lin_s: f64,
    y_eq: &[f64],
) -> Result<Linearization, RigError> {
    let n = model.n();
    let (mut k, c) = model.linear_kc();
    let m = model.masses();
    let layout = model.force_layout();
    let faults = faults_present(model, t_lin_s);
    let (lin, with_fault) = mean_contact_stiffness(model, t_lin_s, y_eq, &faults);
    let departure_limit = with_fault
        .iter()
        .flat_map(|&w| {
            let limit = if w {
                PAIR_DEPARTURE_WITH_FAULT
            } else {
                PAIR_DEPARTURE
            };
            [limit; 2]
        })
        .collect();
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
    let sensor_terms: Vec<Vec<(usize, f64)>> =
        model.sensors.iter().map(|s| s.terms.clone()).collect();
    let modal = Modal::new(&a, 2.0 * dt, &m, &layout, &sensor_terms, model.tacho_dof)?;
    Ok(Linearization {
        lin,
        departure_limit,
        modal,
        faults,
    })
}

/// Contact tangent stiffness at the equilibrium, averaged over one ball spacing of cage
/// rotation (16 positions) from `t0`, as (channel, observation, N/m) entries of the
/// bearings' 2 x 2 blocks (a bearing with one of the `faults` averaged over its fault's
/// positions too, FAULT_PHASES); and per bearing whether its linearization holds faults.
pub(super) fn mean_contact_stiffness(
    model: &Model,
    t0: f64,
    y_eq: &[f64],
    faults: &[(usize, BearingFault)],
) -> (Vec<(usize, usize, f64)>, Vec<bool>) {
    let mut balls = model.new_ball_angles();
    let zeros = vec![0.0; model.balls_total()];
    let positions = 16;
    let mut acc: Vec<[[f64; 2]; 2]> = vec![[[0.0; 2]; 2]; model.bearings.len()];
    let period = model
        .kinematics
        .longest_ball_pass_s(&model.bearings[0].geometry);
    let shaft0 = model.kinematics.shaft_angle_rad(t0);
    let mut depth = [0.0f64; 64];
    let mut with_fault = vec![false; model.bearings.len()];
    for p in 0..positions {
        model.ball_angles(
            t0 + period * p as f64 / positions as f64,
            &zeros,
            &mut balls,
        );
        for (bi, b) in model.bearings.iter().enumerate() {
            let o = ForceLayout::bearing(bi);
            let z = b.geometry.balls as usize;
            let first = balls.start(bi);
            let dxy = (y_eq[o], y_eq[o + 1]);
            let faults: Vec<&BearingFault> = faults
                .iter()
                .filter(|(fb, _)| *fb == bi)
                .map(|(_, f)| f)
                .collect();
            with_fault[bi] = !faults.is_empty();
            if faults.is_empty() {
                let kb = model.bearing_tangent(b, dxy, &balls, first, &[]);
                add_scaled(&mut acc[bi], &kb, 1.0 / positions as f64);
            } else {
                // the bearing's static load at these ball positions, which the faulty race
                // must carry
                let target = model.bearing_force(b, dxy, &balls, first, &[]);
                // the faults as they are at their onset, at every place an inner-race fault
                // takes as its shaft turns (see FAULT_PHASES)
                for q in 0..FAULT_PHASES {
                    let shaft = shaft0 + 2.0 * PI * q as f64 / FAULT_PHASES as f64;
                    let depth = &mut depth[..z];
                    depth.fill(0.0);
                    for f in &faults {
                        let now = f.at(&b.geometry, f.onset_s.max(t0), shaft);
                        for (j, (d, &phi)) in depth
                            .iter_mut()
                            .zip(&balls.phi[first..first + z])
                            .enumerate()
                        {
                            // at the static deflection: a pit's footprint takes its share
                            let k = first + j;
                            let defl = dxy.0 * balls.cos[k] + dxy.1 * balls.sin[k] - b.clearance_m;
                            *d = d.max(f.depth_at(&now, j, phi, defl));
                        }
                    }
                    // where the shaft sits when the faulty race carries it (sunk into a
                    // cavity in the load zone)
                    let sunk = carrying(model, b, dxy, target, &balls, first, depth);
                    let kb = model.bearing_tangent(b, sunk, &balls, first, depth);
                    add_scaled(&mut acc[bi], &kb, 1.0 / (positions * FAULT_PHASES) as f64);
                }
            }
        }
    }
    let mut out = Vec::new();
    for (bi, kb) in acc.iter().enumerate() {
        for (r, row) in kb.iter().enumerate() {
            for (c, &k) in row.iter().enumerate() {
                if k != 0.0 {
                    let o = ForceLayout::bearing(bi);
                    out.push((o + r, o + c, k));
                }
            }
        }
    }
    (out, with_fault)
}

/// The relative displacement at which a bearing's balls, over a race lowered by `depth_m`,
/// carry `target` (N), found by Newton's method from `start`; where the contacts there are
/// too few to give a tangent, by the good race's tangent at `start` (a chord step: slower,
/// but it moves the shaft towards the balls that will carry it). Stops where it cannot get
/// nearer; the result is for a linearization, where a close point serves as well.
pub(super) fn carrying(
    model: &Model,
    b: &crate::rig::model::BearingContact,
    start: (f64, f64),
    target: [f64; 2],
    balls: &BallAngles,
    first: usize,
    depth_m: &[f64],
) -> (f64, f64) {
    let good = model.bearing_tangent(b, start, balls, first, &[]);
    let solve = |k: &[[f64; 2]; 2], r: [f64; 2]| -> Option<(f64, f64)> {
        let det = k[0][0] * k[1][1] - k[0][1] * k[1][0];
        let scale = k[0][0] * k[1][1] + k[0][1] * k[1][0];
        (det.is_finite() && det > 1e-9 * scale.abs()).then(|| {
            (
                (k[1][1] * r[0] - k[0][1] * r[1]) / det,
                (k[0][0] * r[1] - k[1][0] * r[0]) / det,
            )
        })
    };
    let norm = |r: [f64; 2]| r[0].hypot(r[1]);
    let tol = 1e-9 * norm(target).max(1.0);
    let mut d = start;
    for _ in 0..100 {
        let f = model.bearing_force(b, d, balls, first, depth_m);
        let r = [target[0] - f[0], target[1] - f[1]];
        if norm(r) < tol {
            break;
        }
        let k = model.bearing_tangent(b, d, balls, first, depth_m);
        let Some(step) = solve(&k, r).or_else(|| solve(&good, r)) else {
            break;
        };
        d = (d.0 + step.0, d.1 + step.1);
    }
    if d.0.is_finite() && d.1.is_finite() {
        d
    } else {
        start
    }
}

pub(super) fn add_scaled(acc: &mut [[f64; 2]; 2], k: &[[f64; 2]; 2], w: f64) {
    for (ar, kr) in acc.iter_mut().zip(k) {
        for (a, kv) in ar.iter_mut().zip(kr) {
            *a += kv * w;
        }
    }
}
