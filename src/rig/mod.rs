//! The physics of the rig, pure (no I/O): bearings, faults, gear mesh, the nominal motion
//! (kinematics), the assembled lumped-parameter model, statics and the time stepper.
//!
//! Where things go: a bearing fault type in [`fault`], a gear tooth fault in [`tooth`]; an accelerometer location in
//! [`model::Model::from_config`] (its DOF) and `config::SensorLocation`; a speed or load
//! profile in [`kinematics`] (and the drive's static torques in [`model`]).

pub mod bearing;
pub mod fault;
pub mod gear;
pub mod integrator;
mod kernels;
pub mod kinematics;
pub mod model;
pub mod slip;
pub mod statics;
pub mod streams;
pub mod tooth;

pub use bearing::{BearingGeometry, BearingOrders};
pub use fault::{BearingFault, ExtendedFault, LocalizedSpall};
pub use gear::{MeshStiffness, TransmissionError};
pub use integrator::{Outputs, Rig, RigError};
pub use kinematics::Kinematics;
pub use model::Model;
