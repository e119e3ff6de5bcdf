//! Gear tooth faults: a root crack and a flank spall on one tooth of the pinion or the gear.
//! Both lower the stiffness of the faulty tooth's pair while that tooth is in mesh; the
//! mesh ([`super::model`]) multiplies its stiffness by [`ToothFault::stiffness_factor`].
//!
//! * **Crack**: the tooth is a cantilever on its base circle, loaded along the line of
//!   action; its bending, shear and axial compliances come from the potential energy of the
//!   beam (Yang & Lin 1987; Tian 2004, the method Wu, Zuo & Parey 2008 used for cracked
//!   teeth), the contact's from Hertz (Yang & Lin). A straight crack from the root at an
//!   angle to the centre line leaves the cracked side of every section only as thick as the
//!   crack tip's distance to the centre line (Wu, Zuo & Parey's first case: the tip short of
//!   the centre line). The pair's stiffness falls by the ratio of the cracked pair's
//!   compliance to the healthy pair's, at each contact position. The fillet foundation's
//!   compliance is left out (as in Tian's and Wu's models): the reduction is its upper
//!   estimate.
//! * **Spall**: contact is lost over the spall's length across the face (Chaari, Baccar,
//!   Abbes & Haddar 2008): every compliance scales with the face width in contact, so the
//!   pair's stiffness falls by the lost fraction while the spalled stretch of the profile
//!   carries the load.
//!
//! The faulty pair carries the whole mesh stiffness in single contact, half of it in double
//! contact, and takes up or hands over its share smoothly as teeth enter and leave.

use super::gear::double_contact;
use crate::config::{CRACK_TIP_MARGIN, FaultKind, FaultSection, GearSection, GearSide};
use std::f64::consts::PI;

/// Points of a stiffness-ratio table along the path of contact.
const PATH_POINTS: usize = 65;
/// Crack sizes tabulated for a growing crack (from the onset size to the largest).
const GROWTH_LEVELS: usize = 17;
/// Sections of the tooth in the compliance integrals.
const SECTIONS: usize = 200;

/// The involute geometry of a gear's teeth and the contact path it shares with its mate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToothGeometry {
    pub base_radius_m: f64,
    /// half the tooth's angle on the base circle
    pub base_half_angle_rad: f64,
    pub teeth: u32,
}

impl ToothGeometry {
    pub fn of(g: &GearSection, side: GearSide) -> Self {
        ToothGeometry {
            base_radius_m: g.base_radius_m(side),
            base_half_angle_rad: g.base_half_angle_rad(side),
            teeth: g.teeth(side),
        }
    }

    /// Half the tooth's thickness at the base circle (its root in this model), m.
    pub fn root_half_thickness_m(&self) -> f64 {
        self.base_radius_m * self.base_half_angle_rad.sin()
    }
}

/// Compliance (m/N) of one tooth loaded at radius `r_m`, with a crack whose tip is
/// `crack_tip_m` from the centre line (`None`: healthy).
fn tooth_compliance(
    t: &ToothGeometry,
    r_m: f64,
    crack_tip_m: Option<f64>,
    e_pa: f64,
    nu: f64,
    width_m: f64,
) -> f64 {
    let rb = t.base_radius_m;
    let inv = |r: f64| {
        let phi = (rb / r).clamp(-1.0, 1.0).acos();
        phi.tan() - phi
    };
    // half angular thickness, half thickness and height of the section at radius rho
    let psi = |rho: f64| t.base_half_angle_rad - inv(rho);
    let section = |rho: f64| (rho * psi(rho).sin(), rho * psi(rho).cos());
    let phi_c = (rb / r_m).clamp(-1.0, 1.0).acos();
    // the load's angle to the perpendicular of the centre line
    let beta = phi_c - psi(r_m);
    let (h_c, y_c) = section(r_m);
    let g_pa = e_pa / (2.0 * (1.0 + nu));
    let (cb, sb) = (beta.cos(), beta.sin());
    let mut c = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    for i in 0..=SECTIONS {
        let rho = rb + (r_m - rb) * i as f64 / SECTIONS as f64;
        let (h, y) = section(rho);
        let other = crack_tip_m.map_or(h, |tip| h.min(tip));
        let thick = (h + other).max(1e-9);
        let area = thick * width_m;
        let inertia = thick.powi(3) * width_m / 12.0;
        let moment = cb * (y_c - y) - h_c * sb;
        let f = moment * moment / (e_pa * inertia)
            + 1.2 * cb * cb / (g_pa * area)
            + sb * sb / (e_pa * area);
        if let Some((y0, f0)) = prev {
            c += 0.5 * (f + f0) * (y - y0);
        }
        prev = Some((y, f));
    }
    c
}

