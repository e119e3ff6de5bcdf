//! Discrete/random separation (Antoni & Randall 2004): the frequency-domain filter that
//! predicts a signal from its delayed copy. Periodic (gear) components stay coherent over
//! the delay and pass; random ones (bearing, noise) do not, and remain in the residual.

use super::DspError;
use super::Plans;
use super::window::WindowKind;
use rustfft::num_complex::Complex;

/// DRS parameters, in samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrsParams {
    /// Segment (and filter) length N; its resolution fs / N must separate the shaft harmonics.
    pub window: usize,
    /// Delay Delta: longer than the memory of the random part (bearing resonance decays,
    /// a fraction of a ms), short against the coherence time of the periodic part. It must
    /// be at least `window`: a segment and its delayed copy then share no samples, so the
    /// random part cannot be "predicted" from itself (with overlap, the H1 estimate of white
    /// noise tends to the pure advance e^{j 2 pi f Delta} and the filter passes the noise).
    pub delay: usize,
    /// Advance between segments.
    pub hop: usize,
}

impl DrsParams {
    /// Defaults for 48 kHz and a 10 Hz shaft: N = 16384 (2.9 Hz bins), Delta = N (0.34 s,
    /// far beyond the 0.2 ms decay of the 15 kHz resonance and 24 ball passes, so slip has
    /// decorrelated the bearing impulses), 75 % overlap.
    pub fn for_rate(fs_hz: f64) -> Self {
        let window = ((fs_hz / 48_000.0 * 16384.0) as usize)
            .next_power_of_two()
            .max(256);
        DrsParams {
            window,
            delay: window,
            hop: window / 4,
        }
    }
    /// Shortest signal the estimate needs: the delay plus 8 segments.
    pub fn min_len(&self) -> usize {
        self.delay + self.window + 7 * self.hop
    }
}

/// The result: periodic + residual = input (from `valid_from` on).
#[derive(Debug, Clone)]
pub struct Separation {
    pub periodic: Vec<f64>,
    pub residual: Vec<f64>,
    /// Samples before this index have no full past for the filter; do not analyse them.
    pub valid_from: usize,
    /// |H| on the segment grid, bins k fs / N for k <= N / 2.
    pub transfer_magnitude: Vec<f64>,
}

