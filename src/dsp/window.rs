//! Data windows: their shapes and the functions that make them.

use std::f64::consts::PI;

/// A data window's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum WindowKind {
    Hann,
    Parzen,
}

/// Hann window of length n (periodic form, for spectral analysis).
pub fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect()
}

/// Parzen (de la Vallee Poussin) window of length n.
pub fn parzen(n: usize) -> Vec<f64> {
    let half = n as f64 / 2.0;
    (0..n)
        .map(|i| {
            let x = ((i as f64 + 0.5) - half).abs() / half;
            if x <= 0.5 {
                1.0 - 6.0 * x * x + 6.0 * x * x * x
            } else {
                2.0 * (1.0 - x).powi(3)
            }
        })
        .collect()
}