/// Hertzian compliance of a line contact over `width_m` (Yang & Lin: independent of the
/// position along the path).
fn hertz_compliance(e_pa: f64, nu: f64, width_m: f64) -> f64 {
    4.0 * (1.0 - nu * nu) / (PI * e_pa * width_m)
}

/// The contact path: distance along the line of action from each gear's base-circle
/// tangent point, at a position `s` in base pitches from the start of a tooth's contact.
#[derive(Debug, Clone, Copy)]
struct Path {
    pinion_tip_l_m: f64,
    span_m: f64,
    centre_distance_sin_m: f64,
    base_pitch_m: f64,
}

impl Path {
    fn of(g: &GearSection) -> Self {
        let a = g.pressure_angle_deg.to_radians();
        let rb1 = g.base_radius_m(GearSide::Pinion);
        let ra1 = 0.5 * g.module_m * g.pinion_teeth as f64 + g.module_m;
        let pitch_sum = 0.5 * g.module_m * (g.pinion_teeth + g.gear_teeth) as f64;
        Path {
            pinion_tip_l_m: (ra1 * ra1 - rb1 * rb1).max(0.0).sqrt(),
            span_m: g.contact_ratio * g.base_pitch_m(),
            centre_distance_sin_m: pitch_sum * a.sin(),
            base_pitch_m: g.base_pitch_m(),
        }
    }
    /// The driving pinion's tooth enters at its root (s = 0) and leaves at its tip.
    fn l_m(&self, side: GearSide, s: f64) -> f64 {
        let l1 = self.pinion_tip_l_m - self.span_m + s * self.base_pitch_m;
        match side {
            GearSide::Pinion => l1,
            GearSide::Gear => self.centre_distance_sin_m - l1,
        }
    }
}

/// Stiffness ratios (faulty pair over healthy pair) along the path of contact, one table
/// per tabulated size.
#[derive(Debug, Clone, PartialEq)]
struct RatioTables {
    /// sizes of the tables, m (crack depth or spall width), ascending
    sizes_m: Vec<f64>,
    /// per size, PATH_POINTS ratios over s in [0, contact ratio]
    ratios: Vec<Vec<f64>>,
}

impl RatioTables {
    fn at(&self, size_m: f64, s: f64, contact_ratio: f64) -> f64 {
        let lookup = |t: &[f64]| {
            let x = (s / contact_ratio).clamp(0.0, 1.0) * (PATH_POINTS - 1) as f64;
            let i = (x as usize).min(PATH_POINTS - 2);
            let f = x - i as f64;
            t[i] * (1.0 - f) + t[i + 1] * f
        };
        let n = self.sizes_m.len();
        if n == 1 || size_m <= self.sizes_m[0] {
            return lookup(&self.ratios[0]);
        }
        let k = self
            .sizes_m
            .partition_point(|&z| z <= size_m)
            .clamp(1, n - 1);
        let (z0, z1) = (self.sizes_m[k - 1], self.sizes_m[k]);
        let f = ((size_m - z0) / (z1 - z0)).clamp(0.0, 1.0);
        lookup(&self.ratios[k - 1]) * (1.0 - f) + lookup(&self.ratios[k]) * f
    }
}

/// Which damage a tooth carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToothDamage {
    Crack,
    Spall,
}

/// A faulty tooth with its time history: healthy before `onset_s`, its size growing
/// linearly after it (up to the largest the model allows).
#[derive(Debug, Clone, PartialEq)]
pub struct ToothFault {
    pub damage: ToothDamage,
    pub side: GearSide,
    pub tooth: u32,
    pub teeth: u32,
    pub onset_s: f64,
    pub growth_per_s: f64,
    /// size at onset: crack depth or spall width along the profile, m
    pub size_m: f64,
    pub max_size_m: f64,
    contact_ratio: f64,
    tables: RatioTables,
}

