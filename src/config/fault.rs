//! `[fault]` and `[[faults]]`: the simulated bearing and tooth faults.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

/// The simulated bearing fault. The kebab-case names are the one list used by the config
/// (`fault.kind`), the command line (`--fault`) and `RigState.fault_kind`; the physics of
/// each lives in `rig::fault`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case", try_from = "toml::Value")]
#[value(rename_all = "kebab-case")]
pub enum FaultKind {
    /// good bearings
    #[default]
    None,
    /// a spall on the inner race
    InnerLocalized,
    /// a spall on the outer race
    OuterLocalized,
    /// a rough cavity over part of the inner race
    InnerExtended,
    /// a spall on one rolling element (ball 0 of `fault.bearing`): it strikes the outer and
    /// the inner race in turn, once each per revolution of the ball
    BallLocalized,
    /// a crack at the root of one tooth (`fault.gear`, `fault.tooth`): the tooth pair's
    /// stiffness drops while that tooth is in mesh
    ToothCrack,
    /// a spall on one tooth's flank: contact is lost over part of the face width while the
    /// spalled stretch of the profile is in mesh
    ToothSpall,
}

/// A fault kind is read by its name; anything else is refused with the list of names
/// (serde's own message for a number was "invalid type: unit variant").
impl TryFrom<toml::Value> for FaultKind {
    type Error = String;
    fn try_from(v: toml::Value) -> Result<Self, String> {
        use clap::ValueEnum;
        let names = || {
            FaultKind::value_variants()
                .iter()
                .map(|k| format!("\"{}\"", k.as_str()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match &v {
            toml::Value::String(s) => FaultKind::value_variants()
                .iter()
                .find(|k| k.as_str() == s)
                .copied()
                .ok_or_else(|| format!("unknown fault kind `{s}`: one of {}", names())),
            other => Err(format!(
                "`{other}` is not a fault kind: give one of {} (a quoted name)",
                names()
            )),
        }
    }
}

impl FaultKind {
    pub fn as_str(self) -> &'static str {
        // the derives (serde, clap) spell the same kebab-case names; a test holds them equal
        match self {
            FaultKind::None => "none",
            FaultKind::InnerLocalized => "inner-localized",
            FaultKind::OuterLocalized => "outer-localized",
            FaultKind::InnerExtended => "inner-extended",
            FaultKind::BallLocalized => "ball-localized",
            FaultKind::ToothCrack => "tooth-crack",
            FaultKind::ToothSpall => "tooth-spall",
        }
    }
    pub fn is_fault(self) -> bool {
        self != FaultKind::None
    }
    /// A fault of a gear tooth (on `fault.gear`), not of a bearing.
    pub fn is_gear(self) -> bool {
        matches!(self, FaultKind::ToothCrack | FaultKind::ToothSpall)
    }
}

/// The shape of a localized or a ball spall (`fault.spall_shape`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", try_from = "toml::Value")]
pub enum SpallShape {
    /// a slot across the track: the ball drops to its geometric limit
    #[default]
    Slot,
    /// a round pit of diameter `spall_width_m`, which the contact ellipse spans
    RoundPit,
}

/// A spall shape is read by its name; anything else is refused with the names.
impl TryFrom<toml::Value> for SpallShape {
    type Error = String;
    fn try_from(v: toml::Value) -> Result<Self, String> {
        match v.as_str() {
            Some("slot") => Ok(SpallShape::Slot),
            Some("round-pit") => Ok(SpallShape::RoundPit),
            _ => Err(format!(
                "`{v}` is not a spall shape: give \"slot\" or \"round-pit\" (a quoted name)"
            )),
        }
    }
}

#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_default_spall_shape(s: &SpallShape) -> bool {
    *s == SpallShape::Slot
}

/// A ball spall's share of the ball's revolutions on which it meets the races
/// (`fault.ball_strike_probability`): a number in (0, 1], or `"contact-share"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "toml::Value", into = "toml::Value")]
pub enum StrikeProbability {
    /// this share of the revolutions (1: every one)
    Share(f64),
    /// the share of the ball's orientations that bring a round pit within reach of the
    /// contact tracks, at its width and the most loaded ball's contact ellipse
    /// (`rig::BearingGeometry::ball_strike_share`): follows `fault.spall_width_m` and the
    /// bench's load. Needs `fault.spall_shape = "round-pit"`.
    ContactShare,
}

/// The name of [`StrikeProbability::ContactShare`] in a configuration.
pub const CONTACT_SHARE: &str = "contact-share";

impl Default for StrikeProbability {
    fn default() -> Self {
        StrikeProbability::Share(1.0)
    }
}

impl TryFrom<toml::Value> for StrikeProbability {
    type Error = String;
    fn try_from(v: toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Float(p) => Ok(StrikeProbability::Share(p)),
            toml::Value::Integer(p) => Ok(StrikeProbability::Share(p as f64)),
            toml::Value::String(s) if s == CONTACT_SHARE => Ok(StrikeProbability::ContactShare),
            other => Err(format!(
                "`{other}` is not a strike probability: give a share in (0, 1] or \"{CONTACT_SHARE}\""
            )),
        }
    }
}

