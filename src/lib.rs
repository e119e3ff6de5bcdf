//! rigsim — a virtual accelerometer for the UNSW single-stage spur-gear test rig.
//!
//! The physics ([`rig`]) and the signal processing ([`dsp`]) are pure: plain data in, plain
//! data out. The sensor chain ([`daq`]) turns the model's state into 48 kHz blocks; the bag
//! layer ([`bag`]) records them as rosbag2-compatible MCAP.
//!
//! ```no_run
//! use rigsim::{config::RigConfig, daq::Daq};
//! let cfg = RigConfig::default();
//! let mut daq = Daq::new(&cfg).expect("the defaults are valid");
//! let block = daq.next_block();
//! assert_eq!(block.samples.len(), cfg.daq.block_size);
//! ```

pub mod bag;
pub mod config;
pub mod daq;
pub mod diag;
pub mod dsp;
pub mod msgs;
pub mod offline;
pub mod report;
pub mod rig;
pub mod ros;
