//! Moments of a signal.

/// Mean of a slice (0 for an empty one).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Kurtosis E[(x - mu)^4] / sigma^4 (3 for a Gaussian signal).
pub fn kurtosis(x: &[f64]) -> f64 {
    let m = mean(x);
    let (mut m2, mut m4) = (0.0, 0.0);
    for v in x {
        let d = (v - m) * (v - m);
        m2 += d;
        m4 += d * d;
    }
    let n = x.len() as f64;
    if m2 == 0.0 {
        return 0.0;
    }
    (m4 / n) / (m2 / n).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kurtosis_of_known_distributions() {
        // a sine has kurtosis 1.5; a sparse impulse train a very large one
        let s: Vec<f64> = (0..10_000).map(|i| (i as f64 * 0.0123).sin()).collect();
        assert!((kurtosis(&s) - 1.5).abs() < 0.01);
        let mut imp = vec![0.0; 10_000];
        for i in (0..10_000).step_by(1000) {
            imp[i] = 1.0;
        }
        assert!(kurtosis(&imp) > 90.0);
        assert!((rms(&[3.0, -3.0]) - 3.0).abs() < 1e-12);
    }
}
