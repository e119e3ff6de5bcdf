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
