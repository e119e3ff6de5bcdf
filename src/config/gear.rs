//! `[gear]`: the spur gear pair, its meshing and its transmission error.

use super::validate::Validator;
use super::*;
use serde::{Deserialize, Serialize};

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

defaulted!(default_face_width, is_default_face_width, f64, 20.0e-3);
defaulted!(default_modulus, is_default_modulus, f64, 2.07e11);
defaulted!(default_poisson, is_default_poisson, f64, 0.3);

impl RigConfig {
    pub(super) fn check_gear(&self, v: &mut Validator) {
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
    }
}
