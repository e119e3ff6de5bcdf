//! Gear indicators on the synchronous average of one shaft: FM4, NA4 and the sideband
//! energy ratio. A local tooth fault is phase-locked to its shaft, so it survives the
//! average (unlike noise and the bearings' slipping impacts) and shows as a short event
//! once per revolution on top of the regular meshing.
//!
//! * The **difference signal** is the average in the gear band (the first five mesh
//!   harmonics) without the regular meshing: without the mesh harmonics, their first-order
//!   sidebands and the first shaft orders, and without the bearings' lines. **FM4** is its
//!   kurtosis (Stewart 1977; reviewed by Lebold, McClintic et al. 2000): 3 for a healthy
//!   gear's Gaussian-like remainder, higher with a local event.
//! * The **residual signal** keeps the sidebands (only the mesh harmonics and the first
//!   shaft orders go from the gear band). **NA4** (Zakrajsek, Townsend & Decker 1993) is the kurtosis of the
//!   last part of the record's residual over the mean variance of every part's: it grows
//!   as a fault grows instead of resetting as the fault spreads.
//! * **SER**, the sideband energy ratio (Hanna, Hatch, Kalb, Weiss & Luo 2011), is the sum of
//!   the amplitudes of the six sidebands (three each side) of a mesh harmonic over the
//!   harmonic's amplitude; here summed over those of the first three harmonics that carry
//!   the meshing. Below 1 for a healthy gear; a local fault spreads the mesh energy into
//!   the sidebands.

use super::stats::kurtosis;
use super::{DspError, Plans};
use rustfft::num_complex::Complex;

/// Shaft orders taken out of the residual and the difference signal (runout and
/// misalignment are not tooth faults).
const SHAFT_ORDERS: usize = 3;
/// The gear band: orders up to this many mesh harmonics, where the meshing's own vibration
/// lives. Above it a rolling-element bearing's impacts ring the housing's resonance; their
/// strength follows the shaft's angle (the load zone), so that part of the average holds
/// their leftovers, not the gear's.
const MESH_HARMONICS: usize = 5;
/// Parts of the record for NA4's mean variance.
const NA4_PARTS: usize = 4;
/// Sidebands each side of a mesh harmonic in SER.
const SER_SIDEBANDS: usize = 3;

/// The indicators of one shaft's synchronous average.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GearIndicators {
    pub fm4: f64,
    pub na4: f64,
    pub ser: f64,
    /// where in the revolution the difference signal peaks, degrees from the average's start
    pub event_angle_deg: f64,
    /// correlation of the difference signals of the even and the odd revolutions: near 1
    /// for a phase-locked event (a tooth), near 0 for what only happens to gather in the
    /// average (a bearing's slipping impacts, whose strength the shaft's angle modulates)
    pub repeatability: f64,
    pub revolutions: usize,
}

/// The synchronous average of `x` over the whole revolutions of `period_samples`
/// (fractional) from sample 0 that `pick` selects, linearly interpolated at `points` per
/// revolution. The revolutions are weighted by a Hann taper: a plain average lets a strong
/// line that is no shaft order (a bearing's BPFO at 4.88 orders) leak into the orders
/// around it by ~1 / (N pi offset), a tapered one by far less.
fn average_of(
    x: &[f64],
    period_samples: f64,
    points: usize,
    pick: impl Fn(usize) -> bool,
) -> Vec<f64> {
    let whole = ((x.len() as f64 - 1.0) / period_samples).floor() as usize;
    let picked: Vec<usize> = (0..whole)
        .filter(|&r| pick(r) && (r as f64 + 1.0) * period_samples < (x.len() - 1) as f64)
        .collect();
    let m = picked.len();
    let mut avg = vec![0.0; points];
    let mut total = 0.0;
    for (k, &r) in picked.iter().enumerate() {
        let w = (std::f64::consts::PI * (k as f64 + 0.5) / m as f64)
            .sin()
            .powi(2);
        let start = r as f64 * period_samples;
        for (j, a) in avg.iter_mut().enumerate() {
            let t = start + period_samples * j as f64 / points as f64;
            let i = t as usize;
            let f = t - i as f64;
            *a += w * (x[i] * (1.0 - f) + x[i + 1] * f);
        }
        total += w;
    }
    if total > 0.0 {
        avg.iter_mut().for_each(|a| *a /= total);
    }
    avg
}

