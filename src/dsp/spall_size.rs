//! The time a ball spends in a localized spall, from its entry and exit events, pure.
//!
//! A ball entering a spall unloads gradually (a step, mostly low frequency); leaving it, it
//! strikes the far edge (an impulse, high frequency): Sawalhi and Randall, MSSP 25 (2011).
//! Each exit is the strongest event of its fault period, so the exits are found one per
//! period, the squared envelopes around them are averaged aligned at the exits (the slip
//! that smears the fault lines does not move an entry against its own exit), and the entry
//! is the averaged envelope's peak before the exit. The events are split into groups whose
//! averages give one separation each: their spread is the estimate's statistical interval.

use super::Plans;
use rustfft::num_complex::Complex;

/// How the separation is looked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// the band whose squared envelope carries both events, Hz
    pub band_hz: [f64; 2],
    /// an exit is the envelope's largest value within this fraction of the period either
    /// side
    pub reach_fraction: f64,
    /// the entry is looked for up to this fraction of the period before its exit (beyond
    /// it the next ball's exit would be in the spall: an extended fault)
    pub max_fraction: f64,
    /// an exit counts when its envelope peak stands this many times over the envelope's
    /// median (a weaker one, out of the load zone, would average noise in)
    pub exit_over_median: f64,
    /// an exit counts when its peak reaches this fraction of the strongest exits'
    pub strong_fraction: f64,
    /// the averaged entry peak over the floor between events, for a resolved entry
    pub entry_over_floor: f64,
    /// groups of events left out in turn (the jackknife) for the spread
    pub groups: usize,
}

impl PairParams {
    /// The parameters at sample rate `fs_hz`: the band 2-16 kHz (where the simulated
    /// rig's entry and exit both show, and wide enough to part events 0.1 ms apart), cut
    /// to the Nyquist band at lower rates.
    pub fn for_rate(fs_hz: f64) -> Self {
        PairParams {
            band_hz: [2_000.0f64.min(0.05 * fs_hz), 16_000.0f64.min(0.4 * fs_hz)],
            reach_fraction: 0.4,
            max_fraction: 0.6,
            exit_over_median: 5.0,
            strong_fraction: 0.2,
            entry_over_floor: 3.0,
            groups: 8,
        }
    }

    /// How well a peak is placed, samples: an envelope lobe's width, fs / bandwidth.
    pub fn resolution_samples(&self, fs_hz: f64) -> f64 {
        fs_hz / (self.band_hz[1] - self.band_hz[0])
    }

    /// The shortest separation the band resolves, samples: the Hann-shaped band's
    /// envelope lobe reaches its first zero 2 fs / bandwidth from its peak, and an entry
    /// must stand clear of the exit's lobe; at least 3 samples.
    pub fn min_separation_samples(&self, fs_hz: f64) -> f64 {
        (2.0 * fs_hz / (self.band_hz[1] - self.band_hz[0])).max(3.0)
    }
}

/// The entry-exit separation found.
#[derive(Debug, Clone, PartialEq)]
pub struct EntryExit {
    pub separation_s: f64,
    /// the statistical interval (95 %, the jackknife's) widened by the resolution
    /// ([`PairParams::resolution_samples`]); the caller adds the model's
    pub interval_s: [f64; 2],
    /// exits averaged
    pub events: usize,
    /// the averaged entry peak over the floor between events
    pub entry_over_floor: f64,
    /// the averaged profile around the exits: `profile[profile_exit]` is the exit
    pub profile: Vec<f64>,
    pub profile_exit: usize,
}

/// Why no separation could be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unresolved {
    #[error(
        "too little signal: {have} exits stand {over:.0}x over the envelope's median, {need} are needed"
    )]
    TooFewEvents { have: usize, need: usize, over: f64 },
    #[error(
        "too little signal: no entry stands out before the exits (at most {ratio:.1}x the floor between events, {need:.1}x needed)"
    )]
    NoEntry { ratio: f64, need: f64 },
    #[error(
        "too few samples between the events: the entry merges with the exit (they must be {need:.0} samples apart to be told)"
    )]
    TooClose { need: f64 },
    #[error(
        "too little signal: the groups of events disagree on the separation ({spread_s:.2e} s spread on {mean_s:.2e} s)"
    )]
    Scattered { spread_s: f64, mean_s: f64 },
    #[error("bad input: {0}")]
    Input(String),
}

