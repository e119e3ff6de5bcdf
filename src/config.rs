//! Run configuration: one TOML document, embedded defaults for the UNSW rig.
//!
//! [`RigConfig::default`] parses the embedded, commented file that `rigsim config
//! --print-default` prints, so the printed file and the defaults can never drift apart.

use crate::profile::Profile;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The commented default configuration (the UNSW rig).
pub const DEFAULT_TOML: &str = include_str!("default_config.toml");

/// Everything wrong with a configuration, with the offending field and value.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("config {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("config field `{field}` = {value}: {allowed}")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    #[error("override `{0}`: expected KEY=VALUE, e.g. `bearing.clearance_m=5e-6`")]
    Override(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    Gearbox,
    BearingBench,
}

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

/// Which of the two gears carries a tooth fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GearSide {
    /// on the input shaft
    #[default]
    Pinion,
    /// on the output shaft
    Gear,
}

impl GearSide {
    pub fn as_str(self) -> &'static str {
        match self {
            GearSide::Pinion => "pinion",
            GearSide::Gear => "gear",
        }
    }
}

/// Where an accelerometer sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorLocation {
    /// on a bearing housing (the sprung resonance mass of its pedestal)
    Bearing(usize),
    /// on the gearbox casing, above the input shaft's pedestals (the casing modes' motion
    /// there: each mode's first shape entry)
    Casing,
}

impl SensorLocation {
    /// The bearing whose housing carries the sensor (None: the casing).
    pub fn bearing(&self) -> Option<usize> {
        match self {
            SensorLocation::Bearing(b) => Some(*b),
            SensorLocation::Casing => None,
        }
    }
}

/// What a sensor's name may be (it names a topic).
pub const SENSOR_NAME_RULE: &str = "must start with a lower-case letter and hold only a-z, 0-9 and '_' (it names a topic), at most 64 characters";

/// Whether `name` follows [`SENSOR_NAME_RULE`].
pub fn is_sensor_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name.starts_with(|c: char| c.is_ascii_lowercase())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// One accelerometer of the run: its name, place and the frame id of its messages.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    pub name: String,
    pub location: SensorLocation,
    pub frame_id: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    pub preset: Preset,
    pub shaft_speed_hz: f64,
    pub load_torque_nm: f64,
    pub gravity_m_s2: f64,
    pub bench_radial_load_n: f64,
    /// `[[t_s, hz], ...]`: the input shaft's speed, piecewise linear in time, held before
    /// the first and after the last point; empty: the constant `shaft_speed_hz`
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_profile_hz: Vec<[f64; 2]>,
    /// `[[t_s, nm], ...]`: the load torque, likewise; empty: the constant `load_torque_nm`
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub load_profile_nm: Vec<[f64; 2]>,
    /// sinusoidal speed ripple, % of the speed (0: none)
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_ripple_percent: f64,
    /// frequency of the speed ripple, Hz
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_ripple_hz: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A tooth crack's tip stays at least this fraction of the root half-thickness short of
/// the tooth's centre line (the range of the cracked-tooth model, `rig::tooth`).
pub const CRACK_TIP_MARGIN: f64 = 0.05;

/// The speeds the model is valid for, Hz (see docs/model.md, "Varying speed").
pub const SPEED_RANGE_HZ: (f64, f64) = (1.0, 60.0);

/// The highest `daq.sample_rate_hz`: an accelerometer DAQ's range (the rigs record at 12 to
/// 48 kHz); above it a second of signal is billions of integration steps.
pub const MAX_SAMPLE_RATE_HZ: f64 = 200_000.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingSection {
    pub balls: u32,
    pub ball_diameter_m: f64,
    pub pitch_diameter_m: f64,
    pub contact_angle_deg: f64,
    pub hertz_constant_n_per_m1_5: f64,
    pub clearance_m: f64,
    pub slip_percent: f64,
    pub shaft_mass_kg: f64,
    pub pedestal_mass_kg: f64,
    pub shaft_stiffness_n_per_m: f64,
    pub shaft_damping_n_s_per_m: f64,
    pub pedestal_stiffness_n_per_m: f64,
    pub pedestal_damping_n_s_per_m: f64,
    /// gearbox only: the housing's seat in the casing (both directions; along y it joins
    /// the casing modes). None (recordings from before the seat) is the pedestal support.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing_seat_stiffness_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing_seat_damping_n_s_per_m: Option<f64>,
    pub resonance_mass_kg: f64,
    pub resonance_frequency_hz: f64,
    pub resonance_damping_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearSection {
    pub pinion_teeth: u32,
    pub gear_teeth: u32,
    pub module_m: f64,
    pub pressure_angle_deg: f64,
    pub contact_ratio: f64,
    pub mesh_stiffness_single_n_per_m: f64,
    pub mesh_stiffness_double_n_per_m: f64,
    pub mesh_damping_ratio: f64,
    pub ste_mesh_m: Vec<f64>,
    pub ste_pinion_runout_m: f64,
    pub ste_gear_runout_m: f64,
    /// once-per-revolution amplitude modulation of the meshing by the pinion's and by the
    /// gear's eccentricity, as a fraction (recordings made before these keys had none)
    #[serde(default)]
    pub ste_pinion_modulation: f64,
    #[serde(default)]
    pub ste_gear_modulation: f64,
    /// rms tooth-to-tooth variation of the meshing's amplitude, as a fraction, drawn per
    /// tooth of both gears from the seed
    #[serde(default)]
    pub ste_tooth_variation: f64,
    pub pinion_mass_kg: f64,
    pub gear_mass_kg: f64,
    pub pinion_inertia_kg_m2: f64,
    pub gear_inertia_kg_m2: f64,
    /// face width: the tooth faults' stiffness model needs it (assumption, see docs/model.md)
    #[serde(
        default = "default_face_width",
        skip_serializing_if = "is_default_face_width"
    )]
    pub face_width_m: f64,
    /// Young's modulus of the gear steel
    #[serde(
        default = "default_modulus",
        skip_serializing_if = "is_default_modulus"
    )]
    pub elastic_modulus_pa: f64,
    #[serde(
        default = "default_poisson",
        skip_serializing_if = "is_default_poisson"
    )]
    pub poisson_ratio: f64,
}

impl GearSection {
    pub fn teeth(&self, side: GearSide) -> u32 {
        match side {
            GearSide::Pinion => self.pinion_teeth,
            GearSide::Gear => self.gear_teeth,
        }
    }

