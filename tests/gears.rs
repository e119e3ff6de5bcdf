//! Gear tooth faults and a diagnosis that says which component is failing: the tooth's
//! event in the synchronous average, the gear indicators against the crack's depth, the
//! verdicts and findings on seeds the thresholds were not set on (7201..7299), several
//! faults at once, several sensors compared, and the casing's accelerometer.

mod common;
use rigsim::config::{FaultKind, GearSide, RigConfig};
use rigsim::diag::Verdict;
use rigsim::diag::pipeline::{Summary, diagnose};
use rigsim::dsp::Plans;
use rigsim::dsp::gear_metrics::{ForeignLines, gear_indicators};
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| common::shared_dir("gears"))
}

/// Simulates `toml` (laid over the defaults) for `seconds` and diagnoses every sensor.
fn run(name: &str, toml: &str, seed: u64, seconds: f64) -> Summary {
    let cfg = dir().join(format!("{name}.toml"));
    std::fs::write(&cfg, toml).unwrap_or_else(|e| panic!("{e}"));
    let bag = dir().join(format!("{name}.mcap"));
    common::simulate(
        &bag,
        &[
            "--config",
            &cfg.display().to_string(),
            "--seed",
            &seed.to_string(),
            "--seconds",
            &seconds.to_string(),
        ],
    );
    diagnose(&bag, None, &dir().join(format!("{name}-out")), |_| {})
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn components(s: &Summary) -> Vec<(String, Verdict)> {
    s.findings
        .iter()
        .map(|f| (f.component.clone(), f.fault))
        .collect()
}

#[test]
fn tooth_faults_are_found_and_a_good_rig_is_good() {
    for (name, kind, seed) in [
        ("crack", "tooth-crack", 7201),
        ("spall", "tooth-spall", 7202),
    ] {
        let s = run(name, &format!("[fault]\nkind = \"{kind}\"\n"), seed, 5.0);
        assert_eq!(s.verdict, Verdict::GearTooth, "{name}: {}", s.reason);
        assert!(s.masked.is_empty(), "{name}: {:?}", s.masked);
        // 32:32: both shafts turn at one speed, so vibration cannot tell which gear; and
        // no bearing is blamed for a gear fault
        assert_eq!(
            components(&s),
            vec![("pinion-or-gear".to_string(), Verdict::GearTooth)],
            "{name}: {}",
            s.reason
        );
    }
    let s = run("good", "", 7203, 5.0);
    assert_eq!(s.verdict, Verdict::Good, "{}", s.reason);
    assert!(s.findings.is_empty(), "{:?}", s.findings);
    // no bearing finding, so nothing kept the gears from being checked
    assert!(s.masked.is_empty(), "{:?}", s.masked);
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir().join("good-out/summary.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    assert_eq!(j["findings"], serde_json::json!([]));
}

#[test]
fn a_crack_beside_an_outer_spall_is_reported_as_unchecked_not_as_good() {
    // The known limit (docs/limits.md): beside an outer spall the spall's slipping
    // impacts outweigh a 2 mm crack's event in the synchronous average (FM4 2-3 on the
    // tuning seeds, 11-19 alone), so the crack is not found. What must not happen is the
    // gear passing as checked: the summary names it under "masked", with the reason.
    let toml = "[fault]\nkind = \"tooth-crack\"\n\n[[faults]]\nkind = \"outer-localized\"\n";
    let s = run("crack-beside-spall", toml, 7216, 5.0);
    spall_found_gear_masked(&s);
    assert_eq!(s.masked[0].sensor, "bearing1");
    assert!(s.reason.contains("not checked"), "{}", s.reason);
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir().join("crack-beside-spall-out/summary.json"))
            .unwrap_or_default(),
    )
    .unwrap_or_default();
    assert_eq!(j["masked"][0]["component"], "pinion-or-gear", "{j}");
    let text = std::fs::read_to_string(dir().join("crack-beside-spall-out/summary.txt"))
        .unwrap_or_default();
    assert!(
        text.contains("not checked: pinion-or-gear (sensor bearing1)"),
        "{text}"
    );
    // with a sensor on every housing the remote ones may miss the spall's impacts (their
    // kurtosis under the bar) while its leftovers fill their averages: they have not
    // checked the gear either, so it stays masked
    let s = run(
        "crack-beside-spall-four",
        &on_every_housing(toml),
        7217,
        5.0,
    );
    assert_eq!(s.sensors.len(), 4);
    spall_found_gear_masked(&s);
}

