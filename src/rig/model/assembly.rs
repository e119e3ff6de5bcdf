//! The model's assembly by subsystem: the bench's one bearing block, or the gearbox's
//! torsional train, bearing blocks, casing modes, shaft and seat links and gear mesh. The
//! order in which DOF and links are added fixes the matrices' layout, and with it every
//! recording's bytes: keep it.

use super::*;
use crate::config::{CasingMode, DriveSection, GearSection};

impl Model {
    /// Builds the model a configuration describes (the seed fixes the fault's roughness).
    pub fn from_config(cfg: &RigConfig) -> Model {
        let mut b = Builder {
            dofs: Vec::new(),
            links: Vec::new(),
        };
        // a validated config has valid profiles; the constants stand in otherwise
        let load_nm = cfg
            .load_profile_nm()
            .unwrap_or_else(|_| Profile::constant(cfg.rig.load_torque_nm));
        // the run starts (warm-up, t < 0) with the profile's first value held
        let load_static_nm = load_nm.value(f64::NEG_INFINITY);
        let parts = match cfg.rig.preset {
            Preset::BearingBench => bench(&mut b, cfg),
            Preset::Gearbox => gearbox(&mut b, cfg, load_static_nm),
        };
        let static_force = static_forces(&b, cfg.rig.gravity_m_s2, &parts.forces);
        let geometry = BearingGeometry::from_config(&cfg.bearing);
        let (faults, tooth_faults) = faults_of(cfg, &geometry);
        let sensors = sensor_points(cfg, &parts.bearings, &parts.casing, parts.cross_resonance);
        Model {
            dofs: b.dofs,
            links: b.links,
            bearings: parts.bearings,
            mesh: parts.mesh,
            static_force,
            kinematics: Kinematics::from_config(cfg),
            faults,
            tooth_faults,
            sensors,
            unloaded_links: parts.unloaded_links,
            tacho_dof: parts.tacho_dof,
            slip_sigma_rad: crate::rig::slip::SlipJitter::sigma_for_percent(
                cfg.bearing.slip_percent,
                cfg.bearing.balls,
            ),
            load_nm,
            load_static_nm,
            drive: parts.drive,
            kernels: Kernels::detect(),
        }
    }
}

/// What a preset's assembly hands on besides the DOF and links.
struct Parts {
    bearings: Vec<BearingContact>,
    mesh: Option<GearMesh>,
    tacho_dof: Option<usize>,
    /// static forces and torques, (DOF, N or N m), gravity aside
    forces: Vec<(usize, f64)>,
    unloaded_links: Vec<usize>,
    drive: Option<DriveInputs>,
    casing: Vec<usize>,
    /// the bench's horizontal housing mode, which its accelerometer also reads
    cross_resonance: Option<usize>,
}

/// The bearing bench: one bearing block grounded, loaded radially.
fn bench(b: &mut Builder, cfg: &RigConfig) -> Parts {
    let p = &cfg.bearing;
    let bc = add_bearing(b, cfg, 0);
    let unloaded_links = vec![b.links.len(), b.links.len() + 1];
    let (ks, cs) = (p.shaft_stiffness_n_per_m, p.shaft_damping_n_s_per_m);
    let (kp, cp) = (p.pedestal_stiffness_n_per_m, p.pedestal_damping_n_s_per_m);
    b.ground("b0.shaft_x", bc.xs, ks, cs);
    b.ground("b0.shaft_y", bc.ys, ks, cs);
    b.ground("b0.pedestal_x", bc.xp, kp, cp);
    b.ground("b0.pedestal_y", bc.yp, kp, cp);
    // the housing's horizontal mode: a second sprung mass on the pedestal's x, added last
    // (the layout without it stays as it was)
    let cross = p.cross_resonance_frequency_hz.map(|f| {
        let xb = b.dof("b0.x_b", DofKind::X, p.resonance_mass_kg);
        let w = 2.0 * PI * f;
        b.between(
            "b0.cross_resonance",
            xb,
            bc.xp,
            p.resonance_mass_kg * w * w,
            2.0 * p.resonance_damping_ratio * p.resonance_mass_kg * w,
        );
        xb
    });
    Parts {
        forces: vec![(bc.ys, -cfg.rig.bench_radial_load_n)],
        cross_resonance: cross,
        bearings: vec![bc],
        mesh: None,
        tacho_dof: None,
        unloaded_links,
        drive: None,
        casing: Vec::new(),
    }
}