/// The squared envelope of `x` in `band_hz`, the band shaped by a Hann taper: a brick
/// wall's sidelobes round a strong exit would read as entries.
fn tapered_envelope(plans: &mut Plans, x: &[f64], fs: f64, band_hz: [f64; 2]) -> Vec<f64> {
    let n = x.len();
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    plans.complex.plan_fft_forward(n).process(&mut buf);
    let width = band_hz[1] - band_hz[0];
    for (k, b) in buf.iter_mut().enumerate() {
        let f = k as f64 * fs / n as f64;
        // positive frequencies only (doubled): the analytic signal of the band
        let u = (f - band_hz[0]) / width;
        let w = if k < n.div_ceil(2) && (0.0..=1.0).contains(&u) {
            2.0 * (std::f64::consts::PI * u).sin().powi(2)
        } else {
            0.0
        };
        *b *= w / n as f64;
    }
    plans.complex.plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|c| c.norm_sqr()).collect()
}

/// Exits: the envelope's maxima over `thr` that are the largest within `reach` samples
/// either side (an exit is its period's strongest event; no track to lose where the
/// events fade out of the load zone).
fn exits(env: &[f64], reach: usize, thr: f64) -> Vec<usize> {
    let reach = reach.max(1);
    let mut out: Vec<usize> = Vec::new();
    for start in (0..env.len()).step_by(reach) {
        let end = (start + reach).min(env.len());
        let Some(k) = (start..end).max_by(|&a, &b| env[a].total_cmp(&env[b])) else {
            continue;
        };
        let (lo, hi) = (k.saturating_sub(reach), (k + reach + 1).min(env.len()));
        if env[k] > thr && env[lo..hi].iter().all(|&v| v <= env[k]) && out.last() != Some(&k) {
            out.push(k);
        }
    }
    out
}

/// The peak at `k` refined by a parabola through its neighbours.
fn refine(y: &[f64], k: usize) -> f64 {
    if k == 0 || k + 1 >= y.len() {
        return k as f64;
    }
    let (a, b, c) = (y[k - 1], y[k], y[k + 1]);
    let d = a - 2.0 * b + c;
    if d < 0.0 {
        k as f64 + (0.5 * (a - c) / d).clamp(-0.5, 0.5)
    } else {
        k as f64
    }
}

/// The entry in an averaged profile whose exit is at `exit`: the highest local maximum
/// between `min_sep` and `max_sep` samples before it that the profile dips from on its way
/// to the exit. Returns (separation in samples, peak over floor).
fn entry_in(y: &[f64], exit: usize, min_sep: f64, max_sep: usize) -> Option<(f64, f64)> {
    let lo = exit.saturating_sub(max_sep).max(1);
    let hi = exit.saturating_sub(min_sep.ceil() as usize);
    if hi <= lo {
        return None;
    }
    let mut pre: Vec<f64> = y[lo..exit].to_vec();
    pre.sort_by(|a, b| a.total_cmp(b));
    let floor = pre[pre.len() / 4].max(f64::MIN_POSITIVE);
    let mut best: Option<(usize, f64)> = None;
    for k in lo..=hi {
        if y[k] < y[k - 1] || y[k] < y[k + 1] {
            continue;
        }
        // the profile must fall well below the entry before the exit rises: else this
        // is the exit's own flank
        let dip = y[k..exit].iter().cloned().fold(f64::INFINITY, f64::min);
        if dip > 0.6 * y[k] {
            continue;
        }
        if best.is_none_or(|(_, v)| y[k] > v) {
            best = Some((k, y[k]));
        }
    }
    let (k, v) = best?;
    // the band's taper leaves sidelobes round the exit under 0.1 % of its peak, falling
    // off as the sixth power of the distance: gone four lobes out
    if ((exit - k) as f64) < 4.0 * min_sep && v < SIDELOBE_BOUND * y[exit] {
        return None;
    }
    Some((exit as f64 - refine(y, k), v / floor))
}

/// An entry peak under this share of the exit's could be the exit's own sidelobe.
const SIDELOBE_BOUND: f64 = 3e-3;

fn student_t95(dof: usize) -> f64 {
    const T: [f64; 10] = [12.71, 4.30, 3.18, 2.78, 2.57, 2.45, 2.36, 2.31, 2.26, 2.23];
    T.get(dof.max(1) - 1).copied().unwrap_or(2.0)
}

