//! Power spectra.

use rustfft::{FftPlanner, num_complex::Complex};
use std::f64::consts::PI;

/// Hann window of length n (periodic form, for spectral analysis).
pub fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect()
}

/// One-sided Welch PSD (units^2 / Hz), Hann window of `nfft`, 50 % overlap.
/// Bin k is at k * fs / nfft, for k = 0 ..= nfft / 2.
pub fn welch_psd(x: &[f64], fs: f64, nfft: usize) -> Vec<f64> {
    let w = hann(nfft);
    let u: f64 = w.iter().map(|v| v * v).sum();
    let fft = FftPlanner::new().plan_fft_forward(nfft);
    let mut acc = vec![0.0; nfft / 2 + 1];
    let mut buf = vec![Complex::new(0.0, 0.0); nfft];
    let hop = nfft / 2;
    let mut segments = 0usize;
    let mut start = 0;
    while start + nfft <= x.len() {
        let seg = &x[start..start + nfft];
        let m = seg.iter().sum::<f64>() / nfft as f64;
        for ((b, s), wi) in buf.iter_mut().zip(seg).zip(&w) {
            *b = Complex::new((s - m) * wi, 0.0);
        }
        fft.process(&mut buf);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let scale = if segments > 0 {
        1.0 / (segments as f64 * fs * u)
    } else {
        0.0
    };
    let last = nfft / 2;
    for (k, a) in acc.iter_mut().enumerate() {
        *a *= scale * if k == 0 || k == last { 1.0 } else { 2.0 };
    }
    acc
}