/// The gearbox: the torsional train, four bearing blocks, the casing's two modes, the
/// shafts and seats that join them, and the mesh.
fn gearbox(b: &mut Builder, cfg: &RigConfig, load_static_nm: f64) -> Parts {
    let train = torsional_train(b, &cfg.drive, &cfg.gear);
    let bearings: Vec<BearingContact> = (0..4).map(|i| add_bearing(b, cfg, i)).collect();
    let casing = casing_modes(b, &cfg.casing);
    shafts_and_seats(b, cfg, &bearings, &train, &casing);
    let mesh = gear_mesh(&cfg.gear, &train, cfg.seed);
    let ratio = mesh.speed_ratio;
    let inertia = |i: usize| b.dofs[i].mass;
    let drive = DriveInputs {
        inertial: [train.motor, train.hub_in, train.fly_in, train.pinion]
            .into_iter()
            .map(|i| (i, -inertia(i)))
            .chain(
                [train.gear, train.fly_out, train.hub_out, train.load]
                    .into_iter()
                    .map(|i| (i, -inertia(i) * ratio)),
            )
            .collect(),
        load: vec![(train.motor, 1.0), (train.load, -1.0 / ratio)],
    };
    Parts {
        bearings,
        mesh: Some(mesh),
        tacho_dof: Some(train.pinion),
        forces: vec![
            (train.motor, load_static_nm),
            (train.load, -load_static_nm / ratio),
        ],
        unloaded_links: Vec::new(),
        drive: Some(drive),
        casing,
        cross_resonance: None,
    }
}

/// The DOF of the torsional train and the gears' lateral motion.
struct Train {
    motor: usize,
    hub_in: usize,
    fly_in: usize,
    pinion: usize,
    gear: usize,
    fly_out: usize,
    hub_out: usize,
    load: usize,
    xg1: usize,
    yg1: usize,
    xg2: usize,
    yg2: usize,
}

/// Motor, hubs, flywheels, gears and load on their shafts and couplings, the motor held by
/// the speed control; the gears' lateral DOF.
fn torsional_train(b: &mut Builder, d: &DriveSection, gr: &GearSection) -> Train {
    let t = Train {
        motor: b.dof("motor", DofKind::Torsion, d.motor_inertia_kg_m2),
        hub_in: b.dof("hub_in", DofKind::Torsion, d.hub_inertia_kg_m2),
        fly_in: b.dof("flywheel_in", DofKind::Torsion, d.flywheel_inertia_kg_m2),
        pinion: b.dof("pinion", DofKind::Torsion, gr.pinion_inertia_kg_m2),
        gear: b.dof("gear", DofKind::Torsion, gr.gear_inertia_kg_m2),
        fly_out: b.dof("flywheel_out", DofKind::Torsion, d.flywheel_inertia_kg_m2),
        hub_out: b.dof("hub_out", DofKind::Torsion, d.hub_inertia_kg_m2),
        load: b.dof("load", DofKind::Torsion, d.load_inertia_kg_m2),
        xg1: b.dof("pinion.x", DofKind::X, gr.pinion_mass_kg),
        yg1: b.dof("pinion.y", DofKind::Y, gr.pinion_mass_kg),
        xg2: b.dof("gear.x", DofKind::X, gr.gear_mass_kg),
        yg2: b.dof("gear.y", DofKind::Y, gr.gear_mass_kg),
    };
    b.ground(
        "speed_control",
        t.motor,
        d.speed_control_stiffness_nm_per_rad,
        d.speed_control_damping_nm_s_per_rad,
    );
    let cs = d.shaft_torsion_damping_nm_s_per_rad;
    let (k_motor, k_shaft) = (
        d.motor_shaft_stiffness_nm_per_rad,
        d.shaft_torsion_stiffness_nm_per_rad,
    );
    let (k_coupling, c_coupling) = (
        d.coupling_stiffness_nm_per_rad,
        d.coupling_damping_nm_s_per_rad,
    );
    b.between("motor_shaft", t.motor, t.hub_in, k_motor, cs);
    b.between("coupling_in", t.hub_in, t.fly_in, k_coupling, c_coupling);
    b.between("input_shaft", t.fly_in, t.pinion, k_shaft, cs);
    b.between("output_shaft", t.gear, t.fly_out, k_shaft, cs);
    b.between("coupling_out", t.fly_out, t.hub_out, k_coupling, c_coupling);
    b.between("load_shaft", t.hub_out, t.load, k_motor, cs);
    t
}

/// The casing's modes as grounded modal DOF.
fn casing_modes(b: &mut Builder, modes: &[CasingMode]) -> Vec<usize> {
    let dofs: Vec<usize> = ["casing.mode1", "casing.mode2"]
        .iter()
        .zip(modes)
        .map(|(name, m)| b.dof(name, DofKind::CasingMode, m.modal_mass_kg))
        .collect();
    for (&ci, m) in dofs.iter().zip(modes) {
        let w = 2.0 * PI * m.frequency_hz;
        b.ground(
            &b.dofs[ci].name.clone(),
            ci,
            m.modal_mass_kg * w * w,
            2.0 * m.damping_ratio * m.modal_mass_kg * w,
        );
    }
    dofs
}

