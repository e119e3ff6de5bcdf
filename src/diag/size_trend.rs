//! A spall's growth from the live windows' size estimates, pure: a straight line through
//! the estimates (each at its window's centre), its slope the growth rate, and the time
//! until a size limit.
//!
//! Windows overlap (5 s windows every second by default): neighbouring estimates share
//! most of their events, so the line's statistics count `hop / window` of an independent
//! point per window.

use super::size::SpallSize;
use std::collections::VecDeque;

/// Estimates kept: the newest this many windows (10 minutes at a 1 s hop).
const KEPT: usize = 600;
/// Independent windows' worth the line needs before it is reported.
const MIN_INDEPENDENT: f64 = 3.0;

/// The growth seen so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trend {
    pub rate_m_per_s: f64,
    /// 95 % statistical, widened by the estimates' relative model share
    pub rate_interval_m_per_s: [f64; 2],
    /// the line's size at the newest window's end, with its 95 % interval (statistical:
    /// the estimates' common bias, in each estimate's own interval, is not in it)
    pub size_now_m: f64,
    pub size_now_interval_m: [f64; 2],
    /// until the line reaches the limit: 0 once its interval reaches it, None when no
    /// limit is set or the line does not grow
    pub time_to_limit_s: Option<f64>,
}

/// What one window adds.
#[derive(Debug, Clone, PartialEq)]
pub struct TrendUpdate {
    pub trend: Option<Trend>,
    /// said once: the interval of the size now reached the limit
    pub warning: Option<String>,
}

#[derive(Debug, Clone)]
pub struct SizeTrend {
    /// (window centre s, size m)
    points: VecDeque<(f64, f64)>,
    limit_m: Option<f64>,
    warned: bool,
    /// windows per independent estimate (window / hop, at least 1)
    overlap: f64,
}

/// 97.5 % point of Student's t for `dof` degrees of freedom.
fn t975(dof: f64) -> f64 {
    // Cornish-Fisher to three terms: within 4 % from 3 degrees of freedom up
    let (z, v): (f64, f64) = (1.959_964, dof.max(1.0));
    z + (z.powi(3) + z) / (4.0 * v)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
}

impl SizeTrend {
    /// `limit_m`: the size to warn at; `window_s` and `hop_s` of the live windows.
    pub fn new(limit_m: Option<f64>, window_s: f64, hop_s: f64) -> Self {
        SizeTrend {
            points: VecDeque::new(),
            limit_m,
            warned: false,
            overlap: if hop_s > 0.0 {
                (window_s / hop_s).max(1.0)
            } else {
                1.0
            },
        }
    }

    /// Adds the estimate `s` of the window of `window_s` ending at `t_end_s` (a window
    /// without a size adds nothing).
    pub fn push(&mut self, t_end_s: f64, window_s: f64, s: &SpallSize) -> TrendUpdate {
        let t = t_end_s - 0.5 * window_s;
        // a stream that starts again (its time back to the start) starts a new line
        if self.points.back().is_some_and(|p| p.0 > t) {
            self.points.clear();
            self.warned = false;
        }
        if let Some(w) = s.size_m.filter(|w| w.is_finite()) {
            self.points.push_back((t, w));
            if self.points.len() > KEPT {
                self.points.pop_front();
            }
        }
        let trend = self.fit(t_end_s);
        let mut warning = None;
        if let (Some(l), Some(t)) = (self.limit_m, trend)
            && !self.warned
            && t.size_now_interval_m[1] >= l
        {
            self.warned = true;
            warning = Some(format!(
                "spall size reached the limit: {:.2} mm ({:.2}-{:.2} mm) against {:.2} mm at t = {t_end_s:.1} s",
                t.size_now_m * 1e3,
                t.size_now_interval_m[0] * 1e3,
                t.size_now_interval_m[1] * 1e3,
                l * 1e3
            ));
        }
        TrendUpdate { trend, warning }
    }

    /// Whether the limit warning was given.
    pub fn warned(&self) -> bool {
        self.warned
    }

