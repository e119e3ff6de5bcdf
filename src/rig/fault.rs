//! Bearing faults as a depth C_d seen by a ball at a given angle: localized spalls with a
//! gradual entry and exit, and extended inner-race faults with a rough, bucket-shaped cavity.
//!
//! A new fault type: a variant of [`FaultKind`](crate::config::FaultKind) with its parameters
//! in the `[fault]` section (`config/fault.rs` and `default_config.toml`), and here its shape, its
//! depth profile ([`BearingFault::depth`]), how it is built from the config
//! ([`BearingFault::from_config`]) and its ground-truth size ([`FaultSize::of`]).

use super::bearing::{BearingGeometry, ContactEllipse};
use super::streams::{STREAM_BALL_STRIKES, STREAM_ROUGHNESS};
use crate::config::{FaultKind, FaultSection, SpallShape, StrikeProbability};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rustfft::{FftPlanner, num_complex::Complex};
use std::f64::consts::PI;

/// Which race carries the fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Race {
    Inner,
    Outer,
}

/// A localized spall (a slot across the race).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalizedSpall {
    pub race: Race,
    /// Length along the race at onset.
    pub width_m: f64,
    /// Physical depth; the ball drops at most to its geometric limit.
    pub depth_m: f64,
    /// Fraction of the spall over which the ball enters (the depth ramps down, smoothly).
    pub edge_fraction: f64,
    /// Fraction over which it leaves: short, since the ball strikes the far edge
    /// (re-stressing impulse) rather than rolling out of the spall.
    pub exit_edge_fraction: f64,
    /// Start angle: fixed for the outer race, at t = 0 for the inner race (it turns with the shaft).
    pub position_rad: f64,
    /// A pit narrower than the contact ellipse: the share of the ball's deflection it takes
    /// (None: a slot across the track, the ball drops to its geometric limit).
    pub footprint: Option<Footprint>,
}

/// Quadrature points along each axis of a pit's overlap with the contact.
const PIT_QUADRATURE: usize = 48;

/// The Hertzian contact over a pit smaller than it. The ball does not drop into the pit:
/// the contact spans it and keeps its support around it, so the pit removes only the share
/// F of the contact's load its area carried, and the ball sinks until the rest carries it:
/// at a deflection delta, (delta - c)^1.5 = (1 - F) delta^1.5, so it loses
/// c = (1 - (1 - F)^(2/3)) delta of it. The pit's edges keep their timing (the ball enters
/// over the entry edge and meets the far one): the records' content at 2-6 kHz is of
/// impacts shorter than the contact's own passage over the pit (docs/calibration-cwru.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// the share of the deflection the pit takes with the contact centred on it
    pub deflection_share: f64,
}

/// The share of a Hertzian contact's load (ellipse `e`, semi-ellipsoidal pressure
/// 3Q / (2 pi a b) sqrt(1 - x^2/b^2 - y^2/a^2)) that falls on an elliptic pit of `along_m` x
/// `across_m` whose centre lies `offset_m` along the track from the contact's centre.
/// Midpoint quadrature over the overlap of the two's bounding boxes.
pub fn pit_load_share(e: ContactEllipse, along_m: f64, across_m: f64, offset_m: f64) -> f64 {
    let (a, b) = (e.half_across_m, e.half_along_m);
    if !(a > 0.0 && b > 0.0 && along_m > 0.0 && across_m > 0.0) {
        return 0.0;
    }
    let (x0, x1) = (
        (offset_m - 0.5 * along_m).max(-b),
        (offset_m + 0.5 * along_m).min(b),
    );
    let (y0, y1) = ((-0.5 * across_m).max(-a), (0.5 * across_m).min(a));
    if x1 <= x0 || y1 <= y0 {
        return 0.0;
    }
    let n = PIT_QUADRATURE;
    let (hx, hy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let mut sum = 0.0;
    for i in 0..n {
        let x = x0 + (i as f64 + 0.5) * hx;
        let u = 2.0 * (x - offset_m) / along_m;
        for j in 0..n {
            let y = y0 + (j as f64 + 0.5) * hy;
            let v = 2.0 * y / across_m;
            let r = 1.0 - (x / b) * (x / b) - (y / a) * (y / a);
            if u * u + v * v <= 1.0 && r > 0.0 {
                sum += r.sqrt();
            }
        }
    }
    (sum * hx * hy * 3.0 / (2.0 * PI * a * b)).min(1.0)
}

impl Footprint {
    /// The footprint of contact `e` over an elliptic pit of `along_m` x `across_m`.
    pub fn new(e: ContactEllipse, along_m: f64, across_m: f64) -> Self {
        let share = pit_load_share(e, along_m, across_m, 0.0);
        Footprint {
            deflection_share: 1.0 - (1.0 - share).cbrt().powi(2),
        }
    }
}

/// Whether a ball spall strikes on revolution `n` of its ball, with probability `p`: a
/// seeded hash of the revolution (SplitMix64), so the same seed gives the same strikes.
#[inline]
pub fn strikes_on(seed: u64, n: i64, p: f64) -> bool {
    if p >= 1.0 {
        return true;
    }
    let mut z = seed ^ (n as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 11) as f64) * (1.0 / (1u64 << 53) as f64) < p
}

/// An extended inner-race fault: rough surface on a bucket-shaped cavity.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtendedFault {
    /// Angular extent at onset.
    pub extent_rad: f64,
    pub bucket_depth_m: f64,
    pub bucket_edge_fraction: f64,
    pub position_rad: f64,
    /// Roughness over the whole inner race (race-fixed angle), equally spaced, metres.
    pub roughness_m: Vec<f64>,
    /// Low-pass wavelength of the roughness, eq. (8) of the paper: pi sqrt(2 a D_b).
    pub wavelength_m: f64,
    /// Share of the roughness in sharp-edged steps: the floor is the smooth roughness
    /// moved this far towards its stepped form (see [`stepped_roughness`]).
    pub step_fraction: f64,
}