/// Each bearing's shaft joined to its gear, and its housing seated in the casing (along y
/// through the casing modes' shapes).
fn shafts_and_seats(
    b: &mut Builder,
    cfg: &RigConfig,
    bearings: &[BearingContact],
    t: &Train,
    casing: &[usize],
) {
    let p = &cfg.bearing;
    let (ks, cs) = (p.shaft_stiffness_n_per_m, p.shaft_damping_n_s_per_m);
    // the housing sits in the casing: on its seat (recordings from before the seat stood
    // it on the bench's pedestal support)
    let seat_k = p
        .housing_seat_stiffness_n_per_m
        .unwrap_or(p.pedestal_stiffness_n_per_m);
    let seat_c = p
        .housing_seat_damping_n_s_per_m
        .unwrap_or(p.pedestal_damping_n_s_per_m);
    for (i, bc) in bearings.iter().enumerate() {
        let (xgear, ygear, side) = if i < 2 {
            (t.xg1, t.yg1, 0)
        } else {
            (t.xg2, t.yg2, 1)
        };
        b.between(&format!("b{i}.shaft_x"), xgear, bc.xs, ks, cs);
        b.between(&format!("b{i}.shaft_y"), ygear, bc.ys, ks, cs);
        b.ground(&format!("b{i}.pedestal_x"), bc.xp, seat_k, seat_c);
        let seat_y = std::iter::once((bc.yp, 1.0))
            .chain(
                casing
                    .iter()
                    .zip(&cfg.casing)
                    .map(|(&c, m)| (c, -m.shape[side])),
            )
            .collect();
        b.link(&format!("b{i}.pedestal_y"), seat_y, seat_k, seat_c);
    }
}

/// The mesh: delta = r_b1 theta_1 - r_b2 theta_2 + y_1 - y_2 - e.
fn gear_mesh(gr: &GearSection, t: &Train, seed: u64) -> GearMesh {
    let alpha = gr.pressure_angle_deg.to_radians();
    let rb1 = 0.5 * gr.module_m * gr.pinion_teeth as f64 * alpha.cos();
    let rb2 = 0.5 * gr.module_m * gr.gear_teeth as f64 * alpha.cos();
    let stiffness = MeshStiffness::from_contact_ratio(
        gr.contact_ratio,
        gr.mesh_stiffness_single_n_per_m,
        gr.mesh_stiffness_double_n_per_m,
    );
    let m_eq = 1.0 / (rb1 * rb1 / gr.pinion_inertia_kg_m2 + rb2 * rb2 / gr.gear_inertia_kg_m2);
    let damping = 2.0 * gr.mesh_damping_ratio * (stiffness.mean_n_per_m() * m_eq).sqrt();
    GearMesh {
        terms: vec![(t.pinion, rb1), (t.gear, -rb2), (t.yg1, 1.0), (t.yg2, -1.0)],
        stiffness,
        damping_n_s_per_m: damping,
        ste: transmission_error(gr, seed),
        pinion_dof: t.pinion,
        gear_dof: t.gear,
        pinion_teeth: gr.pinion_teeth,
        speed_ratio: gr.pinion_teeth as f64 / gr.gear_teeth as f64,
    }
}

/// Gravity on every vertical DOF, plus the preset's static forces and torques.
fn static_forces(b: &Builder, gravity_m_s2: f64, forces: &[(usize, f64)]) -> Vec<f64> {
    let mut static_force = vec![0.0; b.dofs.len()];
    for (i, d) in b.dofs.iter().enumerate() {
        if d.kind == DofKind::Y {
            static_force[i] -= d.mass * gravity_m_s2;
        }
    }
    for &(i, f) in forces {
        static_force[i] += f;
    }
    static_force
}

/// Where each accelerometer reads: a housing's sprung mass, or the casing's modes.
fn sensor_points(
    cfg: &RigConfig,
    bearings: &[BearingContact],
    casing: &[usize],
    cross_resonance: Option<usize>,
) -> Vec<SensorPoint> {
    cfg.sensors()
        .into_iter()
        .map(|s| match s.location {
            SensorLocation::Bearing(i) => SensorPoint {
                name: s.name,
                terms: std::iter::once((bearings[i].yb, 1.0))
                    .chain(cross_resonance.map(|xb| (xb, 1.0)))
                    .collect(),
                bearing: Some(i),
            },
            SensorLocation::Casing => SensorPoint {
                name: s.name,
                terms: casing
                    .iter()
                    .zip(&cfg.casing)
                    .map(|(&dof, m)| (dof, m.shape[0]))
                    .collect(),
                bearing: None,
            },
        })
        .collect()
}

