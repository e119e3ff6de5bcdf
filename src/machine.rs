//! A machine description: what the diagnosis needs to know of a machine, and nothing of how
//! to simulate it. Its shafts (the first is the reference shaft, whose speed the tacho or the
//! declared speed gives) and their speed ratios, its bearings (geometry, or defect orders
//! straight from a catalogue, on a shaft), a gear pair if it has one, and its sensors (which
//! bearing housing each sits on).
//!
//! The simulator writes the description its configuration implies ([`Machine::of_config`]);
//! `rigsim import --machine FILE` writes the one a file gives. Both travel in
//! `RigState.machine_toml`, and `diagnose` / `diag` read it from there.
//!
//! ```
//! let m = rigsim::machine::Machine::from_toml(r#"
//! name = "a motor"
//! speed_range_hz = [10.0, 30.0]
//! [[shaft]]
//! name = "motor"
//! speed_ratio = 1.0
//! [[bearing]]
//! name = "drive_end"
//! shaft = "motor"
//! bpfo_order = 3.5848
//! bpfi_order = 5.4152
//! ftf_order = 0.39828
//! ball_spin_order = 2.3568
//! [[sensor]]
//! name = "de"
//! bearing = "drive_end"
//! "#).expect("a complete description");
//! assert!(m.gears().is_none()); // no gears: no gear checks
//! assert!((m.bearing_orders(0).bpfi - 5.4152).abs() < 1e-9);
//! ```

use crate::config::{Preset, RigConfig, SensorLocation};
use crate::rig::{BearingGeometry, BearingOrders};
use serde::{Deserialize, Serialize};

/// A description that cannot be used, naming the field and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MachineError {
    #[error("machine description: {0}")]
    Toml(String),
    #[error("machine description: `{field}` = {value}: {rule}")]
    Field {
        field: String,
        value: String,
        rule: String,
    },
}

fn field(
    field: impl Into<String>,
    value: impl std::fmt::Display,
    rule: impl Into<String>,
) -> MachineError {
    MachineError::Field {
        field: field.into(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

/// A shaft. Its speed is `speed_ratio` times the reference shaft's (the first shaft's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    pub name: String,
    pub speed_ratio: f64,
    /// teeth of the gear this shaft carries (none: no gear on it)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear_teeth: Option<u32>,
}

/// A rolling-element bearing with a turning inner race and a fixed outer race: its geometry,
/// its defect orders (multiples of its own shaft's speed), or both (then they must agree).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineBearing {
    pub name: String,
    /// the shaft whose speed turns its inner race
    pub shaft: String,
    /// what it is (type, maker) and where its numbers come from
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub source: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub balls: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_diameter_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_diameter_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ftf_order: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bpfo_order: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bpfi_order: Option<f64>,
    /// the ball's spin, (D/2d)(1 - (d cos a / D)^2): a ball defect strikes at twice this
    /// (the CWRU tables' "BSF" column is that twice)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_spin_order: Option<f64>,
}

/// An accelerometer: its name (the topic `accel/<name>`) and the bearing whose housing
/// carries it (none: the casing or a base plate; it is then read for the first bearing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSensor {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bearing: Option<String>,
    /// `rigsim import` gives a recorded channel this sensor when the channel's name holds
    /// one of these texts (CWRU's `X105_DE_time` holds `_DE_`)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub channel_contains: Vec<String>,
}

/// A machine as the diagnosis sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    pub name: String,
    /// where the description's numbers come from
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub source: String,
    /// the reference shaft's speeds the machine runs at, Hz: a measured or declared speed
    /// outside is refused, and a speed estimated from the spectrum is looked for inside
    pub speed_range_hz: [f64; 2],
    #[serde(rename = "shaft")]
    pub shafts: Vec<Shaft>,
    #[serde(rename = "bearing")]
    pub bearings: Vec<MachineBearing>,
    #[serde(rename = "sensor", default)]
    pub sensors: Vec<MachineSensor>,
}