impl ToothFault {
    /// The tooth fault a fault section describes (None for any other kind).
    pub fn from_config(f: &FaultSection, g: &GearSection) -> Option<Self> {
        let damage = match f.kind {
            FaultKind::ToothCrack => ToothDamage::Crack,
            FaultKind::ToothSpall => ToothDamage::Spall,
            _ => return None,
        };
        let geo = ToothGeometry::of(g, f.gear);
        let path = Path::of(g);
        let (size_m, max_size_m) = match damage {
            ToothDamage::Crack => {
                let sin_nu = f.crack_angle_deg.to_radians().sin().max(1e-6);
                let max = (1.0 - CRACK_TIP_MARGIN) * geo.root_half_thickness_m() / sin_nu;
                (f.crack_depth_m.min(max), max)
            }
            ToothDamage::Spall => (f.tooth_spall_width_m, path.span_m),
        };
        let sizes_m: Vec<f64> = if f.growth_per_s > 0.0 && size_m < max_size_m {
            (0..GROWTH_LEVELS)
                .map(|i| size_m + (max_size_m - size_m) * i as f64 / (GROWTH_LEVELS - 1) as f64)
                .collect()
        } else {
            vec![size_m]
        };
        let ratios = sizes_m
            .iter()
            .map(|&z| ratio_table(damage, f, g, &geo, &path, z))
            .collect();
        Some(ToothFault {
            damage,
            side: f.gear,
            tooth: f.tooth,
            teeth: geo.teeth,
            onset_s: f.onset_s,
            growth_per_s: f.growth_per_s,
            size_m,
            max_size_m,
            contact_ratio: g.contact_ratio,
            tables: RatioTables { sizes_m, ratios },
        })
    }

    /// The size at time `t` (0 before onset).
    pub fn size_at(&self, t: f64) -> f64 {
        if t < self.onset_s {
            return 0.0;
        }
        (self.size_m * (1.0 + self.growth_per_s * (t - self.onset_s))).min(self.max_size_m)
    }

    /// The factor on the mesh stiffness at time `t`, with the faulty gear at mesh phase
    /// `u_own` (its teeth passed, counted from angle 0) and the mesh at phase `u_mesh`.
    #[inline]
    pub fn stiffness_factor(&self, t: f64, u_own: f64, u_mesh: f64) -> f64 {
        if t < self.onset_s {
            return 1.0;
        }
        let z = self.teeth as f64;
        // where the faulty tooth is on its path, in base pitches (0: it enters)
        let s = (u_own - self.tooth as f64 + 0.5).rem_euclid(z) - 0.5;
        let cr = self.contact_ratio;
        let half = 0.5 * super::gear::DOUBLE_CONTACT_RAMP;
        if s < -half || s > cr + half {
            return 1.0;
        }
        let d = double_contact(u_mesh, cr);
        let mid = 0.5 * (cr - 1.0);
        // the faulty pair's share of the mesh stiffness: rising as it enters, all of it in
        // single contact, half in double contact, falling as it leaves
        let share = if s < mid || s > 1.0 + mid {
            0.5 * d
        } else {
            1.0 - 0.5 * d
        };
        let ratio = self.tables.at(self.size_at(t), s, cr);
        1.0 - (1.0 - ratio) * share
    }

    /// The healthy-over-faulty stiffness ratio of the faulty pair at path position `s`
    /// (base pitches from its entry) for a size `size_m`: for tests and the docs.
    pub fn pair_ratio(&self, size_m: f64, s: f64) -> f64 {
        self.tables.at(size_m, s, self.contact_ratio)
    }
}

