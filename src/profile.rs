//! A quantity that changes over a run: piecewise linear in time between knots, held before
//! the first and after the last. The drive's speed and load torque are profiles; a timeline
//! event or a live change rewrites a profile's future ([`Profile::ramp_from`]).
//!
//! ```
//! use rigsim::profile::Profile;
//! let p = Profile::new(vec![(0.0, 6.0), (10.0, 18.0)]).expect("valid knots");
//! assert_eq!(p.value(-1.0), 6.0);
//! assert_eq!(p.value(5.0), 12.0);
//! assert_eq!(p.slope(5.0), 1.2);
//! assert_eq!(p.value(20.0), 18.0);
//! // the integral from 0 to 10 s is the trapezoid
//! assert!((p.integral(10.0) - 120.0).abs() < 1e-12);
//! ```

/// Knots that do not make a profile: times not increasing, or a value not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("a profile needs at least one [t_s, value] point")]
    Empty,
    #[error("point {index} is [{t_s}, {value}]: times and values must be finite numbers")]
    NotFinite { index: usize, t_s: f64, value: f64 },
    #[error(
        "point {index} is at t = {t_s} s, not after the point before it ({before_s} s): \
         times must increase strictly"
    )]
    NotIncreasing {
        index: usize,
        t_s: f64,
        before_s: f64,
    },
}

/// One linear piece, starting at `t_s`, with the running integral at its start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t_s: f64,
    value: f64,
    slope: f64,
    /// integral of the profile from the first knot to `t_s`
    area: f64,
}

/// A piecewise-linear, held function of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    knots: Vec<(f64, f64)>,
    /// one piece per knot: piece k runs from knot k to knot k + 1 (the last one is held)
    pieces: Vec<Piece>,
    /// integral from the first knot to t = 0, so that [`Profile::integral`] is 0 at t = 0
    area_at_zero: f64,
}

impl Profile {
    /// A profile through `knots` (t_s, value), times strictly increasing.
    pub fn new(knots: Vec<(f64, f64)>) -> Result<Profile, ProfileError> {
        if knots.is_empty() {
            return Err(ProfileError::Empty);
        }
        for (index, w) in knots.iter().enumerate() {
            if !(w.0.is_finite() && w.1.is_finite()) {
                return Err(ProfileError::NotFinite {
                    index,
                    t_s: w.0,
                    value: w.1,
                });
            }
            if index > 0 && w.0 <= knots[index - 1].0 {
                return Err(ProfileError::NotIncreasing {
                    index,
                    t_s: w.0,
                    before_s: knots[index - 1].0,
                });
            }
        }
        let mut pieces = Vec::with_capacity(knots.len());
        let mut area = 0.0;
        for (k, &(t, v)) in knots.iter().enumerate() {
            let slope = match knots.get(k + 1) {
                Some(&(t1, v1)) => (v1 - v) / (t1 - t),
                None => 0.0,
            };
            pieces.push(Piece {
                t_s: t,
                value: v,
                slope,
                area,
            });
            if let Some(&(t1, _)) = knots.get(k + 1) {
                let h = t1 - t;
                area += h * (v + 0.5 * slope * h);
            }
        }
        let mut p = Profile {
            knots,
            pieces,
            area_at_zero: 0.0,
        };
        p.area_at_zero = p.area_from_first(0.0);
        Ok(p)
    }

    /// A constant profile.
    pub fn constant(value: f64) -> Profile {
        Profile {
            knots: vec![(0.0, value)],
            pieces: vec![Piece {
                t_s: 0.0,
                value,
                slope: 0.0,
                area: 0.0,
            }],
            area_at_zero: 0.0,
        }
    }

    /// The knots, (t_s, value).
    pub fn knots(&self) -> &[(f64, f64)] {
        &self.knots
    }

    /// True for a profile with one value throughout.
    pub fn is_constant(&self) -> bool {
        self.knots.iter().all(|k| k.1 == self.knots[0].1)
    }

    /// Index of the piece holding `t` (the first piece also holds every earlier time).
    #[inline]
    fn piece(&self, t: f64) -> &Piece {
        let k = self.pieces.partition_point(|p| p.t_s <= t);
        &self.pieces[k.saturating_sub(1)]
    }

