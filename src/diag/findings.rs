//! Which component is failing: every channel's findings compared, pure.
//!
//! A bearing fault reaches every accelerometer of the rig, most strongly the one on its own
//! housing. The indicators compared are self-normalized (a kurtosis, a coherence over its
//! own floor), so a channel's path gain cancels and the channels compare directly: the
//! faulty bearing is the one whose housing's channel shows the fault the strongest (see
//! [`bearing_strength`]). A gear tooth's event is compared by FM4 likewise.
//! With one channel, a bearing fault is named after the bearing that channel sits on.

use super::{Component, Indicators, LocalFinding, MaskedGear, Thresholds, Verdict, masked_gears};
use crate::dsp::gear_metrics::GearIndicators;
use serde::Serialize;

/// One channel's findings and indicators (of its [`Analysis`](super::Analysis)) with where
/// its sensor sits.
#[derive(Debug, Clone, Copy)]
pub struct ChannelAnalysis<'a> {
    pub sensor: &'a str,
    /// the bearing whose housing carries the sensor (None: the casing, or unknown)
    pub bearing: Option<usize>,
    pub findings: &'a [LocalFinding],
    pub indicators: &'a Indicators,
    /// the gears its bearing finding kept it from checking
    pub masked: &'a [MaskedGear],
}

/// The evidence of a finding: the bearing indicators of its channel, or the gear's.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Evidence {
    Bearing {
        residual_local_kurtosis: f64,
        ses_ratio_bpfi: f64,
        ses_ratio_bpfo: f64,
        coherence_ratio: f64,
        /// what the channels were compared by: the residual's 10 ms kurtosis (localized)
        /// or the shaft-speed coherence over its floor (extended)
        strength: f64,
    },
    Gear(GearIndicators),
}

/// A component found faulty, as `summary.json` lists it.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// `bearing0` .. `bearing3` (`bearing` when no channel sits on a bearing), `pinion`,
    /// `gear`, or `pinion-or-gear` for a pair whose shafts turn at one speed
    pub component: String,
    pub fault: Verdict,
    /// the channel that shows it the strongest
    pub sensor: String,
    pub reason: String,
    pub indicators: Evidence,
    /// a localized bearing fault's width (`size_m`, `size_interval_m`; null with
    /// `size_reason` where it cannot be resolved): see [`size`](super::size)
    #[serde(flatten)]
    pub size: super::size::SpallSize,
}

/// How strongly a channel shows a bearing fault of kind `v`. A spall's impacts are sharp
/// at its own housing and reach the others through the shafts and the mesh, which smooth
/// them: the residual's impulsiveness (10 ms kurtosis) falls with the distance, while the
/// envelope's fault line, over the envelope's own median, is alike on every channel. An
/// extended fault is not impulsive: its shaft-rate cyclostationarity (over its floor)
/// measures it.
fn bearing_strength(v: Verdict, i: &Indicators) -> f64 {
    match v {
        Verdict::InnerLocalized | Verdict::OuterLocalized => i.residual_local_kurtosis,
        _ => i.coherence_ratio,
    }
}

fn gear_strength(i: &Indicators) -> f64 {
    let fm4 = |g: &Option<GearIndicators>| g.map_or(0.0, |g| g.fm4);
    fm4(&i.pinion).max(fm4(&i.gear))
}

/// Which findings are one fault seen by several channels: a bearing's race (a remote
/// channel may see an inner-race spall's impacts only as the shaft-rate cyclostationarity
/// of an extended fault, so both inner-race kinds are one group), or the gears.
fn group(v: Verdict) -> u8 {
    match v {
        Verdict::InnerLocalized | Verdict::InnerExtended => 0,
        Verdict::OuterLocalized => 1,
        _ => 2,
    }
}

/// The findings of a recording: one per fault found on any channel (per bearing race, and
/// the gears), of the kind the channels show at their most severe, on the component of
/// the channel that shows that kind the strongest. Ordered most severe first. Two faults
/// of one race on two bearings at once are reported as one.
///
/// `bearing_names` names the bearings by index (the machine's); a bearing without a name
/// there is `bearing<k>`.
pub fn localize(channels: &[ChannelAnalysis<'_>], bearing_names: &[String]) -> Vec<Finding> {
    let mut kinds: Vec<Verdict> = Vec::new();
    for c in channels {
        for f in c.findings {
            match kinds.iter_mut().find(|v| group(**v) == group(f.fault)) {
                Some(v) if f.fault.severity() > v.severity() => *v = f.fault,
                Some(_) => {}
                None => kinds.push(f.fault),
            }
        }
    }
    let mut out = Vec::new();
    for kind in kinds {
        let strength = |c: &ChannelAnalysis<'_>| {
            let i = c.indicators;
            if kind.is_bearing() {
                bearing_strength(kind, i)
            } else {
                gear_strength(i)
            }
        };
        let with: Vec<(&ChannelAnalysis<'_>, &LocalFinding)> = channels
            .iter()
            .filter_map(|c| c.findings.iter().find(|f| f.fault == kind).map(|f| (c, f)))
            .collect();
        // the strongest channel; for a bearing, among the channels on bearings when any
        // of them shows the fault (the casing's channel names no bearing)
        let on_bearing: Vec<_> = with.iter().filter(|(c, _)| c.bearing.is_some()).collect();
        let pool: Vec<_> = if kind.is_bearing() && !on_bearing.is_empty() {
            on_bearing.into_iter().copied().collect()
        } else {
            with.clone()
        };
        let Some((c, f)) = pool
            .into_iter()
            .max_by(|a, b| strength(a.0).total_cmp(&strength(b.0)))
        else {
            continue;
        };
        let i = c.indicators;
        let (component, indicators) = if kind.is_bearing() {
            (
                c.bearing.map_or("bearing".to_string(), |b| {
                    bearing_names
                        .get(b)
                        .cloned()
                        .unwrap_or_else(|| format!("bearing{b}"))
                }),
                Evidence::Bearing {
                    residual_local_kurtosis: i.residual_local_kurtosis,
                    ses_ratio_bpfi: i.ses_ratio_bpfi,
                    ses_ratio_bpfo: i.ses_ratio_bpfo,
                    coherence_ratio: i.coherence_ratio,
                    strength: strength(c),
                },
            )
        } else {
            let g = match f.component {
                Component::Gear => i.gear.or(i.pinion),
                _ => i.pinion,
            };
            match g {
                Some(g) => (f.component.as_str().to_string(), Evidence::Gear(g)),
                None => continue,
            }
        };
        out.push(Finding {
            component,
            fault: kind,
            sensor: c.sensor.to_string(),
            reason: f.reason.clone(),
            indicators,
            size: super::size::SpallSize::unresolved("not estimated"),
        });
    }
    out.sort_by_key(|f| std::cmp::Reverse(f.fault.severity()));
    out
}

/// A gear no channel could check, as `summary.json` lists it under `"masked"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Masked {
    /// `pinion`, `gear` or `pinion-or-gear`
    pub component: String,
    /// the first channel that says so
    pub sensor: String,
    pub reason: String,
}

