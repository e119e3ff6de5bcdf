//! Spectral correlation S_x(alpha, f): the single-alpha slice by frequency shifting (any
//! alpha, symmetric convention), the Fast Spectral Correlation map over (alpha, f)
//! (Antoni, Xin & Hamzaoui 2017; asymmetric convention S(alpha, f) = E X(f) X*(f - alpha)),
//! the spectral coherence, and the dB comparison the paper plots.

use super::DspError;
use super::Plans;
use super::spectrum::welch_csd3_conjugate;
use super::window::WindowKind;
use super::window::hann;
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

/// S(alpha, f) at one cyclic frequency, f from 0 to fs/2.
#[derive(Debug, Clone)]
pub struct Slice {
    pub alpha_hz: f64,
    pub df_hz: f64,
    /// bins k df for k = 0 ..= nfft/2
    pub s: Vec<Complex<f64>>,
    /// the two-sided estimate, bins k df for k in 0..nfft (k >= nfft/2: negative f)
    pub two_sided: Vec<Complex<f64>>,
    /// the spectral coherence |S(alpha, f)| / sqrt(S(0, f + alpha/2) S(0, f - alpha/2))
    pub coherence: Vec<f64>,
}

/// The symmetric S(alpha, f) = E X(f + alpha/2) X*(f - alpha/2) by frequency shifting:
/// u = x e^{-j pi alpha t}, v = x e^{+j pi alpha t}, S = Welch CSD(u, v). Exact for any alpha.
pub fn slice(
    plans: &mut Plans,
    x: &[f64],
    fs: f64,
    alpha_hz: f64,
    nfft: usize,
) -> Result<Slice, DspError> {
    if x.len() < 4 * nfft {
        return Err(DspError::TooShort {
            method: "spectral correlation slice",
            need: 4 * nfft,
            have: x.len(),
        });
    }
    if alpha_hz == 0.0 {
        return Ok(psd_slice(plans, x, fs, nfft));
    }
    let w = PI * alpha_hz / fs;
    // the phasor e^{-j w n} by recurrence, re-anchored exactly every 1024 samples
    let step = Complex::from_polar(1.0, -w);
    let mut u = Vec::with_capacity(x.len());
    let mut ph = Complex::new(1.0, 0.0);
    for (n, &xv) in x.iter().enumerate() {
        if n % 1024 == 0 {
            ph = Complex::from_polar(1.0, -w * n as f64);
        }
        u.push(ph * xv);
        ph *= step;
    }
    // v = x e^{+j pi alpha t} = conj(u): its spectra come from u's
    let (two_sided, pu, pv) = welch_csd3_conjugate(plans, &u, fs, nfft);
    let half = nfft / 2;
    let coherence = (0..=half)
        .map(|k| {
            let d = (pu[k] * pv[k]).sqrt();
            if d > 0.0 {
                two_sided[k].norm() / d
            } else {
                0.0
            }
        })
        .collect();
    Ok(Slice {
        alpha_hz,
        df_hz: fs / nfft as f64,
        s: two_sided[..=half].to_vec(),
        two_sided,
        coherence,
    })
}

/// alpha = 0: the two-sided PSD of the real signal (real FFTs; coherence 1 by definition).
fn psd_slice(plans: &mut Plans, x: &[f64], fs: f64, nfft: usize) -> Slice {
    let one = super::spectrum::welch_psd(plans, x, fs, nfft);
    let half = nfft / 2;
    // one-sided to two-sided: halve all but DC and Nyquist, mirror
    let two: Vec<Complex<f64>> = (0..nfft)
        .map(|k| {
            let i = if k <= half { k } else { nfft - k };
            let v = if i == 0 || i == half {
                one[i]
            } else {
                0.5 * one[i]
            };
            Complex::new(v, 0.0)
        })
        .collect();
    Slice {
        alpha_hz: 0.0,
        df_hz: fs / nfft as f64,
        s: two[..=half].to_vec(),
        coherence: vec![1.0; half + 1],
        two_sided: two,
    }
}

/// 10 log10(|faulty| / |baseline|) bin by bin (the paper's figure 11), floored at 1e-30.
pub fn db_difference(faulty: &[Complex<f64>], baseline: &[Complex<f64>]) -> Vec<f64> {
    faulty
        .iter()
        .zip(baseline)
        .map(|(a, b)| super::db::power_ratio_db(a.norm(), b.norm()))
        .collect()
}

/// The Fast SC map: |S(alpha, f)| for alpha in [0, alpha_max], f in [0, fs/2].
#[derive(Debug, Clone)]
pub struct ScMap {
    pub alpha_hz: Vec<f64>,
    pub f_hz: Vec<f64>,
    /// s[a][i]: cyclic frequency alpha_hz[a], spectral frequency f_hz[i]
    pub s: Vec<Vec<Complex<f64>>>,
}

