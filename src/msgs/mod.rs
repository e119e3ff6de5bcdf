//! Rust mirrors of the `rigsim_msgs` interface package (`msgs/rigsim_msgs/msg/*.msg`), their
//! CDR encoding (the bytes ROS 2 puts on the wire) and the rosbag2 `ros2msg` schema text.
//!
//! Field order and types follow the `.msg` files exactly: CDR carries no field names. The
//! definitions are embedded from the package, so the schema in a bag is the package's text;
//! a test decodes encoded messages with a decoder driven only by that text.

pub mod stock;
pub mod type_hash;

use byteorder::LittleEndian;
use serde::{Deserialize, Serialize, de::DeserializeOwned};

pub const ACCEL_BLOCK_MSG: &str = include_str!("../../msgs/rigsim_msgs/msg/AccelBlock.msg");
pub const TACHO_BLOCK_MSG: &str = include_str!("../../msgs/rigsim_msgs/msg/TachoBlock.msg");
pub const RIG_STATE_MSG: &str = include_str!("../../msgs/rigsim_msgs/msg/RigState.msg");
pub const SPECTRAL_SLICE_MSG: &str = include_str!("../../msgs/rigsim_msgs/msg/SpectralSlice.msg");
pub const BEARING_ALARM_MSG: &str = include_str!("../../msgs/rigsim_msgs/msg/BearingAlarm.msg");
/// `diagnostic_msgs/DiagnosticArray` and its parts.
pub const DIAGNOSTIC_ARRAY_MSG: &str = "std_msgs/Header header\nDiagnosticStatus[] status\n";
pub const DIAGNOSTIC_STATUS_MSG: &str = "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n";
pub const KEY_VALUE_MSG: &str = "string key\nstring value\n";
/// `rosgraph_msgs/Clock`.
pub const CLOCK_MSG: &str = "builtin_interfaces/Time clock\n";
/// `std_msgs/Header` (ROS 2 Humble and later).
pub const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
/// `builtin_interfaces/Time`.
pub const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";