impl From<StrikeProbability> for toml::Value {
    fn from(p: StrikeProbability) -> Self {
        match p {
            StrikeProbability::Share(p) => toml::Value::Float(p),
            StrikeProbability::ContactShare => toml::Value::String(CONTACT_SHARE.into()),
        }
    }
}

/// A tooth crack's tip stays at least this fraction of the root half-thickness short of
/// the tooth's centre line (the range of the cracked-tooth model, `rig::tooth`).
pub const CRACK_TIP_MARGIN: f64 = 0.05;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    pub kind: FaultKind,
    pub bearing: usize,
    pub onset_s: f64,
    pub growth_per_s: f64,
    pub spall_width_m: f64,
    pub spall_depth_m: f64,
    pub edge_fraction: f64,
    pub exit_edge_fraction: f64,
    pub position_deg: f64,
    pub extent_deg: f64,
    pub bucket_depth_m: f64,
    pub bucket_edge_fraction: f64,
    pub roughness_rms_m: f64,
    /// extended fault: the share of the roughness that sits in sharp-edged steps (0 the
    /// smooth floor, 1 a floor of flat cells)
    #[serde(
        default = "default_roughness_step_fraction",
        skip_serializing_if = "is_default_roughness_step_fraction"
    )]
    pub roughness_step_fraction: f64,
    /// localized and ball spalls: `slot` (the default), a slot across the whole track into
    /// which the ball drops to its geometric limit; `round-pit`, a round pit of diameter
    /// `spall_width_m` (an EDM pit), narrower than the Hertzian contact ellipse across the
    /// track: the contact spans it and the pit takes its share of the contact's load
    /// (`rig::fault::Footprint`). Bearing bench only: the ellipse is that of the most loaded
    /// ball under `rig.bench_radial_load_n` and the shaft's weight (and `bearing.preload_m`).
    #[serde(default, skip_serializing_if = "is_default_spall_shape")]
    pub spall_shape: SpallShape,
    /// ball-localized: the share of the ball's revolutions on which its spall meets the
    /// races, (0, 1] or `"contact-share"` (by its rule), drawn per revolution from the
    /// seed: a deep-groove bearing's ball spins about a wandering axis, so its spall
    /// crosses the contact tracks on some revolutions only. 1 (the default): every
    /// revolution.
    #[serde(
        default = "default_ball_strike_probability",
        skip_serializing_if = "is_default_ball_strike_probability"
    )]
    pub ball_strike_probability: StrikeProbability,
    /// tooth faults: the gear that carries the faulty tooth
    #[serde(
        default = "default_gear_side",
        skip_serializing_if = "is_default_gear_side"
    )]
    pub gear: GearSide,
    /// tooth faults: which tooth, counted from the one in mesh at angle 0 of its shaft
    #[serde(default = "default_tooth", skip_serializing_if = "is_default_tooth")]
    pub tooth: u32,
    /// tooth-crack: depth from the root surface along the crack path
    #[serde(
        default = "default_crack_depth",
        skip_serializing_if = "is_default_crack_depth"
    )]
    pub crack_depth_m: f64,
    /// tooth-crack: angle of the crack path to the tooth's centre line
    #[serde(
        default = "default_crack_angle",
        skip_serializing_if = "is_default_crack_angle"
    )]
    pub crack_angle_deg: f64,
    /// tooth-spall: extent along the tooth's profile (its flank surface)
    #[serde(
        default = "default_tooth_spall_width",
        skip_serializing_if = "is_default_tooth_spall_width"
    )]
    pub tooth_spall_width_m: f64,
    /// tooth-spall: extent across the face width
    #[serde(
        default = "default_tooth_spall_length",
        skip_serializing_if = "is_default_tooth_spall_length"
    )]
    pub tooth_spall_length_m: f64,
    /// tooth-spall: centre as a fraction of the path of contact (0 its start, 1 its end)
    #[serde(
        default = "default_tooth_spall_position",
        skip_serializing_if = "is_default_tooth_spall_position"
    )]
    pub tooth_spall_position: f64,
}

