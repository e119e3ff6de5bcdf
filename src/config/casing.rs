//! `[[casing]]`: the gearbox casing's modes.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CasingMode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub modal_mass_kg: f64,
    /// Casing motion under the input-shaft and the output-shaft pedestals.
    pub shape: [f64; 2],
}

impl RigConfig {
    pub(super) fn check_casing(&self, v: &mut Validator) {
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
    }

    /// The highest resonance the model is built to carry (sprung mass, the bench's
    /// horizontal mode, casing modes), Hz, and its key.
    pub fn highest_resonance(&self) -> (f64, String) {
        let mut top = (
            self.bearing.resonance_frequency_hz,
            "bearing.resonance_frequency_hz".to_string(),
        );
        let others = self
            .bearing
            .cross_resonance_frequency_hz
            .map(|f| (f, "bearing.cross_resonance_frequency_hz".to_string()))
            .into_iter()
            .chain(
                self.casing
                    .iter()
                    .enumerate()
                    .map(|(i, c)| (c.frequency_hz, format!("casing[{i}].frequency_hz"))),
            );
        for (f, key) in others {
            if f > top.0 {
                top = (f, key);
            }
        }
        top
    }
}