    /// Base circle radius of a gear, m.
    pub fn base_radius_m(&self, side: GearSide) -> f64 {
        0.5 * self.module_m * self.teeth(side) as f64 * self.pressure_angle_deg.to_radians().cos()
    }

    /// Half the angle a tooth spans on the base circle, rad: a quarter pitch plus the
    /// involute function of the pressure angle (standard tooth, no profile shift).
    pub fn base_half_angle_rad(&self, side: GearSide) -> f64 {
        let a = self.pressure_angle_deg.to_radians();
        std::f64::consts::PI / (2.0 * self.teeth(side) as f64) + a.tan() - a
    }

    /// Tooth thickness at the base circle (chord), m.
    pub fn base_thickness_m(&self, side: GearSide) -> f64 {
        2.0 * self.base_radius_m(side) * self.base_half_angle_rad(side).sin()
    }

    /// Base pitch (tooth spacing along the line of action), m.
    pub fn base_pitch_m(&self) -> f64 {
        std::f64::consts::PI * self.module_m * self.pressure_angle_deg.to_radians().cos()
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSection {
    pub motor_inertia_kg_m2: f64,
    pub hub_inertia_kg_m2: f64,
    pub flywheel_inertia_kg_m2: f64,
    pub load_inertia_kg_m2: f64,
    pub motor_shaft_stiffness_nm_per_rad: f64,
    pub coupling_stiffness_nm_per_rad: f64,
    pub coupling_damping_nm_s_per_rad: f64,
    pub shaft_torsion_stiffness_nm_per_rad: f64,
    pub shaft_torsion_damping_nm_s_per_rad: f64,
    pub speed_control_stiffness_nm_per_rad: f64,
    pub speed_control_damping_nm_s_per_rad: f64,
    /// the most torque the motor delivers: load plus the torque that accelerates the train
    #[serde(default = "default_max_motor_torque")]
    pub max_motor_torque_nm: f64,
    /// a changed speed set point (timeline event, live parameter) is approached at this rate
    #[serde(default = "default_speed_ramp")]
    pub speed_ramp_hz_per_s: f64,
    /// a changed load set point is approached at this rate
    #[serde(default = "default_load_ramp")]
    pub load_ramp_nm_per_s: f64,
}

// the defaults of fields added after recordings existed, so that an older recording's
// configuration still reads (the embedded file sets the same values)
fn default_max_motor_torque() -> f64 {
    250.0
}
fn default_speed_ramp() -> f64 {
    2.0
}
fn default_load_ramp() -> f64 {
    500.0
}

// Fields added for the gear tooth faults: defaults as in the embedded file, and left out of
// the serialized config while they hold them, so a configuration without gear faults
// serializes (and records) exactly as before.
macro_rules! defaulted {
    ($get:ident, $is:ident, $t:ty, $v:expr) => {
        fn $get() -> $t {
            $v
        }
        #[allow(clippy::trivially_copy_pass_by_ref)]
        fn $is(x: &$t) -> bool {
            *x == $v
        }
    };
}
defaulted!(default_face_width, is_default_face_width, f64, 20.0e-3);
defaulted!(default_modulus, is_default_modulus, f64, 2.07e11);
defaulted!(default_poisson, is_default_poisson, f64, 0.3);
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
// added for the extended fault's stepped floor: 0 (the smooth floor) records as before
defaulted!(
    default_roughness_step_fraction,
    is_default_roughness_step_fraction,
    f64,
    0.0
);

impl DriveSection {
    /// Moment of inertia of the whole train seen at the input shaft, kg m^2: the output
    /// side's inertias count with the square of the speed ratio.
    pub fn reflected_inertia_kg_m2(&self, gear: &GearSection) -> f64 {
        let ratio = gear.pinion_teeth as f64 / gear.gear_teeth as f64;
        let input = self.motor_inertia_kg_m2
            + self.hub_inertia_kg_m2
            + self.flywheel_inertia_kg_m2
            + gear.pinion_inertia_kg_m2;
        let output = gear.gear_inertia_kg_m2
            + self.flywheel_inertia_kg_m2
            + self.hub_inertia_kg_m2
            + self.load_inertia_kg_m2;
        input + output * ratio * ratio
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CasingMode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub modal_mass_kg: f64,
    /// Casing motion under the input-shaft and the output-shaft pedestals.
    pub shape: [f64; 2],
}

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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaqSection {
    pub sample_rate_hz: f64,
    pub substeps: u32,
    pub block_size: usize,
    pub snr_db: f64,
    pub noise_rms_m_s2: f64,
    pub warmup_s: f64,
    pub sensor_bearing: usize,
    pub tacho_pulses_per_rev: u32,
    pub frame_id: String,
}

/// The whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    pub seed: u64,
    pub rig: RigSection,
    pub bearing: BearingSection,
    pub gear: GearSection,
    pub drive: DriveSection,
    pub casing: Vec<CasingMode>,
    pub fault: FaultSection,
    /// Faults beyond the first (`[fault]`): `[[faults]]` tables with the same fields, each
    /// laid over the defaults of `[fault]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultSection>,
    pub daq: DaqSection,
    /// Accelerometers beyond the first (which sits on `daq.sensor_bearing`), in channel order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor: Vec<SensorSection>,
    /// The run's timeline: `[[event]]` tables, each setting changeable keys at a time.
    #[serde(default, skip_serializing_if = "Events::is_empty")]
    pub event: Events,
    /// The machine's own vibration at every sensor (absent: none; see
    /// [`crate::background`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub background: Option<crate::background::BackgroundSection>,
}

/// The `[[event]]` list, shared by every configuration that carries it: the configuration in
/// force after each change of a timeline holds the same list, and a clone is a reference,
/// not a copy (n events are held once, not once per change: n^2).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Events(std::sync::Arc<Vec<EventSection>>);

impl Events {
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl std::ops::Deref for Events {
    type Target = [EventSection];
    fn deref(&self) -> &[EventSection] {
        &self.0
    }
}

impl From<Vec<EventSection>> for Events {
    fn from(v: Vec<EventSection>) -> Self {
        Events(std::sync::Arc::new(v))
    }
}

// written and read as the plain list
impl Serialize for Events {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Events {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Vec::<EventSection>::deserialize(d).map(Events::from)
    }
}

/// A timeline event: at `at_s` (simulated time, s) the keys of `set` take new values.
/// Which keys can change in a running model is [`crate::timeline::CHANGEABLE_KEYS`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSection {
    pub at_s: f64,
    /// dotted keys (`"fault.kind" = "inner-extended"`) or nested tables, alike
    pub set: toml::Table,
}

/// A further accelerometer: `[[sensor]]` with a name, a location and a frame id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// lower-case letters, digits and '_'; the topic is `<ns>/accel/<name>`
    pub name: String,
    /// `bearing0` .. `bearing3`: the housing (sprung mass) of that bearing; `casing`: the
    /// gearbox casing above the input shaft
    pub location: String,
    pub frame_id: String,
}

impl Default for RigConfig {
    fn default() -> Self {
        // The embedded file is checked by a unit test; failing here is a build defect.
        toml::from_str(DEFAULT_TOML).expect("embedded default config parses")
    }
}

/// The embedded defaults as a TOML value, parsed once (a dataset's planning builds a
/// configuration per item, each of which lays its layers over them, and parsing them took
/// most of that time).
fn default_value() -> Result<toml::Value, ConfigError> {
    static PARSED: std::sync::OnceLock<Result<toml::Value, String>> = std::sync::OnceLock::new();
    PARSED
        .get_or_init(|| toml::from_str(DEFAULT_TOML).map_err(|e: toml::de::Error| e.to_string()))
        .clone()
        .map_err(|e| parse_err("<embedded defaults>", e))
}

fn parse_err(origin: &str, e: impl std::fmt::Display) -> ConfigError {
    ConfigError::Parse {
        origin: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    }
}

/// Recursively lays `over` on top of `base` (tables merge, everything else replaces).
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

impl RigConfig {
    /// Builds a configuration from the defaults, an optional TOML text laid over them, and
    /// `KEY=VALUE` overrides (TOML values; a bare word is taken as a string).
    pub fn from_layers(
        file: Option<(&str, &str)>,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let keyed = overrides
            .iter()
            .map(|ov| parse_override(ov).map(|(k, v)| (k, v, format!("override `{ov}`"))))
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_keyed(file, &keyed)
    }

