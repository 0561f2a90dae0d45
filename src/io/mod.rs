//! Files: checkpoints for exact restarts, trajectories (GSD, extended XYZ) and a thermo log.
//!
//! - [`checkpoint`]: the container, a versioned binary file of named, versioned sections with
//!   a magic number and a CRC-32, written atomically; [`Persist`] is what a component
//!   implements to be saved in it.
//! - [`state`]: the codecs of the crate's own state: particles, boxes, bodies, integrators,
//!   the run's counters and the neighbour list's reference positions.

pub mod checkpoint;
pub mod state;

pub use checkpoint::{crc32, Checkpoint, Decoder, Encoder, Persist, Section};
pub use state::{check_restored, BodyCodec, RunState, StateDim, VerletState};