/// The outer spall is the one finding and the gears are listed as unchecked.
fn spall_found_gear_masked(s: &Summary) {
    assert_eq!(
        components(s),
        vec![("bearing1".to_string(), Verdict::OuterLocalized)],
        "{}",
        s.reason
    );
    assert_eq!(s.masked.len(), 1, "{:?}", s.masked);
    assert_eq!(s.masked[0].component, "pinion-or-gear");
}

/// `toml` with a sensor on bearings 0, 2 and 3 too (the default one is on bearing 1).
fn on_every_housing(toml: &str) -> String {
    let mut out = toml.to_string();
    for b in [0, 2, 3] {
        out += &format!(
            "\n[[sensor]]\nname = \"bearing{b}\"\nlocation = \"bearing{b}\"\nframe_id = \"bearing{b}_accel\"\n"
        );
    }
    out
}

#[test]
fn the_faulty_gear_is_named_when_the_shafts_turn_at_different_speeds() {
    // a 32:40 pair: the output shaft turns at 0.8 of the input's, so each gear's tooth
    // event is locked to its own shaft's average only
    for (side, want) in [(GearSide::Pinion, "pinion"), (GearSide::Gear, "gear")] {
        let name = format!("ratio-{want}");
        let s = run(
            &name,
            &format!(
                "[gear]\ngear_teeth = 40\n\n[fault]\nkind = \"tooth-crack\"\ngear = \"{}\"\n",
                side.as_str()
            ),
            7205,
            6.0,
        );
        assert_eq!(
            components(&s),
            vec![(want.to_string(), Verdict::GearTooth)],
            "{}",
            s.reason
        );
    }
}

#[test]
fn four_housings_name_the_faulty_bearing() {
    let toml = on_every_housing("[fault]\nkind = \"inner-localized\"\nbearing = 2\n");
    let s = run("four", &toml, 7206, 5.0);
    assert_eq!(s.sensors.len(), 4);
    // every channel carries the BPFI line in its envelope (the fault reaches every housing
    // through the shafts and the mesh), and the faulty housing's channel is the most
    // impulsive: the impacts are sharp there and smoothed on their way to the others
    let seen: Vec<(String, f64, f64)> = s
        .sensors
        .iter()
        .map(|c| {
            let i = c
                .indicators
                .as_ref()
                .unwrap_or_else(|| panic!("{}", c.name));
            (c.name.clone(), i.ses_ratio_bpfi, i.residual_local_kurtosis)
        })
        .collect();
    for (name, r, _) in &seen {
        // 5x the envelope's median: far above a good bearing's lines (2-3x)
        assert!(*r > 5.0, "{name}: BPFI {r}x");
    }
    let sharpest = seen
        .iter()
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(n, _, _)| n.clone());
    assert_eq!(sharpest.as_deref(), Some("bearing2"), "{seen:?}");
    assert_eq!(
        components(&s),
        vec![("bearing2".to_string(), Verdict::InnerLocalized)],
        "{}",
        s.reason
    );
    assert_eq!(s.findings[0].sensor, "bearing2");
    // beside an inner-race finding the gears are checked against a raised bar only
    assert_eq!(s.masked.len(), 1, "{:?}", s.masked);
}

/// The default rig's signal with a crack of `depth_m`, the DRS periodic part from it.
fn cracked(depth_m: f64, seed: u64) -> Vec<f64> {
    let mut cfg = common::config(FaultKind::ToothCrack, seed);
    cfg.fault.crack_depth_m = depth_m;
    let (x, _) = common::signal(&cfg, 5.0);
    let mut plans = Plans::new();
    let p = rigsim::dsp::drs::DrsParams::for_rate(cfg.daq.sample_rate_hz);
    let sep = rigsim::dsp::drs::drs(&mut plans, &x, &p).unwrap_or_else(|e| panic!("{e}"));
    sep.periodic[sep.valid_from..].to_vec()
}

