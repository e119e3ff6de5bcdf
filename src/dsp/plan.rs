//! FFT plans and data windows, prepared once and reused: every transform of the signal
//! processing takes its plan and window from here, so an analysis that runs every hop plans
//! each length only once.

use super::window::{WindowKind, hann, parzen};
use realfft::RealFftPlanner;
use rustfft::FftPlanner;
use std::collections::HashMap;
use std::sync::Arc;

/// The planners (they cache the plan of every length they were asked for) and the windows.
pub struct Plans {
    pub(crate) complex: FftPlanner<f64>,
    pub(crate) complex_f32: FftPlanner<f32>,
    pub(crate) real: RealFftPlanner<f64>,
    windows: HashMap<(WindowKind, usize), Arc<[f64]>>,
}

impl Plans {
    pub fn new() -> Self {
        Plans {
            complex: FftPlanner::new(),
            complex_f32: FftPlanner::new(),
            real: RealFftPlanner::new(),
            windows: HashMap::new(),
        }
    }

    /// The window of `kind` and length `n`, computed on first use.
    pub(crate) fn window(&mut self, kind: WindowKind, n: usize) -> Arc<[f64]> {
        self.windows
            .entry((kind, n))
            .or_insert_with(|| match kind {
                WindowKind::Hann => hann(n).into(),
                WindowKind::Parzen => parzen(n).into(),
            })
            .clone()
    }
}

/// The longest length not above `n` that is a multiple of `multiple` with a quotient of
/// no prime factor above 13: a transform of it runs on the planners' radix kernels, where
/// an arbitrary length (a large prime factor) needs Bluestein's algorithm, three
/// transforms of twice the length and a plan of its own. None when no such length
/// reaches `n` (it is below `multiple`).
pub fn fast_len(n: usize, multiple: usize) -> Option<usize> {
    let multiple = multiple.max(1);
    (1..=n / multiple)
        .rev()
        .find(|&q| {
            let mut r = q;
            for p in [2, 3, 5, 7, 11, 13] {
                while r.is_multiple_of(p) {
                    r /= p;
                }
            }
            r == 1
        })
        .map(|q| q * multiple)
}

impl Default for Plans {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for Plans {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Plans")
    }
}

#[cfg(test)]
mod tests {
    use super::fast_len;

    #[test]
    fn fast_lengths_are_smooth_multiples_just_below_the_length() {
        // 470_017 / 384 = 1_224.0; 1_224 = 2^3 x 3^2 x 17 and every quotient down to 1_216
        // has a prime factor above 13 (1_222 = 2 x 13 x 47, 1_216 = 2^6 x 19); 1_215 = 3^5 x 5
        assert_eq!(fast_len(470_017, 384), Some(466_560));
        assert_eq!(fast_len(480_000, 384), Some(384 * 1_250));
        assert_eq!(fast_len(1_000, 1), Some(1_000));
        assert_eq!(fast_len(1_031, 1), Some(1_029)); // 1_031 is prime; 1_029 = 3 x 7^3
        assert_eq!(fast_len(1_121, 1), Some(1_120)); // 1_121 = 19 x 59; 1_120 = 2^5 x 5 x 7
        assert_eq!(fast_len(1_144, 1), Some(1_144)); // 2^3 x 11 x 13
        assert_eq!(fast_len(383, 384), None);
        // never more than 3 % lost for the lengths an analysis sees (2 s and more at 48 kHz;
        // the widest gap between such quotients there is 2.9 %, below 143_918)
        for n in (96_000..3_000_000).step_by(97) {
            let m = fast_len(n, 384).unwrap_or(0);
            assert!(m <= n && n - m < 3 * n / 100, "{n} -> {m}");
        }
    }
}