/// Relative disagreement allowed between a bearing's geometry and its catalogue orders:
/// catalogues round to 4-5 digits and nominal diameters to 0.01 mm.
const ORDERS_AGREE: f64 = 0.01;

impl Machine {
    /// Parses and checks a description.
    pub fn from_toml(text: &str) -> Result<Machine, MachineError> {
        let m: Machine = toml::from_str(text).map_err(|e| MachineError::Toml(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    /// Reads and checks a description file.
    pub fn from_file(path: &std::path::Path) -> Result<Machine, MachineError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| MachineError::Toml(format!("cannot read {}: {e}", path.display())))?;
        Machine::from_toml(&text).map_err(|e| match e {
            MachineError::Toml(t) => MachineError::Toml(format!("{}: {t}", path.display())),
            other => other,
        })
    }

    /// The description as TOML (what `RigState.machine_toml` carries).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Every rule; the first broken one is the error.
    pub fn validate(&self) -> Result<(), MachineError> {
        self.check_speed_range()?;
        self.check_shafts()?;
        self.check_gear_pair()?;
        self.check_bearings()?;
        self.check_sensors()
    }

    /// The speed range is a positive interval in Hz.
    fn check_speed_range(&self) -> Result<(), MachineError> {
        let [lo, hi] = self.speed_range_hz;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(field(
                "speed_range_hz",
                format!("[{lo}, {hi}]"),
                "must be [low, high] in Hz with 0 < low < high",
            ));
        }
        Ok(())
    }

    /// At least one shaft, the first the reference (ratio 1); each with a positive ratio,
    /// its own name and a plausible tooth count.
    fn check_shafts(&self) -> Result<(), MachineError> {
        let Some(reference) = self.shafts.first() else {
            return Err(field(
                "shaft",
                "[]",
                "at least one [[shaft]] (the first is the reference shaft)",
            ));
        };
        if reference.speed_ratio != 1.0 {
            return Err(field(
                "shaft[0].speed_ratio",
                reference.speed_ratio,
                "the first shaft is the reference shaft (its speed is the measured one): its ratio is 1",
            ));
        }
        for (k, s) in self.shafts.iter().enumerate() {
            if !(s.speed_ratio.is_finite() && s.speed_ratio > 0.0) {
                return Err(field(
                    format!("shaft[{k}].speed_ratio"),
                    s.speed_ratio,
                    "must be a positive number",
                ));
            }
            check_name(&format!("shaft[{k}].name"), &s.name)?;
            if self.shafts[..k].iter().any(|o| o.name == s.name) {
                return Err(field(
                    format!("shaft[{k}].name"),
                    &s.name,
                    "shaft names must differ",
                ));
            }
            if let Some(t) = s.gear_teeth
                && !(5..=1000).contains(&t)
            {
                return Err(field(
                    format!("shaft[{k}].gear_teeth"),
                    t,
                    "must be 5 to 1000",
                ));
            }
        }
        Ok(())
    }

    /// None or one gear pair, whose ratios agree with their teeth and whose first shaft is
    /// the reference.
    fn check_gear_pair(&self) -> Result<(), MachineError> {
        let geared: Vec<&Shaft> = self
            .shafts
            .iter()
            .filter(|s| s.gear_teeth.is_some())
            .collect();
        match geared.as_slice() {
            [] => {}
            [a, b] => {
                let (ta, tb) = (
                    a.gear_teeth.unwrap_or(1) as f64,
                    b.gear_teeth.unwrap_or(1) as f64,
                );
                // meshing gears turn inversely to their teeth
                let want = a.speed_ratio * ta / tb;
                if (b.speed_ratio - want).abs() > 1e-6 * want {
                    return Err(field(
                        format!("shaft `{}`.speed_ratio", b.name),
                        b.speed_ratio,
                        format!(
                            "meshing with `{}` ({} teeth against {}) it turns at {want:.6} of the reference",
                            a.name, ta, tb
                        ),
                    ));
                }
                if a.speed_ratio != 1.0 {
                    return Err(field(
                        format!("shaft `{}`.gear_teeth", a.name),
                        ta,
                        "the gear pair's first shaft must be the reference shaft (the synchronous averages are taken from its speed)",
                    ));
                }
            }
            more => {
                return Err(field(
                    "shaft[].gear_teeth",
                    more.len(),
                    "one gear pair (two shafts with gear_teeth) or none is supported",
                ));
            }
        }
        Ok(())
    }