    /// Like [`RigConfig::from_layers`], with the overrides already parsed: `(dotted key,
    /// value, origin)`, where the origin names the layer in error messages.
    pub fn from_keyed(
        file: Option<(&str, &str)>,
        keyed: &[(String, toml::Value, String)],
    ) -> Result<Self, ConfigError> {
        let mut value = default_value()?;
        if let Some((origin, text)) = file {
            let user: toml::Value = toml::from_str(text).map_err(|e| parse_err(origin, e))?;
            // Catch unknown keys and wrong types against the file alone, so the message
            // points into the user's file rather than the merged document.
            check_partial(origin, &user)?;
            merge(&mut value, user);
        }
        for (key, v, origin) in keyed {
            let nested = nest(key, v.clone());
            check_partial(origin, &nested)?;
            merge(&mut value, nested);
        }
        fill_fault_list(&mut value);
        let cfg: RigConfig = value
            .try_into()
            .map_err(|e: toml::de::Error| parse_err("(merged)", e))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads a TOML file laid over the defaults.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Self, ConfigError> {
        let text = read_bounded(path, MAX_CONFIG_BYTES).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_layers(Some((&path.display().to_string(), &text)), overrides)
    }

    /// The configuration as TOML (carried in the `state` topic so a bag documents its run).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every value against its physical range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check(true)
    }