/// Grid points of the roughness per cell of its stepped form: half the wavelength, since
/// the grid has at least 16 points per wavelength.
const STEP_CELL_POINTS: usize = 8;
/// Fraction of a cell over which the stepped floor passes to the next cell's height.
const STEP_EDGE_FRACTION: f64 = 0.1;

/// A spall on one ball. The ball spins in the cage at (D/d)(1 + (d/D) cos a) times its
/// angular travel round the bearing, so its spall meets the outer race and, half a turn
/// later, the inner race once per revolution of the ball each: 2 x BSF impacts, whose
/// strength the ball's place in the load zone sets (the cage carries it round at FTF).
#[derive(Debug, Clone, PartialEq)]
pub struct BallSpall {
    /// which ball (index into the bearing's balls)
    pub ball: usize,
    /// Length along the ball's circumference at onset.
    pub width_m: f64,
    pub depth_m: f64,
    pub edge_fraction: f64,
    pub exit_edge_fraction: f64,
    /// The spall's spin angle at a ball angle of 0: 0 faces the outer race.
    pub position_rad: f64,
    /// The spall's footprints in the outer and the inner race's contact (None: the ball's
    /// sag drops to its geometric limit).
    pub footprint: Option<[Footprint; 2]>,
    /// The share of the ball's revolutions on which the spall meets the races: a deep-groove
    /// bearing's ball spins about an axis that wanders, so its spall passes through the
    /// contact tracks on some revolutions only (1: every revolution).
    pub strike_probability: f64,
    /// the seed of which revolutions strike
    pub strike_seed: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum FaultShape {
    Localized(LocalizedSpall),
    Extended(ExtendedFault),
    Ball(BallSpall),
}

/// A fault with its time history: good before `onset_s`, size growing linearly after it.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingFault {
    pub shape: FaultShape,
    pub onset_s: f64,
    /// Relative size growth per second after onset (size = size0 (1 + g (t - onset))).
    pub growth_per_s: f64,
}

/// Per-step fault state, prepared once per time step and queried per ball.
#[derive(Debug, Clone, Copy)]
pub struct FaultNow {
    active: bool,
    /// Start angle of the fault in the pedestal frame.
    start_rad: f64,
    extent_rad: f64,
    max_depth_m: f64,
    /// ramp fractions at the low-angle and the high-angle end of the fault
    edge_lo: f64,
    edge_hi: f64,
    /// Shaft angle (the inner-race coordinate offset).
    shaft_rad: f64,
    /// a ball spall: its spin angle per radian of the ball's travel round the bearing
    spin_per_rad: f64,
    /// a pit's footprint: the share of the deflection it takes, in the outer and the inner
    /// race's contact (a race spall's in both; 0 without a footprint)
    share: [f64; 2],
}

/// `x.floor() as i64`, without the library's `floor`, which the baseline x86-64 target
/// calls as a function (hot path: the slip knots and the tacho every step). The same
/// result for every f64, NaN (0) and the saturated ends included.
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let k = x as i64;
    if (k as f64) > x {
        k.saturating_sub(1)
    } else {
        k
    }
}

/// `x` wrapped into [0, 2 pi) without a division by fmod (hot path).
#[inline(always)]
pub fn wrap_2pi(x: f64) -> f64 {
    const TAU: f64 = 2.0 * PI;
    let k = (x * (1.0 / TAU)) as i64 as f64;
    let mut r = x - k * TAU;
    if r < 0.0 {
        r += TAU;
    }
    if r >= TAU {
        r -= TAU;
    }
    r
}

/// Depth of the geometric ball drop into a slot of width `b` for a ball of diameter `d`.
pub fn ball_drop_depth_m(ball_diameter_m: f64, width_m: f64) -> f64 {
    let r = 0.5 * ball_diameter_m;
    let half = (0.5 * width_m).min(r);
    r - (r * r - half * half).sqrt()
}

/// The angle a chord of length `width` spans on a race of radius `radius`.
pub fn chord_angle_rad(width_m: f64, radius_m: f64) -> f64 {
    2.0 * (0.5 * width_m / radius_m).clamp(-1.0, 1.0).asin()
}

/// Ramp profile over u in [0, 1] with ramps of `lo` and `hi` at the two ends; 1 on the
/// flat bottom.
#[inline]
fn ramp_profile(u: f64, lo: f64, hi: f64) -> f64 {
    if !(0.0..=1.0).contains(&u) {
        return 0.0;
    }
    let w = if u < lo {
        u / lo
    } else if u > 1.0 - hi {
        (1.0 - u) / hi
    } else {
        // the flat middle: what the cosine gives at w = 1, exactly, without computing it
        return 1.0;
    };
    half_cosine_step(w)
}

/// 0.5 (1 - cos(pi w)) for w in [0, 1]: smooth in value and slope from 0 to 1. It is
/// 0.5 (1 + sin y) with y = pi (w - 1/2) in [-pi/2, pi/2], and sin y by its Taylor series
/// to y^21: the first omitted term, (pi/2)^23 / 23!, is 1.3e-18, below the last bit of the
/// result. The polynomial in y^2 is summed in pairs (Estrin's scheme), so that its terms do
/// not wait on each other: it is evaluated for every ball on a fault's edge at every step.
#[inline]
fn half_cosine_step(w: f64) -> f64 {
    // (-1)^(k+1) / (2k+3)!, k = 0..9: sin y = y + y x p(x), x = y^2
    const A: [f64; 10] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5_040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 355_687_428_096_000.0,
        -1.0 / 121_645_100_408_832_000.0,
        1.0 / 51_090_942_171_709_440_000.0,
    ];
    let y = PI * (w - 0.5);
    let x = y * y;
    let (x2, x4) = (x * x, x * x * (x * x));
    let q = |k: usize| A[k] + A[k + 1] * x;
    let p = (q(0) + q(2) * x2) + (q(4) + q(6) * x2) * x4 + q(8) * (x4 * x4);
    0.5 * (1.0 + (y + y * x * p))
}

