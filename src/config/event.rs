//! `[[event]]`: the run's timeline, and the keys a running rig can change.

use super::*;
use serde::{Deserialize, Serialize};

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

impl RigConfig {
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
    pub(super) fn check_events(&self) -> Result<(), ConfigError> {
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

pub(super) fn sets_speed(set: &toml::Table) -> bool {
    flatten_keys("", set, &|_| false)
        .iter()
        .any(|(k, _)| k == "rig.shaft_speed_hz")
}