    /// [`RigConfig::validate`]; `at_start` false for a running rig's changed config, where
    /// what only the start needs (the warm-up that measures the noise's reference) holds
    /// already.
    fn check(&self, at_start: bool) -> Result<(), ConfigError> {
        let mut v = Validator::default();
        let r = &self.rig;
        let (lo_hz, hi_hz) = SPEED_RANGE_HZ;
        v.range("rig.shaft_speed_hz", r.shaft_speed_hz, lo_hz, hi_hz);
        v.non_negative("rig.load_torque_nm", r.load_torque_nm);
        v.non_negative("rig.gravity_m_s2", r.gravity_m_s2);
        v.non_negative("rig.bench_radial_load_n", r.bench_radial_load_n);
        let b = &self.bearing;
        if b.balls < 3 || b.balls > 64 {
            v.fail("bearing.balls", b.balls, "must be between 3 and 64");
        }
        v.positive("bearing.ball_diameter_m", b.ball_diameter_m);
        v.positive("bearing.pitch_diameter_m", b.pitch_diameter_m);
        if b.ball_diameter_m >= b.pitch_diameter_m {
            v.fail(
                "bearing.ball_diameter_m",
                b.ball_diameter_m,
                &format!(
                    "must be smaller than bearing.pitch_diameter_m ({})",
                    b.pitch_diameter_m
                ),
            );
        }
        v.range("bearing.contact_angle_deg", b.contact_angle_deg, 0.0, 45.0);
        v.positive(
            "bearing.hertz_constant_n_per_m1_5",
            b.hertz_constant_n_per_m1_5,
        );
        v.range("bearing.clearance_m", b.clearance_m, 0.0, 1e-3);
        v.range("bearing.slip_percent", b.slip_percent, 0.0, 10.0);
        for (f, x) in [
            ("bearing.shaft_mass_kg", b.shaft_mass_kg),
            ("bearing.pedestal_mass_kg", b.pedestal_mass_kg),
            ("bearing.shaft_stiffness_n_per_m", b.shaft_stiffness_n_per_m),
            (
                "bearing.pedestal_stiffness_n_per_m",
                b.pedestal_stiffness_n_per_m,
            ),
            ("bearing.resonance_mass_kg", b.resonance_mass_kg),
            ("bearing.resonance_frequency_hz", b.resonance_frequency_hz),
        ] {
            v.positive(f, x);
        }
        v.non_negative("bearing.shaft_damping_n_s_per_m", b.shaft_damping_n_s_per_m);
        v.non_negative(
            "bearing.pedestal_damping_n_s_per_m",
            b.pedestal_damping_n_s_per_m,
        );
        if let Some(k) = b.housing_seat_stiffness_n_per_m {
            v.range("bearing.housing_seat_stiffness_n_per_m", k, 1e5, 1e12);
        }
        if let Some(c) = b.housing_seat_damping_n_s_per_m {
            v.range("bearing.housing_seat_damping_n_s_per_m", c, 0.0, 1e7);
        }
        v.range(
            "bearing.resonance_damping_ratio",
            b.resonance_damping_ratio,
            0.0,
            1.0,
        );
        let g = &self.gear;
        if g.pinion_teeth < 8 {
            v.fail("gear.pinion_teeth", g.pinion_teeth, "must be at least 8");
        }
        if g.gear_teeth < 8 {
            v.fail("gear.gear_teeth", g.gear_teeth, "must be at least 8");
        }
        v.positive("gear.module_m", g.module_m);
        v.range("gear.pressure_angle_deg", g.pressure_angle_deg, 10.0, 35.0);
        v.range("gear.contact_ratio", g.contact_ratio, 1.0, 2.0);
        v.positive(
            "gear.mesh_stiffness_single_n_per_m",
            g.mesh_stiffness_single_n_per_m,
        );
        v.positive(
            "gear.mesh_stiffness_double_n_per_m",
            g.mesh_stiffness_double_n_per_m,
        );
        v.range("gear.mesh_damping_ratio", g.mesh_damping_ratio, 0.0, 1.0);
        for (i, a) in g.ste_mesh_m.iter().enumerate() {
            v.range(&format!("gear.ste_mesh_m[{i}]"), *a, 0.0, 1e-3);
        }
        v.range("gear.ste_pinion_runout_m", g.ste_pinion_runout_m, 0.0, 1e-3);
        v.range("gear.ste_gear_runout_m", g.ste_gear_runout_m, 0.0, 1e-3);
        // together at most half the meshing: the envelope stays positive
        for (k, x) in [
            ("gear.ste_pinion_modulation", g.ste_pinion_modulation),
            ("gear.ste_gear_modulation", g.ste_gear_modulation),
            ("gear.ste_tooth_variation", g.ste_tooth_variation),
        ] {
            v.range(k, x, 0.0, 0.15);
        }
        v.range("gear.face_width_m", g.face_width_m, 1e-3, 1.0);
        v.range("gear.elastic_modulus_pa", g.elastic_modulus_pa, 1e9, 1e12);
        v.range("gear.poisson_ratio", g.poisson_ratio, 0.0, 0.49);
        for (f, x) in [
            ("gear.pinion_mass_kg", g.pinion_mass_kg),
            ("gear.gear_mass_kg", g.gear_mass_kg),
            ("gear.pinion_inertia_kg_m2", g.pinion_inertia_kg_m2),
            ("gear.gear_inertia_kg_m2", g.gear_inertia_kg_m2),
        ] {
            v.positive(f, x);
        }
        let d = &self.drive;
        for (f, x) in [
            ("drive.motor_inertia_kg_m2", d.motor_inertia_kg_m2),
            ("drive.hub_inertia_kg_m2", d.hub_inertia_kg_m2),
            ("drive.flywheel_inertia_kg_m2", d.flywheel_inertia_kg_m2),
            ("drive.load_inertia_kg_m2", d.load_inertia_kg_m2),
            (
                "drive.motor_shaft_stiffness_nm_per_rad",
                d.motor_shaft_stiffness_nm_per_rad,
            ),
            (
                "drive.coupling_stiffness_nm_per_rad",
                d.coupling_stiffness_nm_per_rad,
            ),
            (
                "drive.shaft_torsion_stiffness_nm_per_rad",
                d.shaft_torsion_stiffness_nm_per_rad,
            ),
            (
                "drive.speed_control_stiffness_nm_per_rad",
                d.speed_control_stiffness_nm_per_rad,
            ),
        ] {
            v.positive(f, x);
        }
        for (f, x) in [
            (
                "drive.coupling_damping_nm_s_per_rad",
                d.coupling_damping_nm_s_per_rad,
            ),
            (
                "drive.shaft_torsion_damping_nm_s_per_rad",
                d.shaft_torsion_damping_nm_s_per_rad,
            ),
            (
                "drive.speed_control_damping_nm_s_per_rad",
                d.speed_control_damping_nm_s_per_rad,
            ),
        ] {
            v.non_negative(f, x);
        }
        if self.rig.preset == Preset::Gearbox && self.casing.len() != 2 {
            v.fail(
                "casing",
                format!("{} modes", self.casing.len()),
                "the gearbox model has exactly two casing modes ([[casing]] twice)",
            );
        }
        for (i, c) in self.casing.iter().enumerate() {
            v.positive(&format!("casing[{i}].frequency_hz"), c.frequency_hz);
            v.range(
                &format!("casing[{i}].damping_ratio"),
                c.damping_ratio,
                0.0,
                1.0,
            );
            v.positive(&format!("casing[{i}].modal_mass_kg"), c.modal_mass_kg);
        }
        let nb = self.bearing_count();
        self.validate_fault(&mut v, "fault", &self.fault);
        for (i, f) in self.faults.iter().enumerate() {
            self.validate_fault(&mut v, &format!("faults[{i}]"), f);
        }
        let q = &self.daq;
        v.positive("daq.sample_rate_hz", q.sample_rate_hz);
        if q.sample_rate_hz > MAX_SAMPLE_RATE_HZ {
            v.fail(
                "daq.sample_rate_hz",
                q.sample_rate_hz,
                &format!(
                    "must be at most {MAX_SAMPLE_RATE_HZ} Hz (an accelerometer DAQ's range; \
                     rigs record at 12 to 48 kHz)"
                ),
            );
        }
        let top = self.highest_resonance_hz();
        if q.sample_rate_hz < 2.0 * top {
            v.fail(
                "daq.sample_rate_hz",
                q.sample_rate_hz,
                &format!(
                    "must be at least twice the highest modelled resonance ({top} Hz), i.e. >= {}",
                    2.0 * top
                ),
            );
        }
        if q.substeps == 0 || q.substeps > 64 {
            v.fail("daq.substeps", q.substeps, "must be between 1 and 64");
        }
        if q.block_size == 0 || q.block_size > 10_000_000 {
            v.fail(
                "daq.block_size",
                q.block_size,
                "must be between 1 and 10000000",
            );
        }
        v.range("daq.snr_db", q.snr_db, -40.0, 200.0);
        // 1e6 m/s^2 is 100 000 g, beyond any accelerometer's range
        v.range("daq.noise_rms_m_s2", q.noise_rms_m_s2, 0.0, 1e6);
        if let Some((key, value, rule)) = self
            .background
            .as_ref()
            .and_then(|b| b.problem(q.sample_rate_hz))
        {
            v.fail(&key, value, &rule);
        }
        v.range("daq.warmup_s", q.warmup_s, 0.0, 60.0);
        // the SNR is set against the signal power of the warm-up's last revolution
        let start_hz = self
            .speed_profile_hz()
            .map_or(self.rig.shaft_speed_hz, |p| p.value(0.0));
        let rev_s = 1.0 / start_hz;
        if at_start && q.noise_rms_m_s2 == 0.0 && q.warmup_s < rev_s {
            v.fail(
                "daq.warmup_s",
                q.warmup_s,
                &format!(
                    "must be at least one shaft revolution ({rev_s:.4} s) when daq.snr_db sets the noise; \
                     or set daq.noise_rms_m_s2"
                ),
            );
        }
        if q.sensor_bearing >= nb {
            v.fail(
                "daq.sensor_bearing",
                q.sensor_bearing,
                &format!("must be 0..={} for preset {:?}", nb - 1, self.rig.preset),
            );
        }
        let mut names = vec![format!("bearing{}", q.sensor_bearing)];
        for (i, s) in self.sensor.iter().enumerate() {
            let field = |f: &str| format!("sensor[{i}].{f}");
            if !is_sensor_name(&s.name) {
                v.fail(&field("name"), format!("\"{}\"", s.name), SENSOR_NAME_RULE);
            }
            if names.contains(&s.name) {
                v.fail(
                    &field("name"),
                    format!("\"{}\"", s.name),
                    &format!(
                        "must differ from the other sensors' names ({})",
                        names.join(", ")
                    ),
                );
            }
            names.push(s.name.clone());
            match sensor_location(&s.location) {
                Some(SensorLocation::Bearing(b)) if b < nb => {}
                Some(SensorLocation::Casing) if self.rig.preset == Preset::Gearbox => {}
                _ => v.fail(
                    &field("location"),
                    format!("\"{}\"", s.location),
                    &format!(
                        "must be bearing0..=bearing{}{} for preset {:?}",
                        nb - 1,
                        if self.rig.preset == Preset::Gearbox {
                            " or casing"
                        } else {
                            ""
                        },
                        self.rig.preset
                    ),
                ),
            }
            if s.frame_id.is_empty() {
                v.fail(&field("frame_id"), "\"\"", "must not be empty");
            }
        }
        if q.tacho_pulses_per_rev == 0 || q.tacho_pulses_per_rev > 1024 {
            v.fail(
                "daq.tacho_pulses_per_rev",
                q.tacho_pulses_per_rev,
                "must be between 1 and 1024",
            );
        }
        self.check_drive(&mut v);
        v.finish()?;
        self.check_events()
    }

