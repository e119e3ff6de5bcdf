//! Measured recordings in: `rigsim import` turns a WAV, CSV, NumPy or MATLAB v5 file into
//! the bag rigsim records, so that `diagnose`, `replay` and `diag` take it as they take a
//! simulated one. The file's channels become sensors of a machine description
//! ([`crate::machine`]), the samples are stored in m/s², and the speed comes from exactly
//! one of a declared value, a scalar in the file, or a tacho channel's pulses.
//!
//! Everything is read and checked before the output is created, so bad input leaves
//! nothing at `--out`.

pub mod formats;
pub mod tacho;

use crate::bag::folder::Split;
use crate::bag::{BagError, QosProfile, Recorder};
use crate::machine::Machine;
use crate::msgs::{AccelBlock, Header, RigState, TachoBlock, Time};
use crate::stream::{self, ACCEL_UNIT, topic};
use formats::{FormatError, Table};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Standard gravity, m/s² per g.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;

/// The largest input read (a float64 channel of 30 min at 100 kHz is 1.4 GB).
pub const MAX_INPUT_BYTES: u64 = 2 << 30;

/// Sample rates accepted, Hz (one home: the accel block's).
pub use crate::msgs::SAMPLE_RATE_RANGE_HZ;

/// The unit of the file's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    G,
    MetrePerSecond2,
}

impl Unit {
    pub fn scale_to_m_s2(self) -> f64 {
        match self {
            Unit::G => STANDARD_GRAVITY_M_S2,
            Unit::MetrePerSecond2 => 1.0,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::G => "g",
            Unit::MetrePerSecond2 => "m/s^2",
        }
    }
}

impl std::str::FromStr for Unit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "g" => Ok(Unit::G),
            "m/s^2" | "m/s2" => Ok(Unit::MetrePerSecond2),
            other => Err(format!("unit `{other}`: g or m/s^2")),
        }
    }
}

/// Where the speed comes from: exactly one.
#[derive(Debug, Clone, PartialEq)]
pub enum Speed {
    /// `--speed-rpm R`
    Rpm(f64),
    /// `--speed-from VAR`: a scalar of the file, in rpm (CWRU's `X106RPM`)
    FromScalar(String),
    /// `--tacho-channel NAME` with `--pulses-per-rev`
    Tacho {
        channel: String,
        pulses_per_rev: u32,
    },
}

/// A channel to import, and the machine sensor it becomes (None: found by its name).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelArg {
    pub name: String,
    pub sensor: Option<String>,
}

impl std::str::FromStr for ChannelArg {
    type Err = String;
    /// `NAME` or `NAME=SENSOR`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, sensor) = match s.split_once('=') {
            Some((n, m)) => (n, Some(m.to_string())),
            None => (s, None),
        };
        if name.is_empty() {
            return Err(format!("--channel `{s}`: NAME or NAME=SENSOR"));
        }
        Ok(ChannelArg {
            name: name.into(),
            sensor,
        })
    }
}

/// What `import` does.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    pub input: PathBuf,
    pub out: PathBuf,
    pub force: bool,
    /// None: one MCAP file; Some: a rosbag2 folder
    pub folder: Option<Split>,
    pub channels: Vec<ChannelArg>,
    pub sample_rate_hz: Option<f64>,
    pub unit: Unit,
    pub speed: Speed,
    pub machine: Machine,
    /// where the machine came from (its file), for the record
    pub machine_source: String,
    pub namespace: String,
    /// samples per AccelBlock (None: a tenth of a second)
    pub block_size: Option<usize>,
}