    /// Value at time `t`.
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        let p = self.piece(t);
        if t < p.t_s {
            return p.value;
        }
        p.value + p.slope * (t - p.t_s)
    }

    /// Rate of change at `t` (the later piece's at a knot; 0 where held).
    #[inline]
    pub fn slope(&self, t: f64) -> f64 {
        let p = self.piece(t);
        if t < p.t_s { 0.0 } else { p.slope }
    }

    fn area_from_first(&self, t: f64) -> f64 {
        let p = self.piece(t);
        let h = t - p.t_s;
        if h < 0.0 {
            return p.area + p.value * h;
        }
        p.area + h * (p.value + 0.5 * p.slope * h)
    }

    /// Integral of the profile from 0 to `t` (negative for t < 0).
    #[inline]
    pub fn integral(&self, t: f64) -> f64 {
        self.area_from_first(t) - self.area_at_zero
    }

    /// Smallest and largest value.
    pub fn range(&self) -> (f64, f64) {
        self.knots
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
                (lo.min(k.1), hi.max(k.1))
            })
    }

    /// The largest |slope| of any piece.
    pub fn steepest(&self) -> f64 {
        self.pieces
            .iter()
            .map(|p| p.slope.abs())
            .fold(0.0, f64::max)
    }

    /// This profile until `next` begins (its first knot), then `next`: a running drive's
    /// whole history when a change carries only the profile from its own instant on. The
    /// knots are those [`Profile::ramp_from`] would have made of the whole history, so the
    /// integral (the shaft's angle) is the same to the bit.
    pub fn continued_by(&self, next: &Profile) -> Profile {
        let from_s = next.knots[0].0;
        let mut knots: Vec<(f64, f64)> = self
            .knots
            .iter()
            .copied()
            .filter(|k| k.0 < from_s)
            .collect();
        knots.extend_from_slice(&next.knots);
        // cannot fail: both were valid profiles and the times still increase
        Profile::new(knots).unwrap_or_else(|_| next.clone())
    }

    /// The knots from `t_s` on, the first of them at `t_s`: what a change that takes effect
    /// at `t_s` needs to carry (the past is the run's, not the change's).
    pub fn since(&self, t_s: f64) -> Vec<(f64, f64)> {
        let mut knots = vec![(t_s, self.value(t_s))];
        knots.extend(self.knots.iter().copied().filter(|k| k.0 > t_s));
        knots
    }

    /// The same profile up to `t_s`, then a ramp at `rate` (per second, > 0) from its value
    /// there to `target`, held after: what a changed set point does to a running drive. The
    /// values before `t_s` are unchanged, so the integral stays continuous.
    pub fn ramp_from(&self, t_s: f64, target: f64, rate: f64) -> Profile {
        let now = self.value(t_s);
        let mut knots: Vec<(f64, f64)> = self.knots.iter().copied().filter(|k| k.0 < t_s).collect();
        knots.push((t_s, now));
        let span = (target - now).abs() / rate;
        if span > 0.0 && span.is_finite() {
            knots.push((t_s + span, target));
        } else if target != now {
            // an unbounded rate is a step, one nanosecond long
            knots.push((t_s + 1e-9, target));
        }
        // cannot fail: times increase and the values are those of a valid profile or finite
        Profile::new(knots).unwrap_or_else(|_| Profile::constant(target))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_is_exact_on_every_piece_and_zero_at_zero() {
        let p = Profile::new(vec![(-1.0, 4.0), (2.0, 10.0), (3.0, 2.0)]).unwrap_or_else(|e| {
            panic!("{e}");
        });
        assert_eq!(p.integral(0.0), 0.0);
        // trapezoid sums by hand: from 0 (value 6) to 2 (value 10): 16; 2..3: 6; then held at 2
        assert!((p.integral(2.0) - 16.0).abs() < 1e-12);
        assert!((p.integral(3.0) - 22.0).abs() < 1e-12);
        assert!((p.integral(5.0) - 26.0).abs() < 1e-12);
        // before the first knot the value 4 is held
        assert!((p.integral(-2.0) - (-(6.0 + 4.0) / 2.0 * 1.0 - 4.0)).abs() < 1e-12);
        // the derivative of the integral is the value (central difference, smooth piece)
        let h = 1e-6;
        let d = (p.integral(1.0 + h) - p.integral(1.0 - h)) / (2.0 * h);
        assert!((d - p.value(1.0)).abs() < 1e-6, "{d}");
    }

    #[test]
    fn bad_knots_are_named() {
        assert_eq!(Profile::new(vec![]), Err(ProfileError::Empty));
        assert!(matches!(
            Profile::new(vec![(0.0, 1.0), (0.0, 2.0)]),
            Err(ProfileError::NotIncreasing { index: 1, .. })
        ));
        assert!(matches!(
            Profile::new(vec![(0.0, f64::NAN)]),
            Err(ProfileError::NotFinite { index: 0, .. })
        ));
    }

    #[test]
    fn a_ramp_keeps_the_past_and_the_integral_continuous() {
        let p = Profile::new(vec![(0.0, 10.0), (4.0, 14.0)]).unwrap_or_else(|e| panic!("{e}"));
        let q = p.ramp_from(2.0, 8.0, 2.0);
        assert_eq!(q.knots(), &[(0.0, 10.0), (2.0, 12.0), (4.0, 8.0)]);
        for t in [-1.0, 0.5, 1.999] {
            assert_eq!(q.value(t), p.value(t));
            assert!((q.integral(t) - p.integral(t)).abs() < 1e-12);
        }
        assert_eq!(q.value(3.0), 10.0);
        assert_eq!(q.value(9.0), 8.0);
        assert_eq!(q.slope(3.0), -2.0);
    }

    #[test]
    fn a_history_continued_by_a_changes_future_is_the_whole_ramp_to_the_bit() {
        // three changes, each carrying only its future, rebuild the profile the changes
        // would have made of the whole history: the same knots, so the same integral bits
        let mut whole =
            Profile::new(vec![(0.0, 6.0), (5.0, 18.0)]).unwrap_or_else(|e| panic!("{e}"));
        let mut running = whole.clone();
        for (t_s, target) in [(1.5, 9.0), (1.5, 12.0), (4.25, 7.0)] {
            whole = whole.ramp_from(t_s, target, 3.0);
            let carried = Profile::new(whole.since(t_s)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(carried.knots()[0], (t_s, whole.value(t_s)));
            running = running.continued_by(&carried);
            assert_eq!(running, whole);
        }
        for t in [0.3, 1.5, 2.0, 4.25, 9.0] {
            assert_eq!(running.integral(t).to_bits(), whole.integral(t).to_bits());
        }
    }
}
