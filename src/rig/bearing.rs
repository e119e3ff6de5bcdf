//! Rolling-element bearing geometry, characteristic frequencies and the Hertzian contact.

use std::f64::consts::PI;

/// Geometry of a ball bearing with a rotating inner race and a fixed outer race.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingGeometry {
    /// Ball positions (for a double-row bearing modelled in one plane: positions per row).
    pub balls: u32,
    pub ball_diameter_m: f64,
    pub pitch_diameter_m: f64,
    pub contact_angle_rad: f64,
}

/// Characteristic frequencies of a bearing, as multiples of the shaft speed ("orders").
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BearingOrders {
    /// Fundamental train (cage) frequency.
    pub ftf: f64,
    /// Ball pass frequency, outer race.
    pub bpfo: f64,
    /// Ball pass frequency, inner race.
    pub bpfi: f64,
    /// Ball spin frequency (a ball defect strikes at 2 x BSF).
    pub bsf: f64,
}

impl BearingOrders {
    /// The frequencies in Hz for a shaft speed in Hz.
    pub fn at(&self, shaft_hz: f64) -> BearingOrders {
        BearingOrders {
            ftf: self.ftf * shaft_hz,
            bpfo: self.bpfo * shaft_hz,
            bpfi: self.bpfi * shaft_hz,
            bsf: self.bsf * shaft_hz,
        }
    }
}

impl BearingGeometry {
    /// The geometry a `[bearing]` section describes.
    pub fn from_config(b: &crate::config::BearingSection) -> Self {
        BearingGeometry {
            balls: b.balls,
            ball_diameter_m: b.ball_diameter_m,
            pitch_diameter_m: b.pitch_diameter_m,
            contact_angle_rad: b.contact_angle_deg.to_radians(),
        }
    }

    /// The SKF 6205-2RS JEM at the CWRU bench's drive end (CWRU's bearing information; its
    /// config is `configs/cwru-drive-end.toml`).
    pub fn skf_6205() -> Self {
        BearingGeometry {
            balls: 9,
            ball_diameter_m: 7.94e-3,
            pitch_diameter_m: 39.04e-3,
            contact_angle_rad: 0.0,
        }
    }

    /// The Koyo 1205 of the UNSW rig, with the pitch chosen so that BPFI = 7.12 x shaft speed.
    pub fn koyo_1205() -> Self {
        BearingGeometry {
            balls: 12,
            ball_diameter_m: 7.144e-3,
            pitch_diameter_m: 38.27e-3,
            contact_angle_rad: 0.0,
        }
    }

    /// (d/D) cos(alpha), the ratio every characteristic frequency depends on.
    pub fn ratio(&self) -> f64 {
        let d_over_pitch = self.ball_diameter_m / self.pitch_diameter_m;
        // every step asks (the cage's speed); cos(0) is exactly 1, so the radial bearing's
        // ratio is the same number without the library's cosine
        if self.contact_angle_rad == 0.0 {
            d_over_pitch
        } else {
            d_over_pitch * self.contact_angle_rad.cos()
        }
    }

    pub fn orders(&self) -> BearingOrders {
        let r = self.ratio();
        let z = self.balls as f64;
        BearingOrders {
            ftf: 0.5 * (1.0 - r),
            bpfo: 0.5 * z * (1.0 - r),
            bpfi: 0.5 * z * (1.0 + r),
            bsf: self.pitch_diameter_m / (2.0 * self.ball_diameter_m) * (1.0 - r * r),
        }
    }

    /// Cage angular speed for a shaft speed in rad/s (the inner race drives, outer fixed).
    pub fn cage_speed_rad_s(&self, shaft_rad_s: f64) -> f64 {
        0.5 * shaft_rad_s * (1.0 - self.ratio())
    }

    /// Radius of the inner raceway at the ball contact.
    pub fn inner_race_radius_m(&self) -> f64 {
        0.5 * (self.pitch_diameter_m - self.ball_diameter_m)
    }

    /// Radius of the outer raceway at the ball contact.
    pub fn outer_race_radius_m(&self) -> f64 {
        0.5 * (self.pitch_diameter_m + self.ball_diameter_m)
    }

