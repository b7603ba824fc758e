//! The simulators' random streams: one ChaCha8 seed, separate streams for the motion,
//! the noise and the tool, so that changing one never shifts the others.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// ChaCha8 stream of the motion (trajectory, vibration, shocks) drawn from `seed`.
pub const STREAM_MOTION: u64 = 1;
/// ChaCha8 stream of the sensor noise drawn from `seed`.
pub const STREAM_NOISE: u64 = 2;
/// ChaCha8 stream of the tool's errors drawn from `tool_seed`.
pub const STREAM_TOOL: u64 = 3;

/// ChaCha8 stream of a consumer-grade tool's errors drawn from `tool_seed`.
pub const STREAM_TOOL_CONSUMER: u64 = 4;
/// ChaCha8 stream of a session's turn-on bias drawn from `seed`.
pub const STREAM_SESSION: u64 = 5;
/// ChaCha8 stream of the host clock's jitter and dropped samples drawn from `seed`.
pub const STREAM_CLOCK: u64 = 6;

/// ChaCha8 stream of a hobby-grade tool's errors drawn from `tool_seed`.
pub const STREAM_TOOL_HOBBY: u64 = 7;
/// ChaCha8 stream of a factory-calibrated tool's errors drawn from `tool_seed`.
pub const STREAM_TOOL_FACTORY: u64 = 8;

/// A seeded ChaCha8 generator on one stream.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}