    /// At least one bearing, each with its own name, on a described shaft, with orders that
    /// can be worked out.
    fn check_bearings(&self) -> Result<(), MachineError> {
        if self.bearings.is_empty() {
            return Err(field("bearing", "[]", "at least one [[bearing]] to watch"));
        }
        for (k, b) in self.bearings.iter().enumerate() {
            check_name(&format!("bearing[{k}].name"), &b.name)?;
            if self.bearings[..k].iter().any(|o| o.name == b.name) {
                return Err(field(
                    format!("bearing[{k}].name"),
                    &b.name,
                    "bearing names must differ",
                ));
            }
            if !self.shafts.iter().any(|s| s.name == b.shaft) {
                return Err(field(
                    format!("bearing `{}`.shaft", b.name),
                    &b.shaft,
                    format!("must name a [[shaft]] ({})", self.shaft_names()),
                ));
            }
            b.own_orders().map_err(|e| match e {
                MachineError::Field {
                    field: f,
                    value,
                    rule,
                } => MachineError::Field {
                    field: format!("bearing `{}`.{f}", b.name),
                    value,
                    rule,
                },
                other => other,
            })?;
        }
        Ok(())
    }

    /// Each sensor with a valid name of its own, a described bearing if it names one, and
    /// no empty channel pattern.
    fn check_sensors(&self) -> Result<(), MachineError> {
        for (k, s) in self.sensors.iter().enumerate() {
            if !crate::config::is_sensor_name(&s.name) {
                return Err(field(
                    format!("sensor[{k}].name"),
                    &s.name,
                    crate::config::SENSOR_NAME_RULE,
                ));
            }
            if self.sensors[..k].iter().any(|o| o.name == s.name) {
                return Err(field(
                    format!("sensor[{k}].name"),
                    &s.name,
                    "sensor names must differ",
                ));
            }
            if let Some(b) = &s.bearing
                && !self.bearings.iter().any(|o| &o.name == b)
            {
                return Err(field(
                    format!("sensor `{}`.bearing", s.name),
                    b,
                    format!("must name a [[bearing]] ({})", self.bearing_names()),
                ));
            }
            if s.channel_contains.iter().any(|c| c.is_empty()) {
                return Err(field(
                    format!("sensor `{}`.channel_contains", s.name),
                    "\"\"",
                    "an empty text matches every channel",
                ));
            }
        }
        Ok(())
    }

