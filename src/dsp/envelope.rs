//! Analytic signal and the squared envelope spectrum.

use super::Plans;
use rustfft::num_complex::Complex;

/// Analytic signal by the FFT (negative frequencies removed), same length as `x`.
pub fn analytic(plans: &mut Plans, x: &[f64]) -> Vec<Complex<f64>> {
    let n = x.len();
    let planner = &mut plans.complex;
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut buf);
    for (k, b) in buf.iter_mut().enumerate() {
        let gain = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            1.0
        } else if k < n.div_ceil(2) {
            2.0
        } else {
            0.0
        };
        *b *= gain / n as f64;
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    buf
}

/// Squared envelope spectrum: |DFT(|x_a|^2 - mean)| / n, bins k * fs / n for k < n / 2.
pub fn squared_envelope_spectrum(plans: &mut Plans, x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let a = analytic(plans, x);
    let env: Vec<f64> = a.iter().map(|c| c.norm_sqr()).collect();
    let m = env.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = env.iter().map(|&e| Complex::new(e - m, 0.0)).collect();
    plans.complex.plan_fft_forward(n).process(&mut buf);
    buf[..n / 2].iter().map(|c| c.norm() / n as f64).collect()
}

/// The squared envelope spectrum of `x` band-passed to `lo_hz..=hi_hz` (brick wall):
/// `squared_envelope_spectrum(bandpass_fft(x, ..))` in three transforms (two of them real)
/// instead of five: the band's analytic signal is its positive-frequency bins doubled, so
/// one forward and one inverse transform give it, and one more the envelope's spectrum.
pub fn banded_squared_envelope_spectrum(
    plans: &mut Plans,
    x: &[f64],
    fs: f64,
    lo_hz: f64,
    hi_hz: f64,
) -> Vec<f64> {
    banded_squared_envelope_spectra(plans, x, fs, &[(lo_hz, hi_hz)])
        .pop()
        .unwrap_or_default()
}

/// [`banded_squared_envelope_spectrum`] of several bands of one signal: the forward
/// transform is shared, each band costs two more.
pub fn banded_squared_envelope_spectra(
    plans: &mut Plans,
    x: &[f64],
    fs: f64,
    bands: &[(f64, f64)],
) -> Vec<Vec<f64>> {
    let n = x.len();
    if n == 0 {
        return bands.iter().map(|_| Vec::new()).collect();
    }
    let mut input = x.to_vec();
    let r2c = plans.real.plan_fft_forward(n);
    let mut half = r2c.make_output_vec();
    // lengths from the plan itself: the transform cannot refuse them
    let _ = r2c.process(&mut input, &mut half);
    let mut out = Vec::with_capacity(bands.len());
    let mut buf = vec![Complex::new(0.0, 0.0); n];
    let mut centred = vec![0.0; n];
    let r2c = plans.real.plan_fft_forward(n);
    let mut spec = r2c.make_output_vec();
    for &(lo_hz, hi_hz) in bands {
        buf.fill(Complex::new(0.0, 0.0));
        for (k, h) in half.iter().enumerate() {
            let f = k as f64 * fs / n as f64;
            if f < lo_hz || f > hi_hz {
                continue;
            }
            let edge = k == 0 || (n.is_multiple_of(2) && k == n / 2);
            buf[k] = h * if edge { 1.0 } else { 2.0 } / n as f64;
        }
        plans.complex.plan_fft_inverse(n).process(&mut buf);
        let m = buf.iter().map(|c| c.norm_sqr()).sum::<f64>() / n as f64;
        for (c, b) in centred.iter_mut().zip(&buf) {
            *c = b.norm_sqr() - m;
        }
        let _ = r2c.process(&mut centred, &mut spec);
        out.push(spec[..n / 2].iter().map(|c| c.norm() / n as f64).collect());
    }
    out
}

/// Zero-phase band-pass by FFT masking (brick wall between `lo_hz` and `hi_hz`).
pub fn bandpass_fft(plans: &mut Plans, x: &[f64], fs: f64, lo_hz: f64, hi_hz: f64) -> Vec<f64> {
    let n = x.len();
    let planner = &mut plans.complex;
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut buf);
    for (k, b) in buf.iter_mut().enumerate() {
        let f = k.min(n - k) as f64 * fs / n as f64;
        if f < lo_hz || f > hi_hz {
            *b = Complex::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|c| c.re / n as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn am_signal_envelope_has_the_modulation_line() {
        // (1 + 0.5 cos(2 pi 10 t)) cos(2 pi 1000 t): squared envelope has a 10 Hz line of
        // amplitude |2 * 0.5 / 2| = 0.5 (from (1 + m cos)^2 = 1 + 2 m cos + ...)
        let fs = 8000.0;
        let n = 8000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                (1.0 + 0.5 * (2.0 * PI * 10.0 * t).cos()) * (2.0 * PI * 1000.0 * t).cos()
            })
            .collect();
        let ses = squared_envelope_spectrum(&mut Plans::new(), &x);
        assert!((ses[10] - 0.5).abs() < 1e-6, "{}", ses[10]);
        // second harmonic from m^2/2 cos(2 w t): amplitude 0.125 / 2
        assert!((ses[20] - 0.0625).abs() < 1e-6, "{}", ses[20]);
        assert!(ses[15] < 1e-9);
    }

    #[test]
    fn the_banded_envelope_spectrum_is_the_envelope_spectrum_of_the_band() {
        // two AM carriers, one in the band and one out of it, on an even and an odd length
        // (1 Hz bins both)
        for n in [8000, 7999] {
            let fs = n as f64;
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    let t = i as f64 / fs;
                    (1.0 + 0.5 * (2.0 * PI * 10.0 * t).cos()) * (2.0 * PI * 1000.0 * t).cos()
                        + (1.0 + 0.8 * (2.0 * PI * 37.0 * t).cos()) * (2.0 * PI * 3000.0 * t).cos()
                })
                .collect();
            let mut plans = Plans::new();
            let banded = bandpass_fft(&mut plans, &x, fs, 500.0, 2000.0);
            let two_pass = squared_envelope_spectrum(&mut plans, &banded);
            let one_pass = banded_squared_envelope_spectrum(&mut plans, &x, fs, 500.0, 2000.0);
            assert_eq!(one_pass.len(), two_pass.len());
            // the same bins by another order of operations: equal to rounding of the 0.5 line
            let worst = one_pass
                .iter()
                .zip(&two_pass)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-12, "{n}: {worst}");
            // the out-of-band carrier's 37 Hz modulation is gone, the 10 Hz one is there
            assert!((one_pass[10] - 0.5).abs() < 1e-9, "{}", one_pass[10]);
            assert!(one_pass[37] < 1e-9, "{}", one_pass[37]);
        }
    }
}