    /// The speed and load as profiles (a constant one where no profile is given).
    pub fn speed_profile_hz(&self) -> Result<Profile, ConfigError> {
        profile_of(
            "rig.speed_profile_hz",
            &self.rig.speed_profile_hz,
            self.rig.shaft_speed_hz,
        )
    }

    /// See [`RigConfig::speed_profile_hz`].
    pub fn load_profile_nm(&self) -> Result<Profile, ConfigError> {
        profile_of(
            "rig.load_profile_nm",
            &self.rig.load_profile_nm,
            self.rig.load_torque_nm,
        )
    }

    /// The profiles, the ripple and the drive's limits: every speed inside
    /// [`SPEED_RANGE_HZ`], and the motor able to deliver the load plus the torque that
    /// accelerates the train, `J a`, at every point (bounded above on each piece).
    fn check_drive(&self, v: &mut Validator) {
        let r = &self.rig;
        let d = &self.drive;
        v.range(
            "rig.speed_ripple_percent",
            r.speed_ripple_percent,
            0.0,
            20.0,
        );
        v.range("rig.speed_ripple_hz", r.speed_ripple_hz, 0.0, 1000.0);
        if r.speed_ripple_percent > 0.0 && r.speed_ripple_hz == 0.0 {
            v.fail(
                "rig.speed_ripple_hz",
                r.speed_ripple_hz,
                "must be > 0 when rig.speed_ripple_percent is set",
            );
        }
        v.positive("drive.max_motor_torque_nm", d.max_motor_torque_nm);
        v.positive("drive.speed_ramp_hz_per_s", d.speed_ramp_hz_per_s);
        v.positive("drive.load_ramp_nm_per_s", d.load_ramp_nm_per_s);
        let (speed, load) = match (self.speed_profile_hz(), self.load_profile_nm()) {
            (Ok(s), Ok(l)) => (s, l),
            (
                Err(ConfigError::Invalid {
                    field,
                    value,
                    allowed,
                }),
                _,
            )
            | (
                _,
                Err(ConfigError::Invalid {
                    field,
                    value,
                    allowed,
                }),
            ) => {
                return v.fail(&field, value, &allowed);
            }
            _ => return,
        };
        let (lo_hz, hi_hz) = SPEED_RANGE_HZ;
        let ripple = r.speed_ripple_percent / 100.0;
        for (field, knots) in [
            ("rig.speed_profile_hz", &r.speed_profile_hz),
            ("rig.load_profile_nm", &r.load_profile_nm),
        ] {
            if let Some((i, k)) = knots.iter().enumerate().find(|(_, k)| k[0] < 0.0) {
                v.fail(
                    &format!("{field}[{i}]"),
                    format!("[{}, {}]", k[0], k[1]),
                    "times must be >= 0 (the run starts at t = 0 s)",
                );
            }
        }
        for (i, k) in r.speed_profile_hz.iter().enumerate() {
            let (lo, hi) = (k[1] * (1.0 - ripple), k[1] * (1.0 + ripple));
            if lo < lo_hz || hi > hi_hz {
                v.fail(
                    &format!("rig.speed_profile_hz[{i}]"),
                    format!("[{}, {}]", k[0], k[1]),
                    &format!(
                        "speeds (with the ripple) must stay within {lo_hz}-{hi_hz} Hz, \
                         the range the model is valid for"
                    ),
                );
            }
        }
        if self.rig.preset == Preset::BearingBench && !r.load_profile_nm.is_empty() {
            v.fail(
                "rig.load_profile_nm",
                format!("{} points", r.load_profile_nm.len()),
                "the bearing bench has no torque path; its load is rig.bench_radial_load_n",
            );
        }
        if self.rig.preset != Preset::Gearbox {
            return;
        }
        let (low_load, top_load) = load.range();
        if low_load < 0.0 || top_load > d.max_motor_torque_nm {
            v.fail(
                if r.load_profile_nm.is_empty() {
                    "rig.load_torque_nm"
                } else {
                    "rig.load_profile_nm"
                },
                if low_load < 0.0 { low_load } else { top_load },
                &format!(
                    "load torques must be between 0 and drive.max_motor_torque_nm = {} N m",
                    d.max_motor_torque_nm
                ),
            );
        }
        let inertia = d.reflected_inertia_kg_m2(&self.gear);
        let (_, top_hz) = speed.range();
        let w_r = 2.0 * std::f64::consts::PI * r.speed_ripple_hz;
        // the steepest acceleration on a piece of slope s: 2 pi (s (1 + a) + f a w_r)
        let accel = |slope_hz_per_s: f64| {
            2.0 * std::f64::consts::PI * (slope_hz_per_s * (1.0 + ripple) + top_hz * ripple * w_r)
        };
        let worst = inertia * accel(speed.steepest()) + top_load;
        if worst > d.max_motor_torque_nm {
            v.fail(
                "rig.speed_profile_hz",
                format!("a steepest slope of {:.3} Hz/s", speed.steepest()),
                &format!(
                    "needs up to {worst:.1} N m from the motor (load {top_load} N m + train \
                     inertia {inertia:.4} kg m^2 x acceleration), more than \
                     drive.max_motor_torque_nm = {}; make the ramps gentler or the ripple smaller",
                    d.max_motor_torque_nm
                ),
            );
        }
        let ramp = inertia * accel(d.speed_ramp_hz_per_s) + top_load;
        if ramp > d.max_motor_torque_nm && self.event.iter().any(|e| sets_speed(&e.set)) {
            v.fail(
                "drive.speed_ramp_hz_per_s",
                d.speed_ramp_hz_per_s,
                &format!(
                    "a speed change at this rate needs {ramp:.1} N m, more than \
                     drive.max_motor_torque_nm = {}",
                    d.max_motor_torque_nm
                ),
            );
        }
    }