/// The separation of the entry and exit events in `x` (sampled at `fs_hz`), whose ball
/// passes come every `period_s`.
pub fn entry_exit(
    plans: &mut Plans,
    x: &[f64],
    fs_hz: f64,
    period_s: f64,
    p: &PairParams,
) -> Result<EntryExit, Unresolved> {
    if !(fs_hz > 0.0 && fs_hz.is_finite() && period_s > 0.0 && period_s.is_finite()) {
        return Err(Unresolved::Input(format!(
            "sample rate {fs_hz} Hz and fault period {period_s} s must be positive"
        )));
    }
    let period = period_s * fs_hz;
    let need = 2 * p.groups.max(2);
    if period < 8.0 || (x.len() as f64) < (need as f64 + 1.0) * period {
        return Err(Unresolved::TooFewEvents {
            have: (x.len() as f64 / period.max(1.0)) as usize,
            need,
            over: p.exit_over_median,
        });
    }
    let env = tapered_envelope(plans, x, fs_hz, p.band_hz);
    let mut sorted = env.clone();
    let mid = sorted.len() / 2;
    let median = *sorted.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    let thr = p.exit_over_median * median;
    let max_sep = (p.max_fraction * period) as usize;
    let after = (0.1 * period) as usize;
    let mut found: Vec<usize> = exits(&env, (p.reach_fraction * period) as usize, thr)
        .into_iter()
        .filter(|&e| e > max_sep && e + after < env.len())
        .collect();
    // out of the load zone an inner-race spall's events are weak, their entries lost in
    // the noise: only the exits within `strong_fraction` of the strongest tenth's count
    if !found.is_empty() {
        let mut peaks: Vec<f64> = found.iter().map(|&e| env[e]).collect();
        peaks.sort_by(|a, b| b.total_cmp(a));
        let top = peaks[peaks.len() / 10];
        found.retain(|&e| env[e] >= p.strong_fraction * top);
    }
    if found.len() < need {
        return Err(Unresolved::TooFewEvents {
            have: found.len(),
            need,
            over: p.exit_over_median,
        });
    }
    let len = max_sep + 1 + after;
    let average = |events: &mut dyn Iterator<Item = &usize>| {
        let mut y = vec![0.0; len];
        let mut n = 0.0;
        for &e in events {
            for (a, v) in y.iter_mut().zip(&env[e - max_sep - 1..]) {
                *a += v;
            }
            n += 1.0;
        }
        y.iter_mut().for_each(|a| *a /= n);
        y
    };
    let exit = max_sep + 1;
    let min_sep = p.min_separation_samples(fs_hz);
    let all = average(&mut found.iter());
    let Some((sep, ratio)) = entry_in(&all, exit, min_sep, max_sep) else {
        return Err(Unresolved::TooClose { need: min_sep });
    };
    if ratio < p.entry_over_floor {
        return Err(Unresolved::NoEntry {
            ratio,
            need: p.entry_over_floor,
        });
    }
    // the jackknife over groups (every k-th event, so each spans the whole record): the
    // average without one group at a time. A leave-out average whose entry is missing
    // counts as off by the whole search range
    let k = p.groups.max(2);
    let mut seps = Vec::with_capacity(k);
    for g in 0..k {
        let mut rest = found
            .iter()
            .enumerate()
            .filter(|(i, _)| i % k != g)
            .map(|(_, e)| e);
        let y = average(&mut rest);
        let s = entry_in(&y, exit, min_sep, max_sep).map_or(max_sep as f64, |s| s.0);
        seps.push(s);
    }
    let mean = seps.iter().sum::<f64>() / k as f64;
    let var = (k - 1) as f64 / k as f64 * seps.iter().map(|s| (s - mean).powi(2)).sum::<f64>();
    // beside the statistics, the resolution: a peak on an envelope lobe fs / bandwidth
    // wide moves by up to that where a ring-down or the other event's lobe lies on it
    let half = student_t95(k - 1) * var.sqrt() + p.resolution_samples(fs_hz);
    if half > 0.5 * sep {
        return Err(Unresolved::Scattered {
            spread_s: var.sqrt() / fs_hz,
            mean_s: sep / fs_hz,
        });
    }
    Ok(EntryExit {
        separation_s: sep / fs_hz,
        interval_s: [(sep - half) / fs_hz, (sep + half) / fs_hz],
        events: found.len(),
        entry_over_floor: ratio,
        profile: all,
        profile_exit: exit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    const FS: f64 = 48_000.0;

    /// `periods` ball passes every `period_s` (each moved by up to 1 % of the period, as
    /// slip moves them): an entry step at the pass (a jump that relaxes over 2 ms) and,
    /// `sep_s` later, an exit impulse ringing a 12 kHz mode, in white noise of rms `noise`.
    fn pairs(period_s: f64, sep_s: f64, periods: usize, noise: f64, seed: u64) -> Vec<f64> {
        let n = (period_s * FS * periods as f64) as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let gauss = Normal::new(0.0, noise).unwrap_or_else(|e| panic!("{e}"));
        let mut x: Vec<f64> = (0..n).map(|_| gauss.sample(&mut rng)).collect();
        let jitter = Normal::new(0.0, 0.005 * period_s).unwrap_or_else(|e| panic!("{e}"));
        let (w, zeta) = (2.0 * PI * 12_000.0, 0.05);
        for k in 1..periods - 1 {
            let t0 = k as f64 * period_s + jitter.sample(&mut rng);
            for (i, v) in x.iter_mut().enumerate() {
                let t = i as f64 / FS - t0;
                if t >= 0.0 && t < 0.9 * period_s {
                    *v -= (-t / 2e-3).exp();
                }
                let te = t - sep_s;
                if te >= 0.0 && te < 0.9 * period_s {
                    *v += 8.0 * (-zeta * w * te).exp() * (w * te).sin();
                }
            }
        }
        x
    }

    #[test]
    fn a_step_and_an_impulse_are_timed_apart() {
        let p = PairParams::for_rate(FS);
        // 0.5 to 8 ms apart in a 20 ms period (the rig's 0.6-3 mm at 6-20 Hz spans
        // 0.5-8.6 ms); the estimate within the resolution (the exit's ring-down moves its
        // envelope peak: 2.6 samples at 0.5 ms), and the interval holding the truth
        for (sep_s, seed) in [(0.5e-3, 1), (1.7e-3, 2), (4.0e-3, 3), (8.0e-3, 4)] {
            let x = pairs(0.02, sep_s, 60, 0.05, seed);
            let e = entry_exit(&mut Plans::new(), &x, FS, 0.02, &p)
                .unwrap_or_else(|e| panic!("{sep_s}: {e}"));
            let err = (e.separation_s - sep_s) * FS;
            assert!(
                err.abs() <= p.resolution_samples(FS),
                "{sep_s}: {} samples off",
                err
            );
            assert!(
                e.interval_s[0] <= sep_s && sep_s <= e.interval_s[1],
                "{sep_s}: {:?}",
                e.interval_s
            );
            assert!(e.events >= 50, "{}", e.events);
        }
    }

    #[test]
    fn no_pair_is_claimed_where_there_is_none() {
        let p = PairParams::for_rate(FS);
        let mut plans = Plans::new();
        // noise alone
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let g = Normal::new(0.0, 1.0).unwrap_or_else(|e| panic!("{e}"));
        let white: Vec<f64> = (0..(0.02 * FS * 40.0) as usize)
            .map(|_| g.sample(&mut rng))
            .collect();
        let r = entry_exit(&mut plans, &white, FS, 0.02, &p);
        assert!(r.is_err(), "{:?}", r.map(|e| e.separation_s));
        // impulses without entries
        let mut lone = white.iter().map(|v| 0.05 * v).collect::<Vec<_>>();
        for k in 1..39 {
            lone[(k as f64 * 0.02 * FS) as usize] += 10.0;
        }
        let r = entry_exit(&mut plans, &lone, FS, 0.02, &p);
        assert!(r.is_err(), "{:?}", r.map(|e| e.separation_s));
        // a pair closer than the band resolves
        let close = pairs(0.02, 2.0 / FS, 40, 0.05, 7);
        let r = entry_exit(&mut plans, &close, FS, 0.02, &p);
        assert!(r.is_err(), "{:?}", r.map(|e| e.separation_s));
        // too short a record, and nonsense input: errors, no panic
        assert!(matches!(
            entry_exit(&mut plans, &white[..2000], FS, 0.02, &p),
            Err(Unresolved::TooFewEvents { .. })
        ));
        for (fs, period) in [
            (0.0, 0.02),
            (FS, f64::NAN),
            (FS, -1.0),
            (f64::INFINITY, 0.02),
        ] {
            assert!(matches!(
                entry_exit(&mut plans, &white, fs, period, &p),
                Err(Unresolved::Input(_))
            ));
        }
    }
}
