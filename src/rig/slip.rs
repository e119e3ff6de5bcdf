//! Random slip of the rolling elements: each ball's angle carries a small random offset
//! that varies from one ball pass to the next, so impact spacings jitter by ~1-2 %.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::ops::Range;

/// Per-ball slip offsets: independent Gaussian knots every `knot_s`, linearly interpolated.
///
/// With i.i.d. knots of standard deviation sigma and linear interpolation, the mean variance
/// (over a knot interval; the knot spacing must be incommensurate with the ball passes)
/// of an offset is (2/3) sigma^2; two neighbouring balls differ by sqrt(4/3) sigma, i.e. a
/// ball-pass spacing jitter of sqrt(4/3) sigma Z / (2 pi) of a period, whatever the race.
/// [`SlipJitter::sigma_for_percent`] inverts this.
#[derive(Debug, Clone)]
pub struct SlipJitter {
    balls: usize,
    knot_s: f64,
    sigma_rad: f64,
    /// index of the knot at or before the latest time asked for
    knot: i64,
    /// the knot before `prev`, so a time one interval back can still be asked for
    older: Vec<f64>,
    prev: Vec<f64>,
    next: Vec<f64>,
    rng: ChaCha8Rng,
}

impl SlipJitter {
    /// sigma (rad) of the knots that gives `percent` rms jitter of the ball-pass spacing.
    pub fn sigma_for_percent(percent: f64, balls_per_bearing: u32) -> f64 {
        let z = balls_per_bearing as f64;
        percent / 100.0 * 2.0 * std::f64::consts::PI / z / (4.0f64 / 3.0).sqrt()
    }

    pub fn new(balls: usize, knot_s: f64, sigma_rad: f64, t0: f64, mut rng: ChaCha8Rng) -> Self {
        let knot = super::fault::floor_i64(t0 / knot_s);
        let mut draw = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| sigma_rad * rng.sample::<f64, _>(StandardNormal))
                .collect()
        };
        let prev = draw(balls);
        let next = draw(balls);
        SlipJitter {
            balls,
            knot_s,
            sigma_rad,
            knot,
            older: prev.clone(),
            prev,
            next,
            rng,
        }
    }

    /// Writes the offsets of every ball at time `t` into `out`. Time may go back by at most
    /// one knot interval from the latest time asked for (a rejected trial step); earlier
    /// times are held at that interval's start.
    pub fn offsets(&mut self, t: f64, out: &mut [f64]) {
        let all = 0..self.balls.min(out.len());
        self.offsets_of(t, out, std::slice::from_ref(&all));
    }

    /// [`SlipJitter::offsets`] of the balls in `which` only (the others in `out` are left
    /// as they are); the knots drawn are the same, whichever balls are asked for.
    pub fn offsets_of(&mut self, t: f64, out: &mut [f64], which: &[Range<usize>]) {
        let n = out.len();
        if self.sigma_rad == 0.0 {
            for r in which {
                out[r.start.min(n)..r.end.min(n)].fill(0.0);
            }
            return;
        }
        let k = super::fault::floor_i64(t / self.knot_s);
        let (a, b, u) = if k < self.knot {
            let u = (t / self.knot_s - (self.knot - 1) as f64).max(0.0);
            (&self.older, &self.prev, u)
        } else {
            while self.knot < k {
                std::mem::swap(&mut self.older, &mut self.prev);
                std::mem::swap(&mut self.prev, &mut self.next);
                for x in self.next.iter_mut() {
                    *x = self.sigma_rad * self.rng.sample::<f64, _>(StandardNormal);
                }
                self.knot += 1;
            }
            (&self.prev, &self.next, t / self.knot_s - self.knot as f64)
        };
        let n = self.balls.min(out.len());
        for r in which {
            for j in r.start.min(n)..r.end.min(n) {
                out[j] = a[j] + (b[j] - a[j]) * u;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::f64::consts::PI;

    /// Kinematic check of the calibration: simulate the times at which successive balls pass
    /// a fixed point of the outer race and compare the spread of their spacing with the
    /// request. 4000 spacings give a standard error of the std estimate of ~1.1 %; the 10 %
    /// tolerance covers that and the interpolation's variation of variance within a knot.
    #[test]
    fn spacing_jitter_matches_the_requested_percent() {
        let z = 12u32;
        let pct = 1.5;
        let sigma = SlipJitter::sigma_for_percent(pct, z);
        let cage = 2.0 * PI * 4.067; // rad/s at 10 Hz shaft
        let period = 2.0 * PI / z as f64 / cage; // 1/BPFO
        let mut slip = SlipJitter::new(
            z as usize,
            0.618_034 * period,
            sigma,
            0.0,
            ChaCha8Rng::seed_from_u64(9),
        );
        let dt = period / 2000.0;
        let mut off = vec![0.0; z as usize];
        let mut last_angle = vec![0.0f64; z as usize];
        let mut crossings: Vec<f64> = Vec::new();
        let mut t = 0.0;
        while crossings.len() < 4001 {
            t += dt;
            slip.offsets(t, &mut off);
            for j in 0..z as usize {
                let a = (cage * t + j as f64 * 2.0 * PI / z as f64 + off[j]).rem_euclid(2.0 * PI);
                if a < last_angle[j] && t > 2.0 * period {
                    crossings.push(t);
                }
                last_angle[j] = a;
            }
        }
        crossings.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let sp: Vec<f64> = crossings
            .windows(2)
            .map(|w| (w[1] - w[0]) / period)
            .collect();
        let mean = sp.iter().sum::<f64>() / sp.len() as f64;
        let sd = (sp.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / sp.len() as f64).sqrt();
        assert!((mean - 1.0).abs() < 0.01, "mean spacing {mean}");
        assert!(
            (sd * 100.0 - pct).abs() < 0.1 * pct,
            "jitter {} %",
            sd * 100.0
        );
    }

    #[test]
    fn seeds_differ_and_repeat() {
        let mk = |s| SlipJitter::new(4, 0.01, 1e-3, 0.0, ChaCha8Rng::seed_from_u64(s));
        let (mut a, mut b, mut c) = (mk(1), mk(1), mk(2));
        let (mut oa, mut ob, mut oc) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
        for i in 0..100 {
            let t = i as f64 * 0.0037;
            a.offsets(t, &mut oa);
            b.offsets(t, &mut ob);
            c.offsets(t, &mut oc);
            assert_eq!(oa, ob);
        }
        assert_ne!(oa, oc);
    }

    #[test]
    fn a_time_one_knot_back_gives_what_it_gave_going_forward() {
        // a rejected trial step can cross a knot and come back: the values must not change
        let mk = || SlipJitter::new(3, 0.01, 1e-3, 0.0, ChaCha8Rng::seed_from_u64(4));
        let (mut fwd, mut back) = (mk(), mk());
        let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 3]);
        for i in 1..200 {
            let t = i as f64 * 0.0013;
            fwd.offsets(t, &mut a);
            // `back` has already been asked for a time up to one knot interval later
            back.offsets(t + 0.0099, &mut b);
            back.offsets(t, &mut b);
            assert_eq!(a, b, "t = {t}");
        }
    }
}
