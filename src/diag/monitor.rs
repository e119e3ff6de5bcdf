//! From verdicts to an alarm, pure: a new verdict must hold for a number of consecutive
//! windows before the alarm changes (hysteresis); the alarm carries the indicator behind
//! its own level, in dB against its threshold.

use super::{Analysis, Indicators, Thresholds, Verdict};
use crate::dsp::db::power_db;

/// Verdict with hysteresis: a new verdict must repeat `n` times before it is adopted.
#[derive(Debug, Clone)]
pub struct Hysteresis {
    current: Verdict,
    pending: Option<(Verdict, u32)>,
    n: u32,
}

impl Hysteresis {
    pub fn new(n: u32) -> Self {
        Hysteresis {
            current: Verdict::Good,
            pending: None,
            n: n.max(1),
        }
    }
    /// The adopted verdict.
    pub fn current(&self) -> Verdict {
        self.current
    }
    /// Adopts `v` at once (no hysteresis); returns true when the adopted verdict changed.
    pub fn force(&mut self, v: Verdict) -> bool {
        self.pending = None;
        let changed = self.current != v;
        self.current = v;
        changed
    }

    /// Feeds one verdict; returns true when the adopted verdict changed.
    pub fn feed(&mut self, v: Verdict) -> bool {
        if v == self.current {
            self.pending = None;
            return false;
        }
        let count = match self.pending {
            Some((p, c)) if p == v => c + 1,
            _ => 1,
        };
        if count >= self.n {
            self.current = v;
            self.pending = None;
            true
        } else {
            self.pending = Some((v, count));
            false
        }
    }
}

/// What the alarm says after one window.
#[derive(Debug, Clone, PartialEq)]
pub struct AlarmState {
    pub verdict: Verdict,
    /// the adopted verdict changed with this window
    pub changed: bool,
    /// the indicator of the adopted verdict's class and its threshold, dB
    pub indicator_db: f64,
    pub threshold_db: f64,
    /// why: the analysis' reason, marked when a different verdict is still pending
    pub message: String,
}

/// Hysteresis over the verdicts of successive windows.
#[derive(Debug, Clone)]
pub struct Monitor {
    hysteresis: Hysteresis,
    thresholds: Thresholds,
}