impl BearingFault {
    fn growth(&self, t: f64) -> f64 {
        1.0 + self.growth_per_s * (t - self.onset_s).max(0.0)
    }

    /// Prepares the fault geometry at time `t` for a shaft angle `shaft_rad`.
    pub fn at(&self, geom: &BearingGeometry, t: f64, shaft_rad: f64) -> FaultNow {
        let active = t >= self.onset_s;
        let g = self.growth(t);
        match &self.shape {
            FaultShape::Localized(s) => {
                let radius = match s.race {
                    Race::Inner => geom.inner_race_radius_m(),
                    Race::Outer => geom.outer_race_radius_m(),
                };
                let width = s.width_m * g;
                let extent = chord_angle_rad(width, radius);
                let depth = s
                    .depth_m
                    .min(ball_drop_depth_m(geom.ball_diameter_m, width));
                // Relative to an outer-race spall the balls move towards higher angles, so they
                // enter at the low end; an inner-race spall overtakes the balls, so they enter
                // at the high end.
                let (start, lo, hi) = match s.race {
                    Race::Inner => (
                        s.position_rad + shaft_rad,
                        s.exit_edge_fraction,
                        s.edge_fraction,
                    ),
                    Race::Outer => (s.position_rad, s.edge_fraction, s.exit_edge_fraction),
                };
                // with a footprint the ball does not drop to its geometric limit
                let (depth, share) = match s.footprint {
                    Some(fp) => (s.depth_m, [fp.deflection_share; 2]),
                    None => (depth, [0.0; 2]),
                };
                FaultNow {
                    active,
                    start_rad: start,
                    extent_rad: extent,
                    max_depth_m: depth,
                    edge_lo: lo,
                    edge_hi: hi,
                    shaft_rad,
                    spin_per_rad: 0.0,
                    share,
                }
            }
            FaultShape::Ball(s) => {
                let width = s.width_m * g;
                // the spall's sag against the race is the ball's own over the spall's chord
                let depth = s
                    .depth_m
                    .min(ball_drop_depth_m(geom.ball_diameter_m, width));
                let (depth, share) = match s.footprint {
                    Some([o, i]) => (s.depth_m, [o.deflection_share, i.deflection_share]),
                    None => (depth, [0.0; 2]),
                };
                FaultNow {
                    active,
                    start_rad: s.position_rad,
                    extent_rad: chord_angle_rad(width, 0.5 * geom.ball_diameter_m),
                    max_depth_m: depth,
                    edge_lo: s.edge_fraction,
                    edge_hi: s.exit_edge_fraction,
                    shaft_rad,
                    spin_per_rad: geom.pitch_diameter_m / geom.ball_diameter_m
                        * (1.0 + geom.ratio()),
                    share,
                }
            }
            FaultShape::Extended(e) => FaultNow {
                active,
                start_rad: e.position_rad + shaft_rad,
                extent_rad: (e.extent_rad * g).min(2.0 * PI),
                max_depth_m: e.bucket_depth_m,
                edge_lo: e.bucket_edge_fraction,
                edge_hi: e.bucket_edge_fraction,
                shaft_rad,
                spin_per_rad: 0.0,
                share: [0.0; 2],
            },
        }
    }

    /// Whether this is a localized spall, on a race or a ball (not an extended cavity).
    pub fn is_localized(&self) -> bool {
        matches!(self.shape, FaultShape::Localized(_) | FaultShape::Ball(_))
    }

    /// A ball spall's angle past its leading edge against the outer race (the first) and
    /// the inner race, for ball `ball` at angle `phi`; None for another ball or fault.
    fn ball_phases(&self, now: &FaultNow, ball: usize, phi: f64) -> Option<[f64; 2]> {
        self.ball_turns(now, ball, phi).map(|(p, _)| p)
    }

    /// [`Self::ball_phases`] with the revolution of the ball each phase belongs to (the
    /// inner race's strike counts with the outer one before it).
    fn ball_turns(&self, now: &FaultNow, ball: usize, phi: f64) -> Option<([f64; 2], [i64; 2])> {
        let FaultShape::Ball(s) = &self.shape else {
            return None;
        };
        if ball != s.ball {
            return None;
        }
        let psi = now.spin_per_rad * phi - now.start_rad;
        let turn = |x: f64| floor_i64(x * (0.5 / PI));
        Some((
            [wrap_2pi(psi), wrap_2pi(psi - PI)],
            [turn(psi), turn(psi - PI)],
        ))
    }

    /// Whether ball `ball` at angle `phi` (pedestal frame) is on a localized spall or within
    /// `margin_rad` of it, where its contact can change within a step faster than the
    /// step's end shows (an extended fault's slow cavity never counts).
    pub fn near_spall(&self, now: &FaultNow, ball: usize, phi: f64, margin_rad: f64) -> bool {
        if !now.active || !self.is_localized() {
            return false;
        }
        if let FaultShape::Ball(_) = &self.shape {
            // a ball's spin sweeps its spall past the race (D/d)(1+r) times as fast
            let m = margin_rad * now.spin_per_rad;
            return self.ball_phases(now, ball, phi).is_some_and(|ph| {
                ph.iter()
                    .any(|&p| wrap_2pi(p + m) < now.extent_rad + 2.0 * m)
            });
        }
        wrap_2pi(phi - now.start_rad + margin_rad) < now.extent_rad + 2.0 * margin_rad
    }

    /// Depth C_d seen by ball `ball` at pedestal-frame angle `phi` (>= 0, metres), for a
    /// ball at no deflection: what a pit with a footprint takes from an unloaded ball (none).
    #[inline]
    pub fn depth(&self, now: &FaultNow, ball: usize, phi: f64) -> f64 {
        self.depth_at(now, ball, phi, 0.0)
    }

