//! The rig model against analytic cases and the paper's published behaviour.

mod common;
use common::*;
use rigsim::config::{FaultKind, Preset, RigConfig};
use rigsim::dsp::Plans;
use rigsim::dsp::envelope::{bandpass_fft, squared_envelope_spectrum};
use rigsim::rig::{BearingGeometry, Model, Rig, statics};

fn bench_config() -> RigConfig {
    let mut c = RigConfig::default();
    c.rig.preset = Preset::BearingBench;
    c.fault.bearing = 0;
    c.daq.sensor_bearing = 0;
    c
}

/// Independent quasi-static solution of the bench at t = 0 (ball 0 at angle 0, so a ball
/// sits at 270 deg and the problem is symmetric about y: x = 0). The shaft's support k_s is
/// unstressed at the equilibrium, so the bearing carries the radial load and the shaft's
/// weight. Unknown u = y_s - y_p:
///   shaft:     0 = -f_y(u) - m_s g - W
/// with f_y(u) = sum_j k_b (u sin(phi_j) - c)^1.5 sin(phi_j) over loaded balls.
fn bench_quasi_static(cfg: &RigConfig) -> f64 {
    let b = &cfg.bearing;
    let g = cfg.rig.gravity_m_s2;
    let w = cfg.rig.bench_radial_load_n;
    let fy = |u: f64| -> f64 {
        (0..b.balls)
            .map(|j| {
                let phi = 2.0 * std::f64::consts::PI * j as f64 / b.balls as f64;
                let d = u * phi.sin() - b.clearance_m;
                if d > 0.0 {
                    b.hertz_constant_n_per_m1_5 * d.powf(1.5) * phi.sin()
                } else {
                    0.0
                }
            })
            .sum()
    };
    let resid = |u: f64| fy(u) + b.shaft_mass_kg * g + w;
    let (mut lo, mut hi) = (-1e-3, 0.0);
    assert!(resid(lo) * resid(hi) < 0.0, "bracket");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (resid(mid) > 0.0) == (resid(lo) > 0.0) {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn bench_statics_match_the_quasi_static_hertz_solution() {
    // 20 um: more than the balls' deflection under the load (about 5 um), so that a first
    // guess without the gap leaves every ball short of the race
    for clearance in [0.0, 5e-6, 20e-6] {
        let mut cfg = bench_config();
        cfg.bearing.clearance_m = clearance;
        cfg.bearing.slip_percent = 0.0;
        let u = bench_quasi_static(&cfg);
        let model = Model::from_config(&cfg);
        let b = &model.bearings[0];
        let (ys, yp) = (b.ys, b.yp);
        let mut rig = Rig::new(model.clone(), 1.0 / 192_000.0, 0.0, 1).unwrap();
        let q0 = rig.q_static().to_vec();
        // Newton solution of the full model at t = 0: same equations, tight tolerance
        assert!(
            ((q0[ys] - q0[yp]) - u).abs() < 1e-6 * u.abs(),
            "static {} vs {}",
            q0[ys] - q0[yp],
            u
        );
        // the bearing carries the stated radial load and the shaft's weight (the shaft's
        // support is unstressed at the equilibrium): the contact force on the shaft
        let mut f = vec![0.0; model.n()];
        let v = vec![0.0; model.n()];
        model.add_nonlinear_forces(0.0, &q0, &v, rig.balls(), &mut f);
        let carried = f[ys];
        let load = cfg.rig.bench_radial_load_n + cfg.bearing.shaft_mass_kg * cfg.rig.gravity_m_s2;
        assert!(
            (carried - load).abs() < 1e-6 * load,
            "the bearing carries {carried} N of {load} N"
        );
        // settled dynamic response: the balls turn, the mean deflection stays within 2 %
        // (the load is shared by 3-4 balls, so the deflection ripples with the ball passes)
        let mut acc = 0.0;
        let steps = 40_000;
        for _ in 0..steps {
            rig.step();
            let q = rig.displacements();
            acc += q[ys] - q[yp];
        }
        let mean = acc / steps as f64;
        assert!(
            ((mean - u) / u).abs() < 0.02,
            "clearance {clearance}: dynamic mean {mean} vs {u}"
        );
    }
}

#[test]
fn gearbox_bearings_carry_the_mesh_force_and_the_weights() {
    // At the default load and at light ones, where the static transmission error (several
    // micrometres) exceeds the teeth's deflection under the load (0.7 um at 10 N m) and a
    // first guess that ignores it leaves the teeth apart; and with a radial clearance (a
    // normal-clearance 1205 has 10-20 um), which a first guess without it leaves open.
    for (load_nm, clearance_m, seed) in [
        (100.0, 0.0, 1),
        (40.0, 0.0, 7411),
        (10.0, 0.0, 7412),
        (1.0, 0.0, 7413),
        (100.0, 20e-6, 7414),
        (20.0, 10e-6, 7415),
    ] {
        let mut cfg = RigConfig::default();
        cfg.rig.load_torque_nm = load_nm;
        cfg.bearing.clearance_m = clearance_m;
        let model = Model::from_config(&cfg);
        let rig = Rig::new(model.clone(), 1.0 / 192_000.0, 0.0, seed)
            .unwrap_or_else(|e| panic!("{load_nm} N m: {e}"));
        let q = rig.q_static();
        let g = cfg.rig.gravity_m_s2;
        let rb = 0.5
            * cfg.gear.module_m
            * cfg.gear.pinion_teeth as f64
            * cfg.gear.pressure_angle_deg.to_radians().cos();
        let mesh = cfg.rig.load_torque_nm / rb;
        // vertical reaction of the pedestals (springs to the casing) of each shaft
        let reaction = |bs: &[usize]| -> f64 {
            bs.iter()
                .map(|&i| {
                    let b = &model.bearings[i];
                    cfg.bearing.pedestal_stiffness_n_per_m
                        * (q[b.yp]
                            - q[model.dof("casing.mode1").unwrap()] * cfg.casing[0].shape[i / 2]
                            - q[model.dof("casing.mode2").unwrap()] * cfg.casing[1].shape[i / 2])
                })
                .sum()
        };
        let b = &cfg.bearing;
        let per_bearing = (b.shaft_mass_kg + b.pedestal_mass_kg + b.resonance_mass_kg) * g;
        // pinion pushed down by the mesh force, gear pushed up
        let pinion = -(mesh + cfg.gear.pinion_mass_kg * g + 2.0 * per_bearing);
        let gear = mesh - cfg.gear.gear_mass_kg * g - 2.0 * per_bearing;
        let (rp, rg) = (reaction(&[0, 1]), reaction(&[2, 3]));
        // the solve stops at a residual of 1e-9 of the loads; 1e-3 of the shaft's whole load
        // (the gear's net reaction passes through zero near 10 N m) leaves room for the
        // casing modes' share
        let whole = mesh + cfg.gear.gear_mass_kg * g + 2.0 * per_bearing;
        assert!(
            (rp - pinion).abs() < 1e-3 * pinion.abs(),
            "{load_nm} N m: {rp} vs {pinion}"
        );
        assert!(
            (rg - gear).abs() < 1e-3 * whole,
            "{load_nm} N m: {rg} vs {gear}"
        );
    }
}

#[test]
fn linearized_modes_hold_the_sprung_masses_and_the_mesh_mode() {
    let cfg = RigConfig::default();
    let model = Model::from_config(&cfg);
    let rig = Rig::new(model.clone(), 1.0 / 192_000.0, 0.0, 1).unwrap();
    let (freqs, shapes) = statics::natural_frequencies(&model, 0.0, rig.q_static(), rig.balls());
    assert_eq!(freqs.len(), 34);
    // m_r on k_r riding on the pedestal m_p: f = f_r sqrt(1 + m_r / m_p); the pedestal's other
    // springs are 10x or more softer than k_r, so the four sprung-mass modes sit there to 0.5 %
    let b = &cfg.bearing;
    let f_sprung =
        b.resonance_frequency_hz * (1.0 + b.resonance_mass_kg / b.pedestal_mass_kg).sqrt();
    let near: Vec<f64> = freqs
        .iter()
        .cloned()
        .filter(|f| (f / f_sprung - 1.0).abs() < 0.005)
        .collect();
    assert_eq!(
        near.len(),
        4,
        "sprung-mass modes {near:?} (expected 4 near {f_sprung} Hz), all {freqs:?}"
    );
    // The mode that strains the mesh most: by first-order eigenvalue perturbation,
    // d(omega^2)/d(k_m) = (g . phi)^2 for a mass-normalized mode phi and the mesh deflection
    // vector g. Raising the mesh stiffness by 1 % must move that mode by exactly this amount
    // (to 2 %, the second-order remainder), which shows the stiffness acts where the mesh is.
    let mesh = model.mesh.as_ref().unwrap();
    // the stiffness in force at t = 0 (the table value at the pinion's static angle)
    let theta = rig.q_static()[mesh.pinion_dof];
    let km = mesh
        .stiffness
        .at_phase(mesh.pinion_teeth as f64 * theta / (2.0 * std::f64::consts::PI));
    let strain = |c: usize| -> f64 { mesh.terms.iter().map(|&(i, a)| a * shapes[(i, c)]).sum() };
    let w2 = |f: f64| (2.0 * std::f64::consts::PI * f).powi(2);
    let c = (0..34)
        .max_by(|&a, &b| {
            (km * strain(a).powi(2) / w2(freqs[a]))
                .total_cmp(&(km * strain(b).powi(2) / w2(freqs[b])))
        })
        .unwrap();
    let frac = km * strain(c).powi(2) / w2(freqs[c]);
    assert!(
        frac > 0.3,
        "the mesh mode holds most of its strain energy in the mesh: {frac}"
    );
    let mut stiffer = cfg.clone();
    stiffer.gear.mesh_stiffness_single_n_per_m *= 1.01;
    stiffer.gear.mesh_stiffness_double_n_per_m *= 1.01;
    let m2 = Model::from_config(&stiffer);
    let rig2 = Rig::new(m2.clone(), 1.0 / 192_000.0, 0.0, 1).unwrap();
    let (f2, _) = statics::natural_frequencies(&m2, 0.0, rig2.q_static(), rig2.balls());
    let predicted = w2(freqs[c]) + 0.01 * km * strain(c).powi(2);
    let moved = f2
        .iter()
        .map(|&f| w2(f))
        .min_by(|a, b| (a - predicted).abs().total_cmp(&(b - predicted).abs()))
        .unwrap();
    let expect = predicted - w2(freqs[c]);
    assert!(
        ((moved - w2(freqs[c])) - expect).abs() < 0.02 * expect,
        "mesh mode at {} Hz moved by {} instead of {expect}",
        freqs[c],
        moved - w2(freqs[c])
    );
}

#[test]
fn good_bearing_spectrum_carries_the_gear_mesh_harmonics() {
    let cfg = config(FaultKind::None, 11);
    let (_, x) = signal(&cfg, 2.0);
    let fs = cfg.daq.sample_rate_hz;
    let nfft = 16384;
    let psd = rigsim::dsp::spectrum::welch_psd(&mut Plans::new(), &x, fs, nfft);
    let df = fs / nfft as f64;
    let gmf = cfg.gear.pinion_teeth as f64 * cfg.rig.shaft_speed_hz;
    for h in 1..=6 {
        let f = gmf * h as f64;
        let k = (f / df).round() as usize;
        let peak = psd[k - 2..=k + 2].iter().cloned().fold(0.0, f64::max);
        let local = median(&psd[k - 60..k + 60]);
        assert!(
            peak > 8.0 * local,
            "GMF harmonic {h}: {peak:e} vs local {local:e}"
        );
    }
}

/// SES of the signal band-passed above the gear-dominated range, as the paper's envelope
/// analysis does; returns the spectrum and its length.
fn ses_of(x: &[f64], fs: f64) -> Vec<f64> {
    let p = &mut Plans::new();
    let banded = bandpass_fft(p, x, fs, 6_000.0, 22_000.0);
    squared_envelope_spectrum(p, &banded)
}

#[test]
fn localized_faults_show_their_ball_pass_frequency_in_the_envelope() {
    let fs = 48_000.0;
    let secs = 3.0;
    let n = (fs * secs) as usize;
    let good = ses_of(&signal(&config(FaultKind::None, 21), secs).0, fs);
    let inner = ses_of(&signal(&config(FaultKind::InnerLocalized, 21), secs).0, fs);
    let outer = ses_of(&signal(&config(FaultKind::OuterLocalized, 21), secs).0, fs);
    // bins are 1/3 Hz; slip jitter smears the lines by ~1 %, so look +-1 Hz around them.
    // "Well above the median": 10x for the fault lines; the good bearing stays below 4x.
    let r = |s: &[f64], f: f64| ses_peak_ratio(s, fs, n, f, 1.0);
    let cfg = RigConfig::default();
    let shaft = cfg.rig.shaft_speed_hz;
    let o = BearingGeometry::from_config(&cfg.bearing)
        .orders()
        .at(shaft);
    let (bpfi, bpfo) = (o.bpfi, o.bpfo);
    assert!(r(&inner, bpfi) > 10.0, "inner BPFI {}", r(&inner, bpfi));
    assert!(
        r(&inner, bpfi - shaft) > 4.0 && r(&inner, bpfi + shaft) > 4.0,
        "shaft sidebands {} {}",
        r(&inner, bpfi - shaft),
        r(&inner, bpfi + shaft)
    );
    assert!(r(&outer, bpfo) > 10.0, "outer BPFO {}", r(&outer, bpfo));
    assert!(
        r(&good, bpfi) < 4.0 && r(&good, bpfo) < 4.0,
        "good {} {}",
        r(&good, bpfi),
        r(&good, bpfo)
    );
    assert!(
        r(&outer, bpfi) < 4.0,
        "outer shows no BPFI {}",
        r(&outer, bpfi)
    );
}

#[test]
fn extended_fault_is_not_impulsive_but_modulated_at_the_shaft_speed() {
    let fs = 48_000.0;
    let secs = 2.0;
    let n = (fs * secs) as usize;
    let (_, good) = signal(&config(FaultKind::None, 31), secs);
    let (_, ext) = signal(&config(FaultKind::InnerExtended, 31), secs);
    let (_, loc) = signal(&config(FaultKind::InnerLocalized, 31), secs);
    // the bearing part: the faulty rig minus the good rig with the same seed (same slip, same
    // gears), noise-free
    let part = |x: &[f64]| -> Vec<f64> { x.iter().zip(&good).map(|(a, b)| a - b).collect() };
    let (pe, pl) = (part(&ext), part(&loc));
    // 10 ms windows: shorter than the 100 ms modulation, longer than a ball pass; a Gaussian
    // signal gives 3 (+- ~0.1 over 200 windows), impulses far more
    let (ke, kl) = (local_kurtosis(&pe, 480), local_kurtosis(&pl, 480));
    assert!(ke < 4.5, "extended bearing part local kurtosis {ke}");
    assert!(kl > 5.0, "localized bearing part local kurtosis {kl}");
    let ses = squared_envelope_spectrum(&mut Plans::new(), &pe);
    let r = ses_peak_ratio(&ses, fs, n, 10.0, 0.6);
    assert!(r > 10.0, "power modulation at the shaft speed: {r}");
}

fn clean(cfg: &RigConfig, substeps: u32, secs: f64) -> Vec<f64> {
    let mut c = cfg.clone();
    c.daq.substeps = substeps;
    signal(&c, secs).1
}

fn rel_rms_change(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    rigsim::dsp::stats::rms(&d) / rigsim::dsp::stats::rms(a)
}

#[test]
fn halving_the_step_changes_the_output_little() {
    // The target: 1 % rms of the noise-free 48 kHz output, for every fault kind, from
    // the default step (2 per sample, refined at impacts) to half of it.
    // Measured (0.3 s, seed 41): good 0.04 %, inner spall 0.09 %, outer spall 0.06 %,
    // extended 0.4 %.
    // The extended fault's floor all in steps (roughness_step_fraction 1, a 20 um cavity
    // whose floor the balls ride): its edges take the step down to dt/8 in runs; 0.28-0.30 %
    // on tuning seeds 6902/6903/6905.
    let stepped = |mut c: RigConfig| {
        c.fault.bucket_depth_m = 20e-6;
        c.fault.roughness_step_fraction = 1.0;
        c
    };
    for (kind, cfg) in [
        (FaultKind::None, config(FaultKind::None, 41)),
        (
            FaultKind::InnerLocalized,
            config(FaultKind::InnerLocalized, 41),
        ),
        (
            FaultKind::OuterLocalized,
            config(FaultKind::OuterLocalized, 41),
        ),
        (
            FaultKind::InnerExtended,
            config(FaultKind::InnerExtended, 41),
        ),
        (
            FaultKind::InnerExtended,
            stepped(config(FaultKind::InnerExtended, 41)),
        ),
    ] {
        let base = cfg.daq.substeps;
        let e = rel_rms_change(&clean(&cfg, 2 * base, 0.3), &clean(&cfg, base, 0.3));
        assert!(
            e < 0.01,
            "{} (floor steps {}): halving the step changed the output by {e}",
            kind.as_str(),
            cfg.fault.roughness_step_fraction
        );
    }
}

#[test]
fn two_steps_taken_as_one_change_the_output_less_than_the_step_error() {
    // Where the forces allow, the rig takes two steps as one and reads the first's end from
    // the exact flow in between. Against every step on its own, the noise-free output may
    // differ by at most half the 1 % budget of halving the step; measured on tuning seeds
    // 6902/6905: 0.04-0.05 % (good, localized faults, crack), 6902/6903/6905: 0.20-0.25 %
    // (extended: its cavity in the load zone takes the contacts far from their
    // linearization, where pairs are refused only beyond 3.5 times the static load). The
    // tacho is the same instant either way. The extended fault also begins a third of the
    // way in, where the rig is linearized again with it. And a 20 um cavity with its floor
    // all in steps (roughness_step_fraction 1), whose edges the balls strike: 0.28-0.30 %
    // on tuning seeds 6902/6903/6905.
    for (kind, onset_s, floor_steps) in [
        (FaultKind::None, 0.0, false),
        (FaultKind::InnerLocalized, 0.0, false),
        (FaultKind::OuterLocalized, 0.0, false),
        (FaultKind::InnerExtended, 0.0, false),
        (FaultKind::InnerExtended, 0.1, false),
        (FaultKind::InnerExtended, 0.0, true),
        (FaultKind::ToothCrack, 0.0, false),
    ] {
        let mut cfg = config(kind, 7303);
        cfg.fault.onset_s = onset_s;
        if floor_steps {
            cfg.fault.bucket_depth_m = 20e-6;
            cfg.fault.roughness_step_fraction = 1.0;
        }
        let label = match (floor_steps, onset_s > 0.0) {
            (true, _) => format!("{}, its floor in steps", kind.as_str()),
            (false, true) => format!("{}, from {onset_s} s", kind.as_str()),
            (false, false) => kind.as_str().to_string(),
        };
        let n = (0.3 * cfg.daq.sample_rate_hz) as usize;
        let run = |mut d: rigsim::daq::Daq| {
            let (mut x, mut p) = (Vec::new(), Vec::new());
            while x.len() < n {
                let b = d.next_block().unwrap_or_else(|e| panic!("{e}"));
                x.extend(b.channels[0].clean.iter().map(|&v| v as f64));
                p.extend(b.tacho_positions);
            }
            let levels = d.rig().steps_at_level().to_vec();
            (x, p, levels)
        };
        let (paired, p1, levels) =
            run(rigsim::daq::Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}")));
        let (single, p2, single_levels) =
            run(rigsim::daq::Daq::without_step_pairs(&cfg).unwrap_or_else(|e| panic!("{e}")));
        let e = rel_rms_change(&single, &paired);
        assert!(e < 0.005, "{label}: pairing changed the output by {e}");
        // pairs were taken (most steps: a good rig pairs 90 % of them), and never without
        assert!(
            levels[0] as f64 * 2.0 > 0.5 * (levels[0] * 2 + levels[1]) as f64,
            "{label}: steps per level {levels:?}"
        );
        assert_eq!(single_levels[0], 0, "{label}");
        assert_eq!(p1.len(), p2.len(), "{label}");
        for (a, b) in p1.iter().zip(&p2) {
            assert!((a - b).abs() < 1e-3, "{label}: pulse {a} vs {b}");
        }
    }
}

/// (clean accel, tacho pulse positions) of the first `n` samples at `substeps`.
fn clean_and_tacho(substeps: u32, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut cfg = config(FaultKind::InnerLocalized, 41);
    cfg.daq.substeps = substeps;
    let mut d = rigsim::daq::Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let (mut x, mut p) = (Vec::new(), Vec::new());
    while x.len() < n {
        let b = d.next_block().unwrap_or_else(|e| panic!("{e}"));
        x.extend(b.channels[0].clean.iter().map(|&v| v as f64));
        p.extend(b.tacho_positions);
    }
    x.truncate(n);
    (x, p)
}

#[test]
fn accel_and_tacho_share_sample_zero_for_every_substep_count() {
    // With one step per sample the accel is sampled without a filter: sample k is the sprung
    // mass at t = k / fs, the time base of the tacho positions. With more steps the centred
    // anti-alias filter must not delay it: the lag of best correlation with the unfiltered
    // run is 0, and the impacts of a spall make a wrong lag obvious (one sample of lag
    // drops the correlation of these 10 kHz-wide impulses far below its peak).
    let n = 24_000;
    let (x1, p1) = clean_and_tacho(1, n);
    for s in [2, 3, 4] {
        let (xs, ps) = clean_and_tacho(s, n);
        let corr = |lag: i64| -> f64 {
            let (mut xy, mut xx, mut yy) = (0.0, 0.0, 0.0);
            for k in 100..n - 100 {
                let (a, b) = (x1[k], xs[(k as i64 + lag) as usize]);
                xy += a * b;
                xx += a * a;
                yy += b * b;
            }
            xy / (xx * yy).sqrt()
        };
        let (best, c) = (-30..=30)
            .map(|l| (l, corr(l)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((i64::MAX, 0.0));
        assert_eq!(best, 0, "substeps {s}: accel lags by {best} samples");
        // the filtered and unfiltered runs differ only above 20 kHz and by the step size
        assert!(c > 0.95, "substeps {s}: correlation {c}");
        // the tacho is the same instant whatever the step: the pulses agree to 1e-3 sample
        // (the shaft turns 1.3e-3 rad per sample; interpolating its angle linearly within a
        // step is exact for the nominal rotation)
        assert_eq!(ps.len(), p1.len(), "substeps {s}");
        for (a, b) in p1.iter().zip(&ps) {
            assert!((a - b).abs() < 1e-3, "substeps {s}: pulse at {a} vs {b}");
        }
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_signal() {
    let cfg = config(FaultKind::InnerExtended, 5);
    let (a, ca) = signal(&cfg, 0.2);
    let (b, cb) = signal(&cfg, 0.2);
    assert_eq!(a, b);
    assert_eq!(ca, cb);
    let (c, cc) = signal(&config(FaultKind::InnerExtended, 6), 0.2);
    assert_ne!(ca, cc, "another seed must give another roughness and slip");
    assert_ne!(a, c);
    // the roughness itself differs
    let m5 = Model::from_config(&cfg);
    let m6 = Model::from_config(&config(FaultKind::InnerExtended, 6));
    let rough = |m: &Model| match &m.faults[0].1.shape {
        rigsim::rig::fault::FaultShape::Extended(e) => e.roughness_m.clone(),
        _ => unreachable!(),
    };
    assert_ne!(rough(&m5), rough(&m6));
}

#[test]
fn noise_is_set_by_the_snr_and_tacho_pulses_come_once_per_revolution() {
    let cfg = config(FaultKind::None, 7);
    let mut d = rigsim::daq::Daq::new(&cfg).unwrap();
    let mut noise = Vec::new();
    let mut pulses = Vec::new();
    let mut sig = Vec::new();
    for _ in 0..20 {
        let b = d.next_block().unwrap_or_else(|e| panic!("{e}"));
        let ch = &b.channels[0];
        assert_eq!(ch.samples.len(), 4800);
        noise.extend(
            ch.samples
                .iter()
                .zip(&ch.clean)
                .map(|(a, c)| (a - c) as f64),
        );
        sig.extend(ch.clean.iter().map(|&c| c as f64));
        pulses.extend(b.tacho_positions.iter().cloned());
    }
    let snr = 10.0 * (d.warmup_signal_power(0) / rigsim::dsp::stats::rms(&noise).powi(2)).log10();
    // the noise's power over 2 s of pink noise from 5 Hz spreads by 0.19 dB from seed to
    // seed (200 seeds): within 3 of those
    assert!((snr - 12.0).abs() < 0.6, "SNR {snr} dB");
    // 2 s at 10 Hz: 20 pulses, 4800 samples apart (torsional vibration moves them by far
    // less than a sample)
    assert!(
        pulses.len() == 20 || pulses.len() == 19,
        "{} pulses",
        pulses.len()
    );
    for w in pulses.windows(2) {
        assert!(
            (w[1] - w[0] - 4800.0).abs() < 0.5,
            "spacing {}",
            w[1] - w[0]
        );
    }
}

#[test]
fn a_second_accelerometer_is_a_config_change_and_hears_its_own_bearing_best() {
    // an inner-race spall on bearing 2, sensors on bearings 1 (the default) and 2
    let mut one = config(FaultKind::InnerLocalized, 9402);
    one.fault.bearing = 2;
    let mut two = one.clone();
    two.sensor.push(rigsim::config::SensorSection {
        name: "bearing2".into(),
        location: "bearing2".into(),
        frame_id: "bearing2_accel".into(),
    });
    two.validate().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        rigsim::stream::accel_topics(&two, "/rig"),
        ["/rig/accel", "/rig/accel/bearing2"]
    );
    let run = |cfg: &RigConfig| {
        let mut d = rigsim::daq::Daq::new(cfg).unwrap_or_else(|e| panic!("{e}"));
        let mut ch: Vec<(Vec<f64>, Vec<f64>)> = vec![Default::default(); d.channels()];
        for _ in 0..30 {
            let b = d.next_block().unwrap_or_else(|e| panic!("{e}"));
            for (c, blk) in ch.iter_mut().zip(&b.channels) {
                c.0.extend(blk.samples.iter().map(|&v| v as f64));
                c.1.extend(blk.clean.iter().map(|&v| v as f64));
            }
        }
        ch
    };
    let (a, b) = (run(&one), run(&two));
    assert_eq!((a.len(), b.len()), (1, 2));
    // the first channel's noise is its own: the same with and without the second sensor
    let noise = |c: &(Vec<f64>, Vec<f64>)| -> Vec<f64> {
        c.0.iter().zip(&c.1).map(|(x, y)| x - y).collect()
    };
    let (na, nb) = (noise(&a[0]), noise(&b[0]));
    let worst = na
        .iter()
        .zip(&nb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // f32 rounding of signal + noise and of the signal alone: ~1e-6 of the signal level
    assert!(worst < 1e-4, "noise of channel 0 changed by {worst}");
    assert!(rigsim::dsp::stats::rms(&noise(&b[1])) > 0.0);
    // the faulty bearing's own housing carries the stronger BPFI line
    let fs = 48_000.0;
    let shaft = one.rig.shaft_speed_hz;
    let bpfi = BearingGeometry::from_config(&one.bearing)
        .orders()
        .at(shaft)
        .bpfi;
    // +-0.5 Hz: the line's peak (slip smears its skirt over ~1 %), not the 7th shaft order
    // 1.2 Hz below it, which the meshing's tooth-to-tooth variation puts in every envelope
    let r = |x: &[f64]| ses_peak_ratio(&ses_of(x, fs), fs, x.len(), bpfi, 0.5);
    let (far, near) = (r(&b[0].1), r(&b[1].1));
    assert!(
        near > far && near > 10.0,
        "BPFI at bearing 1 {far}, at bearing 2 {near}"
    );
}

/// The meshing is modulated at the shaft rate (each gear's eccentricity and the
/// tooth-to-tooth variation): the mesh harmonics at the sensor carry first-order sidebands
/// clearly above the floor, at the level of a healthy gear's, and without the modulation
/// they are nearly absent.
#[test]
fn the_mesh_harmonics_carry_shaft_rate_sidebands() {
    let fs = 48_000.0;
    let secs = 4.0;
    let sidebands_db = |cfg: &RigConfig| -> Vec<f64> {
        let (_, clean) = signal(cfg, secs);
        let n = clean.len();
        // one Hann segment of the whole record: bins of 0.25 Hz
        let psd = rigsim::dsp::spectrum::welch_psd(&mut Plans::new(), &clean, fs, n);
        // the strongest of +-2 bins (the speed control lets the lines wander a little)
        let line = |f: f64| {
            let i = (f * n as f64 / fs).round() as usize;
            psd[i - 2..=i + 2].iter().cloned().fold(0.0, f64::max)
        };
        let (mesh, shaft) = (320.0, cfg.rig.shaft_speed_hz);
        // the 1st, 2nd, 4th and 5th harmonics: the 3rd is weak at this sensor
        [1.0, 2.0, 4.0, 5.0]
            .iter()
            .map(|h| {
                let c = line(h * mesh);
                let sb = 0.5 * (line(h * mesh - shaft) + line(h * mesh + shaft));
                10.0 * (sb / c).log10()
            })
            .collect()
    };
    let cfg = config(FaultKind::None, 7301);
    let mut flat = cfg.clone();
    flat.gear.ste_pinion_modulation = 0.0;
    flat.gear.ste_gear_modulation = 0.0;
    flat.gear.ste_tooth_variation = 0.0;
    let (on, off) = (sidebands_db(&cfg), sidebands_db(&flat));
    for (h, (a, b)) in on.iter().zip(&off).enumerate() {
        // -40..-15 dB: visible beside every harmonic (a good gear's sidebands are low but
        // there, SER well below 1: Hanna et al. 2011); without modulation they sit 25 dB
        // lower (the model's mesh alone gave -52..-86 dB)
        assert!(
            (-40.0..-15.0).contains(a),
            "harmonic {h}: {a:.1} dB ({on:?})"
        );
        assert!(
            *b < a - 15.0,
            "harmonic {h}: {b:.1} dB without modulation ({off:?})"
        );
    }
}

/// A spall with square edges (edge fractions 0: the ball drops in and meets the far wall at
/// once) is simulated like any other: finite, impulsive, its BPFI in the envelope.
#[test]
fn a_spall_with_square_edges_is_a_true_step_and_still_a_spall() {
    let mut cfg = config(FaultKind::InnerLocalized, 7302);
    cfg.fault.edge_fraction = 0.0;
    cfg.fault.exit_edge_fraction = 0.0;
    cfg.validate().unwrap_or_else(|e| panic!("{e}"));
    let fs = 48_000.0;
    let (x, clean) = signal(&cfg, 3.0);
    assert!(clean.iter().all(|v| v.is_finite()));
    // impulsive: mean kurtosis of 10 ms windows of the clean signal above 4 (Gaussian 3;
    // measured 4.6 on this seed, as for the default smooth entry; each is a mean of 300
    // windows, so it varies little)
    let k = local_kurtosis(&clean, 480);
    assert!(k > 4.0, "local kurtosis {k}");
    let bpfi = BearingGeometry::from_config(&cfg.bearing)
        .orders()
        .at(cfg.rig.shaft_speed_hz)
        .bpfi;
    // the line's peak, +-0.5 Hz (see the two-sensor test), well above the median
    let r = ses_peak_ratio(&ses_of(&x, fs), fs, x.len(), bpfi, 0.5);
    assert!(r > 10.0, "BPFI {r}");
}

/// The extended fault's stepped floor (`fault.roughness_step_fraction`): the balls strike
/// the asperities' edges, which rings the resonances, while the cavity's slow load
/// modulation, the floor's low-frequency content, stays as it was.
#[test]
fn a_stepped_cavity_floor_rings_the_resonances_and_leaves_the_low_band() {
    let mut cfg = config(FaultKind::InnerExtended, 7311);
    cfg.fault.bucket_depth_m = 40e-6;
    let fs = cfg.daq.sample_rate_hz;
    let (_, smooth) = signal(&cfg, 1.0);
    cfg.fault.roughness_step_fraction = 0.1;
    cfg.validate().unwrap_or_else(|e| panic!("{e}"));
    let (_, stepped) = signal(&cfg, 1.0);
    let mut plans = Plans::new();
    let (ps, px) = (
        rigsim::dsp::spectrum::welch_psd(&mut plans, &smooth, fs, 1024),
        rigsim::dsp::spectrum::welch_psd(&mut plans, &stepped, fs, 1024),
    );
    let df = fs / 1024.0;
    let band_db = |lo: f64, hi: f64| {
        let sum = |p: &[f64]| -> f64 {
            let k = (lo / df) as usize..(hi / df) as usize;
            p[k].iter().sum()
        };
        10.0 * (sum(&px) / sum(&ps)).log10()
    };
    // measured on tuning seeds 6902/6903/6905/6906 (1 s, noise-free): 12-20 kHz +8.5 to
    // +10.6 dB, 0.2-2 kHz -0.6 to 0.0 dB; the bounds leave half the rise and three times
    // the low band's spread
    let (high, low) = (band_db(12_000.0, 20_000.0), band_db(200.0, 2_000.0));
    assert!(high > 4.0, "12-20 kHz {high} dB");
    assert!(low.abs() < 2.0, "0.2-2 kHz {low} dB");
}

#[test]
fn an_inner_spall_strikes_hardest_in_the_load_zone() {
    // The paper (C1): the inner-race spall's impulses are modulated by the load zone, "with
    // the maximum being centred in the load zone". Each ball pass's largest |a| of the
    // bearing part (faulty minus good rig, same seed, noise-free) is binned by where the
    // spall then is, relative to the direction the static load pushes the shaft into
    // bearing 1 (the load zone's centre).
    let cfg = config(FaultKind::InnerLocalized, 7311);
    let fs = cfg.daq.sample_rate_hz;
    let secs = 3.0;
    let (_, good) = signal(&config(FaultKind::None, 7311), secs);
    let (_, faulty) = signal(&cfg, secs);
    let part: Vec<f64> = faulty.iter().zip(&good).map(|(a, b)| a - b).collect();
    let daq = rigsim::daq::Daq::new(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let model = daq.rig().model();
    let b = &model.bearings[cfg.fault.bearing];
    let layout = model.force_layout();
    let q = daq.rig().q_static();
    let zeros = vec![0.0; q.len()];
    let o = 2 * cfg.fault.bearing;
    let (dx, dy) = (
        layout.observations[o].value(q, &zeros),
        layout.observations[o + 1].value(q, &zeros),
    );
    let load_rad = dy.atan2(dx);
    let spall_half_rad = 0.5
        * rigsim::rig::fault::chord_angle_rad(
            cfg.fault.spall_width_m,
            b.geometry.inner_race_radius_m(),
        );
    let speed_hz = cfg.rig.shaft_speed_hz;
    let pass = (fs / (b.geometry.orders().bpfi * speed_hz)) as usize;
    // six sectors of 60 degrees, sector 0 centred on the load zone, 3 opposite it
    let (mut sum, mut n) = ([0.0f64; 6], [0usize; 6]);
    // the first 0.2 s settle
    let skip = (0.2 * fs) as usize;
    for (wi, w) in part[skip..].chunks_exact(pass).enumerate() {
        let (k, peak) = w
            .iter()
            .enumerate()
            .map(|(k, x)| (k, x.abs()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let t = (skip + wi * pass + k) as f64 / fs;
        let spall = cfg.fault.position_deg.to_radians()
            + model.kinematics.shaft_angle_rad(t)
            + spall_half_rad;
        let rel = (spall - load_rad + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        let sector = ((rel / (std::f64::consts::PI / 3.0)).round() as i64).rem_euclid(6) as usize;
        sum[sector] += peak;
        n[sector] += 1;
    }
    let mean: Vec<f64> = sum
        .iter()
        .zip(&n)
        .map(|(s, &c)| s / c.max(1) as f64)
        .collect();
    let centre = mean[0];
    // measured on tuning seeds 6601/6602 (12 bins of 30 degrees): 1.0 at the centre, 0.76
    // at +-30 deg, 0.23 at +-60 deg, about 0.02 beyond. A load zone that did not shape the
    // impulses would put every sector near the centre's level; 0.8 leaves room for the
    // sectors' few passes (14-52 each) and the slip's spread of where they fall
    assert!(n.iter().all(|&c| c >= 5), "ball passes per sector {n:?}");
    for (s, m) in mean.iter().enumerate().skip(1) {
        assert!(
            *m < 0.8 * centre,
            "sector {s}: {m} against the centre's {centre} ({mean:?})"
        );
    }
    // away from the load zone the balls carry no load, and the spall strikes nothing
    for s in [2, 3, 4] {
        assert!(mean[s] < 0.1 * centre, "sector {s}: {mean:?}");
    }
}