fn average(x: &[f64], period_samples: f64, points: usize) -> Result<Vec<f64>, DspError> {
    Ok(average_of(x, period_samples, points, |_| true))
}

/// The average with the bins of `keep` false zeroed (orders are bins: one revolution).
fn filtered(plans: &mut Plans, avg: &[f64], keep: impl Fn(usize) -> bool) -> Vec<f64> {
    let n = avg.len();
    let mut buf: Vec<Complex<f64>> = avg.iter().map(|&v| Complex::new(v, 0.0)).collect();
    plans.complex.plan_fft_forward(n).process(&mut buf);
    for (k, c) in buf.iter_mut().enumerate() {
        let order = k.min(n - k);
        if !keep(order) {
            *c = Complex::new(0.0, 0.0);
        }
    }
    plans.complex.plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|c| c.re / n as f64).collect()
}

fn amplitudes(plans: &mut Plans, avg: &[f64]) -> Vec<f64> {
    let n = avg.len();
    let mut buf: Vec<Complex<f64>> = avg.iter().map(|&v| Complex::new(v, 0.0)).collect();
    plans.complex.plan_fft_forward(n).process(&mut buf);
    buf[..n / 2].iter().map(|c| c.norm()).collect()
}

/// Pearson correlation of two equally long signals (0 when either is constant).
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let (ma, mb) = (
        a[..n].iter().sum::<f64>() / n as f64,
        b[..n].iter().sum::<f64>() / n as f64,
    );
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a[..n].iter().zip(&b[..n]) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    if aa > 0.0 && bb > 0.0 {
        ab / (aa * bb).sqrt()
    } else {
        0.0
    }
}

fn is_mesh(order: usize, teeth: usize) -> bool {
    order > 0 && order.is_multiple_of(teeth)
}

fn is_sideband(order: usize, teeth: usize) -> bool {
    let r = order % teeth;
    order > 1 && (r == 1 || r == teeth - 1)
}

/// The difference signal of one revolution's average `avg` of a gear of `teeth` teeth:
/// the gear band without the first shaft orders, the mesh harmonics, their first-order
/// sidebands and the orders `foreign` says are another component's.
pub fn difference_signal(
    plans: &mut Plans,
    avg: &[f64],
    teeth: usize,
    foreign: &ForeignLines,
) -> Vec<f64> {
    let top = MESH_HARMONICS * teeth;
    filtered(plans, avg, |o| {
        o > SHAFT_ORDERS
            && o <= top
            && !is_mesh(o, teeth)
            && !is_sideband(o, teeth)
            && !foreign.covers(o)
    })
}

/// Lines of other components (a bearing's fault frequencies, in orders of the averaged
/// shaft) that the difference signal leaves out: each line's harmonics cover the orders
/// within its tolerance. A harmonic that falls on a shaft order (the outer race's 25th
/// BPFO harmonic of a Koyo 1205 is order 122.0) stays in any average: give every bearing
/// line with the average's main lobe (2 / revolutions). A bearing fault that is present
/// rings the housing with strong harmonics that leak into the orders next to them: give
/// its line with 0.5 (the nearest order of each harmonic).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForeignLines {
    /// (line in orders, tolerance in orders)
    pub lines: Vec<(f64, f64)>,
}

impl ForeignLines {
    fn covers(&self, order: usize) -> bool {
        let o = order as f64;
        self.lines.iter().any(|&(f, tol)| {
            f > 0.0 && {
                let h = (o / f).round().max(1.0);
                (h * f - o).abs() < tol
            }
        })
    }
}

/// Residual: the gear band without DC, the first shaft orders and the mesh harmonics.
fn residual(plans: &mut Plans, avg: &[f64], teeth: usize) -> Vec<f64> {
    let top = MESH_HARMONICS * teeth;
    filtered(plans, avg, |o| {
        o > SHAFT_ORDERS && o <= top && !is_mesh(o, teeth)
    })
}

