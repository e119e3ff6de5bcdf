//! Run configuration: one TOML document, embedded defaults for the UNSW rig.
//!
//! [`RigConfig::default`] parses the embedded, commented file that `rigsim config
//! --print-default` prints, so the printed file and the defaults can never drift apart.//!
//! One file a section: each holds its struct with units and defaults, and its validation
//! rules, so a new key is one edit in one file. This file lays the layers (embedded
//! defaults, a file, `--set` overrides) over each other and runs every section's rules.

use serde::{Deserialize, Serialize};
use std::path::Path;
pub use validate::Shown;

/// The error a configuration of these `--set` overrides over the defaults gets ("" if
/// none): what the config tests assert on.
#[cfg(test)]
pub(crate) fn error_of(sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    RigConfig::from_layers(None, &sets)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
}
use validate::Validator;

/// The commented default configuration (the UNSW rig).
pub const DEFAULT_TOML: &str = include_str!("../default_config.toml");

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

mod bearing;
mod casing;
mod daq;
mod drive;
mod event;
mod fault;
mod gear;
mod rig;
mod sensor;
mod validate;

pub use bearing::*;
pub use casing::*;
pub use daq::*;
pub use drive::*;
pub use event::*;
pub use fault::*;
pub use gear::*;
pub use rig::*;
pub use sensor::*;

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
        self.check_rig(&mut v);
        self.check_bearing(&mut v);
        self.check_gear(&mut v);
        self.check_drive_values(&mut v);
        self.check_casing(&mut v);
        self.check_faults(&mut v);
        self.check_daq(&mut v, at_start);
        self.check_sensors(&mut v);
        self.check_drive(&mut v);
        v.finish()?;
        self.check_events()
    }
}

fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> ConfigError {
    ConfigError::Invalid {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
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

/// Deserializes a partial document against the schema with every field optional, so that a
/// typo or a wrong type in a user layer is reported with its own location.
fn check_partial(origin: &str, v: &toml::Value) -> Result<(), ConfigError> {
    let mut full = default_value()?;
    merge(&mut full, v.clone());
    fill_fault_list(&mut full);
    full.try_into::<RigConfig>()
        .map(|_| ())
        .map_err(|e| parse_err(origin, e))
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