#[test]
fn the_gear_indicators_rise_with_the_crack_and_the_event_is_one_tooth_wide() {
    let cfg = RigConfig::default();
    let period = cfg.daq.sample_rate_hz / cfg.rig.shaft_speed_hz;
    let mut plans = Plans::new();
    let mut last: Option<(f64, f64)> = None;
    let none = ForeignLines::default();
    for depth in [1.0e-3, 2.0e-3, 3.0e-3, 3.8e-3] {
        let g = gear_indicators(&mut plans, &cracked(depth, 7207), period, 32, &none)
            .unwrap_or_else(|e| panic!("{e}"));
        if let Some((fm4, na4)) = last {
            assert!(g.fm4 > fm4, "FM4 {} at {depth} m after {fm4}", g.fm4);
            // NA4 looks at a quarter of the record (its last part) over the parts' mean
            // variance: it must not fall, within its spread
            assert!(g.na4 > 0.9 * na4, "NA4 {} at {depth} m after {na4}", g.na4);
        }
        last = Some((g.fm4, g.na4));
    }
    // the deepest crack's event: phase-locked (the even and the odd revolutions agree)
    // and local: the difference signal's energy sits within a few teeth of its peak
    let x = cracked(3.0e-3, 7207);
    let g = gear_indicators(&mut plans, &x, period, 32, &none).unwrap_or_else(|e| panic!("{e}"));
    assert!(g.repeatability > 0.8 && g.fm4 > 9.0, "{g:?}");
    let t = rigsim::dsp::tsa::tsa(
        &x,
        &(0..)
            .map(|k| k as f64 * period)
            .take_while(|p| *p < (x.len() - 1) as f64)
            .collect::<Vec<_>>(),
        period.round() as usize,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let diff = rigsim::dsp::gear_metrics::difference_signal(&mut plans, &t.average, 32, &none);
    let n = diff.len();
    let peak = (0..n)
        .max_by(|&a, &b| diff[a].abs().total_cmp(&diff[b].abs()))
        .unwrap_or(0);
    // four tooth pitches (the cracked tooth's 1.67 in mesh, and the ringing after it)
    let half = n / 32 * 2;
    let near: f64 = (0..n)
        .filter(|&i| {
            let d = (i as isize - peak as isize).rem_euclid(n as isize) as usize;
            d.min(n - d) <= half
        })
        .map(|i| diff[i] * diff[i])
        .sum();
    let all: f64 = diff.iter().map(|v| v * v).sum();
    // a local event puts most of its energy in 4 of the 32 pitches (12.5 % of the turn)
    assert!(
        near / all > 0.5,
        "{:.2} of the energy near the peak",
        near / all
    );
}

#[test]
fn the_casing_accelerometer_sees_the_casing_modes() {
    // the frequency response of the linear model (see `frf`) from a force at the mesh and
    // from one at bearing 1 to the casing sensor's acceleration
    let mut cfg = RigConfig::default();
    cfg.sensor.push(rigsim::config::SensorSection {
        name: "casing".into(),
        location: "casing".into(),
        frame_id: "casing_accel".into(),
    });
    let scan = |mesh: bool, lo: f64, hi: f64| -> Vec<f64> {
        let f: Vec<f64> = (0..=20).map(|i| lo + (hi - lo) * i as f64 / 20.0).collect();
        frf(&cfg, 1, mesh, &f)
    };
    for (what, input) in [("mesh", true), ("bearing 1", false)] {
        // the trough between the two modes, and each mode's peak within 10 % of its
        // frequency. The pedestal links load the modes (their dampers add to the casing's
        // 3 %), so the peaks are broad: a mode must still rise 40 % above the trough, and
        // its peak must lie inside the band, not at its edge
        let trough = scan(input, 2400.0, 2800.0)
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        for f in [2000.0, 3200.0] {
            let band = scan(input, 0.9 * f, 1.1 * f);
            let (at, peak) =
                band.iter().enumerate().fold(
                    (0, 0.0f64),
                    |(bi, bv), (i, &v)| if v > bv { (i, v) } else { (bi, bv) },
                );
            assert!(
                peak > 1.4 * trough && at > 0 && at < band.len() - 1,
                "{what} -> casing near {f} Hz: peak {peak:.3e} at step {at}, trough {trough:.3e}"
            );
        }
    }
}

/// |acceleration| per newton at sensor `sensor` of the linear model (mean mesh stiffness,
/// the contacts linearized at the static equilibrium) for a unit force at the mesh
/// (`mesh = true`) or at bearing 1's contact, at each of `f_hz`.
fn frf(cfg: &RigConfig, sensor: usize, mesh: bool, f_hz: &[f64]) -> Vec<f64> {
    use nalgebra::{Complex, DMatrix, DVector};
    let m = rigsim::rig::Model::from_config(cfg);
    let (k0, c) = m.linear_kc();
    let mut balls = m.new_ball_angles();
    m.ball_angles(0.0, &vec![0.0; m.balls_total()], &mut balls);
    let q0 = rigsim::rig::statics::equilibrium(&m, 0.0, &balls).unwrap_or_else(|e| panic!("{e}"));
    let k = k0 + m.nonlinear_tangent(0.0, &q0, &balls);
    let mass = m.masses();
    let n = m.n();
    let terms = &m.sensors[sensor].terms;
    let layout = m.force_layout();
    let input = if mesh {
        &layout.inputs[rigsim::rig::model::ForceLayout::mesh(4)]
    } else {
        &layout.inputs[rigsim::rig::model::ForceLayout::bearing(1) + 1]
    };
    f_hz.iter()
        .map(|&f| {
            let w = 2.0 * std::f64::consts::PI * f;
            let a = DMatrix::from_fn(n, n, |i, j| {
                Complex::new(
                    k[(i, j)] - if i == j { w * w * mass[i] } else { 0.0 },
                    w * c[(i, j)],
                )
            });
            let mut b = DVector::from_element(n, Complex::new(0.0, 0.0));
            for &(i, v) in input {
                b[i] += Complex::new(v, 0.0);
            }
            let q = a
                .lu()
                .solve(&b)
                .unwrap_or_else(|| panic!("singular at {f} Hz"));
            terms
                .iter()
                .map(|&(i, s)| q[i] * s * (-w * w))
                .sum::<Complex<f64>>()
                .norm()
        })
        .collect()
}

/// The largest resonance peak (a local maximum, on a 25 Hz grid) inside `lo..hi`: its
/// frequency and response; (lo, 0) if there is none.
fn peak(cfg: &RigConfig, sensor: usize, mesh: bool, lo: f64, hi: f64) -> (f64, f64) {
    let f: Vec<f64> = (0..)
        .map(|i| lo + 25.0 * i as f64)
        .take_while(|&f| f <= hi)
        .collect();
    let r = frf(cfg, sensor, mesh, &f);
    (1..r.len().saturating_sub(1))
        .filter(|&i| r[i] > r[i - 1] && r[i] >= r[i + 1])
        .fold(
            (lo, 0.0),
            |(bf, bv), i| if r[i] > bv { (f[i], r[i]) } else { (bf, bv) },
        )
}

/// The housings seated in the casing (the opt-in layout of the default config's comment).
fn seated() -> RigConfig {
    let mut cfg = RigConfig::default();
    cfg.bearing.housing_seat_stiffness_n_per_m = Some(1.0e10);
    cfg.bearing.housing_seat_damping_n_s_per_m = Some(1.0e4);
    cfg.casing[0].frequency_hz = 5000.0;
    cfg.casing[1].frequency_hz = 9000.0;
    cfg
}

#[test]
fn seated_housings_hear_the_casing_modes() {
    // Seated in the casing on stiff seats, the housings put the casing in the path from the
    // mesh and from a bearing to every housing's accelerometer, not only to the casing's.
    // The rig's two casing resonances (bare casing 5.0 / 9.0 kHz, loaded by the housings,
    // shafts and gears) are the largest peaks in 1.9-2.7 and 2.7-3.6 kHz; proof that they
    // are the casing's: they follow it. With the casing 10 % stiffer in frequency, each
    // peak rises by 2-12 % (the housings and shafts that ride on it stay as they are, so
    // less than the casing's own 10 %), and the mesh's response at its 10th harmonic (3.2
    // kHz, near the upper resonance) changes by more than 1 dB (measured 2.9 dB from the mesh to
    // the housing). Unseated, a review measured at most 0.07 dB on the mesh lines for a
    // 25 % move of the casing: more than ten times less for a move 2.5 times larger.
    let mut cfg = seated();
    cfg.sensor.push(rigsim::config::SensorSection {
        name: "casing".into(),
        location: "casing".into(),
        frame_id: "casing_accel".into(),
    });
    let mut stiffer = cfg.clone();
    for m in &mut stiffer.casing {
        m.frequency_hz *= 1.1;
    }
    for (sensor, what) in [(0, "bearing 1 housing"), (1, "casing")] {
        for mesh in [true, false] {
            let from = if mesh { "mesh" } else { "bearing 1" };
            for (lo, hi) in [(1900.0, 2700.0), (2700.0, 3600.0)] {
                let (f0, v0) = peak(&cfg, sensor, mesh, lo, hi);
                let (f1, _) = peak(&stiffer, sensor, mesh, lo, hi * 1.12);
                // a resonance inside the band, not its edge
                assert!(
                    f0 > lo && f0 < hi && v0 > 0.0,
                    "{from} -> {what}: peak at {f0} Hz in {lo}-{hi}"
                );
                let rise = f1 / f0 - 1.0;
                assert!(
                    (0.02..0.12).contains(&rise),
                    "{from} -> {what}: the {lo}-{hi} Hz peak moved from {f0} to {f1} Hz"
                );
            }
            if !mesh {
                continue;
            }
            let at = |c: &RigConfig| frf(c, sensor, mesh, &[3200.0])[0];
            let change_db = 20.0 * (at(&stiffer) / at(&cfg)).log10();
            assert!(
                change_db.abs() > 1.0,
                "{from} -> {what}: 3.2 kHz changed by {change_db:.2} dB"
            );
        }
    }
}