defaulted!(
    default_gear_side,
    is_default_gear_side,
    GearSide,
    GearSide::Pinion
);
defaulted!(default_tooth, is_default_tooth, u32, 0);
defaulted!(default_crack_depth, is_default_crack_depth, f64, 2.0e-3);
defaulted!(default_crack_angle, is_default_crack_angle, f64, 45.0);
defaulted!(
    default_tooth_spall_width,
    is_default_tooth_spall_width,
    f64,
    2.0e-3
);
defaulted!(
    default_tooth_spall_length,
    is_default_tooth_spall_length,
    f64,
    10.0e-3
);
defaulted!(
    default_tooth_spall_position,
    is_default_tooth_spall_position,
    f64,
    0.5
);
// added for the ball spall's wandering axis: 1 (every revolution strikes) records as before
defaulted!(
    default_ball_strike_probability,
    is_default_ball_strike_probability,
    StrikeProbability,
    StrikeProbability::Share(1.0)
);
// added for the extended fault's stepped floor: 0 (the smooth floor) records as before
defaulted!(
    default_roughness_step_fraction,
    is_default_roughness_step_fraction,
    f64,
    0.0
);

impl RigConfig {
    pub(super) fn check_faults(&self, v: &mut Validator) {
        self.validate_fault(v, "fault", &self.fault);
        for (i, f) in self.faults.iter().enumerate() {
            self.validate_fault(v, &format!("faults[{i}]"), f);
        }
    }