impl Monitor {
    /// The thresholds its verdicts were decided by.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    pub fn new(hysteresis: u32, thresholds: Thresholds) -> Self {
        Monitor {
            hysteresis: Hysteresis::new(hysteresis),
            thresholds,
        }
    }

    pub fn current(&self) -> Verdict {
        self.hysteresis.current()
    }

    /// Takes a window that could not be analysed: the alarm says so at once (a sensor
    /// fault is not a diagnosis to confirm), and a later verdict must persist as usual.
    pub fn feed_invalid(&mut self, reason: &str) -> AlarmState {
        let changed = self.hysteresis.force(Verdict::InvalidData);
        AlarmState {
            verdict: Verdict::InvalidData,
            changed,
            indicator_db: 0.0,
            threshold_db: 0.0,
            message: format!("invalid data: {reason}"),
        }
    }

    /// Takes one window's analysis.
    pub fn feed(&mut self, a: &Analysis) -> AlarmState {
        self.feed_verdict(a.verdict, &a.indicators, &a.reason)
    }

    /// Takes one window's verdict with the indicators and the reason behind it (those of
    /// the channel that shows it, when several channels are compared).
    pub fn feed_verdict(&mut self, verdict: Verdict, i: &Indicators, reason: &str) -> AlarmState {
        let changed = self.hysteresis.feed(verdict);
        let current = self.hysteresis.current();
        let th = &self.thresholds;
        let (indicator, threshold) = match current.class() {
            super::FaultClass::Localized if current == Verdict::GearTooth => (
                i.pinion
                    .map_or(0.0, |p| p.fm4)
                    .max(i.gear.map_or(0.0, |g| g.fm4)),
                th.gear_fm4,
            ),
            super::FaultClass::Localized => (i.ses_ratio_bpfi.max(i.ses_ratio_bpfo), th.ses_ratio),
            super::FaultClass::Extended => (i.coherence_ratio, th.coherence_ratio),
            // an abnormality: how far the residual's shaft-rate cyclostationarity stands
            // on the scale that makes one (invalid data is never analysed)
            super::FaultClass::Unknown => (i.coherence_ratio, th.abnormal_coherence_ratio),
            // the closest any bearing fault came to its rule, on the extended scale: a
            // localized one needs a line and impulses together, so it comes as close as
            // the weaker of the two (a good rig's envelope in a gear-dominated band can
            // carry a line hundreds of times its median, 8 Hz; without impulses that is
            // no fault)
            super::FaultClass::None => {
                let line = i.ses_ratio_bpfi.max(i.ses_ratio_bpfo) / th.ses_ratio;
                let impulses = i.residual_local_kurtosis / th.impulsive_kurtosis;
                let localized = line.min(impulses);
                let extended = i.coherence_ratio / th.coherence_ratio;
                (
                    localized.max(extended) * th.coherence_ratio,
                    th.coherence_ratio,
                )
            }
        };
        let message = if verdict == current {
            reason.to_string()
        } else {
            format!("{current}; pending {verdict}: {reason}")
        };
        AlarmState {
            verdict: current,
            changed,
            indicator_db: power_db(indicator.max(1e-12)),
            threshold_db: power_db(threshold),
            message,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn indicators(ses_bpfi: f64, kurtosis: f64, coherence_ratio: f64) -> Indicators {
        Indicators {
            residual_local_kurtosis: kurtosis,
            residual_kurtosis: kurtosis,
            ses_ratio_bpfi: ses_bpfi,
            coherence_at_shaft: 0.03 * coherence_ratio,
            coherence_ratio,
            envelope_band_hz: [1250.0, 1500.0],
            envelope_band_kurtosis: 1.0,
            ..Indicators::quiet()
        }
    }

    #[test]
    fn a_good_verdict_reports_how_close_a_fault_came_by_its_whole_rule() {
        let th = Thresholds::default();
        let mut m = Monitor::new(1, th);
        // a good rig at 8 Hz (tuning seed 6861): a BPFI "line" 1821x its median in a
        // gear-dominated band, kurtosis 2.91, coherence 1.15x: below every rule
        let s = m.feed_verdict(Verdict::Good, &indicators(1821.0, 2.91, 1.15), "good");
        assert!(s.indicator_db < s.threshold_db, "{s:?}");
        // as close as its impulses: 2.91 of the 4 they need, on the extended scale
        let want = power_db(2.91 / th.impulsive_kurtosis * th.coherence_ratio);
        assert!((s.indicator_db - want).abs() < 1e-9, "{s:?}");
        // the cyclostationarity counts alone
        let s = m.feed_verdict(Verdict::Good, &indicators(2.0, 2.9, 2.2), "good");
        assert!((s.indicator_db - power_db(2.2)).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn a_new_verdict_must_persist() {
        let mut h = Hysteresis::new(2);
        assert!(!h.feed(Verdict::InnerExtended));
        assert_eq!(h.current(), Verdict::Good);
        // interrupted: the count starts again
        assert!(!h.feed(Verdict::Good));
        assert!(!h.feed(Verdict::InnerExtended));
        assert!(h.feed(Verdict::InnerExtended));
        assert_eq!(h.current(), Verdict::InnerExtended);
        // a different fault also has to persist
        assert!(!h.feed(Verdict::OuterLocalized));
        assert!(h.feed(Verdict::OuterLocalized));
        // invalid data is adopted at once, and leaving it takes the usual persistence
        assert!(h.force(Verdict::InvalidData));
        assert!(!h.feed(Verdict::Good));
        assert!(h.feed(Verdict::Good));
        let mut one = Hysteresis::new(0);
        assert!(one.feed(Verdict::InnerLocalized), "n = 0 acts as 1");
    }
}