/// Separates `x` with the H1 estimate H = sum X conj(X_D) / sum |X_D|^2.
pub fn drs(plans: &mut Plans, x: &[f64], p: &DrsParams) -> Result<Separation, DspError> {
    let n = p.window;
    if p.window < 16 || p.hop == 0 || p.delay < p.window {
        return Err(DspError::Parameter(format!(
            "DRS window {} / hop {} / delay {}: window >= 16, hop > 0, delay >= window",
            p.window, p.hop, p.delay
        )));
    }
    if x.len() < p.min_len() {
        return Err(DspError::TooShort {
            method: "DRS",
            need: p.min_len(),
            have: x.len(),
        });
    }
    let w = plans.window(WindowKind::Parzen, n);
    let Plans {
        complex: planner,
        real,
        ..
    } = plans;
    let rfft = real.plan_fft_forward(n);
    let nb = n / 2 + 1;
    let mut num = vec![Complex::new(0.0, 0.0); nb];
    let mut den = vec![0.0; nb];
    // Segment spectra, each computed once: when the delay is a multiple of the hop, the
    // delayed segment of one position is the plain segment of the position `delay` back,
    // kept from then (a queue of the last delay / hop spectra, moved, never copied).
    let mut inbuf = rfft.make_input_vec();
    let mut spec = |start: usize| -> Vec<Complex<f64>> {
        for i in 0..n {
            inbuf[i] = x[start + i] * w[i];
        }
        let mut out = rfft.make_output_vec();
        // the lengths match the plan by construction
        let _ = rfft.process(&mut inbuf, &mut out);
        out
    };
    let mut kept: std::collections::VecDeque<(usize, Vec<Complex<f64>>)> =
        std::collections::VecDeque::new();
    let mut s = p.delay;
    while s + n <= x.len() {
        let a = spec(s);
        while kept.front().is_some_and(|(k, _)| *k < s - p.delay) {
            kept.pop_front();
        }
        let b = match kept.front() {
            Some((k, _)) if *k == s - p.delay => kept.pop_front().map(|(_, v)| v),
            _ => None,
        }
        .unwrap_or_else(|| spec(s - p.delay));
        for i in 0..nb {
            num[i] += a[i] * b[i].conj();
            den[i] += b[i].norm_sqr();
        }
        kept.push_back((s, a));
        s += p.hop;
    }
    // back to the full (Hermitian) spectrum for the two-sided filter
    let num: Vec<Complex<f64>> = (0..n)
        .map(|i| if i < nb { num[i] } else { num[n - i].conj() })
        .collect();
    let den: Vec<f64> = (0..n)
        .map(|i| if i < nb { den[i] } else { den[n - i] })
        .collect();
    let floor = den.iter().cloned().fold(0.0, f64::max) * 1e-15;
    let mut h: Vec<Complex<f64>> = num
        .iter()
        .zip(&den)
        .map(|(nu, d)| {
            if *d > floor {
                nu / d
            } else {
                Complex::new(0.0, 0.0)
            }
        })
        .collect();
    let transfer_magnitude = h[..=n / 2].iter().map(|c| c.norm()).collect();
    planner.plan_fft_inverse(n).process(&mut h);
    // the filter, two-sided: circular index m >= N/2 is the lag m - N. H is Hermitian, so h
    // is real and the convolution runs on real FFTs.
    let len = x.len() + n;
    let l = len.next_power_of_two();
    let fwd = real.plan_fft_forward(l);
    let inv = real.plan_fft_inverse(l);
    let mut hh = fwd.make_input_vec();
    for (m, c) in h.iter().enumerate() {
        let idx = if m < n / 2 { m } else { l - (n - m) };
        hh[idx] = c.re / n as f64;
    }
    let mut xd = fwd.make_input_vec();
    xd[p.delay..x.len()].copy_from_slice(&x[..x.len() - p.delay]);
    let mut hs = fwd.make_output_vec();
    let mut xs = fwd.make_output_vec();
    // the buffers match the plans by construction
    let _ = fwd.process(&mut hh, &mut hs);
    let _ = fwd.process(&mut xd, &mut xs);
    for (v, g) in xs.iter_mut().zip(&hs) {
        *v *= g;
    }
    // the inverse needs a real DC and Nyquist bin; rounding leaves tiny imaginary parts
    xs[0].im = 0.0;
    if let Some(last) = xs.last_mut() {
        last.im = 0.0;
    }
    let mut out = inv.make_output_vec();
    let _ = inv.process(&mut xs, &mut out);
    let periodic: Vec<f64> = out[..x.len()].iter().map(|v| v / l as f64).collect();
    let residual = x.iter().zip(&periodic).map(|(a, b)| a - b).collect();
    Ok(Separation {
        periodic,
        residual,
        valid_from: (p.delay + n / 2).min(x.len()),
        transfer_magnitude,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;

    /// Sines buried in white noise: the periodic part must match the sines in amplitude and
    /// phase, the residual must carry the noise's power. Tolerances: with ~70 independent
    /// averages the H1 estimate's error at a line of SNR 0.125 per bin is a few percent in
    /// amplitude and a few hundredths of a radian; the residual loses the leaked ~1.5 %.
    #[test]
    fn recovers_sines_in_noise_and_leaves_the_noise() {
        let fs = 12_000.0;
        let n = 300_000;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let sines = [(50.0, 1.0, 0.3), (320.0, 0.5, -1.1), (1234.5, 0.25, 2.0)];
        let clean: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                sines
                    .iter()
                    .map(|(f, a, ph)| a * (2.0 * PI * f * t + ph).sin())
                    .sum()
            })
            .collect();
        let noise: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let x: Vec<f64> = clean.iter().zip(&noise).map(|(a, b)| a + b).collect();
        let p = DrsParams {
            window: 8192,
            delay: 8192,
            hop: 2048,
        };
        let s = drs(&mut Plans::new(), &x, &p).unwrap();
        let v = s.valid_from;
        let err: Vec<f64> = s.periodic[v..]
            .iter()
            .zip(&clean[v..])
            .map(|(a, b)| a - b)
            .collect();
        let rms = |y: &[f64]| (y.iter().map(|q| q * q).sum::<f64>() / y.len() as f64).sqrt();
        // error of the periodic part against the true sines: the H1 estimate leaks noise of
        // power ~ sigma^2 / K_eff at every bin (K_eff ~ 70 independent segments here, so
        // ~0.014, i.e. 0.12 rms against the sines' 0.79): allow 0.2
        assert!(
            rms(&err) / rms(&clean[v..]) < 0.2,
            "periodic error {}",
            rms(&err) / rms(&clean[v..])
        );
        // phase and amplitude of the 320 Hz line by projection
        let proj = |y: &[f64], f: f64| -> (f64, f64) {
            let (mut c, mut sn) = (0.0, 0.0);
            for (i, yi) in y.iter().enumerate() {
                let t = (i + v) as f64 / fs;
                c += yi * (2.0 * PI * f * t).cos();
                sn += yi * (2.0 * PI * f * t).sin();
            }
            let m = y.len() as f64 / 2.0;
            ((c * c + sn * sn).sqrt() / m, c.atan2(sn))
        };
        let (amp, ph) = proj(&s.periodic[v..], 320.0);
        assert!((amp - 0.5).abs() < 0.02, "amplitude {amp}");
        assert!((ph - (-1.1)).abs() < 0.05, "phase {ph}");
        let pr = rms(&s.residual[v..]).powi(2);
        assert!((pr - 1.0).abs() < 0.03, "residual power {pr}");
    }

    #[test]
    fn too_short_is_an_error() {
        let e = drs(
            &mut Plans::new(),
            &[0.0; 100],
            &DrsParams::for_rate(48_000.0),
        )
        .unwrap_err();
        assert!(e.to_string().contains("DRS"), "{e}");
    }
}