/// The faulty pair's stiffness over the healthy pair's along the path, for one size.
fn ratio_table(
    damage: ToothDamage,
    f: &FaultSection,
    g: &GearSection,
    geo: &ToothGeometry,
    path: &Path,
    size_m: f64,
) -> Vec<f64> {
    let (e, nu, w) = (g.elastic_modulus_pa, g.poisson_ratio, g.face_width_m);
    let mate = ToothGeometry::of(
        g,
        match f.gear {
            GearSide::Pinion => GearSide::Gear,
            GearSide::Gear => GearSide::Pinion,
        },
    );
    let other_side = match f.gear {
        GearSide::Pinion => GearSide::Gear,
        GearSide::Gear => GearSide::Pinion,
    };
    let radius = |t: &ToothGeometry, l: f64| (t.base_radius_m.powi(2) + l * l).sqrt();
    match damage {
        ToothDamage::Crack => {
            let sin_nu = f.crack_angle_deg.to_radians().sin();
            let tip = geo.root_half_thickness_m() - size_m * sin_nu;
            (0..PATH_POINTS)
                .map(|i| {
                    let s = g.contact_ratio * i as f64 / (PATH_POINTS - 1) as f64;
                    let r_own = radius(geo, path.l_m(f.gear, s));
                    let r_mate = radius(&mate, path.l_m(other_side, s));
                    let base = hertz_compliance(e, nu, w)
                        + tooth_compliance(&mate, r_mate, None, e, nu, w);
                    let healthy = base + tooth_compliance(geo, r_own, None, e, nu, w);
                    let cracked = base + tooth_compliance(geo, r_own, Some(tip), e, nu, w);
                    healthy / cracked
                })
                .collect()
        }
        ToothDamage::Spall => {
            // the spall's stretch of the path: centred on its position, its width measured
            // along the flank (the involute's arc from the base circle is l^2 / (2 r_b))
            let rb = geo.base_radius_m;
            let arc = |s: f64| path.l_m(f.gear, s).powi(2) / (2.0 * rb);
            let centre = arc(f.tooth_spall_position * g.contact_ratio);
            let (a0, a1) = (centre - 0.5 * size_m, centre + 0.5 * size_m);
            let lost = (f.tooth_spall_length_m / w).clamp(0.0, 1.0);
            let (lo, hi) = (a0.min(a1), a0.max(a1));
            let ramp = 0.1 * (hi - lo);
            (0..PATH_POINTS)
                .map(|i| {
                    let s = g.contact_ratio * i as f64 / (PATH_POINTS - 1) as f64;
                    let a = arc(s);
                    // inside the spall, with short smooth edges (the rim is worn, not sharp)
                    let edge = |d: f64| (d / ramp).clamp(0.0, 1.0);
                    let inside = edge(a - lo).min(edge(hi - a));
                    let smooth = 0.5 * (1.0 - (PI * inside).cos());
                    1.0 - lost * smooth
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RigConfig;

    fn crack(depth_m: f64) -> ToothFault {
        let mut c = RigConfig::default();
        c.fault.kind = FaultKind::ToothCrack;
        c.fault.crack_depth_m = depth_m;
        ToothFault::from_config(&c.fault, &c.gear).expect("a tooth fault")
    }

    #[test]
    fn a_healthy_tooth_pair_has_the_stiffness_of_the_literature() {
        // ISO 6336's single-pair stiffness of steel spur gears is c' ~ 1.4e10 N/m per m of
        // face, fillet foundation included; the foundation's compliance is about as large as
        // the tooth's bending and shear (Sainsot et al. 2004), and this model (like Tian's)
        // leaves it out and puts the root on the base circle, so near the pitch point it
        // must be stiffer than ISO by up to a factor of ~3, not softer and not more.
        let c = RigConfig::default();
        let g = &c.gear;
        let p = ToothGeometry::of(g, GearSide::Pinion);
        let path = Path::of(g);
        let s = 0.5 * g.contact_ratio; // the pitch point's neighbourhood
        let r = (p.base_radius_m.powi(2) + path.l_m(GearSide::Pinion, s).powi(2)).sqrt();
        let (e, nu, w) = (g.elastic_modulus_pa, g.poisson_ratio, g.face_width_m);
        let k = 1.0 / (hertz_compliance(e, nu, w) + 2.0 * tooth_compliance(&p, r, None, e, nu, w));
        let per_width = k / w;
        assert!(
            (1.4e10..4.5e10).contains(&per_width),
            "pair stiffness {k:.3e} N/m = {per_width:.3e} N/m per m of face"
        );
        // the contact path spans the contact ratio's worth of base pitches and reaches the
        // pinion's tip circle: the pitch point lies inside it
        let pitch_l =
            0.5 * g.module_m * g.pinion_teeth as f64 * g.pressure_angle_deg.to_radians().sin();
        let (l0, l1) = (
            path.l_m(GearSide::Pinion, 0.0),
            path.l_m(GearSide::Pinion, g.contact_ratio),
        );
        assert!(l0 < pitch_l && pitch_l < l1, "{l0} {pitch_l} {l1}");
        assert!(l0 > 0.0, "the path starts above the pinion's base circle");
    }

    #[test]
    fn the_crack_softens_the_pair_more_the_deeper_it_is() {
        let mut last = 1.0;
        for depth in [0.5e-3, 1.0e-3, 2.0e-3, 3.0e-3] {
            let f = crack(depth);
            // mid single contact, where the cracked pair carries the whole load
            let s = 0.5 * (f.contact_ratio - 1.0) + 0.5;
            let r = f.pair_ratio(depth, s);
            assert!(r < last && r > 0.2, "ratio {r} at {depth} m after {last}");
            last = r;
        }
        // a crack halfway to the centre line (2 mm at 45 deg: 1.41 of 2.88 mm) costs Wu et
        // al.'s comparable case roughly 10-30 % of the single-pair stiffness
        let f = crack(2.0e-3);
        let r = f.pair_ratio(2.0e-3, 0.8);
        assert!((0.65..0.92).contains(&r), "ratio {r}");
        // a root crack matters most when the load acts far from the root (the tooth's tip):
        // the pinion's tip is at the end of its path
        assert!(f.pair_ratio(2.0e-3, f.contact_ratio) < f.pair_ratio(2.0e-3, 0.0));
    }

    #[test]
    fn the_factor_follows_the_tooth_through_the_mesh() {
        let f = crack(2.0e-3);
        let z = f.teeth as f64;
        // far from the faulty tooth: no change
        assert_eq!(f.stiffness_factor(1.0, 10.3, 10.3), 1.0);
        // the faulty tooth (0) alone in mesh: the whole pair ratio
        let s = 0.8;
        let single = f.stiffness_factor(1.0, s, s);
        assert!((single - f.pair_ratio(2.0e-3, s)).abs() < 1e-12);
        // in double contact it carries half
        let s2 = 0.3;
        let double = f.stiffness_factor(1.0, s2, s2);
        let expect = 1.0 - 0.5 * (1.0 - f.pair_ratio(2.0e-3, s2));
        assert!((double - expect).abs() < 1e-9, "{double} {expect}");
        // continuous where the tooth enters and leaves, and the same a revolution later
        for edge in [0.0, f.contact_ratio] {
            let a = f.stiffness_factor(1.0, edge - 0.031, edge - 0.031);
            let b = f.stiffness_factor(1.0, edge - 0.029, edge - 0.029);
            assert!((a - b).abs() < 0.01, "jump {a} -> {b} at {edge}");
        }
        assert!((f.stiffness_factor(1.0, s + z, s + z) - single).abs() < 1e-12);
        // healthy before onset
        let mut c = RigConfig::default();
        c.fault.kind = FaultKind::ToothCrack;
        c.fault.onset_s = 2.0;
        let late = ToothFault::from_config(&c.fault, &c.gear).expect("fault");
        assert_eq!(late.stiffness_factor(1.0, s, s), 1.0);
    }

    #[test]
    fn a_spall_loses_its_share_of_the_face_over_its_stretch_of_the_profile() {
        let mut c = RigConfig::default();
        c.fault.kind = FaultKind::ToothSpall;
        let f = ToothFault::from_config(&c.fault, &c.gear).expect("fault");
        let lost = c.fault.tooth_spall_length_m / c.gear.face_width_m;
        let centre = c.fault.tooth_spall_position * c.gear.contact_ratio;
        let r = f.pair_ratio(f.size_m, centre);
        assert!((r - (1.0 - lost)).abs() < 1e-9, "{r}");
        assert_eq!(f.pair_ratio(f.size_m, 0.0), 1.0);
        assert_eq!(f.pair_ratio(f.size_m, c.gear.contact_ratio), 1.0);
        // a growing spall reaches further along the path
        let mut g = c.clone();
        g.fault.growth_per_s = 1.0;
        let grow = ToothFault::from_config(&g.fault, &g.gear).expect("fault");
        let near = centre + 0.4;
        assert!(grow.pair_ratio(3.0 * f.size_m, near) <= grow.pair_ratio(f.size_m, near));
        assert!(grow.size_at(2.0) > grow.size_at(1.0));
    }
}