/// builtin_interfaces/Time
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    pub fn from_nanos(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    pub fn to_nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// std_msgs/Header
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// rigsim_msgs/AccelBlock
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct AccelBlock {
    pub header: Header,
    pub first_sample_index: u64,
    pub sample_rate_hz: f64,
    pub unit: String,
    pub samples: Vec<f32>,
}

/// rigsim_msgs/TachoBlock
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TachoBlock {
    pub header: Header,
    pub first_sample_index: u64,
    pub sample_rate_hz: f64,
    pub pulses_per_rev: u32,
    pub pulse_sample_positions: Vec<f64>,
}

/// The `cause` of the state `rigsim import` writes.
pub const IMPORT_CAUSE: &str = "import";

/// The sample rates an accel block may carry, Hz: an accelerometer's, from a slow logger's
/// to an ultrasonic one.
pub const SAMPLE_RATE_RANGE_HZ: (f64, f64) = (1_000.0, 1_000_000.0);

/// rigsim_msgs/RigState
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RigState {
    pub header: Header,
    pub shaft_speed_hz: f64,
    pub load_torque_nm: f64,
    pub fault_kind: String,
    pub fault_bearing: u8,
    pub fault_onset_s: f64,
    pub fault_size_m: f64,
    pub fault_depth_m: f64,
    pub fault_roughness_rms_m: f64,
    pub fault_growth_per_s: f64,
    pub seed: u64,
    pub config_toml: String,
    pub valid_from_sample_index: u64,
    pub cause: String,
    pub speed_profile_t_s: Vec<f64>,
    pub speed_profile_hz: Vec<f64>,
    pub load_profile_t_s: Vec<f64>,
    pub load_profile_nm: Vec<f64>,
    pub speed_ripple_percent: f64,
    pub speed_ripple_hz: f64,
    /// the machine description (`rigsim::machine`); empty in bags of earlier versions
    pub machine_toml: String,
}

/// `RigState` before `machine_toml`: what bags of earlier versions hold.
#[derive(Deserialize)]
struct RigStateWithoutMachine {
    header: Header,
    shaft_speed_hz: f64,
    load_torque_nm: f64,
    fault_kind: String,
    fault_bearing: u8,
    fault_onset_s: f64,
    fault_size_m: f64,
    fault_depth_m: f64,
    fault_roughness_rms_m: f64,
    fault_growth_per_s: f64,
    seed: u64,
    config_toml: String,
    valid_from_sample_index: u64,
    cause: String,
    speed_profile_t_s: Vec<f64>,
    speed_profile_hz: Vec<f64>,
    load_profile_t_s: Vec<f64>,
    load_profile_nm: Vec<f64>,
    speed_ripple_percent: f64,
    speed_ripple_hz: f64,
}

impl RigState {
    /// Decodes a state message, also one recorded before `machine_toml` existed (then
    /// empty: the diagnosis falls back on `config_toml`).
    pub fn from_cdr_any(data: &[u8]) -> Result<RigState, CdrError> {
        from_cdr::<RigState>(data).or_else(|e| {
            let Ok(o) = decode_as::<RigStateWithoutMachine>(data, Self::TYPE_NAME) else {
                return Err(e);
            };
            Ok(RigState {
                header: o.header,
                shaft_speed_hz: o.shaft_speed_hz,
                load_torque_nm: o.load_torque_nm,
                fault_kind: o.fault_kind,
                fault_bearing: o.fault_bearing,
                fault_onset_s: o.fault_onset_s,
                fault_size_m: o.fault_size_m,
                fault_depth_m: o.fault_depth_m,
                fault_roughness_rms_m: o.fault_roughness_rms_m,
                fault_growth_per_s: o.fault_growth_per_s,
                seed: o.seed,
                config_toml: o.config_toml,
                valid_from_sample_index: o.valid_from_sample_index,
                cause: o.cause,
                speed_profile_t_s: o.speed_profile_t_s,
                speed_profile_hz: o.speed_profile_hz,
                load_profile_t_s: o.load_profile_t_s,
                load_profile_nm: o.load_profile_nm,
                speed_ripple_percent: o.speed_ripple_percent,
                speed_ripple_hz: o.speed_ripple_hz,
                machine_toml: String::new(),
            })
        })
    }
}

/// rigsim_msgs/SpectralSlice
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SpectralSlice {
    pub header: Header,
    pub signal: String,
    pub alpha_hz: f64,
    pub f0_hz: f64,
    pub df_hz: f64,
    pub level_db: Vec<f32>,
    pub baseline_db: Vec<f32>,
    pub difference_db: Vec<f32>,
}

/// rigsim_msgs/BearingAlarm
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct BearingAlarm {
    pub header: Header,
    pub level: u8,
    pub bearing: u8,
    pub fault_class: String,
    pub verdict: String,
    pub indicator_db: f64,
    pub threshold_db: f64,
    pub window_first_sample_index: u64,
    pub window_samples: u64,
    pub message: String,
}

impl BearingAlarm {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
}

/// diagnostic_msgs/KeyValue
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// diagnostic_msgs/DiagnosticStatus
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    /// the component's information is out of date
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/DiagnosticArray
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// rosgraph_msgs/Clock
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Clock {
    pub clock: Time,
}

/// A ROS 2 message type of this package.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// `pkg/msg/Type`, as rosbag2 names schemas.
    const TYPE_NAME: &'static str;
    /// The `.msg` text.
    const DEFINITION: &'static str;
    /// Types it depends on, each once, depth first: (`pkg/Type`, definition).
    const DEPENDENCIES: &'static [(&'static str, &'static str)];

    /// The DDS type name, `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        let pkg = Self::TYPE_NAME.split('/').next().unwrap_or_default();
        let name = Self::TYPE_NAME.rsplit('/').next().unwrap_or_default();
        format!("{pkg}::msg::dds_::{name}_")
    }

    /// The RIHS01 type hash (REP-2011) of the definition, as Jazzy announces it.
    fn type_hash() -> Result<String, type_hash::TypeHashError> {
        type_hash::type_hash(Self::TYPE_NAME, Self::DEFINITION, Self::DEPENDENCIES)
    }

    /// The rosbag2 `ros2msg` schema: the definition, then each dependency after a line of
    /// 80 '=' and `MSG: pkg/Type`.
    fn schema_text() -> String {
        let mut s = Self::DEFINITION.trim_end().to_string();
        for (name, def) in Self::DEPENDENCIES {
            s.push('\n');
            s.push_str(&"=".repeat(80));
            s.push_str("\nMSG: ");
            s.push_str(name);
            s.push('\n');
            s.push_str(def.trim_end());
        }
        s.push('\n');
        s
    }
}