/// Why a recording cannot be imported: each names the offending value and the rule.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error(transparent)]
    Format(#[from] FormatError),
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("--channel {name}: {input} has no such channel; its channels: {available}")]
    NoChannel {
        name: String,
        input: String,
        available: String,
    },
    #[error("no --channel given; {input} holds the channels: {available}")]
    NoChannels { input: String, available: String },
    #[error("--channel {0} is given twice")]
    DuplicateChannel(String),
    #[error(
        "{input} does not say its sample rate: give --sample-rate-hz (e.g. 12000 for CWRU's 12k records)"
    )]
    NoSampleRate { input: String },
    #[error(
        "--sample-rate-hz {given} disagrees with the {header} Hz of {input}'s header; leave it out or correct it"
    )]
    SampleRateMismatch {
        input: String,
        given: f64,
        header: f64,
    },
    #[error("sample rate {0} Hz: must be 1000 to 1000000 Hz")]
    SampleRate(f64),
    #[error("--speed-from {name}: {input} has no such scalar; its scalars: {available}")]
    NoScalar {
        name: String,
        input: String,
        available: String,
    },
    #[error(
        "speed {rpm} rpm ({hz:.3} Hz, {from}): the machine `{machine}` runs at {lo}-{hi} Hz (its speed_range_hz)"
    )]
    SpeedOutOfRange {
        rpm: f64,
        hz: f64,
        from: String,
        machine: String,
        lo: f64,
        hi: f64,
    },
    #[error("--tacho-channel {channel}: {reason}")]
    Tacho { channel: String, reason: String },
    #[error(
        "--channel {channel}: {rule}; the machine's sensors: {sensors} (map it with --channel {channel}=SENSOR)"
    )]
    NoSensor {
        channel: String,
        rule: String,
        sensors: String,
    },
    #[error("channels {first} and {second} both become sensor `{sensor}`")]
    SensorTwice {
        first: String,
        second: String,
        sensor: String,
    },
    #[error("--block-size {0}: must be 16 to 1000000 samples")]
    BlockSize(usize),
    #[error(transparent)]
    Namespace(#[from] crate::stream::NamespaceError),
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
}

/// What was imported, as the state's `config_toml` records it.
#[derive(Debug, Clone, Serialize)]
pub struct ImportRecord {
    pub import: ImportedFrom,
}

