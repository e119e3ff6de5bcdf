//! Time-synchronous averaging from tacho pulses (angular resampling), the separation used
//! for measured signals, and its residual.

use super::DspError;

/// The synchronous average over one revolution and the residual signal.
#[derive(Debug, Clone)]
pub struct Tsa {
    /// One revolution at `points` samples.
    pub average: Vec<f64>,
    /// x minus the average mapped back to time, over [start, end); zero outside.
    pub residual: Vec<f64>,
    pub start: usize,
    pub end: usize,
    pub revolutions: usize,
}

fn sample_at(x: &[f64], t: f64) -> f64 {
    let i = t.floor();
    let k = i as usize;
    if k + 1 >= x.len() {
        return x[x.len() - 1];
    }
    let f = t - i;
    x[k] * (1.0 - f) + x[k + 1] * f
}

/// Averages `x` over the revolutions delimited by `pulses` (fractional sample indices, one
/// per revolution), resampled to `points` per revolution.
pub fn tsa(x: &[f64], pulses: &[f64], points: usize) -> Result<Tsa, DspError> {
    let pulses: Vec<f64> = pulses
        .iter()
        .cloned()
        .filter(|p| *p >= 0.0 && *p < (x.len() - 1) as f64)
        .collect();
    if pulses.len() < 3 || points < 8 {
        return Err(DspError::TooShort {
            method: "TSA (revolutions)",
            need: 2,
            have: pulses.len().saturating_sub(1),
        });
    }
    let revs = pulses.len() - 1;
    let mut avg = vec![0.0; points];
    for r in 0..revs {
        let (a, b) = (pulses[r], pulses[r + 1]);
        for (j, s) in avg.iter_mut().enumerate() {
            *s += sample_at(x, a + (b - a) * j as f64 / points as f64);
        }
    }
    avg.iter_mut().for_each(|s| *s /= revs as f64);
    let start = pulses[0].ceil() as usize;
    let end = (pulses[revs].floor() as usize).min(x.len());
    let mut residual = vec![0.0; x.len()];
    let mut r = 0;
    for (n, res) in residual.iter_mut().enumerate().take(end).skip(start) {
        let t = n as f64;
        while r + 1 < revs && t >= pulses[r + 1] {
            r += 1;
        }
        let phase = (t - pulses[r]) / (pulses[r + 1] - pulses[r]) * points as f64;
        let i = phase.floor() as usize % points;
        let f = phase - phase.floor();
        let periodic = avg[i] * (1.0 - f) + avg[(i + 1) % points] * f;
        *res = x[n] - periodic;
    }
    Ok(Tsa {
        average: avg,
        residual,
        start,
        end,
        revolutions: revs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn averages_a_shaft_locked_signal_and_removes_it() {
        // 32nd shaft order at a slightly varying speed; the tacho follows the speed
        let fs = 10_000.0;
        let n = 100_000;
        let speed = |t: f64| 10.0 * (1.0 + 0.02 * (2.0 * PI * 0.3 * t).sin());
        let mut angle = vec![0.0; n];
        for i in 1..n {
            angle[i] = angle[i - 1] + 2.0 * PI * speed(i as f64 / fs) / fs;
        }
        let x: Vec<f64> = angle.iter().map(|a| (32.0 * a).sin()).collect();
        let mut pulses = Vec::new();
        for i in 1..n {
            let (a0, a1) = (angle[i - 1] / (2.0 * PI), angle[i] / (2.0 * PI));
            if a1.floor() > a0.floor() {
                pulses.push((i - 1) as f64 + (a1.floor() - a0) / (a1 - a0));
            }
        }
        let t = tsa(&x, &pulses, 1024).unwrap();
        assert!(t.revolutions >= 95);
        let peak = t.average.iter().cloned().fold(0.0, f64::max);
        assert!((peak - 1.0).abs() < 0.01, "{peak}");
        let r: f64 = t.residual[t.start..t.end]
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            / (t.end - t.start) as f64;
        // two linear interpolations (to the angle grid and back) of a 320 Hz tone sampled 31
        // times per cycle leave ~ (pi/31)^2 / 8 twice, plus the speed change within a revolution
        assert!(r.sqrt() < 0.05, "residual rms {}", r.sqrt());
    }
}