    fn shaft_names(&self) -> String {
        self.shafts
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn bearing_names(&self) -> String {
        self.bearings
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Bearing `k`'s defect orders as multiples of the reference shaft's speed (its own
    /// shaft's ratio applied). `k` must be a bearing of a validated description.
    pub fn bearing_orders(&self, k: usize) -> BearingOrders {
        let Some(b) = self.bearings.get(k) else {
            return BearingOrders {
                ftf: 0.0,
                bpfo: 0.0,
                bpfi: 0.0,
                bsf: 0.0,
            };
        };
        let r = self
            .shafts
            .iter()
            .find(|s| s.name == b.shaft)
            .map_or(1.0, |s| s.speed_ratio);
        let o = b.own_orders().unwrap_or(BearingOrders {
            ftf: 0.0,
            bpfo: 0.0,
            bpfi: 0.0,
            bsf: 0.0,
        });
        BearingOrders {
            ftf: o.ftf * r,
            bpfo: o.bpfo * r,
            bpfi: o.bpfi * r,
            bsf: o.bsf * r,
        }
    }

    /// The index of the bearing named `name`.
    pub fn bearing_index(&self, name: &str) -> Option<usize> {
        self.bearings.iter().position(|b| b.name == name)
    }

    /// The bearing a sensor is read for: the one under it, else the first.
    pub fn sensor_bearing(&self, sensor: &str) -> usize {
        self.sensors
            .iter()
            .find(|s| s.name == sensor)
            .and_then(|s| s.bearing.as_deref())
            .and_then(|b| self.bearing_index(b))
            .unwrap_or(0)
    }

    /// The sensor named `name`.
    pub fn sensor(&self, name: &str) -> Option<&MachineSensor> {
        self.sensors.iter().find(|s| s.name == name)
    }

    /// The gear pair (the reference shaft's teeth first); None: no gears, no gear checks.
    pub fn gears(&self) -> Option<GearTeeth> {
        let mut g = self.shafts.iter().filter_map(|s| s.gear_teeth);
        Some(GearTeeth {
            pinion: g.next()?,
            gear: g.next()?,
        })
    }

    /// The description a simulator configuration implies: the UNSW gearbox (input and
    /// output shafts, bearings 0-1 on the input, 2-3 on the output, the 32:32 pair) or the
    /// bearing bench (one shaft, one bearing, no gears), with the configured sensors.
    pub fn of_config(cfg: &RigConfig) -> Machine {
        let b = &cfg.bearing;
        let bearing = |k: usize, shaft: &str| MachineBearing {
            name: format!("bearing{k}"),
            shaft: shaft.into(),
            source: String::new(),
            balls: Some(b.balls),
            ball_diameter_m: Some(b.ball_diameter_m),
            pitch_diameter_m: Some(b.pitch_diameter_m),
            contact_angle_deg: Some(b.contact_angle_deg),
            ftf_order: None,
            bpfo_order: None,
            bpfi_order: None,
            ball_spin_order: None,
        };
        let (name, shafts, bearings) = match cfg.rig.preset {
            Preset::Gearbox => (
                "UNSW single-stage spur gearbox (simulated)",
                vec![
                    Shaft {
                        name: "input".into(),
                        speed_ratio: 1.0,
                        gear_teeth: Some(cfg.gear.pinion_teeth),
                    },
                    Shaft {
                        name: "output".into(),
                        speed_ratio: cfg.gear.pinion_teeth as f64 / cfg.gear.gear_teeth as f64,
                        gear_teeth: Some(cfg.gear.gear_teeth),
                    },
                ],
                vec![
                    bearing(0, "input"),
                    bearing(1, "input"),
                    bearing(2, "output"),
                    bearing(3, "output"),
                ],
            ),
            Preset::BearingBench => (
                "bearing bench (simulated)",
                vec![Shaft {
                    name: "shaft".into(),
                    speed_ratio: 1.0,
                    gear_teeth: None,
                }],
                vec![bearing(0, "shaft")],
            ),
        };
        let sensors = cfg
            .sensors()
            .into_iter()
            .map(|s| MachineSensor {
                bearing: match s.location {
                    SensorLocation::Bearing(k) => Some(format!("bearing{k}")),
                    SensorLocation::Casing => None,
                },
                name: s.name,
                channel_contains: Vec::new(),
            })
            .collect();
        Machine {
            name: name.into(),
            source: "the simulator's configuration".into(),
            speed_range_hz: [
                crate::config::SPEED_RANGE_HZ.0,
                crate::config::SPEED_RANGE_HZ.1,
            ],
            shafts,
            bearings,
            sensors,
        }
    }
}

fn check_name(what: &str, name: &str) -> Result<(), MachineError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(field(what, name, "1-64 letters, digits, '_' or '-'"))
    }
}

/// The catalogue's defect-order fields, in the order of [`BearingOrders`]' fields.
const ORDER_NAMES: [&str; 4] = ["ftf_order", "bpfo_order", "bpfi_order", "ball_spin_order"];

impl MachineBearing {
    /// The orders as multiples of its own shaft's speed: from the geometry, the catalogue
    /// orders, or both when they agree. Errors name the field (without the bearing).
    pub fn own_orders(&self) -> Result<BearingOrders, MachineError> {
        match (self.geometry_orders()?, self.catalogue_orders()?) {
            (None, None) => Err(field(
                "balls",
                "missing",
                "give the geometry (balls, ball_diameter_m, pitch_diameter_m, contact_angle_deg) or the four defect orders",
            )),
            (Some(g), None) => Ok(g),
            (None, Some(o)) => Ok(o),
            (Some(g), Some(o)) => orders_agree(&g, &o).map(|()| o),
        }
    }

