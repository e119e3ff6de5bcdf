//! `[[sensor]]`: the accelerometers beyond the first, and where each sits.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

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

impl RigConfig {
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

    pub(super) fn check_sensors(&self, v: &mut Validator) {
        let nb = self.bearing_count();
        let q = &self.daq;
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
    }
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
