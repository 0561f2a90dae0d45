//! Files: checkpoints for exact restarts, trajectories (GSD, extended XYZ), a thermo log, and
//! the plan of a run's files.
//!
//! This layer sits above [`crate::simulation`] and [`crate::observe`]: its writers are
//! [`crate::simulation::Operation`]s that read the state through a
//! [`crate::simulation::Snapshot`].
//!
//! - [`checkpoint`]: the container, a versioned binary file of named sections with a magic
//!   number and a CRC-32, written atomically; [`encode`] and [`decode`] turn any `serde` state
//!   into its bytes and back, bit for bit.
//! - [`gsd`]: the GSD 2.x file layer (writer, reader) and HOOMD-schema frames.
//! - [`frames`]: from a state to a frame: types and bodies, the (tilted) cell, wrapped
//!   positions, image counts.
//! - [`trajectory`]: a GSD trajectory as an operation, with `log/` thermodynamics.
//! - [`xyz`]: extended XYZ as OVITO reads it, and its parser.
//! - [`thermo`]: a CSV thermo log in the manner of LAMMPS's.
//! - [`outputs`]: an output plan (trajectory, log, checkpoints, restart) checked before any
//!   work and attached as operations, the checkpointer, a progress callback, and
//!   [`crate::simulation::Simulation::restore`].
//!
//! Per particle, a GSD frame takes 44 bytes (position and velocity in float32, type id,
//! body, image); an extended XYZ frame about 95 bytes of text in 2D and 130 in 3D.

pub mod checkpoint;
pub mod frames;
pub mod gsd;
pub mod outputs;
pub mod thermo;
pub mod trajectory;
pub mod xyz;

pub use checkpoint::{crc32, decode, encode, Checkpoint, Section};
pub use frames::{Cell, HoomdFrames, Labels};
pub use gsd::{Chunk, GsdFrame, GsdReader, GsdType, GsdWriter, LogEntry, FLUSH_SECONDS};
pub use outputs::{crate_operations, run_path, Checkpointer, Outputs, Progress, TrajectoryFormat};
pub use thermo::{ThermoLog, DEFAULT_THERMO_COLUMNS, THERMO_COLUMNS};
pub use trajectory::{frame_log, GsdTrajectory, DEFAULT_TYPE_NAMES};
pub use xyz::{parse_xyz, read_xyz, XyzColumn, XyzFrame, XyzWriter};