impl ScMap {
    /// The column nearest to `alpha`.
    pub fn column(&self, alpha: f64) -> &[Complex<f64>] {
        let a = self
            .alpha_hz
            .iter()
            .enumerate()
            .min_by(|x, y| (x.1 - alpha).abs().total_cmp(&(y.1 - alpha).abs()))
            .map(|(i, _)| i)
            .unwrap_or(0);
        &self.s[a]
    }
}

/// Short-time Fourier transform with a local time origin (frames at k hop, Hann window),
/// bin-major in single precision: row i holds bin i of every frame, so that the transforms
/// along the frames read it contiguously and run twice as wide in SIMD (the map needs no
/// more than f32 precision).
fn stft_bins(plans: &mut Plans, x: &[f64], nw: usize, hop: usize) -> Vec<Vec<Complex<f32>>> {
    let w = plans.window(WindowKind::Hann, nw);
    let fft = plans.complex.plan_fft_forward(nw);
    let frames = if x.len() >= nw {
        (x.len() - nw) / hop + 1
    } else {
        0
    };
    let nf = nw / 2 + 1;
    let mut rows = vec![Vec::with_capacity(frames); nf];
    let mut b = vec![Complex::new(0.0, 0.0); nw];
    let mut scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    for k in 0..frames {
        let s = k * hop;
        for ((bi, xi), wi) in b.iter_mut().zip(&x[s..s + nw]).zip(w.iter()) {
            *bi = Complex::new(xi * wi, 0.0);
        }
        fft.process_with_scratch(&mut b, &mut scratch);
        for (row, v) in rows.iter_mut().zip(&b) {
            row.push(Complex::new(v.re as f32, v.im as f32));
        }
    }
    rows
}

/// Fast spectral correlation: STFT (Hann `nw`, hop R = fs / (2 alpha_max) clamped to
/// [1, nw/4]); for each bin shift p = 0..=P (P = nw / (2R)), the products X(f_i) X*(f_i - p df)
/// are Fourier-transformed along the frames, which scans the cyclic frequencies within half a
/// bin of p df at the resolution fs / (R L); each is corrected for the window's attenuation at
/// that offset (limited to 2x, as in Antoni's calibration) and scaled like a PSD.
pub fn fast_sc(
    plans: &mut Plans,
    x: &[f64],
    fs: f64,
    nw: usize,
    alpha_max_hz: f64,
) -> Result<ScMap, DspError> {
    if !nw.is_power_of_two() || nw < 16 {
        return Err(DspError::Parameter(format!(
            "Fast SC window {nw}: a power of two >= 16"
        )));
    }
    if alpha_max_hz.is_nan() || alpha_max_hz <= 0.0 {
        return Err(DspError::Parameter(format!(
            "alpha_max {alpha_max_hz} Hz: must be > 0"
        )));
    }
    let hop = ((fs / (2.0 * alpha_max_hz)) as usize).clamp(1, nw / 4);
    let tr = stft_bins(plans, x, nw, hop);
    let k = tr.first().map_or(0, |r| r.len());
    if k < 16 {
        return Err(DspError::TooShort {
            method: "Fast SC",
            need: nw + 15 * hop,
            have: x.len(),
        });
    }
    let df = fs / nw as f64;
    let nf = nw / 2 + 1;
    let la = next_fast_len(k);
    let dalpha = fs / (hop as f64 * la as f64);
    let na = ((alpha_max_hz / dalpha).floor() as usize + 1).min(la / 2);
    let w = plans.window(WindowKind::Hann, nw);
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let gain = |delta: f64| -> f64 {
        // sum of w^2 e^{i 2 pi delta n / fs}: the phase advances by one fixed rotation per
        // sample (a recurrence instead of a sine and cosine per sample)
        let (step_s, step_c) = (2.0 * PI * delta / fs).sin_cos();
        let (mut rc, mut rs) = (1.0, 0.0);
        let (mut c, mut s) = (0.0, 0.0);
        for wn in w.iter() {
            c += wn * wn * rc;
            s += wn * wn * rs;
            (rc, rs) = (rc * step_c - rs * step_s, rs * step_c + rc * step_s);
        }
        ((c * c + s * s).sqrt() / w2).max(0.5)
    };
    let scale = 1.0 / (k as f64 * fs * w2);
    // shifts whose half-bin neighbourhood reaches [0, alpha_max]
    let p_max = (alpha_max_hz / df + 0.5).floor() as usize;
    let mut out = vec![vec![Complex::new(0.0, 0.0); nf]; na];
    let fft = plans.complex_f32.plan_fft_forward(la);
    let mut scratch = vec![Complex::new(0.0f32, 0.0); fft.get_inplace_scratch_len()];
    let mut buf = vec![Complex::new(0.0f32, 0.0); la];
    for p in 0..=p_max.min(nf - 1) {
        // cyclic bins this shift is responsible for: |alpha - p df| <= df / 2
        let a_lo = (((p as f64 - 0.5) * df / dalpha).ceil().max(0.0)) as usize;
        let a_hi = ((((p as f64 + 0.5) * df) / dalpha).floor() as usize).min(na.saturating_sub(1));
        if a_lo > a_hi || a_lo >= na {
            continue;
        }
        let gains: Vec<f64> = (a_lo..=a_hi)
            .map(|a| scale / gain(a as f64 * dalpha - p as f64 * df))
            .collect();
        for i in p..nf {
            let (x, y) = (&tr[i], &tr[i - p]);
            for ((b, xv), yv) in buf.iter_mut().zip(x).zip(y) {
                *b = xv * yv.conj();
            }
            buf[k..]
                .iter_mut()
                .for_each(|b| *b = Complex::new(0.0, 0.0));
            fft.process_with_scratch(&mut buf, &mut scratch);
            for (j, a) in (a_lo..=a_hi).enumerate() {
                out[a][i] = Complex::new(buf[a].re as f64, buf[a].im as f64) * gains[j];
            }
        }
    }
    Ok(ScMap {
        alpha_hz: (0..na).map(|a| a as f64 * dalpha).collect(),
        f_hz: (0..nf).map(|i| i as f64 * df).collect(),
        s: out,
    })
}