const HEADER_DEPS: &[(&str, &str)] = &[
    ("std_msgs/Header", HEADER_MSG),
    ("builtin_interfaces/Time", TIME_MSG),
];

impl RosMessage for AccelBlock {
    const TYPE_NAME: &'static str = "rigsim_msgs/msg/AccelBlock";
    const DEFINITION: &'static str = ACCEL_BLOCK_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = HEADER_DEPS;
}
impl RosMessage for TachoBlock {
    const TYPE_NAME: &'static str = "rigsim_msgs/msg/TachoBlock";
    const DEFINITION: &'static str = TACHO_BLOCK_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = HEADER_DEPS;
}
impl RosMessage for RigState {
    const TYPE_NAME: &'static str = "rigsim_msgs/msg/RigState";
    const DEFINITION: &'static str = RIG_STATE_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = HEADER_DEPS;
}

#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("CDR payload of {len} bytes is too short for the 4-byte encapsulation header")]
    TooShort { len: usize },
    #[error("CDR encapsulation {0:02x?} is not little-endian plain CDR (00 01 00 00)")]
    Encapsulation([u8; 4]),
    #[error("CDR decode of {type_name}: {message}")]
    Decode { type_name: String, message: String },
    #[error("CDR encode: {0}")]
    Encode(String),
}

/// Encodes a message as ROS 2 does on the wire: `00 01 00 00` then little-endian CDR.
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg)
        .map_err(|e| CdrError::Encode(e.to_string()))?;
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes a CDR payload with its encapsulation header.
pub fn from_cdr<T: RosMessage>(data: &[u8]) -> Result<T, CdrError> {
    decode_as::<T>(data, T::TYPE_NAME)
}

fn decode_as<T: DeserializeOwned>(data: &[u8], type_name: &str) -> Result<T, CdrError> {
    if data.len() < 4 {
        return Err(CdrError::TooShort { len: data.len() });
    }
    let enc = [data[0], data[1], data[2], data[3]];
    if enc[0] != 0 || enc[1] != 1 {
        return Err(CdrError::Encapsulation(enc));
    }
    cdr_encoding::from_bytes::<T, LittleEndian>(&data[4..])
        .map(|(m, _)| m)
        .map_err(|e| CdrError::Decode {
            type_name: type_name.to_string(),
            message: e.to_string(),
        })
}

impl RosMessage for SpectralSlice {
    const TYPE_NAME: &'static str = "rigsim_msgs/msg/SpectralSlice";
    const DEFINITION: &'static str = SPECTRAL_SLICE_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = HEADER_DEPS;
}
impl RosMessage for BearingAlarm {
    const TYPE_NAME: &'static str = "rigsim_msgs/msg/BearingAlarm";
    const DEFINITION: &'static str = BEARING_ALARM_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = HEADER_DEPS;
}
impl RosMessage for DiagnosticArray {
    const TYPE_NAME: &'static str = "diagnostic_msgs/msg/DiagnosticArray";
    const DEFINITION: &'static str = DIAGNOSTIC_ARRAY_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[
        ("std_msgs/Header", HEADER_MSG),
        ("builtin_interfaces/Time", TIME_MSG),
        ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_STATUS_MSG),
        ("diagnostic_msgs/KeyValue", KEY_VALUE_MSG),
    ];
}
impl RosMessage for Clock {
    const TYPE_NAME: &'static str = "rosgraph_msgs/msg/Clock";
    const DEFINITION: &'static str = CLOCK_MSG;
    const DEPENDENCIES: &'static [(&'static str, &'static str)] =
        &[("builtin_interfaces/Time", TIME_MSG)];
}

/// The (package, type) pair ros2-client names a type by.
pub fn package_and_name<T: RosMessage>() -> (&'static str, &'static str) {
    let pkg = T::TYPE_NAME.split('/').next().unwrap_or_default();
    let name = T::TYPE_NAME.rsplit('/').next().unwrap_or_default();
    (pkg, name)
}
