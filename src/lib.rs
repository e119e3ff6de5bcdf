//! rigsim — a virtual accelerometer for the UNSW single-stage spur-gear test rig.
//!
//! The physics ([`rig`]) and the signal processing ([`dsp`]) are pure: plain data in, plain
//! data out. The sensor chain ([`daq`]) turns the model's state into 48 kHz blocks, one
//! channel per accelerometer; [`stream`] makes them messages stamped from one anchor; the
//! bag layer ([`bag`]) records them as rosbag2-compatible MCAP; [`diag`] diagnoses them
//! (offline from a bag, or live window by window) and [`report`] draws the figures. The
//! ROS 2 nodes ([`ros`]) are a thin edge over all of that.
//!
//! ```no_run
//! use rigsim::{config::RigConfig, daq::Daq, diag};
//! let cfg = RigConfig::default();
//! let mut daq = Daq::new(&cfg).expect("the defaults are valid");
//! let block = daq.next_block().expect("finite");
//! assert_eq!(block.channels[0].samples.len(), cfg.daq.block_size);
//!
//! // ten seconds of the sensor, diagnosed
//! let mut x: Vec<f64> = Vec::new();
//! while x.len() < 480_000 {
//!     x.extend(daq.next_block().expect("finite").channels[0].samples.iter().map(|&v| v as f64));
//! }
//! let signal = diag::Signal {
//!     samples: x,
//!     sample_rate_hz: cfg.daq.sample_rate_hz,
//!     shaft_speed_hz: cfg.rig.shaft_speed_hz,
//!     band_top_hz: None,
//!     orders: rigsim::rig::BearingGeometry::from_config(&cfg.bearing).orders(),
//!     gears: diag::GearTeeth::of(&cfg),
//! };
//! let mut analyzer = diag::Analyzer::new(diag::Thresholds::default());
//! let a = analyzer.analyse(&signal).expect("10 s is enough");
//! assert_eq!(a.verdict, diag::Verdict::Good);
//! ```

pub mod background;
pub mod bag;
pub mod calibration;
pub mod config;
pub mod daq;
pub mod dataset;
pub mod diag;
pub mod dsp;
pub mod flags;
pub mod import;
pub mod machine;
pub mod msgs;
pub mod offline;
pub mod profile;
pub mod report;
pub mod rig;
pub mod ros;
pub mod stop;
pub mod stream;
pub mod timeline;