    /// The configuration after `set` (dotted keys, TOML values) takes effect in a running
    /// rig: only [`CHANGEABLE_KEYS`] may change, and the result must be valid. The timeline
    /// is kept as it was (it is not re-checked).
    pub fn with_changes(
        &self,
        set: &[(String, toml::Value)],
        origin: &str,
    ) -> Result<RigConfig, ConfigError> {
        let mut base = self.clone();
        let events = std::mem::take(&mut base.event);
        let mut value = toml::Value::try_from(&base).map_err(|e| parse_err(origin, e))?;
        for (key, v) in set {
            if !CHANGEABLE_KEYS.contains(&key.as_str()) {
                return Err(ConfigError::Invalid {
                    field: format!("{origin}: {key}"),
                    value: v.to_string(),
                    allowed: format!(
                        "cannot change in a running rig; the keys that can are {}",
                        CHANGEABLE_KEYS.join(", ")
                    ),
                });
            }
            merge(&mut value, nest(key, v.clone()));
        }
        let mut cfg: RigConfig = value
            .try_into()
            .map_err(|e: toml::de::Error| parse_err(origin, e))?;
        cfg.check(false).map_err(|e| match e {
            ConfigError::Invalid {
                field,
                value,
                allowed,
            } => ConfigError::Invalid {
                field: format!("{origin}: {field}"),
                value,
                allowed,
            },
            other => other,
        })?;
        cfg.event = events;
        Ok(cfg)
    }

    /// Every event in time order, each setting only changeable keys to valid values.
    fn check_events(&self) -> Result<(), ConfigError> {
        let mut cfg = self.clone();
        let mut last = 0.0;
        for (i, e) in self.event.iter().enumerate() {
            let field = format!("event[{i}].at_s");
            // 1e9 s (32 years) keeps every sample index exact in the stream's counters
            if !(e.at_s.is_finite() && (0.0..=1e9).contains(&e.at_s)) {
                return Err(invalid(
                    &field,
                    e.at_s,
                    "must be a time between 0 and 1e9 s",
                ));
            }
            if e.at_s < last {
                return Err(invalid(
                    &field,
                    e.at_s,
                    &format!("events must be in time order (the one before is at {last} s)"),
                ));
            }
            last = e.at_s;
            let set = flatten_keys("", &e.set, &|_| false);
            if set.is_empty() {
                return Err(invalid(
                    &format!("event[{i}].set"),
                    "{}",
                    "must set at least one key",
                ));
            }
            cfg = cfg.with_changes(&set, &format!("event[{i}].set"))?;
        }
        Ok(())
    }

    /// The accelerometers, in channel order: the first on the housing of
    /// `daq.sensor_bearing` (topic `accel`), then the `[[sensor]]` list (a validated config
    /// has only valid locations; an invalid one is left out).
    pub fn sensors(&self) -> Vec<SensorSpec> {
        let first = SensorSpec {
            name: format!("bearing{}", self.daq.sensor_bearing),
            location: SensorLocation::Bearing(self.daq.sensor_bearing),
            frame_id: self.daq.frame_id.clone(),
        };
        std::iter::once(first)
            .chain(self.sensor.iter().filter_map(|s| {
                Some(SensorSpec {
                    name: s.name.clone(),
                    location: sensor_location(&s.location)?,
                    frame_id: s.frame_id.clone(),
                })
            }))
            .collect()
    }