#[derive(Debug, Clone, Serialize)]
pub struct ImportedFrom {
    /// the input's file name
    pub source: String,
    pub sha256: String,
    pub format: String,
    pub sample_rate_hz: f64,
    /// the file's unit; the bag's samples are m/s²
    pub unit: String,
    pub scale_to_m_s2: f64,
    /// how the speed was given: `--speed-rpm 1797`, `--speed-from X105RPM`,
    /// `--tacho-channel NAME`
    pub speed_from: String,
    /// the declared speed, Hz (0 with a tacho: the diagnosis measures it)
    pub declared_speed_hz: f64,
    pub machine: String,
    pub machine_source: String,
    pub samples: usize,
    pub channel: Vec<ImportedChannel>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ImportedChannel {
    /// the file's name for it
    pub name: String,
    /// the machine sensor it became (its topic: `accel` for the first, `accel/<sensor>`)
    pub sensor: String,
    pub topic: String,
}

/// The result of an import.
#[derive(Debug, Clone)]
pub struct Imported {
    pub record: ImportRecord,
    pub messages: u64,
    pub pulses: usize,
}

/// The sensor a channel becomes: the one asked for, else the machine's sensor of that
/// name, else the one whose `channel_contains` the name holds (exactly one), else, with
/// one channel and a machine of one sensor, that sensor.
fn sensor_for(arg: &ChannelArg, m: &Machine, single: bool) -> Result<String, ImportError> {
    let sensors = || {
        m.sensors
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(s) = &arg.sensor {
        if m.sensor(s).is_none() {
            return Err(ImportError::NoSensor {
                channel: arg.name.clone(),
                rule: format!("the machine `{}` has no sensor `{s}`", m.name),
                sensors: sensors(),
            });
        }
        return Ok(s.clone());
    }
    if m.sensor(&arg.name).is_some() {
        return Ok(arg.name.clone());
    }
    let hits: Vec<&str> = m
        .sensors
        .iter()
        .filter(|s| s.channel_contains.iter().any(|c| arg.name.contains(c)))
        .map(|s| s.name.as_str())
        .collect();
    match hits.as_slice() {
        [one] => Ok(one.to_string()),
        [] if single && m.sensors.len() == 1 => Ok(m.sensors[0].name.clone()),
        [] => Err(ImportError::NoSensor {
            channel: arg.name.clone(),
            rule: "no sensor of the machine has that name or a channel_contains text it holds"
                .into(),
            sensors: sensors(),
        }),
        many => Err(ImportError::NoSensor {
            channel: arg.name.clone(),
            rule: format!("it matches several sensors ({})", many.join(", ")),
            sensors: sensors(),
        }),
    }
}

/// Reads, checks and converts the input, then writes the bag. Nothing is created at
/// `opts.out` unless everything read is good; a write that fails removes what it made.
pub fn import(opts: &ImportOptions) -> Result<Imported, ImportError> {
    crate::stream::check_namespace(&opts.namespace)?;
    let input = opts.input.display().to_string();
    // the measured recording is never written over, by whatever name (--force or not)
    if crate::bag::same_file(&opts.input, &opts.out) {
        return Err(BagError::Content {
            path: opts.out.display().to_string(),
            message: format!(
                "is the input {input} (the same file: same device and inode); write the bag \
                 to another file"
            ),
        }
        .into());
    }
    let bytes = read_bounded(&opts.input)?;
    let format = formats::Format::of_path(&opts.input)?;
    let table = formats::parse(format, &bytes, &input)?;
    let sha256 = crate::dataset::spec::hex(&Sha256::digest(&bytes));
    drop(bytes);
    let fs = sample_rate(opts, &table, &input)?;
    let available = || table.channel_names().join(", ");
    if opts.channels.is_empty() {
        return Err(ImportError::NoChannels {
            input,
            available: available(),
        });
    }
    let m = &opts.machine;
    let mut picked: Vec<(&ChannelArg, String, &[f64])> = Vec::new();
    for (k, c) in opts.channels.iter().enumerate() {
        if opts.channels[..k].iter().any(|o| o.name == c.name) {
            return Err(ImportError::DuplicateChannel(c.name.clone()));
        }
        let Some(x) = table.channel(&c.name) else {
            return Err(ImportError::NoChannel {
                name: c.name.clone(),
                input,
                available: available(),
            });
        };
        let sensor = sensor_for(c, m, opts.channels.len() == 1)?;
        if let Some((first, ..)) = picked.iter().find(|(_, s, _)| *s == sensor) {
            return Err(ImportError::SensorTwice {
                first: first.name.clone(),
                second: c.name.clone(),
                sensor,
            });
        }
        picked.push((c, sensor, x));
    }
    let n = picked[0].2.len();
    let (speed_from, declared_hz, pulses, ppr) = speed(opts, &table, fs, n, &input)?;
    let block = opts.block_size.unwrap_or((fs / 10.0).round() as usize);
    if !(16..=1_000_000).contains(&block) {
        return Err(ImportError::BlockSize(block));
    }
    // the machine as recorded: its sensors are the bag's channels, in channel order
    let mut machine = m.clone();
    machine.sensors = picked
        .iter()
        .filter_map(|(_, s, _)| m.sensor(s).cloned())
        .collect();
    let channels: Vec<ImportedChannel> = picked
        .iter()
        .enumerate()
        .map(|(k, (c, s, _))| ImportedChannel {
            name: c.name.clone(),
            sensor: s.clone(),
            topic: topic(&opts.namespace, &stream::accel_topic(k, s)),
        })
        .collect();
    let record = ImportRecord {
        import: ImportedFrom {
            source: opts
                .input
                .file_name()
                .map_or_else(|| input.clone(), |f| f.to_string_lossy().into_owned()),
            sha256,
            format: format.as_str().into(),
            sample_rate_hz: fs,
            unit: opts.unit.as_str().into(),
            scale_to_m_s2: opts.unit.scale_to_m_s2(),
            speed_from,
            declared_speed_hz: declared_hz.unwrap_or(0.0),
            machine: m.name.clone(),
            machine_source: opts.machine_source.clone(),
            samples: n,
            channel: channels,
        },
    };
    let state = RigState {
        header: Header {
            stamp: Time::from_nanos(0),
            frame_id: picked[0].1.clone(),
        },
        shaft_speed_hz: declared_hz.unwrap_or(0.0),
        config_toml: toml::to_string(&record).unwrap_or_default(),
        cause: crate::msgs::IMPORT_CAUSE.into(),
        machine_toml: machine.to_toml(),
        ..RigState::default()
    };
    let scale = opts.unit.scale_to_m_s2();
    let data: Vec<(&str, &[f64])> = picked.iter().map(|(_, s, x)| (s.as_str(), *x)).collect();
    let written = write_bag(
        opts,
        &state,
        &data,
        scale,
        fs,
        block,
        pulses.as_deref(),
        ppr,
    );
    match written {
        Ok(messages) => Ok(Imported {
            record,
            messages,
            pulses: pulses.map_or(0, |p| p.len()),
        }),
        Err(e) => {
            // what a failed write made is not a recording
            if opts.folder.is_some() {
                let _ = std::fs::remove_dir_all(&opts.out);
            } else {
                let _ = std::fs::remove_file(&opts.out);
            }
            Err(e.into())
        }
    }
}

fn read_bounded(path: &Path) -> Result<Vec<u8>, ImportError> {
    let read = |source| ImportError::Read {
        path: path.display().to_string(),
        source,
    };
    let len = std::fs::metadata(path).map_err(read)?.len();
    if len > MAX_INPUT_BYTES {
        return Err(FormatError::TooLarge {
            path: path.display().to_string(),
            size: len,
            limit: MAX_INPUT_BYTES,
        }
        .into());
    }
    std::fs::read(path).map_err(read)
}

fn sample_rate(opts: &ImportOptions, t: &Table, input: &str) -> Result<f64, ImportError> {
    let fs = match (opts.sample_rate_hz, t.sample_rate_hz) {
        (Some(g), Some(h)) if (g - h).abs() > 1e-9 * h => {
            return Err(ImportError::SampleRateMismatch {
                input: input.into(),
                given: g,
                header: h,
            });
        }
        (Some(g), _) => g,
        (None, Some(h)) => h,
        (None, None) => {
            return Err(ImportError::NoSampleRate {
                input: input.into(),
            });
        }
    };
    let (lo, hi) = SAMPLE_RATE_RANGE_HZ;
    if !(fs >= lo && fs <= hi) {
        return Err(ImportError::SampleRate(fs));
    }
    Ok(fs)
}

type SpeedFound = (String, Option<f64>, Option<Vec<f64>>, u32);

/// The speed's record, the declared speed (Hz) or the tacho's pulses.
fn speed(
    opts: &ImportOptions,
    t: &Table,
    fs: f64,
    n: usize,
    input: &str,
) -> Result<SpeedFound, ImportError> {
    let m = &opts.machine;
    let [lo, hi] = m.speed_range_hz;
    let declared = |rpm: f64, from: String| {
        let hz = rpm / 60.0;
        if !(hz >= lo && hz <= hi) {
            return Err(ImportError::SpeedOutOfRange {
                rpm,
                hz,
                from,
                machine: m.name.clone(),
                lo,
                hi,
            });
        }
        Ok((from, Some(hz), None, 1))
    };
    match &opts.speed {
        Speed::Rpm(r) => declared(*r, format!("--speed-rpm {r}")),
        Speed::FromScalar(name) => {
            let Some(r) = t.scalar(name) else {
                return Err(ImportError::NoScalar {
                    name: name.clone(),
                    input: input.into(),
                    available: t
                        .scalars
                        .iter()
                        .map(|(n, _)| n.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            declared(r, format!("--speed-from {name}"))
        }
        Speed::Tacho {
            channel,
            pulses_per_rev,
        } => {
            let err = |reason: String| ImportError::Tacho {
                channel: channel.clone(),
                reason,
            };
            let Some(x) = t.channel(channel) else {
                return Err(err(format!(
                    "{input} has no such channel; its channels: {}",
                    t.channel_names().join(", ")
                )));
            };
            if x.len() != n {
                return Err(err(format!(
                    "it has {} samples, the accelerometer channels {n}",
                    x.len()
                )));
            }
            let p = tacho::pulses(x).map_err(|e| err(e.to_string()))?;
            let ppr = (*pulses_per_rev).max(1);
            let Some(hz) = crate::diag::speed::speed_from_pulses(&p, fs, ppr) else {
                return Err(err(format!(
                    "{} pulses detected; at least 3 are needed",
                    p.len()
                )));
            };
            if !(hz >= lo && hz <= hi) {
                return Err(err(format!(
                    "its pulses give {hz:.3} Hz at {ppr} pulses per revolution, outside the machine's {lo}-{hi} Hz: check --pulses-per-rev"
                )));
            }
            Ok((format!("--tacho-channel {channel}"), None, Some(p), ppr))
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn write_bag(
    opts: &ImportOptions,
    state: &RigState,
    data: &[(&str, &[f64])],
    scale: f64,
    fs: f64,
    block: usize,
    pulses: Option<&[f64]>,
    ppr: u32,
) -> Result<u64, BagError> {
    let ns = &opts.namespace;
    // staged (`bag::Staged`, `bag::StagedFolder`): an interrupted import leaves nothing under
    // the output's name, and --force replaces the old bag only with a finished one
    let (mut bag, staged) = match opts.folder {
        Some(split) => {
            let staged = crate::bag::StagedFolder::new(&opts.out, opts.force)?;
            let name = staged.name().to_string();
            let w = crate::bag::folder::FolderWriter::create_named(&staged.path, name, split)?;
            (Recorder::Folder(w), Staging::Folder(staged))
        }
        None => {
            let staged = crate::bag::Staged::new(&opts.out, opts.force)?;
            let w = crate::bag::BagWriter::create(&staged.path, true)?.recorded_as(&opts.out);
            (Recorder::File(w), Staging::File(staged))
        }
    };
    let ch_state = bag.add_topic::<RigState>(&topic(ns, stream::STATE), QosProfile::latched())?;
    let ch_accel = data
        .iter()
        .enumerate()
        .map(|(k, (s, _))| {
            bag.add_topic::<AccelBlock>(
                &topic(ns, &stream::accel_topic(k, s)),
                QosProfile::stream(10),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let ch_tacho = match pulses {
        Some(_) => {
            Some(bag.add_topic::<TachoBlock>(&topic(ns, stream::TACHO), QosProfile::stream(10))?)
        }
        None => None,
    };
    bag.write(ch_state, 0, state)?;
    let n = data[0].1.len();
    let mut next_pulse = 0;
    let mut start = 0;
    let result = (|| {
        while start < n {
            let end = (start + block).min(n);
            let t = stream::stamp_ns(0, start as u64, fs);
            let stamp = Time::from_nanos(t);
            for (ch, (sensor, x)) in ch_accel.iter().zip(data) {
                let msg = AccelBlock {
                    header: Header {
                        stamp,
                        frame_id: sensor.to_string(),
                    },
                    first_sample_index: start as u64,
                    sample_rate_hz: fs,
                    unit: ACCEL_UNIT.into(),
                    samples: x[start..end].iter().map(|v| (v * scale) as f32).collect(),
                };
                bag.write(*ch, t, &msg)?;
            }
            if let (Some(ch), Some(p)) = (ch_tacho, pulses) {
                let from = next_pulse;
                while next_pulse < p.len() && p[next_pulse] < end as f64 {
                    next_pulse += 1;
                }
                let msg = TachoBlock {
                    header: Header {
                        stamp,
                        frame_id: data[0].0.to_string(),
                    },
                    first_sample_index: start as u64,
                    sample_rate_hz: fs,
                    pulses_per_rev: ppr,
                    pulse_sample_positions: p[from..next_pulse].to_vec(),
                };
                bag.write(ch, t, &msg)?;
            }
            start = end;
        }
        Ok(())
    })();
    let messages = bag.messages();
    let finished = bag.finish();
    result?;
    finished?;
    match staged {
        Staging::File(s) => s.commit()?,
        Staging::Folder(s) => s.commit()?,
    }
    Ok(messages)
}

/// Where an import's bag is staged.
enum Staging {
    File(crate::bag::Staged),
    Folder(crate::bag::StagedFolder),
}
