//! Power and cross spectra (Welch), windows.

use super::Plans;
use super::window::WindowKind;
use rustfft::num_complex::Complex;

/// One-sided Welch PSD (units^2 / Hz), Hann window of `nfft`, 50 % overlap, segment means
/// removed. Bin k is at k * fs / nfft, for k = 0 ..= nfft / 2.
pub fn welch_psd(plans: &mut Plans, x: &[f64], fs: f64, nfft: usize) -> Vec<f64> {
    let w = plans.window(WindowKind::Hann, nfft);
    let norm: f64 = w.iter().map(|v| v * v).sum();
    let fft = plans.real.plan_fft_forward(nfft);
    let mut inp = fft.make_input_vec();
    let mut out = fft.make_output_vec();
    let half = nfft / 2;
    let mut acc = vec![0.0; half + 1];
    let hop = nfft / 2;
    let mut segments = 0usize;
    let mut start = 0;
    while start + nfft <= x.len() {
        let seg = &x[start..start + nfft];
        let m = seg.iter().sum::<f64>() / nfft as f64;
        for ((b, s), wi) in inp.iter_mut().zip(seg).zip(w.iter()) {
            *b = (s - m) * wi;
        }
        // the buffers match the plan by construction
        let _ = fft.process(&mut inp, &mut out);
        for (a, b) in acc.iter_mut().zip(&out) {
            *a += b.norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let scale = density_scale(segments, fs, norm);
    for (k, a) in acc.iter_mut().enumerate() {
        *a *= scale * if k == 0 || k == half { 1.0 } else { 2.0 };
    }
    acc
}

/// Welch's scale from summed |FFT|^2 to a density: 1 / (segments fs sum(w^2)); 0 without
/// segments.
fn density_scale(segments: usize, fs: f64, window_energy: f64) -> f64 {
    if segments > 0 {
        1.0 / (segments as f64 * fs * window_energy)
    } else {
        0.0
    }
}

/// The three Welch spectra S_uv, S_uu, S_vv in one pass (two FFTs per segment).
pub fn welch_csd3(
    plans: &mut Plans,
    u: &[Complex<f64>],
    v: &[Complex<f64>],
    fs: f64,
    nfft: usize,
) -> (Vec<Complex<f64>>, Vec<f64>, Vec<f64>) {
    let n = u.len().min(v.len());
    let w = plans.window(WindowKind::Hann, nfft);
    let norm: f64 = w.iter().map(|x| x * x).sum();
    let fft = plans.complex.plan_fft_forward(nfft);
    let mut uv = vec![Complex::new(0.0, 0.0); nfft];
    let mut uu = vec![0.0; nfft];
    let mut vv = vec![0.0; nfft];
    let mut bu = vec![Complex::new(0.0, 0.0); nfft];
    let mut bv = vec![Complex::new(0.0, 0.0); nfft];
    let mut scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let hop = nfft / 2;
    let mut segments = 0usize;
    let mut start = 0;
    while start + nfft <= n {
        let mu = u[start..start + nfft].iter().sum::<Complex<f64>>() / nfft as f64;
        let mv = v[start..start + nfft].iter().sum::<Complex<f64>>() / nfft as f64;
        for i in 0..nfft {
            bu[i] = (u[start + i] - mu) * w[i];
            bv[i] = (v[start + i] - mv) * w[i];
        }
        fft.process_with_scratch(&mut bu, &mut scratch);
        fft.process_with_scratch(&mut bv, &mut scratch);
        for i in 0..nfft {
            uv[i] += bu[i] * bv[i].conj();
            uu[i] += bu[i].norm_sqr();
            vv[i] += bv[i].norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let scale = density_scale(segments, fs, norm);
    uv.iter_mut().for_each(|a| *a *= scale);
    uu.iter_mut().for_each(|a| *a *= scale);
    vv.iter_mut().for_each(|a| *a *= scale);
    (uv, uu, vv)
}

/// [`welch_csd3`] for v = conj(u), the two frequency-shifted copies of a real signal that
/// a spectral correlation slice compares: the FFT of conj(u) is U's conjugate mirrored,
/// V(k) = conj(U(-k)), so one FFT per segment gives all three spectra.
pub fn welch_csd3_conjugate(
    plans: &mut Plans,
    u: &[Complex<f64>],
    fs: f64,
    nfft: usize,
) -> (Vec<Complex<f64>>, Vec<f64>, Vec<f64>) {
    let w = plans.window(WindowKind::Hann, nfft);
    let norm: f64 = w.iter().map(|x| x * x).sum();
    let fft = plans.complex.plan_fft_forward(nfft);
    let mut uv = vec![Complex::new(0.0, 0.0); nfft];
    let mut uu = vec![0.0; nfft];
    let mut bu = vec![Complex::new(0.0, 0.0); nfft];
    let mut scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let hop = nfft / 2;
    let mut segments = 0usize;
    let mut start = 0;
    while start + nfft <= u.len() {
        let mu = u[start..start + nfft].iter().sum::<Complex<f64>>() / nfft as f64;
        for i in 0..nfft {
            bu[i] = (u[start + i] - mu) * w[i];
        }
        fft.process_with_scratch(&mut bu, &mut scratch);
        // U(k) conj(V(k)) = U(k) U(-k)
        uv[0] += bu[0] * bu[0];
        for i in 1..nfft {
            uv[i] += bu[i] * bu[nfft - i];
        }
        for i in 0..nfft {
            uu[i] += bu[i].norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let scale = density_scale(segments, fs, norm);
    uv.iter_mut().for_each(|a| *a *= scale);
    uu.iter_mut().for_each(|a| *a *= scale);
    // |V(k)|^2 = |U(-k)|^2
    let vv = (0..nfft).map(|k| uu[(nfft - k) % nfft]).collect();
    (uv, uu, vv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn white_noise_psd_integrates_to_its_variance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let fs = 1000.0;
        let x: Vec<f64> = (0..200_000)
            .map(|_| {
                2.0 * {
                    let v: f64 = StandardNormal.sample(&mut rng);
                    v
                }
            })
            .collect();
        let p = welch_psd(&mut Plans::new(), &x, fs, 256);
        // flat at sigma^2 / (fs / 2) = 4 / 500 per Hz; 780 averages -> 3.6 % per bin
        let mean = p[5..120].iter().sum::<f64>() / 115.0;
        assert!((mean - 0.008).abs() < 0.0004, "{mean}");
        let total: f64 = p.iter().sum::<f64>() * fs / 256.0;
        assert!((total - 4.0).abs() < 0.15, "{total}");
    }

    #[test]
    fn parzen_is_symmetric_and_peaks_at_one() {
        let w = super::super::window::parzen(64);
        for i in 0..32 {
            assert!((w[i] - w[63 - i]).abs() < 1e-12);
        }
        assert!((w[31] - 1.0).abs() < 0.01 && w[0] < 0.001);
    }

    #[test]
    fn the_conjugate_pair_spectra_equal_the_general_ones() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let fs = 1000.0;
        let u: Vec<Complex<f64>> = (0..20_000)
            .map(|n| {
                let x: f64 = StandardNormal.sample(&mut rng);
                Complex::from_polar(x, -0.37 * n as f64)
            })
            .collect();
        let v: Vec<Complex<f64>> = u.iter().map(|c| c.conj()).collect();
        let p = &mut Plans::new();
        let (a, b, c) = welch_csd3(p, &u, &v, fs, 256);
        let (x, y, z) = welch_csd3_conjugate(p, &u, fs, 256);
        // the same sums in another order: equal to rounding (1e-12 of the spectrum's scale)
        let scale = b.iter().cloned().fold(0.0, f64::max);
        for k in 0..256 {
            assert!((a[k] - x[k]).norm() < 1e-12 * scale, "uv {k}");
            assert!((b[k] - y[k]).abs() < 1e-12 * scale, "uu {k}");
            assert!((c[k] - z[k]).abs() < 1e-12 * scale, "vv {k}");
        }
    }
}