    /// Bearings of the preset: four on the gearbox, one on the bench.
    pub fn bearing_count(&self) -> usize {
        match self.rig.preset {
            Preset::Gearbox => 4,
            Preset::BearingBench => 1,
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

    /// The highest resonance the model is built to carry (sprung mass, casing modes).
    pub fn highest_resonance_hz(&self) -> f64 {
        self.casing
            .iter()
            .map(|c| c.frequency_hz)
            .fold(self.bearing.resonance_frequency_hz, f64::max)
    }
}

/// The keys a running rig can change (a timeline event, a live parameter). Everything else
/// builds the model's linear part (masses, stiffnesses, geometry, casing: diagonalized once
/// at the start), the stream's layout (sample rate, block size, sensors and their topics) or
/// its random draws (the seed), which a running rig cannot rebuild.
pub const CHANGEABLE_KEYS: &[&str] = &[
    "rig.shaft_speed_hz",
    "rig.load_torque_nm",
    "fault.kind",
    "fault.bearing",
    "fault.onset_s",
    "fault.growth_per_s",
    "fault.spall_width_m",
    "fault.spall_depth_m",
    "fault.edge_fraction",
    "fault.exit_edge_fraction",
    "fault.position_deg",
    "fault.extent_deg",
    "fault.bucket_depth_m",
    "fault.bucket_edge_fraction",
    "fault.roughness_rms_m",
    "fault.roughness_step_fraction",
];

fn sets_speed(set: &toml::Table) -> bool {
    flatten_keys("", set, &|_| false)
        .iter()
        .any(|(k, _)| k == "rig.shaft_speed_hz")
}

fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> ConfigError {
    ConfigError::Invalid {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// A profile from its config points, or the constant `value` when there are none.
fn profile_of(field: &str, points: &[[f64; 2]], value: f64) -> Result<Profile, ConfigError> {
    if points.is_empty() {
        return Ok(Profile::constant(value));
    }
    Profile::new(points.iter().map(|p| (p[0], p[1])).collect())
        .map_err(|e| invalid(field, format!("{points:?}"), &e.to_string()))
}

/// Leaves of a table as dotted keys: `fault.kind = ...` nested or `"fault.kind" = ...`
/// quoted are the same key. `leaf` says where a table stops being a path.
pub fn flatten_keys(
    prefix: &str,
    t: &toml::Table,
    leaf: &dyn Fn(&toml::Table) -> bool,
) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) if !leaf(sub) => out.extend(flatten_keys(&key, sub, leaf)),
            _ => out.push((key, v.clone())),
        }
    }
    out
}

/// The location a name gives: `bearing<N>` or `casing`.
fn sensor_location(location: &str) -> Option<SensorLocation> {
    if location == "casing" {
        return Some(SensorLocation::Casing);
    }
    location
        .strip_prefix("bearing")?
        .parse()
        .ok()
        .map(SensorLocation::Bearing)
}

/// A config file larger than this is refused (the full default is 6 kB).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads a regular file of at most `max` bytes as UTF-8 (a device or a pipe could be endless).
pub(crate) fn read_bounded(path: &Path, max: u64) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(max + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > max {
        return Err(std::io::Error::other(format!(
            "larger than {max} bytes; a config is a short TOML file"
        )));
    }
    Ok(text)
}

/// `KEY=VALUE` with a TOML value (a bare word is taken as a string).
fn parse_override(ov: &str) -> Result<(String, toml::Value), ConfigError> {
    let (key, raw) = ov
        .split_once('=')
        .ok_or_else(|| ConfigError::Override(ov.to_string()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(ConfigError::Override(ov.to_string()));
    }
    let raw = raw.trim();
    let parsed = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        // one override is one key: a line break followed by `k = v` would be read as a
        // second key and dropped without a word
        Ok(t) if t.len() > 1 => {
            let more: Vec<&str> = t.keys().filter(|k| *k != "v").map(|k| k.as_str()).collect();
            return Err(ConfigError::Invalid {
                field: format!("override `{}`", ov.escape_debug()),
                value: format!("a second line setting {}", more.join(", ")),
                allowed: "one --set is one KEY=VALUE; pass --set again for another key".into(),
            });
        }
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) if raw.contains(['\n', '\r']) => {
            return Err(ConfigError::Invalid {
                field: format!("override `{}`", ov.escape_debug()),
                value: "a line break in a value that is not TOML".into(),
                allowed: "one --set is one KEY=VALUE on one line (a bare word is a string)".into(),
            });
        }
        Err(_) => toml::Value::String(raw.to_string()),
    };
    Ok((key.to_string(), parsed))
}

/// `a.b.c` and a value as the table `{a = {b = {c = value}}}`.
fn nest(key: &str, value: toml::Value) -> toml::Value {
    let mut nested = value;
    for part in key.split('.').rev() {
        let mut t = toml::Table::new();
        t.insert(part.to_string(), nested);
        nested = toml::Value::Table(t);
    }
    nested
}

/// Deserializes a partial document against the schema with every field optional, so that a
/// typo or a wrong type in a user layer is reported with its own location.
/// Lays every `[[faults]]` table over the embedded `[fault]` defaults, so a further fault
/// names only what differs from a default fault.
fn fill_fault_list(value: &mut toml::Value) {
    let Ok(defaults) = default_value() else {
        return;
    };
    let Some(base) = defaults.get("fault") else {
        return;
    };
    if let Some(toml::Value::Array(list)) = value.get_mut("faults") {
        for f in list.iter_mut() {
            if f.is_table() {
                let mut full = base.clone();
                merge(&mut full, f.clone());
                *f = full;
            }
        }
    }
}

fn check_partial(origin: &str, v: &toml::Value) -> Result<(), ConfigError> {
    let mut full = default_value()?;
    merge(&mut full, v.clone());
    fill_fault_list(&mut full);
    full.try_into::<RigConfig>()
        .map(|_| ())
        .map_err(|e| parse_err(origin, e))
}

#[derive(Default)]
struct Validator {
    first: Option<ConfigError>,
}

