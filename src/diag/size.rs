//! How big a localized bearing fault is: its entry-exit separation
//! ([`entry_exit`](crate::dsp::spall_size::entry_exit)) times the ball-race relative speed,
//! pure. See docs/spall-size.md.

use super::Verdict;
use crate::dsp::Plans;
use crate::dsp::spall_size::{EntryExit, PairParams, entry_exit};
use crate::machine::Machine;
use crate::rig::BearingGeometry;
use serde::Serialize;

/// The model's share of the interval, relative, both sides: where in its smooth entry
/// ramp the ball's step shows is not known (the simulated entry ramps over a fifth of the
/// width).
pub const MODEL_FRACTION: f64 = 0.05;
/// ... and above the estimate: on the tuning seeds (3601, 3602) the estimate ran
/// 0.01-0.09 mm under the width, alike at every width and speed (the ball meets the far
/// edge before its centre reaches it); see docs/spall-size.md.
pub const MODEL_UNDER_M: f64 = 0.12e-3;

/// A finding's size, as `summary.json` and /diagnostics report it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpallSize {
    /// the spall's width along the race (a ball's: along its surface); None when it
    /// cannot be resolved, then `reason` says why
    pub size_m: Option<f64>,
    /// where the width lies (95 % statistical, sampling and model)
    pub size_interval_m: Option<[f64; 2]>,
    /// the entry-exit separation it comes from
    #[serde(rename = "size_separation_s")]
    pub separation_s: Option<f64>,
    /// exits averaged
    #[serde(rename = "size_events")]
    pub events: usize,
    /// why there is no size (null with one)
    #[serde(rename = "size_reason")]
    pub reason: Option<String>,
}

impl SpallSize {
    pub fn unresolved(reason: impl Into<String>) -> Self {
        SpallSize {
            size_m: None,
            size_interval_m: None,
            separation_s: None,
            events: 0,
            reason: Some(reason.into()),
        }
    }

    /// The size of a measured recording is withheld, its separation kept: the entry-exit
    /// method holds on simulated spalls, and on the CWRU development records (0.18 mm EDM
    /// pits, below its resolution) it gave widths whose intervals missed the truth. An
    /// honest "not resolved" beats a confident wrong width (docs/spall-size.md).
    pub fn withheld_if_measured(mut self, measured: bool) -> Self {
        if measured && self.size_m.is_some() {
            self.size_m = None;
            self.size_interval_m = None;
            self.reason = Some(
                "a measured recording: the entry-exit method is validated on simulated spalls \
                 only, and on measured records of known width it did not hold"
                    .into(),
            );
        }
        self
    }

    /// "0.82 mm (0.71-0.95 mm)" or "not resolved: REASON".
    pub fn describe(&self) -> String {
        match (self.size_m, self.size_interval_m) {
            (Some(s), Some([lo, hi])) => format!(
                "{:.2} mm ({:.2}-{:.2} mm, {} events)",
                s * 1e3,
                lo * 1e3,
                hi * 1e3,
                self.events
            ),
            _ => format!(
                "not resolved: {}",
                self.reason.as_deref().unwrap_or("no estimate")
            ),
        }
    }
}

/// The ball-race relative speed at the contact and the fault period, for fault `v` on a
/// bearing of geometry `g` whose shaft turns at `shaft_hz`: in one period the race (for a
/// ball spall: the ball's surface) moves one ball pitch past the contact. None for a fault
/// without a single entry and exit.
pub fn contact_speed(v: Verdict, g: &BearingGeometry, shaft_hz: f64) -> Option<(f64, f64)> {
    let o = g.orders().at(shaft_hz);
    let pitch = |r: f64| 2.0 * std::f64::consts::PI * r / g.balls as f64;
    let (speed, f) = match v {
        Verdict::OuterLocalized => (pitch(g.outer_race_radius_m()) * o.bpfo, o.bpfo),
        Verdict::InnerLocalized => (pitch(g.inner_race_radius_m()) * o.bpfi, o.bpfi),
        // the ball's surface spins past each race at pi d BSF, and strikes at 2 x BSF
        Verdict::BallLocalized => (
            std::f64::consts::PI * g.ball_diameter_m * o.bsf,
            2.0 * o.bsf,
        ),
        _ => return None,
    };
    (speed > 0.0 && f > 0.0).then_some((speed, 1.0 / f))
}

/// The size of fault `v` from the residual `x` (at `fs_hz`) of the channel that shows it,
/// on a bearing of geometry `geom` (None: only its orders are known, so no speed).
pub fn estimate(
    plans: &mut Plans,
    x: &[f64],
    fs_hz: f64,
    shaft_hz: f64,
    v: Verdict,
    geom: Option<&BearingGeometry>,
) -> SpallSize {
    if v == Verdict::InnerExtended {
        return SpallSize::unresolved(
            "an extended fault: no single entry and exit to time (its rough floor strikes all along)",
        );
    }
    let Some(g) = geom else {
        return SpallSize::unresolved(
            "the bearing's geometry is not known (only its orders): no ball-race speed",
        );
    };
    let Some((speed, period_s)) = contact_speed(v, g, shaft_hz) else {
        return SpallSize::unresolved(format!("a {v} finding has no spall to size"));
    };
    let p = PairParams::for_rate(fs_hz);
    match entry_exit(plans, x, fs_hz, period_s, &p) {
        Ok(e) => from_pair(&e, speed),
        Err(e) => SpallSize::unresolved(e.to_string()),
    }
}

/// The width of a separation `e` at the relative speed `speed_m_s`, with the model's
/// share added to the interval.
pub fn from_pair(e: &EntryExit, speed_m_s: f64) -> SpallSize {
    let w = e.separation_s * speed_m_s;
    let m = MODEL_FRACTION * w;
    SpallSize {
        size_m: Some(w),
        size_interval_m: Some([
            (e.interval_s[0] * speed_m_s - m).max(0.0),
            e.interval_s[1] * speed_m_s + m + MODEL_UNDER_M,
        ]),
        separation_s: Some(e.separation_s),
        events: e.events,
        reason: None,
    }
}

/// Bearing `k`'s geometry and its shaft's speed ratio to the reference shaft; None when
/// the machine gives only its orders.
pub fn geometry_of(m: &Machine, k: usize) -> Option<(BearingGeometry, f64)> {
    let b = m.bearings.get(k)?;
    let ratio = m
        .shafts
        .iter()
        .find(|s| s.name == b.shaft)
        .map_or(1.0, |s| s.speed_ratio);
    let g = BearingGeometry {
        balls: b.balls?,
        ball_diameter_m: b.ball_diameter_m?,
        pitch_diameter_m: b.pitch_diameter_m?,
        contact_angle_rad: b.contact_angle_deg.unwrap_or(0.0).to_radians(),
    };
    Some((g, ratio))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measured_recordings_size_is_withheld_and_its_separation_kept() {
        let sized = SpallSize {
            size_m: Some(1.5e-3),
            size_interval_m: Some([1.2e-3, 1.9e-3]),
            separation_s: Some(6e-4),
            events: 40,
            reason: None,
        };
        assert_eq!(sized.clone().withheld_if_measured(false), sized);
        let w = sized.withheld_if_measured(true);
        assert_eq!((w.size_m, w.size_interval_m), (None, None));
        assert_eq!((w.separation_s, w.events), (Some(6e-4), 40));
        assert!(w.reason.is_some_and(|r| r.contains("measured recording")));
        // an unresolved size keeps its own reason
        let u = SpallSize::unresolved("events too close").withheld_if_measured(true);
        assert_eq!(u.reason.as_deref(), Some("events too close"));
    }
}
