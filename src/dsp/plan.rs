//! FFT plans, prepared once and reused: every transform of the signal processing takes its
//! plan from here, so an analysis that runs every hop plans each length only once.

use realfft::RealFftPlanner;
use rustfft::FftPlanner;

/// The planners (they cache the plan of every length they were asked for).
pub struct Plans {
    pub(crate) complex: FftPlanner<f64>,
    pub(crate) complex_f32: FftPlanner<f32>,
    pub(crate) real: RealFftPlanner<f64>,
}

impl Plans {
    pub fn new() -> Self {
        Plans {
            complex: FftPlanner::new(),
            complex_f32: FftPlanner::new(),
            real: RealFftPlanner::new(),
        }
    }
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