    /// The rules of one fault section; `at` names it in errors (`fault`, `faults[1]`).
    fn validate_fault(&self, v: &mut Validator, at: &str, f: &FaultSection) {
        let b = &self.bearing;
        let field = |name: &str| format!("{at}.{name}");
        let nb = self.bearing_count();
        if f.bearing >= nb {
            v.fail(
                &field("bearing"),
                f.bearing,
                &format!("must be 0..={} for preset {:?}", nb - 1, self.rig.preset),
            );
        }
        v.non_negative(&field("onset_s"), f.onset_s);
        v.non_negative(&field("growth_per_s"), f.growth_per_s);
        v.positive(&field("spall_depth_m"), f.spall_depth_m);
        // 0: a true step at that edge (the ball drops in, or meets the far wall, at once)
        v.range(&field("edge_fraction"), f.edge_fraction, 0.0, 0.5);
        v.range(&field("exit_edge_fraction"), f.exit_edge_fraction, 0.0, 0.5);
        v.range(
            &field("bucket_edge_fraction"),
            f.bucket_edge_fraction,
            1e-3,
            0.5,
        );
        v.range(&field("position_deg"), f.position_deg, -360.0, 360.0);
        v.range(&field("bucket_depth_m"), f.bucket_depth_m, 0.0, 1e-3);
        v.range(&field("roughness_rms_m"), f.roughness_rms_m, 0.0, 1e-3);
        v.range(
            &field("roughness_step_fraction"),
            f.roughness_step_fraction,
            0.0,
            1.0,
        );
        match f.ball_strike_probability {
            StrikeProbability::Share(p) if !(p > 0.0 && p <= 1.0) => v.fail(
                &field("ball_strike_probability"),
                p,
                "must be in (0, 1] or \"contact-share\": the share of the ball's revolutions its spall strikes on",
            ),
            StrikeProbability::ContactShare
                if f.kind == FaultKind::BallLocalized && f.spall_shape != SpallShape::RoundPit =>
            {
                v.fail(
                    &field("ball_strike_probability"),
                    CONTACT_SHARE,
                    &format!(
                        "needs {at}.spall_shape = \"round-pit\" for a ball spall: the share is \
                         the round pit's reach of the contact ellipse (give a number for a slot)"
                    ),
                )
            }
            _ => {}
        }
        // the shape is a localized or a ball spall's; other kinds leave it unused
        let spalled = matches!(
            f.kind,
            FaultKind::InnerLocalized | FaultKind::OuterLocalized | FaultKind::BallLocalized
        );
        if f.spall_shape == SpallShape::RoundPit && spalled {
            if self.rig.preset != Preset::BearingBench {
                v.fail(
                    &field("spall_shape"),
                    "round-pit",
                    "needs rig.preset = \"bearing-bench\": the contact ellipse is computed at the bench's radial load",
                );
            }
            if f.growth_per_s != 0.0 {
                v.fail(
                    &field("spall_shape"),
                    "round-pit",
                    "needs fault.growth_per_s = 0: the pit's footprint is computed for its size at onset",
                );
            }
        }
        if !(f.extent_deg > 0.0 && f.extent_deg <= 360.0) {
            v.fail(
                &field("extent_deg"),
                f.extent_deg,
                "must be in (0, 360]: the fault cannot be wider than the race",
            );
        }
        // A spall wider than the race circumference (of the race it sits on) is impossible.
        let race_d = match f.kind {
            FaultKind::OuterLocalized => b.pitch_diameter_m + b.ball_diameter_m,
            // a ball's spall lies on the ball: at most a third of its circumference
            FaultKind::BallLocalized => b.ball_diameter_m / 3.0,
            _ => b.pitch_diameter_m - b.ball_diameter_m,
        };
        if !(f.spall_width_m > 0.0 && f.spall_width_m < race_d) {
            v.fail(
                &field("spall_width_m"),
                f.spall_width_m,
                &format!(
                    "must be in (0, {race_d:.4e}) m: a localized spall cannot be wider than the race (a ball's: a third of the ball's diameter)"
                ),
            );
        }
        let g = &self.gear;
        if f.kind.is_gear() && self.rig.preset != Preset::Gearbox {
            v.fail(
                &field("kind"),
                f.kind.as_str(),
                "a tooth fault needs the gears: rig.preset = \"gearbox\"",
            );
        }
        let teeth = g.teeth(f.gear);
        if f.tooth >= teeth {
            v.fail(
                &field("tooth"),
                f.tooth,
                &format!(
                    "must be 0..={} (the {} has {teeth} teeth)",
                    teeth - 1,
                    f.gear.as_str()
                ),
            );
        }
        v.range(&field("crack_angle_deg"), f.crack_angle_deg, 1.0, 90.0);
        // the model's range: the crack tip stays short of the tooth's centre line
        let half = 0.5 * g.base_thickness_m(f.gear);
        let cut = f.crack_depth_m * f.crack_angle_deg.to_radians().sin();
        if !(f.crack_depth_m > 0.0 && cut.is_finite() && cut <= (1.0 - CRACK_TIP_MARGIN) * half) {
            v.fail(
                &field("crack_depth_m"),
                f.crack_depth_m,
                &format!(
                    "must be > 0 with crack_depth_m x sin(crack_angle_deg) <= {} x half the tooth's \
                     root thickness ({half:.3e} m): the crack's tip must stay short of the tooth's \
                     centre line",
                    1.0 - CRACK_TIP_MARGIN
                ),
            );
        }
        let path = g.contact_ratio * g.base_pitch_m();
        if !(f.tooth_spall_width_m > 0.0 && f.tooth_spall_width_m <= path) {
            v.fail(
                &field("tooth_spall_width_m"),
                f.tooth_spall_width_m,
                &format!("must be in (0, {path:.3e}] m: at most the tooth's active profile"),
            );
        }
        if !(f.tooth_spall_length_m > 0.0 && f.tooth_spall_length_m <= g.face_width_m) {
            v.fail(
                &field("tooth_spall_length_m"),
                f.tooth_spall_length_m,
                &format!(
                    "must be in (0, {}] m: at most the face width",
                    g.face_width_m
                ),
            );
        }
        v.range(
            &field("tooth_spall_position"),
            f.tooth_spall_position,
            0.0,
            1.0,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::error_of;

    /// The spall's shape and a ball spall's strike probability: today's behaviour by
    /// default and left out of a recorded configuration, checked by name and rule.
    #[test]
    fn spall_shape_and_strike_probability_are_defaulted_and_checked() {
        let c = RigConfig::default();
        assert_eq!(c.fault.spall_shape, SpallShape::Slot);
        assert_eq!(
            c.fault.ball_strike_probability,
            StrikeProbability::Share(1.0)
        );
        let text = c.to_toml();
        assert!(!text.contains("spall_shape") && !text.contains("ball_strike_probability"));
        let bench = [
            "rig.preset=\"bearing-bench\"",
            "fault.bearing=0",
            "daq.sensor_bearing=0",
            "fault.spall_shape=\"round-pit\"",
            "fault.ball_strike_probability=0.4",
        ];
        let sets: Vec<String> = bench.iter().map(|s| s.to_string()).collect();
        let c = RigConfig::from_layers(None, &sets).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.fault.spall_shape, SpallShape::RoundPit);
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, back);
        for bad in ["0", "1.5", "nan"] {
            let e = error_of(&[&format!("fault.ball_strike_probability={bad}")]);
            assert!(
                e.contains("fault.ball_strike_probability") && e.contains("(0, 1]"),
                "{e}"
            );
        }
        for bad in ["\"every\"", "true"] {
            let e = error_of(&[&format!("fault.ball_strike_probability={bad}")]);
            assert!(
                e.contains("fault.ball_strike_probability") && e.contains("contact-share"),
                "{e}"
            );
        }
        // by its rule: kept by name through a recording, and only for a round pit
        let mut rule = sets.clone();
        rule.push("fault.ball_strike_probability=\"contact-share\"".into());
        let c = RigConfig::from_layers(None, &rule).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            c.fault.ball_strike_probability,
            StrikeProbability::ContactShare
        );
        assert!(
            c.to_toml()
                .contains("ball_strike_probability = \"contact-share\"")
        );
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, back);
        let e = error_of(&[
            bench[0],
            bench[1],
            bench[2],
            "fault.kind=\"ball-localized\"",
            "fault.ball_strike_probability=\"contact-share\"",
        ]);
        assert!(
            e.contains("fault.ball_strike_probability") && e.contains("round-pit"),
            "{e}"
        );
        let e = error_of(&[
            "fault.kind=\"inner-localized\"",
            "fault.spall_shape=\"round-pit\"",
        ]);
        assert!(
            e.contains("fault.spall_shape") && e.contains("bearing-bench"),
            "{e}"
        );
        // unused by the other kinds: an extended fault grows under a configuration that
        // names a round pit for its localized spalls
        let mut grows = sets.clone();
        grows.extend([
            "fault.kind=\"inner-extended\"".to_string(),
            "fault.growth_per_s=0.1".to_string(),
        ]);
        assert!(RigConfig::from_layers(None, &grows).is_ok());
        let e = error_of(&[
            bench[0],
            bench[1],
            bench[2],
            bench[3],
            "fault.kind=\"inner-localized\"",
            "fault.growth_per_s=0.1",
        ]);
        assert!(
            e.contains("fault.spall_shape") && e.contains("growth_per_s"),
            "{e}"
        );
        assert!(!error_of(&["fault.spall_shape=\"square\""]).is_empty());
    }
}