    fn fit(&self, now_s: f64) -> Option<Trend> {
        let n = self.points.len() as f64;
        let n_eff = n / self.overlap;
        if n < 3.0 || n_eff < MIN_INDEPENDENT {
            return None;
        }
        let mt = self.points.iter().map(|p| p.0).sum::<f64>() / n;
        let my = self.points.iter().map(|p| p.1).sum::<f64>() / n;
        let stt: f64 = self.points.iter().map(|p| (p.0 - mt).powi(2)).sum();
        if stt <= 0.0 {
            return None;
        }
        let b = self
            .points
            .iter()
            .map(|p| (p.0 - mt) * (p.1 - my))
            .sum::<f64>()
            / stt;
        let rss: f64 = self
            .points
            .iter()
            .map(|p| (p.1 - my - b * (p.0 - mt)).powi(2))
            .sum();
        // the residual variance per window, and the sums over independent points only
        let s2 = rss / (n - 2.0);
        let t = t975(n_eff - 2.0);
        let se_b = (s2 * self.overlap / stt).sqrt();
        let now = my + b * (now_s - mt);
        let se_now = (s2 * self.overlap * (1.0 / n + (now_s - mt).powi(2) / stt)).sqrt();
        let interval = [now - t * se_now, now + t * se_now];
        let time_to_limit_s = self.limit_m.and_then(|l| {
            if interval[1] >= l {
                Some(0.0)
            } else if b > 0.0 {
                Some((l - now) / b)
            } else {
                None
            }
        });
        // a scale error of the estimates (the model's relative share) scales the rate alike
        let half = t * se_b + super::size::MODEL_FRACTION * b.abs();
        Some(Trend {
            rate_m_per_s: b,
            rate_interval_m_per_s: [b - half, b + half],
            size_now_m: now,
            size_now_interval_m: interval,
            time_to_limit_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sized(w: f64) -> SpallSize {
        SpallSize {
            size_m: Some(w),
            size_interval_m: Some([w - 1e-4, w + 1e-4]),
            separation_s: Some(1e-3),
            events: 100,
            reason: None,
        }
    }

    #[test]
    fn a_line_through_noisy_estimates_gives_the_rate_and_the_limit() {
        // 1 mm growing 10 um/s, estimates scattered +-20 um (a fixed pattern), 5 s windows
        // every second, a limit of 1.4 mm: crossed at t = 40 s
        let mut tr = SizeTrend::new(Some(1.4e-3), 5.0, 1.0);
        let mut warned_at = None;
        for k in 5..60 {
            let t_end = k as f64;
            let truth = 1e-3 + 1e-5 * (t_end - 2.5);
            let wobble = 2e-5 * ((k * 7919) % 13) as f64 / 6.0 - 2e-5;
            let u = tr.push(t_end, 5.0, &sized(truth + wobble));
            if u.warning.is_some() {
                assert!(warned_at.is_none(), "warned twice");
                warned_at = Some(t_end);
            }
            if k == 59 {
                let t = u.trend.unwrap_or_else(|| panic!("no trend"));
                assert!((t.rate_m_per_s - 1e-5).abs() < 1e-6, "{t:?}");
                assert!(t.rate_interval_m_per_s[0] < 1e-5 && 1e-5 < t.rate_interval_m_per_s[1]);
                assert_eq!(t.time_to_limit_s, Some(0.0));
            }
            if k == 20 {
                let t = u.trend.unwrap_or_else(|| panic!("no trend"));
                let left = t.time_to_limit_s.unwrap_or(f64::NAN);
                // 20 s to go, within the scatter's pull on the line
                assert!((left - 20.0).abs() < 4.0, "{t:?}");
            }
        }
        let at = warned_at.unwrap_or_else(|| panic!("no warning"));
        // the line's interval reaches 1.4 mm a few seconds before the truth does
        assert!((34.0..=41.0).contains(&at), "warned at {at}");
        assert!(tr.warned());
    }

    #[test]
    fn no_trend_without_sizes_and_none_for_a_steady_spall_limit() {
        let mut tr = SizeTrend::new(Some(2e-3), 5.0, 1.0);
        for k in 5..30 {
            let u = tr.push(k as f64, 5.0, &SpallSize::unresolved("too little signal"));
            assert!(u.trend.is_none() && u.warning.is_none());
        }
        // a restarted stream forgets the line before it (growing 20 um/s, under the limit)
        for k in 5..30 {
            let u = tr.push(k as f64, 5.0, &sized(1e-3 + 2e-5 * k as f64));
            assert!(u.warning.is_none());
        }
        for k in 3..60 {
            let w = 1e-3 + if k % 2 == 0 { 1e-5 } else { -1e-5 };
            let u = tr.push(k as f64, 5.0, &sized(w));
            assert!(u.warning.is_none());
            if let Some(t) = u.trend {
                assert!(t.rate_interval_m_per_s[0] < 0.0 && 0.0 < t.rate_interval_m_per_s[1]);
            }
        }
    }
}