    /// Depth C_d seen by ball `ball` at pedestal-frame angle `phi` (>= 0, metres), the
    /// ball's contact deflection being `deflection_m` without the fault (a footprint takes
    /// its share of it; a slot's depth does not depend on it).
    #[inline]
    pub fn depth_at(&self, now: &FaultNow, ball: usize, phi: f64, deflection_m: f64) -> f64 {
        if !now.active {
            return 0.0;
        }
        if let FaultShape::Ball(s) = &self.shape {
            let Some((ph, turns)) = self.ball_turns(now, ball, phi) else {
                return 0.0;
            };
            let mut deepest = 0.0f64;
            for race in 0..2 {
                let p = ph[race];
                if p >= now.extent_rad
                    || !strikes_on(s.strike_seed, turns[race], s.strike_probability)
                {
                    continue;
                }
                let shape = ramp_profile(p / now.extent_rad, now.edge_lo, now.edge_hi);
                let d = match s.footprint {
                    Some(_) => {
                        shape * (now.share[race] * deflection_m.max(0.0)).min(now.max_depth_m)
                    }
                    None => now.max_depth_m * shape,
                };
                deepest = deepest.max(d);
            }
            return deepest;
        }
        let d = wrap_2pi(phi - now.start_rad);
        if d >= now.extent_rad {
            return 0.0;
        }
        let u = d / now.extent_rad;
        let shape = ramp_profile(u, now.edge_lo, now.edge_hi);
        match &self.shape {
            FaultShape::Localized(LocalizedSpall {
                footprint: Some(_), ..
            }) => shape * (now.share[0] * deflection_m.max(0.0)).min(now.max_depth_m),
            FaultShape::Localized(_) | FaultShape::Ball(_) => now.max_depth_m * shape,
            FaultShape::Extended(e) => {
                // roughness is fixed to the race: look it up at the race coordinate
                let n = e.roughness_m.len();
                let x = wrap_2pi(phi - now.shaft_rad) / (2.0 * PI) * n as f64;
                let i = (x as usize).min(n - 1);
                let t = x - i as f64;
                let mut r = e.roughness_m[i] * (1.0 - t) + e.roughness_m[(i + 1) % n] * t;
                if e.step_fraction > 0.0 {
                    r += e.step_fraction * (stepped_roughness(&e.roughness_m, x) - r);
                }
                // the roughness fades in with the cavity so the ball meets no step at the rim
                (now.max_depth_m * shape + r * shape).max(0.0)
            }
        }
    }
}

/// The stepped form of a roughness sampled on `r` (a power-of-two grid around the race), at
/// grid coordinate `x` in [0, len): flat over each cell of [`STEP_CELL_POINTS`], at the
/// height of the roughness at the cell's start, passing to the next cell's over the last
/// [`STEP_EDGE_FRACTION`] of the cell (a half-cosine, continuous in value and slope). A
/// ball rolling over it meets an edge, short against the contact, at every cell: the
/// asperity impacts that a floor low-passed at the contact's scale lacks.
#[inline]
fn stepped_roughness(r: &[f64], x: f64) -> f64 {
    let n = r.len();
    let cells = x / STEP_CELL_POINTS as f64;
    let cell = cells as usize; // x >= 0: truncation is the floor
    let frac = cells - cell as f64;
    let here = r[(cell * STEP_CELL_POINTS) % n];
    let start = 1.0 - STEP_EDGE_FRACTION;
    if frac < start {
        return here;
    }
    let next = r[((cell + 1) * STEP_CELL_POINTS) % n];
    here + (next - here) * half_cosine_step((frac - start) / STEP_EDGE_FRACTION)
}

/// The ground-truth size of a configured fault at onset (what `RigState` reports).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSize {
    /// along the race, m
    pub size_m: f64,
    /// depth the ball drops to (localized) or cavity depth (extended), m
    pub depth_m: f64,
    pub roughness_rms_m: f64,
}

impl FaultSize {
    pub fn of(f: &FaultSection, geom: &BearingGeometry) -> FaultSize {
        match f.kind {
            FaultKind::None => FaultSize::default(),
            // the tooth faults' sizes (crack depth, spall width along the profile)
            FaultKind::ToothCrack => FaultSize {
                size_m: f.crack_depth_m,
                ..FaultSize::default()
            },
            FaultKind::ToothSpall => FaultSize {
                size_m: f.tooth_spall_width_m,
                depth_m: 0.0,
                roughness_rms_m: 0.0,
            },
            FaultKind::InnerLocalized | FaultKind::OuterLocalized | FaultKind::BallLocalized => {
                FaultSize {
                    size_m: f.spall_width_m,
                    depth_m: f
                        .spall_depth_m
                        .min(ball_drop_depth_m(geom.ball_diameter_m, f.spall_width_m)),
                    roughness_rms_m: 0.0,
                }
            }
            FaultKind::InnerExtended => FaultSize {
                size_m: f.extent_deg.to_radians() * geom.inner_race_radius_m(),
                depth_m: f.bucket_depth_m,
                roughness_rms_m: f.roughness_rms_m,
            },
        }
    }
}