impl Validator {
    fn fail(&mut self, field: &str, value: impl std::fmt::Display, allowed: &str) {
        if self.first.is_none() {
            self.first = Some(ConfigError::Invalid {
                field: field.to_string(),
                value: value.to_string(),
                allowed: allowed.to_string(),
            });
        }
    }
    fn positive(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(field, x, "must be a finite number > 0");
        }
    }
    fn non_negative(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(field, x, "must be a finite number >= 0");
        }
    }
    fn range(&mut self, field: &str, x: f64, lo: f64, hi: f64) {
        if !(x.is_finite() && x >= lo && x <= hi) {
            self.fail(field, x, &format!("must be between {lo} and {hi}"));
        }
    }
    fn finish(self) -> Result<(), ConfigError> {
        match self.first {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_defaults_parse_and_validate() {
        let c: RigConfig = toml::from_str(DEFAULT_TOML).unwrap();
        c.validate().unwrap();
        assert_eq!(c.daq.sample_rate_hz, 48000.0);
        assert_eq!(c.rig.shaft_speed_hz, 10.0);
        assert_eq!(c.daq.snr_db, 12.0);
    }

    #[test]
    fn round_trip_through_toml() {
        let c = RigConfig::default();
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn overrides_reach_nested_fields() {
        let c = RigConfig::from_layers(
            None,
            &[
                "bearing.clearance_m=5e-6".into(),
                "fault.kind=inner-extended".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.bearing.clearance_m, 5e-6);
        assert_eq!(c.fault.kind, FaultKind::InnerExtended);
    }

    #[test]
    fn the_housing_seat_is_optional_and_checked() {
        // unset by default (and in recordings from before it): the pedestal support
        assert_eq!(
            RigConfig::default().bearing.housing_seat_stiffness_n_per_m,
            None
        );
        let c = RigConfig::from_layers(
            None,
            &["bearing.housing_seat_stiffness_n_per_m=1e10".into()],
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.bearing.housing_seat_stiffness_n_per_m, Some(1e10));
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, back);
        for bad in ["-1", "1e13", "nan"] {
            let e = RigConfig::from_layers(
                None,
                &[format!("bearing.housing_seat_stiffness_n_per_m={bad}")],
            )
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
            assert!(
                e.contains("bearing.housing_seat_stiffness_n_per_m") && e.contains("between"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn further_faults_lie_over_the_fault_defaults_and_are_checked_by_their_index() {
        let text = "[fault]\nkind = \"tooth-crack\"\ncrack_depth_m = 1e-3\n\n[[faults]]\nkind = \"outer-localized\"\n";
        let c = RigConfig::from_layers(Some(("f.toml", text)), &[]).unwrap_or_default();
        assert_eq!(c.fault.kind, FaultKind::ToothCrack);
        assert_eq!(c.faults.len(), 1);
        // the further fault takes the defaults, not the first fault's values
        assert_eq!(c.faults[0].kind, FaultKind::OuterLocalized);
        assert_eq!(
            c.faults[0].crack_depth_m,
            RigConfig::default().fault.crack_depth_m
        );
        assert_eq!(c.faults[0].bearing, 1);
        // a config without gear faults serializes without the new keys (bags unchanged)
        let d = RigConfig::default().to_toml();
        assert!(
            !d.contains("crack_depth_m") && !d.contains("face_width_m") && !d.contains("faults")
        );
        // and one with them round-trips
        let back: RigConfig = toml::from_str(&c.to_toml()).unwrap_or_default();
        assert_eq!(back, c);
        for (bad, field) in [
            (
                "[[faults]]\nkind = \"tooth-crack\"\ntooth = 32\n",
                "faults[0].tooth",
            ),
            (
                "[[faults]]\nkind = \"inner-localized\"\nbearing = 7\n",
                "faults[0].bearing",
            ),
            (
                "[fault]\nkind = \"tooth-crack\"\ncrack_depth_m = 5e-3\n",
                "fault.crack_depth_m",
            ),
            (
                "[fault]\nkind = \"tooth-spall\"\ntooth_spall_length_m = 0.05\n",
                "fault.tooth_spall_length_m",
            ),
            (
                "[rig]\npreset = \"bearing-bench\"\n[fault]\nkind = \"tooth-spall\"\nbearing = 0\n",
                "fault.kind",
            ),
            ("[[faults]]\nkind = \"tooth-crack\"\ngear = \"wheel\"\n", ""),
        ] {
            match RigConfig::from_layers(Some(("f.toml", bad)), &[]) {
                Err(ConfigError::Invalid { field: f, .. }) => assert_eq!(f, field, "{bad}"),
                Err(e) => assert!(field.is_empty(), "{bad}: {e}"),
                Ok(_) => panic!("accepted {bad}"),
            }
        }
    }

    #[test]
    fn further_sensors_are_checked_by_name_location_and_frame() {
        let text = "[[sensor]]\nname = \"bearing2\"\nlocation = \"bearing2\"\nframe_id = \"b2\"\n";
        let c =
            RigConfig::from_layers(Some(("two.toml", text)), &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.sensors().len(), 2);
        assert_eq!(c.sensors()[1].location, SensorLocation::Bearing(2));
        // the default config serializes as before (no sensor list)
        assert!(!RigConfig::default().to_toml().contains("sensor]"));
        for (bad, field) in [
            (
                "name = \"bearing1\"\nlocation = \"bearing2\"\nframe_id = \"x\"",
                "sensor[0].name",
            ),
            (
                "name = \"Bad\"\nlocation = \"bearing2\"\nframe_id = \"x\"",
                "sensor[0].name",
            ),
            (
                "name = \"s\"\nlocation = \"roof\"\nframe_id = \"x\"",
                "sensor[0].location",
            ),
            (
                "name = \"s\"\nlocation = \"bearing4\"\nframe_id = \"x\"",
                "sensor[0].location",
            ),
            (
                "name = \"s\"\nlocation = \"bearing0\"\nframe_id = \"\"",
                "sensor[0].frame_id",
            ),
        ] {
            let e = RigConfig::from_layers(Some(("s.toml", &format!("[[sensor]]\n{bad}\n"))), &[])
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{bad}: {e}");
        }
    }

    #[test]
    fn fault_names_are_one_list_for_serde_and_the_command_line() {
        for k in <FaultKind as clap::ValueEnum>::value_variants() {
            let t =
                toml::to_string(&std::collections::BTreeMap::from([("k", *k)])).unwrap_or_default();
            assert_eq!(t.trim(), format!("k = \"{}\"", k.as_str()));
            assert_eq!(
                <FaultKind as clap::ValueEnum>::from_str(k.as_str(), false),
                Ok(*k)
            );
        }
        assert_eq!(FaultKind::InnerExtended.as_str(), "inner-extended");
    }

    #[test]
    fn an_override_is_one_key_on_one_line_and_a_kind_a_name() {
        let err = |ov: &str| match RigConfig::from_layers(None, &[ov.to_string()]) {
            Ok(_) => panic!("{ov:?} was accepted"),
            Err(e) => e.to_string(),
        };
        let e = err("seed=3\nrig.shaft_speed_hz=1000");
        assert!(e.contains("rig") && e.contains("pass --set again"), "{e}");
        let e = err("daq.frame_id=a\nb = [");
        assert!(e.contains("line break"), "{e}");
        // a value over lines that is one TOML value is still one override
        let c = RigConfig::from_layers(None, &["rig.speed_profile_hz=[[0, 10],\n[1, 12]]".into()])
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.rig.speed_profile_hz.len(), 2);
        let e = err("fault.kind=3");
        assert!(
            e.contains("`3` is not a fault kind") && e.contains("\"inner-localized\""),
            "{e}"
        );
        let e = err("fault.kind=\"inner\"");
        assert!(e.contains("unknown fault kind `inner`"), "{e}");
        let e = err("daq.sample_rate_hz=1e9");
        assert!(e.contains("at most 200000 Hz"), "{e}");
    }
}