    /// The orders from the geometry, when any of it is given (then all but the contact
    /// angle must be, each in its range); `None` without a geometry.
    fn geometry_orders(&self) -> Result<Option<BearingOrders>, MachineError> {
        let geo = [
            self.balls.map(|_| ()),
            self.ball_diameter_m.map(|_| ()),
            self.pitch_diameter_m.map(|_| ()),
        ];
        let any_geo = geo.iter().any(Option::is_some) || self.contact_angle_deg.is_some();
        if !any_geo {
            return Ok(None);
        }
        let (Some(z), Some(d), Some(p)) = (self.balls, self.ball_diameter_m, self.pitch_diameter_m)
        else {
            let missing = [
                ("balls", geo[0]),
                ("ball_diameter_m", geo[1]),
                ("pitch_diameter_m", geo[2]),
            ]
            .iter()
            .filter(|(_, v)| v.is_none())
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ");
            return Err(field(
                missing,
                "missing",
                "a geometry needs balls, ball_diameter_m and pitch_diameter_m (contact_angle_deg defaults to 0)",
            ));
        };
        let a = self.contact_angle_deg.unwrap_or(0.0);
        if !(3..=64).contains(&z) {
            return Err(field("balls", z, "must be 3 to 64"));
        }
        if !(d.is_finite() && d > 0.0 && d < 1.0) {
            return Err(field(
                "ball_diameter_m",
                d,
                "must be a diameter in metres, 0 to 1",
            ));
        }
        if !(p.is_finite() && p > d && p < 10.0) {
            return Err(field(
                "pitch_diameter_m",
                p,
                "must be in metres and larger than the ball diameter",
            ));
        }
        if !(a.is_finite() && (0.0..60.0).contains(&a)) {
            return Err(field("contact_angle_deg", a, "must be 0 to 60 degrees"));
        }
        Ok(Some(
            BearingGeometry {
                balls: z,
                ball_diameter_m: d,
                pitch_diameter_m: p,
                contact_angle_rad: a.to_radians(),
            }
            .orders(),
        ))
    }