/// The indicators of the shaft turning once every `period_samples` samples of `x` and
/// carrying a gear of `teeth` teeth; `foreign` are the other components' lines to leave
/// out (see [`ForeignLines`]).
pub fn gear_indicators(
    plans: &mut Plans,
    x: &[f64],
    period_samples: f64,
    teeth: u32,
    foreign: &ForeignLines,
) -> Result<GearIndicators, DspError> {
    let teeth = teeth as usize;
    if !(period_samples.is_finite() && period_samples >= 8.0) || teeth < 2 {
        return Err(DspError::Parameter(format!(
            "gear indicators need a revolution of at least 8 samples and 2 teeth (got {period_samples} samples, {teeth} teeth)"
        )));
    }
    // the average's length: the revolution's samples, so that nothing is lost; orders
    // up to its Nyquist are kept
    let points = period_samples.round() as usize;
    let revolutions = ((x.len() as f64 - 1.0) / period_samples).floor() as usize;
    let need = NA4_PARTS * 3;
    if revolutions < need {
        return Err(DspError::TooShort {
            method: "the gear indicators (revolutions)",
            need,
            have: revolutions,
        });
    }
    let avg = average(x, period_samples, points)?;
    let difference = |plans: &mut Plans, a: &[f64]| difference_signal(plans, a, teeth, foreign);
    let diff = difference(plans, &avg);
    // even against odd revolutions: interleaved, so that a changing speed (the angle
    // domain of a run-up, where the resonances' orders move) leaves both alike
    let even = difference(
        plans,
        &average_of(x, period_samples, points, |r| r % 2 == 0),
    );
    let odd = difference(
        plans,
        &average_of(x, period_samples, points, |r| r % 2 == 1),
    );
    let repeatability = correlation(&even, &odd);
    let fm4 = kurtosis(&diff);
    let peak = diff
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |(bi, bv), (i, v)| {
            if v.abs() > bv { (i, v.abs()) } else { (bi, bv) }
        })
        .0;
    // NA4: the parts' residuals, the last one's fourth moment over their mean variance
    let part_revs = revolutions / NA4_PARTS;
    let mut variances = Vec::with_capacity(NA4_PARTS);
    let mut last = Vec::new();
    for p in 0..NA4_PARTS {
        let from = (p as f64 * part_revs as f64 * period_samples).floor() as usize;
        let to = (((p + 1) * part_revs) as f64 * period_samples).ceil() as usize + 1;
        let seg = &x[from..to.min(x.len())];
        let r = residual(plans, &average(seg, period_samples, points)?, teeth);
        let m = r.iter().sum::<f64>() / r.len() as f64;
        variances.push(r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / r.len() as f64);
        last = r;
    }
    let mean_var = variances.iter().sum::<f64>() / variances.len() as f64;
    let m = last.iter().sum::<f64>() / last.len() as f64;
    let m4 = last.iter().map(|v| (v - m).powi(4)).sum::<f64>() / last.len() as f64;
    let na4 = if mean_var > 0.0 {
        m4 / (mean_var * mean_var)
    } else {
        0.0
    };
    // SER over the first three mesh harmonics that carry the meshing (at least a tenth of
    // the strongest): an absent harmonic's ratio would be noise over noise
    let amp = amplitudes(plans, &avg);
    let harmonics: Vec<usize> = (1..=3)
        .map(|h| h * teeth)
        .filter(|c| c + SER_SIDEBANDS < amp.len())
        .collect();
    let strongest = harmonics.iter().map(|&c| amp[c]).fold(0.0, f64::max);
    let (mut side, mut carrier) = (0.0, 0.0);
    for &c in harmonics.iter().filter(|&&c| amp[c] >= 0.1 * strongest) {
        side += (1..=SER_SIDEBANDS)
            .map(|k| amp[c - k] + amp[c + k])
            .sum::<f64>();
        carrier += amp[c];
    }
    let ser = if carrier > 0.0 { side / carrier } else { 0.0 };
    Ok(GearIndicators {
        fm4,
        na4,
        ser,
        event_angle_deg: 360.0 * peak as f64 / points as f64,
        repeatability,
        revolutions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    /// Mesh tones at order `teeth` and its harmonics with noise; `event` adds a once-per-rev
    /// burst on one tooth (an amplitude dip of the mesh tone over one tooth's passage, as a
    /// crack's stiffness loss gives).
    fn gear_signal(event: f64, revs: usize, seed: u64) -> (Vec<f64>, f64) {
        let period = 480.25; // a fractional revolution, as a real speed gives
        let teeth = 32.0;
        let n = (revs as f64 * period) as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.5).unwrap_or_else(|_| unreachable!());
        let x = (0..n)
            .map(|i| {
                let a = 2.0 * PI * i as f64 / period;
                let phase = (a / (2.0 * PI)).fract();
                // one tooth's passage: 1/32 of the revolution around phase 0.3
                let d = (phase - 0.3) * teeth;
                let dip = if d.abs() < 0.5 {
                    (PI * d).cos().powi(2)
                } else {
                    0.0
                };
                (1.0 - event * dip) * (teeth * a).sin()
                    + 0.3 * (2.0 * teeth * a + 1.0).sin()
                    + noise.sample(&mut rng)
            })
            .collect();
        (x, period)
    }

    #[test]
    fn a_healthy_gear_has_gaussian_indicators_and_no_sidebands() {
        let mut plans = Plans::new();
        let (x, p) = gear_signal(0.0, 200, 1);
        let g = gear_indicators(&mut plans, &x, p, 32, &ForeignLines::default()).unwrap();
        // averaging 200 revolutions leaves Gaussian noise in the difference signal:
        // kurtosis 3 within the estimator's spread for 480 points (sd ~ sqrt(24/480) = 0.22)
        assert!((g.fm4 - 3.0).abs() < 0.7, "FM4 {}", g.fm4);
        assert!((g.na4 - 3.0).abs() < 0.9, "NA4 {}", g.na4);
        // pure tones: the sidebands hold only the averaged noise, 0.5 / sqrt(200) per bin
        // against a carrier of amplitude 1
        assert!(g.ser < 0.3, "SER {}", g.ser);
        // the even and odd revolutions' averaged noise: uncorrelated, within a few 1 / sqrt(480)
        assert!(
            g.repeatability.abs() < 0.2,
            "repeatability {}",
            g.repeatability
        );
        assert_eq!(g.revolutions, 199);
    }

    #[test]
    fn a_local_tooth_event_raises_every_indicator_and_is_located() {
        let mut plans = Plans::new();
        let (x0, p) = gear_signal(0.0, 200, 2);
        let healthy = gear_indicators(&mut plans, &x0, p, 32, &ForeignLines::default()).unwrap();
        let mut last = healthy;
        for event in [0.2, 0.4, 0.8] {
            let (x, p) = gear_signal(event, 200, 2);
            let g = gear_indicators(&mut plans, &x, p, 32, &ForeignLines::default()).unwrap();
            // NA4 looks at a quarter of the record, where a weak event is still below the
            // noise: only FM4 and SER must rise at every step
            assert!(
                g.fm4 > last.fm4 && g.ser > last.ser,
                "{event}: {g:?} after {last:?}"
            );
            last = g;
        }
        // an 80 % dip over one of 32 teeth puts ~0.8 / 32 of the carrier in each near
        // sideband, fewer further out: SER ~0.1 against the healthy average's noise (~0.03)
        assert!(
            last.fm4 > 6.0 && last.na4 > 6.0 && last.ser > 2.5 * healthy.ser,
            "{last:?} healthy {healthy:?}"
        );
        // the same event in even and odd revolutions: the correlation is the event's share
        // of a half's difference signal, power ~0.0028 against a half's noise 0.5^2 / 100
        // (x 0.55 for the bins kept), i.e. ~0.67
        assert!((0.5..0.85).contains(&last.repeatability), "{last:?}");
        // the event at 0.3 of the revolution: 108 degrees (within a tooth, 11 degrees)
        assert!((last.event_angle_deg - 108.0).abs() < 11.25, "{last:?}");
    }

    #[test]
    fn a_foreign_line_on_a_shaft_order_is_left_out() {
        // the Koyo 1205's BPFO is 4.88 orders: its 25th harmonic is order 122.0 exactly,
        // its 10th 48.8 (0.2 off: the average rejects it by itself)
        let f = ForeignLines {
            lines: vec![(4.88, 2.0 / 50.0)],
        };
        assert!(f.covers(122));
        assert!(!f.covers(49) && !f.covers(121) && !f.covers(123));
        assert!(f.covers(5) == ((5.0f64 - 4.88).abs() < 0.04));
    }

    #[test]
    fn too_few_revolutions_or_a_bad_period_are_errors() {
        let mut plans = Plans::new();
        let (x, p) = gear_signal(0.0, 5, 3);
        assert!(matches!(
            gear_indicators(&mut plans, &x, p, 32, &ForeignLines::default()),
            Err(DspError::TooShort { .. })
        ));
        assert!(gear_indicators(&mut plans, &x, f64::NAN, 32, &ForeignLines::default()).is_err());
        assert!(gear_indicators(&mut plans, &x, 4.0, 32, &ForeignLines::default()).is_err());
    }
}
