//! The physics of the rig, pure (no I/O): bearings, faults, gear mesh, the assembled
//! lumped-parameter model, statics and the time stepper.

pub mod bearing;
pub mod fault;
pub mod gear;
pub mod integrator;
mod kernels;
pub mod model;
pub mod slip;
pub mod statics;

pub use bearing::{BearingGeometry, BearingOrders};
pub use fault::{BearingFault, ExtendedFault, LocalizedSpall};
pub use gear::{MeshStiffness, TransmissionError};
pub use integrator::{Rig, RigError};
pub use model::Model;