    /// The catalogue's four defect orders, all or none of them given; `None` when none is.
    fn catalogue_orders(&self) -> Result<Option<BearingOrders>, MachineError> {
        let ord = [
            self.ftf_order,
            self.bpfo_order,
            self.bpfi_order,
            self.ball_spin_order,
        ];
        let given = ord.iter().filter(|o| o.is_some()).count();
        match given {
            0 => Ok(None),
            4 => {
                for (n, o) in ORDER_NAMES.iter().zip(ord) {
                    let o = o.unwrap_or(0.0);
                    if !(o.is_finite() && o > 0.0 && o < 100.0) {
                        return Err(field(
                            *n,
                            o,
                            "must be a positive multiple of the shaft speed, under 100",
                        ));
                    }
                }
                Ok(Some(BearingOrders {
                    ftf: ord[0].unwrap_or(0.0),
                    bpfo: ord[1].unwrap_or(0.0),
                    bpfi: ord[2].unwrap_or(0.0),
                    bsf: ord[3].unwrap_or(0.0),
                }))
            }
            _ => {
                let missing = ORDER_NAMES
                    .iter()
                    .zip(ord)
                    .filter(|(_, o)| o.is_none())
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ");
                Err(field(
                    missing,
                    "missing",
                    "defect orders need all four: ftf_order, bpfo_order, bpfi_order, ball_spin_order",
                ))
            }
        }
    }
}

/// Geometry orders `g` and catalogue orders `o` given both: each pair within
/// [`ORDERS_AGREE`], else the first that is not names the catalogue field.
fn orders_agree(g: &BearingOrders, o: &BearingOrders) -> Result<(), MachineError> {
    for (n, (a, b)) in ORDER_NAMES.iter().zip([
        (g.ftf, o.ftf),
        (g.bpfo, o.bpfo),
        (g.bpfi, o.bpfi),
        (g.bsf, o.bsf),
    ]) {
        if (a - b).abs() > ORDERS_AGREE * a {
            return Err(field(
                *n,
                b,
                format!(
                    "the geometry gives {a:.4}: the two disagree by more than 1 % (is a \"BSF\" column twice the ball spin?)"
                ),
            ));
        }
    }
    Ok(())
}

/// Tooth counts of the pinion (on the tacho's shaft) and the gear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct GearTeeth {
    pub pinion: u32,
    pub gear: u32,
}

impl GearTeeth {
    /// The UNSW rig's 32:32 spur pair: assumed for a recording without a rig state.
    pub const UNSW: GearTeeth = GearTeeth {
        pinion: 32,
        gear: 32,
    };

    /// The gears of a configuration (None on the bearing bench).
    pub fn of(cfg: &crate::config::RigConfig) -> Option<GearTeeth> {
        (cfg.rig.preset == crate::config::Preset::Gearbox).then_some(GearTeeth {
            pinion: cfg.gear.pinion_teeth,
            gear: cfg.gear.gear_teeth,
        })
    }

