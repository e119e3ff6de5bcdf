#![allow(dead_code)]
use rigsim::config::{FaultKind, RigConfig};
use rigsim::daq::Daq;

pub fn config(kind: FaultKind, seed: u64) -> RigConfig {
    let mut c = RigConfig::default();
    c.fault.kind = kind;
    c.seed = seed;
    c
}

/// (noisy, clean) signals of `seconds` of simulation.
pub fn signal(cfg: &RigConfig, seconds: f64) -> (Vec<f64>, Vec<f64>) {
    let mut d = Daq::new(cfg).expect("valid config");
    let n = (seconds * cfg.daq.sample_rate_hz) as usize;
    let (mut x, mut c) = (Vec::with_capacity(n), Vec::with_capacity(n));
    while x.len() < n {
        let b = d.next_block();
        x.extend(b.samples.iter().map(|&v| v as f64));
        c.extend(b.clean.iter().map(|&v| v as f64));
    }
    x.truncate(n);
    c.truncate(n);
    (x, c)
}

pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    s[s.len() / 2]
}

/// Largest squared-envelope-spectrum value within +-tol Hz of f, over the median level of
/// the 1..500 Hz range. The SES of n samples at fs has bins of fs / n Hz.
pub fn ses_peak_ratio(ses: &[f64], fs: f64, n: usize, f: f64, tol: f64) -> f64 {
    let df = fs / n as f64;
    let lo = ((f - tol) / df).floor().max(1.0) as usize;
    let hi = ((f + tol) / df).ceil() as usize;
    let peak = ses[lo..=hi].iter().cloned().fold(0.0, f64::max);
    let med = median(&ses[(1.0 / df) as usize..(500.0 / df) as usize]);
    peak / med
}

/// Mean kurtosis over windows of `w` samples: insensitive to slow power modulation, high
/// for impulses.
pub fn local_kurtosis(x: &[f64], w: usize) -> f64 {
    let k: Vec<f64> = x
        .chunks_exact(w)
        .map(rigsim::dsp::stats::kurtosis)
        .collect();
    k.iter().sum::<f64>() / k.len() as f64
}