impl BearingFault {
    /// The fault a `[fault]` section describes, or None for a good bearing (the seed fixes
    /// the roughness of an extended fault and a ball spall's strikes). `ball_load_n`: the
    /// bearing's most loaded ball's static load, which sets a pit's contact ellipse.
    pub fn from_config(
        f: &FaultSection,
        geom: &BearingGeometry,
        seed: u64,
        ball_load_n: f64,
    ) -> Option<Self> {
        let ball_load = ball_load_n;
        // a round pit of the spall's width
        let footprint = |inner: bool| {
            (f.spall_shape == SpallShape::RoundPit).then(|| {
                Footprint::new(
                    geom.contact_ellipse(inner, ball_load),
                    f.spall_width_m,
                    f.spall_width_m,
                )
            })
        };
        let shape = match f.kind {
            // no fault, or one of a gear tooth (rig::tooth)
            FaultKind::None | FaultKind::ToothCrack | FaultKind::ToothSpall => return None,
            FaultKind::InnerLocalized | FaultKind::OuterLocalized => {
                FaultShape::Localized(LocalizedSpall {
                    race: if f.kind == FaultKind::InnerLocalized {
                        Race::Inner
                    } else {
                        Race::Outer
                    },
                    width_m: f.spall_width_m,
                    depth_m: f.spall_depth_m,
                    edge_fraction: f.edge_fraction,
                    exit_edge_fraction: f.exit_edge_fraction,
                    position_rad: f.position_deg.to_radians(),
                    footprint: footprint(f.kind == FaultKind::InnerLocalized),
                })
            }
            FaultKind::BallLocalized => FaultShape::Ball(BallSpall {
                ball: 0,
                width_m: f.spall_width_m,
                depth_m: f.spall_depth_m,
                edge_fraction: f.edge_fraction,
                exit_edge_fraction: f.exit_edge_fraction,
                position_rad: f.position_deg.to_radians(),
                footprint: footprint(false).zip(footprint(true)).map(|(o, i)| [o, i]),
                strike_probability: match f.ball_strike_probability {
                    StrikeProbability::Share(p) => p,
                    StrikeProbability::ContactShare => {
                        geom.ball_strike_share(ball_load, f.spall_width_m)
                    }
                },
                strike_seed: {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    rng.set_stream(STREAM_BALL_STRIKES);
                    rng.random()
                },
            }),
            FaultKind::InnerExtended => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(STREAM_ROUGHNESS);
                FaultShape::Extended(
                    ExtendedFault::generate(
                        geom,
                        f.extent_deg.to_radians(),
                        f.bucket_depth_m,
                        f.bucket_edge_fraction,
                        f.position_deg.to_radians(),
                        f.roughness_rms_m,
                        &mut rng,
                    )
                    .with_steps(f.roughness_step_fraction),
                )
            }
        };
        Some(BearingFault {
            shape,
            onset_s: f.onset_s,
            growth_per_s: f.growth_per_s,
        })
    }
}

