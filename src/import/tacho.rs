//! Tacho pulses from a recorded tacho signal, pure: rising edges through a threshold with
//! hysteresis, placed to a fraction of a sample.

/// A tacho signal without pulses in it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TachoError {
    #[error("the signal is flat (its 2nd and 98th percentiles are both {0}): no pulses to detect")]
    Flat(f64),
}

/// The rising edges of `x` as fractional sample positions. The threshold is halfway
/// between the signal's low and high levels (its 2nd and 98th percentiles, so a few
/// spikes cannot set it), with a hysteresis of a fifth of that span: an edge counts once
/// the signal has been below the lower level since the last edge, so noise on a slow edge
/// is not a second pulse. The position is interpolated linearly at the threshold.
pub fn pulses(x: &[f64]) -> Result<Vec<f64>, TachoError> {
    let mut s: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if s.is_empty() {
        return Ok(Vec::new());
    }
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(0.02), at(0.98));
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        return Err(TachoError::Flat(lo));
    }
    let mid = 0.5 * (lo + hi);
    let band = 0.1 * (hi - lo);
    let (low, high) = (mid - band, mid + band);
    let mut armed = x.first().is_some_and(|&v| v < low);
    let mut out = Vec::new();
    for k in 1..x.len() {
        let (a, b) = (x[k - 1], x[k]);
        if b < low {
            armed = true;
        } else if armed && b >= high {
            armed = false;
            // the crossing of the midpoint at or before k, searched back over the edge
            let mut j = k;
            while j > 0 && x[j - 1] >= mid {
                j -= 1;
            }
            let (p, q) = if j > 0 { (x[j - 1], x[j]) } else { (a, b) };
            let frac = if q > p { (mid - p) / (q - p) } else { 0.0 };
            out.push((j as f64 - 1.0 + frac.clamp(0.0, 1.0)).max(0.0));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square wave at 25 Hz sampled at 12 kHz, with a slow edge carrying noise: one pulse
    /// per period, placed where the analytic edge crosses the midpoint.
    #[test]
    fn square_pulses_are_found_once_each_at_their_edge() {
        let fs = 12_000.0;
        let period = fs / 25.0; // 480 samples
        let x: Vec<f64> = (0..12_000)
            .map(|k| {
                let ph = (k as f64 + 0.3) % period;
                // a 10-sample rising ramp from 0 to 5 V, with ripple on it
                let v = if ph < 10.0 {
                    0.5 * ph
                } else if ph < 240.0 {
                    5.0
                } else {
                    0.0
                };
                v + 0.3 * ((k as f64) * 2.1).sin()
            })
            .collect();
        let p = pulses(&x).unwrap_or_default();
        assert_eq!(p.len(), 25, "{p:?}");
        for (k, pos) in p.iter().enumerate() {
            // the ramp crosses 2.5 V 5 samples after the period starts (at -0.3); the
            // ripple moves the linear crossing by at most a sample
            let want = k as f64 * period - 0.3 + 5.0;
            assert!((pos - want).abs() < 1.0, "pulse {k} at {pos}, want {want}");
        }
        // each crossing moves by at most ripple / slope = 0.6 samples, a spacing by 1.2 of
        // 480: 0.25 % of the speed
        let speed = crate::diag::speed::speed_from_pulses(&p, fs, 1).unwrap_or(0.0);
        assert!((speed - 25.0).abs() < 0.07, "{speed}");
    }

    #[test]
    fn a_flat_signal_has_no_pulses_and_says_so() {
        assert_eq!(pulses(&[1.0; 100]), Err(TachoError::Flat(1.0)));
        assert_eq!(pulses(&[]), Ok(Vec::new()));
    }
}
