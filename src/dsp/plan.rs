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
/// 2s and 3s times at most one of 5, 7, 11 and 13: the planner runs such a length on its
/// radix kernels and one butterfly, where any other length (two such factors, or a larger
/// prime) needs Bluestein's algorithm, three transforms of twice the length and a plan of
/// its own. None when `n` is below `multiple`.
pub fn fast_len(n: usize, multiple: usize) -> Option<usize> {
    let multiple = multiple.max(1);
    (1..=n / multiple)
        .rev()
        .find(|&q| {
            let mut r = q;
            for p in [2, 3] {
                while r.is_multiple_of(p) {
                    r /= p;
                }
            }
            matches!(r, 1 | 5 | 7 | 11 | 13)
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
        // 10 s at 48 kHz after DRS's 24_576 samples: 455_424 = 384 x 1_186 (2 x 593); the
        // quotients down to 1_153 have another factor (1_183 = 7 x 13^2: two of them), and
        // 1_152 = 2^7 x 3^2
        assert_eq!(fast_len(455_424, 384), Some(442_368));
        assert_eq!(fast_len(480_000, 384), Some(384 * 1_248)); // 2^5 x 3 x 13
        assert_eq!(fast_len(1_000, 1), Some(972)); // 2^2 x 3^5 (1_000 = 2^3 x 5^3)
        assert_eq!(fast_len(1_031, 1), Some(1_024));
        assert_eq!(fast_len(1_248, 1), Some(1_248));
        assert_eq!(fast_len(383, 384), None);
        // never more than 6.3 % lost for the lengths an analysis sees (2 s and more at
        // 48 kHz; the widest gap between such quotients there is 6.2 %, below 110_550)
        for n in (96_000..3_000_000).step_by(97) {
            let m = fast_len(n, 384).unwrap_or(0);
            assert!(m <= n && (n - m) as f64 <= 0.063 * n as f64, "{n} -> {m}");
        }
    }
}