    /// True when the two shafts turn at different speeds, so that a tooth fault's shaft
    /// can be told from the synchronous averages.
    pub fn shafts_differ(&self) -> bool {
        self.pinion != self.gear
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Machine {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("machines")
            .join(name);
        match Machine::from_file(&path) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn the_shipped_unsw_description_is_the_default_configs() {
        let cfg = RigConfig::default();
        let of = Machine::of_config(&cfg);
        let file = shipped("unsw-gearbox.toml");
        assert_eq!(file.gears(), of.gears());
        assert_eq!(file.bearings.len(), 4);
        for k in 0..4 {
            let (a, b) = (file.bearing_orders(k), of.bearing_orders(k));
            // the file gives the geometry's numbers to 5 digits
            assert!((a.bpfi - b.bpfi).abs() < 1e-4 * b.bpfi, "{a:?} {b:?}");
            assert!((a.bpfo - b.bpfo).abs() < 1e-4 * b.bpfo, "{a:?} {b:?}");
        }
        // BPFI = 7.12 x shaft speed is the paper's figure for the Koyo 1205
        assert!((of.bearing_orders(1).bpfi - 7.12).abs() < 0.01);
        assert_eq!(Machine::from_toml(&of.to_toml()), Ok(of));
    }

    #[test]
    fn the_shipped_cwru_descriptions_give_the_published_orders() {
        // CWRU's tables: drive end BPFI 5.4152, BPFO 3.5848, FTF 0.39828, "BSF" 4.7135
        // (twice the ball spin); fan end 4.9469, 3.0530, 0.3817, 3.9874
        for (file, bpfi, bpfo, ftf, bsf2) in [
            ("cwru-drive-end.toml", 5.4152, 3.5848, 0.39828, 4.7135),
            ("cwru-fan-end.toml", 4.9469, 3.0530, 0.3817, 3.9874),
        ] {
            let m = shipped(file);
            let o = m.bearing_orders(0);
            for (got, want) in [
                (o.bpfi, bpfi),
                (o.bpfo, bpfo),
                (o.ftf, ftf),
                (2.0 * o.bsf, bsf2),
            ] {
                assert!((got - want).abs() < 2e-4 * want, "{file}: {o:?}");
            }
            assert!(m.gears().is_none(), "{file}: a motor bench has no gears");
            assert!(
                m.sensors
                    .iter()
                    .any(|s| s.channel_contains.iter().any(|c| c == "_DE_"))
            );
        }
    }

    #[test]
    fn a_partial_or_inconsistent_description_names_the_field() {
        let base = r#"
name = "m"
speed_range_hz = [5.0, 50.0]
[[shaft]]
name = "s"
speed_ratio = 1.0
[[bearing]]
name = "b"
shaft = "s"
balls = 9
ball_diameter_m = 7.94e-3
pitch_diameter_m = 39.04e-3
"#;
        assert!(Machine::from_toml(base).is_ok());
        let cases = [
            (base.replace("balls = 9\n", ""), "balls"),
            (
                base.replace("shaft = \"s\"", "shaft = \"t\""),
                "bearing `b`.shaft",
            ),
            (base.replace("[5.0, 50.0]", "[50.0, 5.0]"), "speed_range_hz"),
            (
                base.replace("speed_ratio = 1.0", "speed_ratio = 2.0"),
                "shaft[0].speed_ratio",
            ),
            (base.to_string() + "bpfi_order = 5.4\n", "ftf_order"),
            (
                base.to_string()
                    + "ftf_order = 0.398\nbpfo_order = 3.585\nbpfi_order = 5.415\nball_spin_order = 4.7135\n",
                "ball_spin_order",
            ),
            (
                base.to_string() + "[[sensor]]\nname = \"DE\"\n",
                "sensor[0].name",
            ),
            (
                base.to_string() + "[[sensor]]\nname = \"de\"\nbearing = \"x\"\n",
                "sensor `de`.bearing",
            ),
            (
                base.replace(
                    "name = \"s\"\nspeed_ratio = 1.0",
                    "name = \"s\"\nspeed_ratio = 1.0\ngear_teeth = 20",
                ),
                "gear_teeth",
            ),
            (
                base.replace("balls = 9", "balls = 9\nwidth_m = 0.1"),
                "unknown field",
            ),
        ];
        for (text, needle) in cases {
            match Machine::from_toml(&text) {
                Ok(_) => panic!("accepted without {needle}:\n{text}"),
                Err(e) => assert!(e.to_string().contains(needle), "{needle}: {e}"),
            }
        }
    }

    #[test]
    fn a_bearing_on_a_slower_shaft_has_its_orders_scaled_and_the_pair_is_checked() {
        let text = r#"
name = "m"
speed_range_hz = [5.0, 50.0]
[[shaft]]
name = "in"
speed_ratio = 1.0
gear_teeth = 20
[[shaft]]
name = "out"
speed_ratio = 0.5
gear_teeth = 40
[[bearing]]
name = "b"
shaft = "out"
ftf_order = 0.4
bpfo_order = 3.6
bpfi_order = 5.4
ball_spin_order = 2.4
"#;
        let m = match Machine::from_toml(text) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(
            m.gears(),
            Some(GearTeeth {
                pinion: 20,
                gear: 40
            })
        );
        assert!((m.bearing_orders(0).bpfi - 2.7).abs() < 1e-12);
        let wrong = text.replace("speed_ratio = 0.5", "speed_ratio = 0.4");
        match Machine::from_toml(&wrong) {
            Ok(_) => panic!("a 20:40 pair at 0.4 accepted"),
            Err(e) => assert!(e.to_string().contains("0.500000"), "{e}"),
        }
    }
}