    /// Angular spacing of the balls.
    pub fn ball_spacing_rad(&self) -> f64 {
        2.0 * PI / self.balls as f64
    }
}

/// Bearing steel's Young's modulus and Poisson's ratio (Harris): the contact ellipse's.
pub const STEEL_YOUNG_PA: f64 = 208e9;
pub const STEEL_POISSON: f64 = 0.3;
/// Groove radius over ball diameter of a deep-groove ball bearing's races: Harris's typical
/// conformities, inner and outer (the makers publish none for the 6205 or 6203).
pub const INNER_CONFORMITY: f64 = 0.52;
pub const OUTER_CONFORMITY: f64 = 0.53;

/// The Hertzian contact ellipse of a ball on a race: its half-widths across the rolling
/// track (the groove's direction) and along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEllipse {
    pub half_across_m: f64,
    pub half_along_m: f64,
}

impl BearingGeometry {
    /// The most loaded ball's load under a radial load `radial_n` (Stribeck: 5 F_r / (Z cos a)
    /// for a bearing of nominal zero clearance).
    pub fn max_ball_load_n(&self, radial_n: f64) -> f64 {
        5.0 * radial_n / (self.balls as f64 * self.contact_angle_rad.cos())
    }

    /// The most loaded ball's load under a radial load `radial_n` when every ball is pressed
    /// in by `preload_m` with the shaft centred (Hertz constant `k_b`, a ball under the load
    /// line): the shaft's displacement u along the load solves
    /// sum_j k_b (u cos(psi_j) + preload)^1.5 cos(psi_j) = F_r (balls off the race carry
    /// nothing), and the most loaded ball carries k_b (u + preload)^1.5. Without a preload,
    /// Stribeck's [`Self::max_ball_load_n`].
    pub fn max_ball_load_preloaded_n(&self, radial_n: f64, k_b: f64, preload_m: f64) -> f64 {
        if preload_m <= 0.0 {
            return self.max_ball_load_n(radial_n);
        }
        let z = self.balls as usize;
        let carried = |u: f64| -> f64 {
            (0..z)
                .map(|j| {
                    let c = (self.ball_spacing_rad() * j as f64).cos();
                    hertz_force(k_b, u * c + preload_m) * c
                })
                .sum()
        };
        let (mut lo, mut hi) = (0.0, preload_m);
        while carried(hi) < radial_n {
            hi *= 2.0;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if carried(mid) < radial_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hertz_force(k_b, 0.5 * (lo + hi) + preload_m)
    }

    /// The balls' normal approach in a deep-groove bearing of radial internal clearance
    /// `internal_clearance_m` (the makers' figure: the diametral play P_d, twice the gap of
    /// `bearing.clearance_m` at each ball) held by an axial force `axial_n` (Hertz constant
    /// `k_b` per ball, both contacts): the
    /// balls take the contact angle a that solves Harris's
    /// F_a / (Z k_b (B d)^1.5) = sin(a) (cos(a0) / cos(a) - 1)^1.5, with B = f_i + f_o - 1 and
    /// the free contact angle cos(a0) = 1 - P_d / (2 B d); each ball is pressed in by B d (cos(a0) / cos(a) - 1) and carries
    /// F_a / (Z sin a). Returns (approach m, contact angle rad).
    pub fn axial_preload_approach(
        &self,
        axial_n: f64,
        internal_clearance_m: f64,
        k_b: f64,
    ) -> (f64, f64) {
        let bd = (INNER_CONFORMITY + OUTER_CONFORMITY - 1.0) * self.ball_diameter_m;
        let cos0 = 1.0 - internal_clearance_m / (2.0 * bd);
        let lhs = axial_n / (self.balls as f64 * k_b * bd * bd.sqrt());
        let f = |a: f64| a.sin() * (cos0 / a.cos() - 1.0).max(0.0).powf(1.5);
        let (mut lo, mut hi) = (cos0.acos(), 0.5 * PI - 1e-9);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < lhs {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let a = 0.5 * (lo + hi);
        (bd * (cos0 / a.cos() - 1.0), a)
    }

    /// The contact ellipse of a ball loaded with `load_n` on the inner (`inner`) or the outer
    /// race, steel on steel, by the Hamrock-Brewe fits to Hertz's theory (Harris, Rolling
    /// Bearing Analysis, ch. 6): with the curvature radii R_x along the track and R_y across
    /// it, R = 1 / (1/R_x + 1/R_y), k = 1.0339 (R_y/R_x)^0.636, E = 1.0003 + 0.5968 R_x/R_y,
    /// a = (6 k^2 E Q R / (pi E'))^(1/3) across and b = (6 E Q R / (pi k E'))^(1/3) along,
    /// E' = E_steel / (1 - nu^2).
    pub fn contact_ellipse(&self, inner: bool, load_n: f64) -> ContactEllipse {
        let (d, pitch) = (self.ball_diameter_m, self.pitch_diameter_m);
        let gamma = d * self.contact_angle_rad.cos() / pitch;
        let (rx, f) = if inner {
            (0.5 * d * (1.0 - gamma), INNER_CONFORMITY)
        } else {
            (0.5 * d * (1.0 + gamma), OUTER_CONFORMITY)
        };
        let ry = f * d / (2.0 * f - 1.0);
        let r = 1.0 / (1.0 / rx + 1.0 / ry);
        let k = 1.0339 * (ry / rx).powf(0.636);
        let e = 1.0003 + 0.5968 * rx / ry;
        let e_eff = STEEL_YOUNG_PA / (1.0 - STEEL_POISSON * STEEL_POISSON);
        let q = load_n.max(0.0);
        ContactEllipse {
            half_across_m: (6.0 * k * k * e * q * r / (PI * e_eff)).cbrt(),
            half_along_m: (6.0 * e * q * r / (PI * k * e_eff)).cbrt(),
        }
    }
}

impl BearingGeometry {
    /// The share of a ball spall's revolutions on which it meets the races, for a ball of
    /// static load `ball_load_n` and a spall `spall_width_m` across: with the ball's spin
    /// axis random from one revolution to the next, the spall is within reach of a contact
    /// track when it lies within a + w/2 of the great circle the contacts roll on, on a
    /// share sin((a + w/2) / (d/2)) of the ball's orientations, with a the contact ellipse's
    /// semi-axis across the track, the mean of the inner and the outer contact's (one share
    /// serves both races: `fault.ball_strike_probability`).
    pub fn ball_strike_share(&self, ball_load_n: f64, spall_width_m: f64) -> f64 {
        let a = 0.5
            * (self.contact_ellipse(true, ball_load_n).half_across_m
                + self.contact_ellipse(false, ball_load_n).half_across_m);
        ((a + 0.5 * spall_width_m) / (0.5 * self.ball_diameter_m))
            .min(0.5 * PI)
            .sin()
    }
}

/// The most loaded ball's static load of the bench's bearing: its radial load and the
/// shaft's weight, Stribeck's or with `bearing.preload_m` every ball pressed in (the load
/// that sets a round pit's contact ellipse).
pub fn bench_max_ball_load_n(cfg: &crate::config::RigConfig) -> f64 {
    let load = cfg.rig.bench_radial_load_n + cfg.bearing.shaft_mass_kg * cfg.rig.gravity_m_s2;
    BearingGeometry::from_config(&cfg.bearing).max_ball_load_preloaded_n(
        load,
        cfg.bearing.hertz_constant_n_per_m1_5,
        cfg.bearing.preload_m,
    )
}

/// Hertzian point contact: force k_b * delta^1.5 for positive deflection, none otherwise.
#[inline(always)]
pub fn hertz_force(k_b: f64, delta_m: f64) -> f64 {
    if delta_m > 0.0 {
        k_b * delta_m * delta_m.sqrt()
    } else {
        0.0
    }
}

/// Tangent stiffness of the Hertzian contact, d(force)/d(delta).
#[inline]
pub fn hertz_stiffness(k_b: f64, delta_m: f64) -> f64 {
    if delta_m > 0.0 {
        1.5 * k_b * delta_m.sqrt()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The orders only depend on (d/D)cos(alpha) and Z; the formulas are checked against the
    // values they must produce for the rig (physics brief section 1.3), to 1e-3 of an order,
    // which is the rounding of the published 7.12.
    #[test]
    fn koyo_1205_orders() {
        let o = BearingGeometry::koyo_1205().orders();
        assert!((o.bpfi - 7.12).abs() < 1e-3, "bpfi {}", o.bpfi);
        assert!((o.bpfo - 4.880).abs() < 1e-3, "bpfo {}", o.bpfo);
        assert!((o.ftf - 0.4067).abs() < 1e-3, "ftf {}", o.ftf);
        assert!((o.bsf - 2.585).abs() < 1e-3, "bsf {}", o.bsf);
        let hz = o.at(10.0);
        assert!((hz.bpfi - 71.2).abs() < 0.01);
    }

    #[test]
    fn orders_obey_the_textbook_identities() {
        // BPFO + BPFI = Z and BPFO = Z * FTF hold for every geometry.
        for (d, dp, a) in [
            (7.94e-3, 39.04e-3, 0.0),
            (8.4e-3, 71.5e-3, 0.27),
            (5e-3, 30e-3, 0.1),
        ] {
            let g = BearingGeometry {
                balls: 9,
                ball_diameter_m: d,
                pitch_diameter_m: dp,
                contact_angle_rad: a,
            };
            let o = g.orders();
            assert!((o.bpfo + o.bpfi - 9.0).abs() < 1e-12);
            assert!((o.bpfo - 9.0 * o.ftf).abs() < 1e-12);
            let r = g.ratio();
            assert!((o.bsf - dp / (2.0 * d) * (1.0 - r * r)).abs() < 1e-12);
            // cage speed is the FTF
            assert!((g.cage_speed_rad_s(1.0) - o.ftf).abs() < 1e-12);
        }
        // CWRU drive-end 6205: published BPFI 5.4152, BPFO 3.5848, FTF 0.39828.
        let cwru = BearingGeometry {
            balls: 9,
            ball_diameter_m: 0.3126 * 25.4e-3,
            pitch_diameter_m: 1.537 * 25.4e-3,
            contact_angle_rad: 0.0,
        }
        .orders();
        assert!((cwru.bpfi - 5.4152).abs() < 2e-3);
        assert!((cwru.bpfo - 3.5848).abs() < 2e-3);
        assert!((cwru.ftf - 0.39828).abs() < 2e-4);
    }

    /// The 6205's inner-race contact at 833.3 N (5 x 1500 N / 9 balls), by hand from
    /// Harris's formulas: R_x = 3.9700 (1 - 0.20338) = 3.16258 mm, R_y = 0.52 x 7.94 / 0.04 =
    /// 103.220 mm, R = 3.06856 mm, R_y/R_x = 32.6379, k = 1.0339 x 32.6379^0.636 = 9.48869,
    /// E = 1.0003 + 0.5968 / 32.6379 = 1.01859, E' = 208 / 0.91 = 228.571 GPa:
    /// a = (6 k^2 E Q R / (pi E'))^(1/3) = 1.25136 mm, b = 0.131879 mm. The outer race:
    /// R_x = 4.77742 mm, R_y = 0.53 x 7.94 / 0.06 = 70.1367 mm, k = 5.70864, E = 1.04095,
    /// a = 1.01849 mm, b = 0.178412 mm.
    #[test]
    fn the_contact_ellipse_is_harris_s() {
        let g = BearingGeometry::skf_6205();
        let q = g.max_ball_load_n(1500.0);
        assert!((q - 833.333).abs() < 1e-3, "{q}");
        let i = g.contact_ellipse(true, q);
        let o = g.contact_ellipse(false, q);
        // to the hand calculation's six digits
        for (got, want) in [
            (i.half_across_m, 1.25136e-3),
            (i.half_along_m, 0.131879e-3),
            (o.half_across_m, 1.01849e-3),
            (o.half_along_m, 0.178412e-3),
        ] {
            assert!((got / want - 1.0).abs() < 1e-5, "{got} against {want}");
        }
        // the ellipticity is k, and Hertz's half-widths grow as the cube root of the load
        assert!((i.half_across_m / i.half_along_m - 9.48869).abs() < 1e-4);
        let i8 = g.contact_ellipse(true, 8.0 * q);
        assert!((i8.half_across_m / i.half_across_m - 2.0).abs() < 1e-12);
        assert_eq!(g.contact_ellipse(true, 0.0).half_along_m, 0.0);
    }

    /// The ball spall's share of strikes, by hand on the ellipse above (833 N): the mean
    /// half-width (1.25136 + 1.01849) / 2 = 1.13493 mm; a 0.178 mm spall reaches
    /// (1.13493 + 0.089) / 3.97 = 0.308293 rad of the great circle, sin = 0.303433; a 0.533 mm
    /// one 0.353004 rad, sin = 0.345718. A contact wider than the ball strikes every time.
    #[test]
    fn a_ball_spall_strikes_on_the_share_its_contact_reaches() {
        let g = BearingGeometry::skf_6205();
        let q = g.max_ball_load_n(1500.0);
        for (w, want) in [(0.178e-3, 0.303433), (0.533e-3, 0.345718)] {
            let got = g.ball_strike_share(q, w);
            assert!((got / want - 1.0).abs() < 1e-5, "{got} against {want}");
        }
        assert_eq!(g.ball_strike_share(1e9, 0.178e-3), 1.0);
    }

    /// Pressed in by c with no radial load, every ball carries k c^1.5; under a light load the
    /// contacts act as linear springs of 1.5 k c^0.5, which share F_r as cos^2: the most
    /// loaded ball gains 2 F_r / Z. Without a preload it is Stribeck's 5 F_r / Z.
    #[test]
    fn a_preloaded_bearing_loads_every_ball() {
        let g = BearingGeometry::skf_6205();
        let (k, c): (f64, f64) = (8.0e9, 5e-6);
        let alone = k * c * c.sqrt();
        assert!((g.max_ball_load_preloaded_n(0.0, k, c) / alone - 1.0).abs() < 1e-9);
        let fr = 1.0;
        let gain = g.max_ball_load_preloaded_n(fr, k, c) - alone;
        assert!((gain / (2.0 * fr / 9.0) - 1.0).abs() < 1e-3, "{gain}");
        assert_eq!(
            g.max_ball_load_preloaded_n(1500.0, k, 0.0),
            g.max_ball_load_n(1500.0)
        );
        // far beyond the preload the load zone is Stribeck's again, nearly
        let heavy = g.max_ball_load_preloaded_n(1e5, k, c) / g.max_ball_load_n(1e5);
        assert!((0.8..1.1).contains(&heavy), "{heavy}");
    }

    /// The 6205 (B d = 0.05 x 7.94 mm = 0.397 mm) with 10 um of radial internal clearance
    /// (P_d, mid CN) under 200 N
    /// of axial preload, by hand: cos(a0) = 1 - 0.02 / 0.794, a0 = 9.10 deg; the balls settle
    /// at a = 13.0 deg, pressed in by 5.3 um, each carrying 200 N / (9 sin a) = 99 N, which is
    /// k_b x approach^1.5 (the two ends of the solve agree).
    #[test]
    fn an_axial_preload_presses_every_ball_in() {
        let g = BearingGeometry::skf_6205();
        let k = 8.0e9;
        let (approach, a) = g.axial_preload_approach(200.0, 10e-6, k);
        assert!((a.to_degrees() - 13.0).abs() < 0.1, "{}", a.to_degrees());
        assert!((approach - 5.3e-6).abs() < 0.1e-6, "{approach}");
        let q = 200.0 / (9.0 * a.sin());
        assert!((hertz_force(k, approach) / q - 1.0).abs() < 1e-9);
        assert!((q - 99.0).abs() < 1.0, "{q}");
    }

    #[test]
    fn hertz_law() {
        assert_eq!(hertz_force(1e10, -1e-6), 0.0);
        let f = hertz_force(1.89e10, 8.9e-6);
        assert!((f - 1.89e10 * 8.9e-6f64.powf(1.5)).abs() < 1e-9 * f);
        let h = 1e-12;
        let num = (hertz_force(1.89e10, 1e-5 + h) - hertz_force(1.89e10, 1e-5 - h)) / (2.0 * h);
        assert!((num - hertz_stiffness(1.89e10, 1e-5)).abs() < 1e-4 * num);
    }
}