impl std::fmt::Display for Masked {
    /// As the recording's verdict reason and the rig's alarm say it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} not checked: {}", self.component, self.reason)
    }
}

/// The gears of a recording that went unchecked: masked on every channel that analysed
/// them. A channel that found no bearing fault itself is judged by the recording's most
/// severe one: a remote housing may miss a spall's impacts (its kurtosis under the bar)
/// while their leftovers still fill its synchronous average. None when a gear fault was
/// found: its channel could check.
pub fn masked(
    channels: &[ChannelAnalysis<'_>],
    findings: &[Finding],
    th: &Thresholds,
) -> Vec<Masked> {
    if findings.iter().any(|f| !f.fault.is_bearing()) {
        return Vec::new();
    }
    let Some(bearing) = findings.first().map(|f| f.fault) else {
        return Vec::new();
    };
    let per_channel: Vec<Vec<MaskedGear>> = channels
        .iter()
        .map(|c| {
            if c.findings.iter().any(|f| f.fault.is_bearing()) {
                c.masked.to_vec()
            } else {
                masked_gears(c.indicators, bearing, false, th)
            }
        })
        .collect();
    let mut out: Vec<Masked> = Vec::new();
    for (c, ms) in channels.iter().zip(&per_channel) {
        for m in ms {
            let name = m.component.as_str();
            // a channel without gear averages (too short a record) checked nothing
            let everywhere = channels
                .iter()
                .zip(&per_channel)
                .filter(|(o, _)| o.indicators.pinion.is_some())
                .all(|(_, o)| o.iter().any(|n| n.component == m.component));
            if everywhere && !out.iter().any(|o| o.component == name) {
                out.push(Masked {
                    component: name.to_string(),
                    sensor: c.sensor.to_string(),
                    reason: m.reason.clone(),
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_pinion(repeatability: f64) -> Indicators {
        Indicators::with_pinion(2.6, repeatability)
    }

    fn outer(sensor: &str) -> Finding {
        Finding {
            component: "bearing1".into(),
            fault: Verdict::OuterLocalized,
            sensor: sensor.into(),
            reason: String::new(),
            indicators: Evidence::Bearing {
                residual_local_kurtosis: 11.0,
                ses_ratio_bpfi: 1.0,
                ses_ratio_bpfo: 120.0,
                coherence_ratio: 1.0,
                strength: 11.0,
            },
            size: crate::diag::size::SpallSize::unresolved("not estimated"),
        }
    }

    #[test]
    fn a_gear_is_unchecked_only_where_no_channel_could_check_it() {
        let th = Thresholds::default();
        let th = &th;
        // the spall's own channel: its finding and its masked gear
        let own = [LocalFinding {
            fault: Verdict::OuterLocalized,
            component: Component::Bearing,
            reason: String::new(),
        }];
        let m = [MaskedGear {
            component: Component::PinionOrGear,
            reason: "leftovers".into(),
        }];
        let (leftovers, repeating) = (with_pinion(-0.4), with_pinion(0.9));
        let at_spall = ChannelAnalysis {
            sensor: "bearing1",
            bearing: Some(1),
            findings: &own,
            indicators: &leftovers,
            masked: &m,
        };
        // a remote housing that missed the impacts: judged by the recording's finding
        let remote = |indicators| ChannelAnalysis {
            sensor: "bearing2",
            bearing: Some(2),
            findings: &[],
            indicators,
            masked: &[],
        };
        let got = masked(&[at_spall, remote(&leftovers)], &[outer("bearing1")], th);
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!(got[0].component, "pinion-or-gear");
        assert_eq!(got[0].sensor, "bearing1");
        assert_eq!(got[0].reason, "leftovers");
        // the remote housing's average repeats: there the gear was checked
        assert!(masked(&[at_spall, remote(&repeating)], &[outer("bearing1")], th).is_empty());
        // a channel without gear averages checked nothing, so it does not count
        let none = Indicators::quiet();
        assert_eq!(
            masked(&[at_spall, remote(&none)], &[outer("bearing1")], th).len(),
            1
        );
        // nothing found, or a gear fault found: nothing is masked
        assert!(masked(&[at_spall, remote(&leftovers)], &[], th).is_empty());
        let tooth = Finding {
            component: "pinion-or-gear".into(),
            fault: Verdict::GearTooth,
            ..outer("bearing2")
        };
        assert!(masked(&[at_spall], &[outer("bearing1"), tooth], th).is_empty());
    }
}
