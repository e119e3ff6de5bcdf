//! The shaft speed the analysis uses, one algorithm for a live stream and a bag: the speed
//! the simulator's state message declares when there is one, else the median spacing of the
//! tacho pulses (robust to a missed or a doubled pulse).

use std::collections::VecDeque;

/// Mean shaft speed, Hz, from tacho pulse positions (fractional sample indices, any order),
/// or None with fewer than three distinct pulses.
pub fn speed_from_pulses(
    positions: &[f64],
    sample_rate_hz: f64,
    pulses_per_rev: u32,
) -> Option<f64> {
    let mut p: Vec<f64> = positions
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    p.sort_by(|a, b| a.total_cmp(b));
    let mut d: Vec<f64> = p
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.len() < 2 {
        return None;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    let v = sample_rate_hz / (d[d.len() / 2] * pulses_per_rev.max(1) as f64);
    (v.is_finite() && v > 0.0).then_some(v)
}

/// The speed of a live stream: the declared speed if the state said it, else the tacho's,
/// over the most recent pulses.
#[derive(Debug, Clone, Default)]
pub struct SpeedEstimator {
    declared_hz: Option<f64>,
    pulses: VecDeque<f64>,
    sample_rate_hz: f64,
    pulses_per_rev: u32,
}

/// Pulses kept for the median: enough to outvote a few missed ones.
const PULSES_KEPT: usize = 64;

impl SpeedEstimator {
    pub fn new() -> Self {
        Self::default()
    }

    /// The speed a state message declares (ignored unless finite and positive).
    pub fn declare(&mut self, shaft_speed_hz: f64) {
        if shaft_speed_hz.is_finite() && shaft_speed_hz > 0.0 {
            self.declared_hz = Some(shaft_speed_hz);
        }
    }

    /// One tacho block's pulses.
    pub fn push_tacho(&mut self, sample_rate_hz: f64, pulses_per_rev: u32, positions: &[f64]) {
        if sample_rate_hz != self.sample_rate_hz || pulses_per_rev != self.pulses_per_rev {
            self.pulses.clear();
            self.sample_rate_hz = sample_rate_hz;
            self.pulses_per_rev = pulses_per_rev;
        }
        self.pulses.extend(positions.iter().copied());
        while self.pulses.len() > PULSES_KEPT {
            self.pulses.pop_front();
        }
    }

    /// Forgets the pulses (the stream restarted).
    pub fn restart(&mut self) {
        self.pulses.clear();
    }

    /// The shaft speed, Hz, or None while neither the state nor enough pulses have come.
    pub fn shaft_speed_hz(&self) -> Option<f64> {
        self.declared_hz.or_else(|| {
            let (a, b) = self.pulses.as_slices();
            speed_from_pulses(&[a, b].concat(), self.sample_rate_hz, self.pulses_per_rev)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_spacing_survives_a_missed_pulse() {
        // 10 Hz at 48 kHz, one pulse per revolution, the fourth pulse missing
        let p: Vec<f64> = [0, 1, 2, 4, 5, 6]
            .iter()
            .map(|&k| 123.25 + 4800.0 * k as f64)
            .collect();
        let v = speed_from_pulses(&p, 48_000.0, 1).unwrap_or(0.0);
        assert!((v - 10.0).abs() < 1e-12, "{v}");
        // two pulses per revolution halve the spacing, not the speed
        let p2: Vec<f64> = (0..6).map(|k| 2400.0 * k as f64).collect();
        let v2 = speed_from_pulses(&p2, 48_000.0, 2).unwrap_or(0.0);
        assert!((v2 - 10.0).abs() < 1e-12, "{v2}");
        assert_eq!(speed_from_pulses(&[0.0, 4800.0], 48_000.0, 1), None);
    }

    #[test]
    fn the_declared_speed_wins_and_the_tacho_fills_in() {
        let mut s = SpeedEstimator::new();
        assert_eq!(s.shaft_speed_hz(), None);
        for k in 0..3 {
            s.push_tacho(48_000.0, 1, &[k as f64 * 4000.0]);
        }
        let v = s.shaft_speed_hz().unwrap_or(0.0);
        assert!((v - 12.0).abs() < 1e-12, "{v}");
        s.declare(f64::NAN);
        assert!((s.shaft_speed_hz().unwrap_or(0.0) - 12.0).abs() < 1e-12);
        s.declare(10.0);
        assert_eq!(s.shaft_speed_hz(), Some(10.0));
    }
}