/// The smallest length >= n whose only prime factors are 2, 3 and 5 (fast FFT sizes; a
/// power of two can pad by almost 2x).
fn next_fast_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

/// Direct averaged cyclic periodogram at an exact alpha (asymmetric, absolute time origin),
/// same frames as [`fast_sc`]: the reference it is tested against. Slow; for small cases.
pub fn acp_direct(x: &[f64], fs: f64, nw: usize, hop: usize, alpha_hz: f64) -> Vec<Complex<f64>> {
    let w = hann(nw);
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let nf = nw / 2 + 1;
    let mut acc = vec![Complex::new(0.0, 0.0); nf];
    let mut frames = 0;
    let mut s = 0;
    while s + nw <= x.len() {
        for (i, a) in acc.iter_mut().enumerate() {
            let f = i as f64 * fs / nw as f64;
            let (mut x1, mut x2) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
            for n in 0..nw {
                let t = (s + n) as f64 / fs;
                let v = x[s + n] * w[n];
                x1 += Complex::from_polar(v, -2.0 * PI * f * t);
                x2 += Complex::from_polar(v, -2.0 * PI * (f - alpha_hz) * t);
            }
            *a += x1 * x2.conj();
        }
        frames += 1;
        s += hop;
    }
    acc.iter().map(|a| a / (frames as f64 * fs * w2)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn am_noise(n: usize, fs: f64, alpha: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|i| {
                let a = 1.0 + 0.8 * (2.0 * PI * alpha * i as f64 / fs).cos();
                a * {
                    let v: f64 = StandardNormal.sample(&mut rng);
                    v
                }
            })
            .collect()
    }

    // For x = a(t) n(t), n white with unit variance: S(alpha, f) = c_alpha(a^2) / fs, flat in
    // f, with c the Fourier coefficient of a^2 = 1.32 + 1.6 cos + 0.16 cos 2: 0.8 at alpha,
    // 0.16 at 2 alpha, 1.32 at 0, nothing elsewhere.
    #[test]
    fn am_white_noise_has_a_line_at_the_modulation_frequency_only() {
        let fs = 1000.0;
        let alpha = 37.0;
        let x = am_noise(400_000, fs, alpha, 1);
        let mean = |s: &Slice| s.s[5..120].iter().map(|c| c.norm()).sum::<f64>() / 115.0 * fs;
        let at = slice(&mut Plans::new(), &x, fs, alpha, 256).unwrap();
        assert!((mean(&at) - 0.8).abs() < 0.05, "at alpha {}", mean(&at));
        let at2 = slice(&mut Plans::new(), &x, fs, 2.0 * alpha, 256).unwrap();
        assert!(
            (mean(&at2) - 0.16).abs() < 0.04,
            "at 2 alpha {}",
            mean(&at2)
        );
        let zero = slice(&mut Plans::new(), &x, fs, 0.0, 256).unwrap();
        assert!((mean(&zero) - 1.32).abs() < 0.06, "at 0 {}", mean(&zero));
        for off in [11.0, 23.5, 50.0] {
            let s = slice(&mut Plans::new(), &x, fs, off, 256).unwrap();
            assert!(mean(&s) < 0.05, "off line at {off}: {}", mean(&s));
        }
        // coherence at alpha: 0.8 / 1.32 with the slice's own normalization
        let c = at.coherence[5..120].iter().sum::<f64>() / 115.0;
        assert!((c - 0.8 / 1.32).abs() < 0.06, "coherence {c}");
    }

    #[test]
    fn stationary_noise_lives_at_alpha_zero_only() {
        let fs = 1000.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..200_000)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let m = fast_sc(&mut Plans::new(), &x, fs, 64, 100.0).unwrap();
        let level = |a: f64| m.column(a)[3..30].iter().map(|c| c.norm()).sum::<f64>() / 27.0 * fs;
        assert!((level(0.0) - 1.0).abs() < 0.08, "alpha 0: {}", level(0.0));
        for a in [10.0, 37.0, 71.0] {
            // estimator floor ~ 1 / sqrt(frames) ~ 0.01
            assert!(level(a) < 0.05, "alpha {a}: {}", level(a));
        }
    }

    #[test]
    fn a_periodic_signal_gives_a_bed_of_nails() {
        // two tones at 100 and 130 Hz: S is nonzero only at alpha in {0, 30} near the tones
        let fs = 1000.0;
        let n = 100_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                (2.0 * PI * 100.0 * t).cos() + (2.0 * PI * 130.0 * t).cos()
            })
            .collect();
        let m = fast_sc(&mut Plans::new(), &x, fs, 128, 60.0).unwrap();
        let col = m.column(30.0);
        let df = fs / 128.0;
        let peak_bin = col
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .unwrap()
            .0;
        assert!(
            (peak_bin as f64 * df - 130.0).abs() < 2.0 * df,
            "nail at f = {}",
            peak_bin as f64 * df
        );
        let far = col[(300.0 / df) as usize].norm();
        assert!(far < 1e-6 * col[peak_bin].norm(), "no continuum: {far}");
        let off = m.column(17.0);
        assert!(off.iter().map(|c| c.norm()).fold(0.0, f64::max) < 0.02 * col[peak_bin].norm());
    }

    #[test]
    fn integral_over_f_is_the_fourier_coefficient_of_the_instantaneous_power() {
        // sum_f S(alpha, f) df over all f = (1/T) sum x^2 e^{-j 2 pi alpha t}: the
        // squared-envelope spectrum of the real signal at alpha
        let fs = 1000.0;
        let alpha = 37.0;
        let x = am_noise(200_000, fs, alpha, 5);
        let s = slice(&mut Plans::new(), &x, fs, alpha, 128).unwrap();
        let integral: Complex<f64> = s.two_sided.iter().sum::<Complex<f64>>() * s.df_hz;
        let n = x.len();
        let c: Complex<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| Complex::from_polar(v * v, -2.0 * PI * alpha * i as f64 / fs))
            .sum::<Complex<f64>>()
            / n as f64;
        assert!(
            (integral.norm() - c.norm()).abs() < 0.05 * c.norm(),
            "{} vs {}",
            integral.norm(),
            c.norm()
        );
        // and the envelope route gives the same line (|c| = 0.8 for this signal)
        assert!((c.norm() - 0.8).abs() < 0.03);
    }

    #[test]
    fn fast_sc_agrees_with_the_direct_cyclic_periodogram() {
        let fs = 1000.0;
        let x = am_noise(20_000, fs, 62.5, 7);
        let nw = 64;
        let m = fast_sc(&mut Plans::new(), &x, fs, nw, 125.0).unwrap();
        let hop = (fs / (2.0 * 125.0)) as usize;
        // alpha on the Fast SC grid nearest 62.5 Hz
        let a = m
            .alpha_hz
            .iter()
            .cloned()
            .min_by(|x, y| (x - 62.5).abs().total_cmp(&(y - 62.5).abs()))
            .unwrap();
        let direct = acp_direct(&x, fs, nw, hop, a);
        let fast = m.column(a);
        let p = (a / (fs / nw as f64)).round() as usize;
        let mean = |v: &[Complex<f64>]| {
            v[p + 2..30].iter().map(|c| c.norm()).sum::<f64>() / (28 - p) as f64
        };
        let (md, mf) = (mean(&direct), mean(fast));
        assert!((mf - md).abs() < 0.1 * md, "fast {mf} vs direct {md}");
    }
}
