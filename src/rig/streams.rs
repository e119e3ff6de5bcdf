//! The random-number streams drawn from the one master seed: each consumer has its own
//! ChaCha stream, so adding draws to one never changes another.

/// The extended fault's roughness.
pub const STREAM_ROUGHNESS: u64 = 1;
/// The rolling elements' slip.
pub const STREAM_SLIP: u64 = 2;
/// The first sensor's noise (further sensors derive theirs from their names).
pub const STREAM_NOISE: u64 = 3;
/// The gears' tooth-to-tooth variation.
pub const STREAM_TEETH: u64 = 4;
/// Which revolutions of a spalled ball strike the races.
pub const STREAM_BALL_STRIKES: u64 = 5;