impl ExtendedFault {
    /// Generates the rough surface of the inner race: Gaussian heights, low-pass filtered
    /// (zero phase, in the spatial-frequency domain) at the wavelength of eq. (8),
    /// lambda = pi sqrt(2 a D_b) with a = rms roughness, then scaled to the rms `rms_m`.
    pub fn generate<R: Rng>(
        geom: &BearingGeometry,
        extent_rad: f64,
        bucket_depth_m: f64,
        bucket_edge_fraction: f64,
        position_rad: f64,
        rms_m: f64,
        rng: &mut R,
    ) -> Self {
        let circumference = 2.0 * PI * geom.inner_race_radius_m();
        let wavelength = PI * (2.0 * rms_m.max(1e-9) * geom.ball_diameter_m).sqrt();
        // at least 16 points per wavelength, a power of two for the FFT
        let n = ((16.0 * circumference / wavelength).ceil() as usize)
            .next_power_of_two()
            .clamp(1024, 1 << 18);
        let mut buf: Vec<Complex<f64>> = (0..n)
            .map(|_| Complex::new(rng.sample::<f64, _>(StandardNormal), 0.0))
            .collect();
        let mut planner = FftPlanner::new();
        planner.plan_fft_forward(n).process(&mut buf);
        // spatial frequency of bin k: k / circumference (cycles per metre)
        let cutoff = 1.0 / wavelength;
        for (k, c) in buf.iter_mut().enumerate() {
            let kk = if k <= n / 2 { k } else { n - k } as f64;
            if kk / circumference > cutoff {
                *c = Complex::new(0.0, 0.0);
            }
        }
        buf[0] = Complex::new(0.0, 0.0); // zero mean: the bucket sets the mean depth
        planner.plan_fft_inverse(n).process(&mut buf);
        let mut r: Vec<f64> = buf.iter().map(|c| c.re).collect();
        let rms = (r.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        if rms > 0.0 {
            for x in &mut r {
                *x *= rms_m / rms;
            }
        }
        ExtendedFault {
            extent_rad,
            bucket_depth_m,
            bucket_edge_fraction,
            position_rad,
            roughness_m: r,
            wavelength_m: wavelength,
            step_fraction: 0.0,
        }
    }

    /// The same fault with `fraction` of its roughness in sharp-edged steps (0..1).
    pub fn with_steps(self, fraction: f64) -> Self {
        ExtendedFault {
            step_fraction: fraction,
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.5 mm slot on ball 0 at `position_rad`, striking on a share `p` of its
    /// revolutions drawn from `seed`.
    fn ball_spall(position_rad: f64, p: f64, seed: u64) -> BearingFault {
        BearingFault {
            shape: FaultShape::Ball(BallSpall {
                ball: 0,
                width_m: 0.5e-3,
                depth_m: 1e-3,
                edge_fraction: 0.2,
                exit_edge_fraction: 0.03,
                position_rad,
                footprint: None,
                strike_probability: p,
                strike_seed: seed,
            }),
            onset_s: 0.0,
            growth_per_s: 0.0,
        }
    }

    /// A ball's spall meets the outer race, then the inner, once each per revolution of
    /// the ball: as the ball travels at the cage's speed, the entries alternate between the
    /// races and are 1 / (2 BSF) apart (the SKF 6205: BSF = 2.3568 x shaft). No other ball
    /// sees it.
    #[test]
    fn a_ball_spall_strikes_each_race_once_per_ball_revolution() {
        let g = BearingGeometry::skf_6205();
        let f = ball_spall(0.3, 1.0, 0);
        let shaft_hz = 30.0;
        let cage_rad_s = g.cage_speed_rad_s(2.0 * PI * shaft_hz);
        let bsf_hz = g.orders().bsf * shaft_hz;
        let dt = 1e-7;
        let mut entries: Vec<(f64, bool)> = Vec::new();
        let mut was = false;
        let now = f.at(&g, 0.0, 0.0);
        for k in 0..(0.4 / dt) as usize {
            let t = k as f64 * dt;
            let phi = cage_rad_s * t;
            let on = f.depth(&now, 0, phi) > 0.0;
            if on && !was {
                // which race: the spall faces the outer race in the first half-turn
                let psi = wrap_2pi(now.spin_per_rad * phi - 0.3);
                entries.push((t, psi < PI));
            }
            was = on;
            assert_eq!(f.depth(&now, 1, phi), 0.0, "ball 1 has no spall");
        }
        // 2 x BSF = 141 Hz: 56 entries in 0.4 s
        assert!(entries.len() >= 55, "{}", entries.len());
        for w in entries.windows(2) {
            let gap = w[1].0 - w[0].0;
            // the step of the scan is the only error: 1e-7 s in 7 ms
            assert!(
                (gap - 0.5 / bsf_hz).abs() < 2.0 * dt,
                "{gap} against {}",
                0.5 / bsf_hz
            );
            assert_ne!(w[0].1, w[1].1, "the races alternate");
        }
        // the depth is the ball's own sag over the spall's chord, as for a race spall
        let deepest = (0..10_000)
            .map(|k| {
                f.depth(
                    &now,
                    0,
                    (0.3 + k as f64 * 1e-4 * now.extent_rad) / now.spin_per_rad,
                )
            })
            .fold(0.0, f64::max);
        assert!((deepest - ball_drop_depth_m(g.ball_diameter_m, 0.5e-3)).abs() < 1e-9);
    }

    /// The pit's share of the contact's load against Hertz's pressure in closed form: a pit
    /// far smaller than the ellipse at its centre carries p0 A / Q = 3 A / (2 pi a b) (A =
    /// pi w^2 / 4), to the midpoint rule's error at the disc's edge (~ 48^-1.5 = 0.3 %); a
    /// pit that covers the ellipse carries all of it (the same error on the pressure's
    /// square-root edge); a pit beyond the contact nothing; a pit across the whole track
    /// and b long carries the share of |x| < b/2 of the pressure's marginal along the track,
    /// (3 / 4b)(1 - x^2/b^2): (3/4)(1 - 1/12) = 0.6875.
    #[test]
    fn a_pit_carries_its_share_of_the_contact_load() {
        let e = ContactEllipse {
            half_across_m: 1.25e-3,
            half_along_m: 0.13e-3,
        };
        let w = 2.6e-6;
        let tiny = pit_load_share(e, w, w, 0.0);
        let want = 3.0 * (PI * w * w / 4.0) / (2.0 * PI * 1.25e-3 * 0.13e-3);
        assert!((tiny / want - 1.0).abs() < 5e-3, "{tiny} against {want}");
        let all = pit_load_share(e, 1e-3, 3e-3, 0.0);
        assert!((all - 1.0).abs() < 5e-3, "{all}");
        assert_eq!(pit_load_share(e, 0.1e-3, 0.1e-3, 0.2e-3), 0.0);
        let band = pit_load_share(e, 0.13e-3, 1e-2, 0.0);
        assert!((band - 0.6875).abs() < 5e-3, "{band}");
    }

    /// A 0.178 mm round pit in the 6205's outer-race contact at 1500 N takes a few per cent
    /// of the contact's load, and 1 - (1 - F)^(2/3) of the ball's deflection, as the pit's
    /// edges let it (the entry's ramp, the far edge), and nothing from an unloaded ball.
    #[test]
    fn a_round_pit_takes_its_share_of_the_deflection() {
        let g = BearingGeometry::skf_6205();
        let e = g.contact_ellipse(false, g.max_ball_load_n(1500.0));
        let share = pit_load_share(e, 0.178e-3, 0.178e-3, 0.0);
        assert!(share > 0.02 && share < 0.1, "{share}");
        let fp = Footprint::new(e, 0.178e-3, 0.178e-3);
        assert!((fp.deflection_share - (1.0 - (1.0 - share).powf(2.0 / 3.0))).abs() < 1e-12);
        let f = BearingFault {
            shape: FaultShape::Localized(LocalizedSpall {
                race: Race::Outer,
                width_m: 0.178e-3,
                depth_m: 0.279e-3,
                edge_fraction: 0.2,
                exit_edge_fraction: 0.03,
                position_rad: 1.0,
                footprint: Some(fp),
            }),
            onset_s: 0.0,
            growth_per_s: 0.0,
        };
        let now = f.at(&g, 0.0, 0.0);
        let ext = chord_angle_rad(0.178e-3, g.outer_race_radius_m());
        assert!((now.extent_rad - ext).abs() < 1e-15);
        let at = |u: f64, defl: f64| f.depth_at(&now, 0, 1.0 + u * ext, defl);
        assert!((at(0.5, 20e-6) - fp.deflection_share * 20e-6).abs() < 1e-18);
        assert!((at(0.1, 20e-6) - 0.5 * fp.deflection_share * 20e-6).abs() < 1e-12);
        assert_eq!(f.depth(&now, 0, 1.0 + 0.5 * ext), 0.0);
        assert_eq!(at(0.5, -1e-6), 0.0);
        assert_eq!(at(1.01, 20e-6), 0.0);
        assert_eq!(at(-0.01, 20e-6), 0.0);
    }

    /// A ball's spall strikes on a share p of its revolutions, each revolution drawn apart
    /// from the others: over 20 000 revolutions the share is p within 4 standard deviations
    /// (sqrt(p (1 - p) / n) = 0.0034 for p = 0.35), and so is the share of consecutive
    /// pairs that both strike, p^2 (its deviation 0.0026). Another seed strikes on other
    /// revolutions; p = 1 on every one.
    #[test]
    fn a_ball_spall_strikes_on_its_share_of_the_revolutions() {
        let (n, p) = (20_000i64, 0.35);
        let hits: Vec<bool> = (0..n).map(|k| strikes_on(77, k, p)).collect();
        let share = hits.iter().filter(|&&h| h).count() as f64 / n as f64;
        assert!(
            (share - p).abs() < 4.0 * (p * (1.0 - p) / n as f64).sqrt(),
            "{share}"
        );
        let both = hits.windows(2).filter(|w| w[0] && w[1]).count() as f64 / (n - 1) as f64;
        let p2 = p * p;
        assert!(
            (both - p2).abs() < 4.0 * (p2 * (1.0 - p2) / n as f64).sqrt(),
            "{both}"
        );
        let other: Vec<bool> = (0..n).map(|k| strikes_on(78, k, p)).collect();
        assert_ne!(hits, other);
        assert!((-50..50).all(|k| strikes_on(77, k, 1.0)));
        // in the model: the entries of a spalled ball (outer, inner, outer, ...) come in
        // pairs of one revolution, either both or neither
        let g = BearingGeometry::koyo_1205();
        let f = ball_spall(0.0, p, 77);
        let now = f.at(&g, 0.0, 0.0);
        let turns = 2000;
        let mut struck = 0;
        for k in 0..turns {
            // the middle of the spall against the outer race, then the inner race
            let psi = 2.0 * PI * k as f64 + 0.5 * now.extent_rad;
            let o = f.depth(&now, 0, psi / now.spin_per_rad) > 0.0;
            let i = f.depth(&now, 0, (psi + PI) / now.spin_per_rad) > 0.0;
            assert_eq!(o, i, "revolution {k}");
            assert_eq!(o, strikes_on(77, k as i64, p));
            struck += o as usize;
        }
        let share = struck as f64 / turns as f64;
        assert!((share - p).abs() < 4.0 * (p * (1.0 - p) / turns as f64).sqrt());
    }

    /// `"contact-share"` is the rule's share at the pit's width and the ball load the
    /// bearing is built with, and follows the width; a number is taken as it is.
    #[test]
    fn a_contact_share_strike_probability_is_the_rule_at_the_pits_width() {
        let g = BearingGeometry::skf_6205();
        let load_n = 111.0;
        let of = |p: StrikeProbability, w: f64| {
            let f = FaultSection {
                kind: FaultKind::BallLocalized,
                spall_width_m: w,
                spall_shape: SpallShape::RoundPit,
                ball_strike_probability: p,
                ..crate::config::RigConfig::default().fault
            };
            match BearingFault::from_config(&f, &g, 5, load_n).map(|b| b.shape) {
                Some(FaultShape::Ball(s)) => s.strike_probability,
                other => panic!("not a ball spall: {other:?}"),
            }
        };
        let (small, large) = (0.178e-3, 0.533e-3);
        for w in [small, large] {
            let got = of(StrikeProbability::ContactShare, w);
            assert_eq!(got, g.ball_strike_share(load_n, w));
        }
        assert!(
            of(StrikeProbability::ContactShare, large) > of(StrikeProbability::ContactShare, small)
        );
        assert_eq!(of(StrikeProbability::Share(0.4), large), 0.4);
    }

    #[test]
    fn floor_i64_is_the_library_floor_cast() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_999,
            -2.000_000_001,
            1e15 + 0.5,
            -1e15 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        xs.extend((0..2000).map(|i| (i as f64 - 1000.0) * 0.123_456_7));
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn an_edge_fraction_of_zero_is_a_true_step() {
        // full depth right inside the entry edge, and none right outside it
        assert_eq!(ramp_profile(0.0, 0.0, 0.03), 1.0);
        assert_eq!(ramp_profile(1e-12, 0.0, 0.03), 1.0);
        assert_eq!(ramp_profile(-1e-12, 0.0, 0.03), 0.0);
        // and at the exit edge likewise
        assert_eq!(ramp_profile(1.0, 0.2, 0.0), 1.0);
        assert_eq!(ramp_profile(1.0 + 1e-12, 0.2, 0.0), 0.0);
        // a smooth edge starts at zero
        assert!(ramp_profile(1e-6, 0.2, 0.0) < 1e-9);
    }

    #[test]
    fn the_half_cosine_step_is_the_librarys_cosine_to_rounding() {
        // 0.5 (1 - cos(pi w)) carries the rounding of its terms, a few 1e-17; the series'
        // truncation is below that
        let mut worst: f64 = 0.0;
        for i in 0..=10_000 {
            let w = i as f64 / 10_000.0;
            let exact = 0.5 * (1.0 - (PI * w).cos());
            worst = worst.max((half_cosine_step(w) - exact).abs());
        }
        assert!(worst < 4e-16, "largest difference {worst}");
        assert!(half_cosine_step(0.0).abs() < 1e-16);
        assert!((half_cosine_step(1.0) - 1.0).abs() < 1e-16);
    }

    #[test]
    fn ball_drop_is_geometric() {
        // 7.144 mm ball into a 0.8 mm slot: r - sqrt(r^2 - 0.4^2) = 22.4 um
        let h = ball_drop_depth_m(7.144e-3, 0.8e-3);
        assert!((h - 22.43e-6).abs() < 0.05e-6, "{h}");
    }

    #[test]
    fn spall_profile_enters_and_leaves_gradually() {
        let g = BearingGeometry::koyo_1205();
        let f = BearingFault {
            shape: FaultShape::Localized(LocalizedSpall {
                race: Race::Outer,
                width_m: 0.8e-3,
                depth_m: 0.6e-3,
                edge_fraction: 0.2,
                exit_edge_fraction: 0.2,
                position_rad: 1.0,
                footprint: None,
            }),
            onset_s: 0.0,
            growth_per_s: 0.0,
        };
        let now = f.at(&g, 0.0, 0.0);
        let ext = chord_angle_rad(0.8e-3, g.outer_race_radius_m());
        assert_eq!(f.depth(&now, 0, 1.0 - 1e-6), 0.0);
        assert!(f.depth(&now, 0, 1.0 + 0.01 * ext) < 0.05 * 22.4e-6);
        assert!(
            (f.depth(&now, 0, 1.0 + 0.5 * ext) - ball_drop_depth_m(g.ball_diameter_m, 0.8e-3))
                .abs()
                < 1e-12
        );
        assert_eq!(f.depth(&now, 0, 1.0 + 1.01 * ext), 0.0);
        // before onset nothing
        let late = BearingFault {
            onset_s: 1.0,
            ..f.clone()
        };
        assert_eq!(late.depth(&late.at(&g, 0.5, 0.0), 0, 1.0 + 0.5 * ext), 0.0);
    }

    #[test]
    fn inner_spall_turns_with_the_shaft() {
        let g = BearingGeometry::koyo_1205();
        let f = BearingFault {
            shape: FaultShape::Localized(LocalizedSpall {
                race: Race::Inner,
                width_m: 0.8e-3,
                depth_m: 0.6e-3,
                edge_fraction: 0.2,
                exit_edge_fraction: 0.02,
                position_rad: 0.0,
                footprint: None,
            }),
            onset_s: 0.0,
            growth_per_s: 0.0,
        };
        let ext = chord_angle_rad(0.8e-3, g.inner_race_radius_m());
        let now = f.at(&g, 0.0, 2.0);
        assert!(f.depth(&now, 0, 2.0 + 0.5 * ext) > 0.0);
        assert_eq!(f.depth(&now, 0, 0.5 * ext), 0.0);
    }

    #[test]
    fn roughness_has_the_set_rms_and_no_content_above_the_cutoff() {
        let g = BearingGeometry::koyo_1205();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let e = ExtendedFault::generate(&g, 2.0 * PI / 3.0, 50e-6, 0.25, 0.0, 15e-6, &mut rng);
        let n = e.roughness_m.len();
        let rms = (e.roughness_m.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        assert!((rms - 15e-6).abs() < 1e-9);
        // wavelength of eq. (8): pi sqrt(2 * 15 um * 7.144 mm) = 1.454 mm
        assert!((e.wavelength_m - 1.4539e-3).abs() < 1e-6);
        let mut buf: Vec<Complex<f64>> = e
            .roughness_m
            .iter()
            .map(|&x| Complex::new(x, 0.0))
            .collect();
        FftPlanner::new().plan_fft_forward(n).process(&mut buf);
        let circ = 2.0 * PI * g.inner_race_radius_m();
        let above: f64 = buf
            .iter()
            .enumerate()
            .filter(|(k, _)| (*k.min(&(n - *k)) as f64) / circ > 1.01 / e.wavelength_m)
            .map(|(_, c)| c.norm_sqr())
            .sum();
        assert!(above < 1e-20, "energy above cutoff {above}");
        // another seed, another surface
        let mut rng2 = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let e2 = ExtendedFault::generate(&g, 2.0 * PI / 3.0, 50e-6, 0.25, 0.0, 15e-6, &mut rng2);
        assert_ne!(e.roughness_m, e2.roughness_m);
    }

    #[test]
    fn a_stepped_floor_is_flat_over_each_cell_and_steps_sharply_between_them() {
        let g = BearingGeometry::koyo_1205();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let smooth = ExtendedFault::generate(&g, 2.0 * PI, 40e-6, 0.25, 0.0, 10e-6, &mut rng);
        let r = smooth.roughness_m.clone();
        let n = r.len();
        let cell = STEP_CELL_POINTS as f64;
        assert_eq!(n % STEP_CELL_POINTS, 0, "cells tile the race");
        // flat at the cell's own height up to its edge, the next one's at the boundary
        for c in [0usize, 7, n / STEP_CELL_POINTS - 1] {
            let x0 = c as f64 * cell;
            for u in [0.0, 0.3, 0.89] {
                assert_eq!(
                    stepped_roughness(&r, x0 + u * cell),
                    r[c * STEP_CELL_POINTS]
                );
            }
            let next = r[((c + 1) * STEP_CELL_POINTS) % n];
            let end = stepped_roughness(&r, x0 + cell * (1.0 - 1e-9));
            assert!((end - next).abs() < 1e-9 * 10e-6, "{c}: {end} vs {next}");
        }
        // the steps: over a tenth of a cell (0.8 grid points) instead of the smooth
        // roughness's 16 points per wavelength, so the steepest slope (per grid point) is
        // several times the smooth floor's; half a cosine over 0.8 points peaks at
        // pi / 2 / 0.8 ~ 2 times the height difference
        let slope = |f: &dyn Fn(f64) -> f64| {
            (0..n * 10)
                .map(|k| k as f64 / 10.0)
                .map(|x| (f((x + 0.05).min(n as f64 - 1e-9)) - f(x)).abs() / 0.05)
                .fold(0.0, f64::max)
        };
        let smooth_at = |x: f64| {
            let i = x as usize;
            let t = x - i as f64;
            r[i] * (1.0 - t) + r[(i + 1) % n] * t
        };
        let (s_smooth, s_step) = (slope(&smooth_at), slope(&|x| stepped_roughness(&r, x)));
        assert!(s_step > 4.0 * s_smooth, "{s_step} vs {s_smooth}");
        // in the cavity's flat middle the floor is the smooth roughness moved by the fraction
        let stepped = smooth.clone().with_steps(0.25);
        let f = |e: ExtendedFault| BearingFault {
            shape: FaultShape::Extended(e),
            onset_s: 0.0,
            growth_per_s: 0.0,
        };
        let (fs, fx) = (f(smooth), f(stepped));
        let (ns, nx) = (fs.at(&g, 0.0, 0.0), fx.at(&g, 0.0, 0.0));
        for k in 0..200 {
            let phi = PI * (0.9 + 0.001 * k as f64);
            let x = phi / (2.0 * PI) * n as f64;
            let want = 40e-6 + smooth_at(x) + 0.25 * (stepped_roughness(&r, x) - smooth_at(x));
            assert!((fx.depth(&nx, 0, phi) - want.max(0.0)).abs() < 1e-15);
            assert!((fs.depth(&ns, 0, phi) - (40e-6 + smooth_at(x)).max(0.0)).abs() < 1e-15);
        }
    }
}