struct Builder {
    dofs: Vec<Dof>,
    links: Vec<Link>,
}

impl Builder {
    fn dof(&mut self, name: &str, kind: DofKind, mass: f64) -> usize {
        self.dofs.push(Dof {
            name: name.to_string(),
            kind,
            mass,
        });
        self.dofs.len() - 1
    }
    fn link(&mut self, name: &str, terms: Vec<(usize, f64)>, k: f64, c: f64) {
        self.links.push(Link {
            name: name.to_string(),
            terms,
            stiffness: k,
            damping: c,
        });
    }
    fn between(&mut self, name: &str, a: usize, b: usize, k: f64, c: f64) {
        self.link(name, vec![(a, 1.0), (b, -1.0)], k, c);
    }
    fn ground(&mut self, name: &str, a: usize, k: f64, c: f64) {
        self.link(name, vec![(a, 1.0)], k, c);
    }
}

/// The bearing faults (with their bearings) and the tooth faults of `[fault]` and
/// `[[faults]]`.
pub(super) fn faults_of(
    cfg: &RigConfig,
    geometry: &BearingGeometry,
) -> (Vec<(usize, BearingFault)>, Vec<ToothFault>) {
    let all = || std::iter::once(&cfg.fault).chain(&cfg.faults);
    // the bench's bearing carries its radial load and the shaft's weight (a footprint is
    // for the bench only, validated); its most loaded ball: Stribeck's, or with a preload
    // every ball pressed in
    let ball_load = crate::rig::bearing::bench_max_ball_load_n(cfg);
    let bearing = all()
        .filter_map(|f| {
            BearingFault::from_config(f, geometry, cfg.seed, ball_load).map(|b| (f.bearing, b))
        })
        .collect();
    let tooth = all()
        .filter_map(|f| ToothFault::from_config(f, &cfg.gear))
        .collect();
    (bearing, tooth)
}

/// The static transmission error the gear section describes; the teeth's variation from
/// its own stream of `seed`, the pinion's teeth drawn first.
fn transmission_error(gr: &crate::config::GearSection, seed: u64) -> TransmissionError {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(crate::rig::streams::STREAM_TEETH);
    let var = gr.ste_tooth_variation;
    let pinion_tooth_deviation = ToothDeviation::random(gr.pinion_teeth, var, &mut rng);
    let gear_tooth_deviation = ToothDeviation::random(gr.gear_teeth, var, &mut rng);
    TransmissionError {
        mesh_harmonics_m: gr.ste_mesh_m.clone(),
        pinion_runout_m: gr.ste_pinion_runout_m,
        gear_runout_m: gr.ste_gear_runout_m,
        pinion_teeth: gr.pinion_teeth,
        pinion_modulation: gr.ste_pinion_modulation,
        gear_modulation: gr.ste_gear_modulation,
        pinion_tooth_deviation,
        gear_tooth_deviation,
    }
}

/// Adds the five DOF of a bearing/pedestal block and its internal links; returns the contact.
fn add_bearing(b: &mut Builder, cfg: &RigConfig, i: usize) -> BearingContact {
    let p = &cfg.bearing;
    let xs = b.dof(&format!("b{i}.x_s"), DofKind::X, p.shaft_mass_kg);
    let ys = b.dof(&format!("b{i}.y_s"), DofKind::Y, p.shaft_mass_kg);
    let xp = b.dof(&format!("b{i}.x_p"), DofKind::X, p.pedestal_mass_kg);
    let yp = b.dof(&format!("b{i}.y_p"), DofKind::Y, p.pedestal_mass_kg);
    let yb = b.dof(&format!("b{i}.y_b"), DofKind::Y, p.resonance_mass_kg);
    let w = 2.0 * PI * p.resonance_frequency_hz;
    b.between(
        &format!("b{i}.resonance"),
        yb,
        yp,
        p.resonance_mass_kg * w * w,
        2.0 * p.resonance_damping_ratio * p.resonance_mass_kg * w,
    );
    BearingContact {
        name: format!("bearing {i}"),
        xs,
        ys,
        xp,
        yp,
        yb,
        geometry: BearingGeometry::from_config(&cfg.bearing),
        hertz_n_per_m1_5: p.hertz_constant_n_per_m1_5,
        // a preload takes up the clearance (validated: one of them is 0)
        clearance_m: if p.preload_m > 0.0 {
            -p.preload_m
        } else {
            p.clearance_m
        },
    }
}
