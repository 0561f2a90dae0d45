//! Files: checkpoints for exact restarts, trajectories (GSD, extended XYZ) and a thermo log.
//!
//! This layer sits above [`crate::simulation`] and [`crate::observe`]: it reads states
//! through their public accessors (and, for the bodies, whole-state copies made for it) and
//! writes them; below it only [`crate::simulation::Simulation::checkpoint`] and
//! [`crate::simulation::SimulationBuilder::restore`] use it, to save and restore a whole run
//! through these codecs.
//!
//! - [`checkpoint`]: the container, a versioned binary file of named, versioned sections
//!   with a magic number and a CRC-32, written atomically; [`Persist`] is what a component
//!   implements to be saved in it.
//! - [`state`]: the codecs of the crate's own state (particles, boxes, bodies, integrators,
//!   the run's counters, the neighbour list's reference positions), bit for bit.
//! - [`gsd`]: the GSD 2.x file layer (writer, reader) and HOOMD-schema frames.
//! - [`frames`]: from a state to a frame: types and bodies, the (tilted) cell, wrapped
//!   positions, image counts.
//! - [`trajectory`]: a GSD trajectory as an observer, with `log/` thermodynamics.
//! - [`xyz`]: extended XYZ as OVITO reads it, and its parser.
//! - [`thermo`]: a CSV thermo log in the manner of LAMMPS's.
//! - [`observers`]: the codecs of what observers accumulate (block averages, profiles,
//!   radial distributions, the rheology sampler, the Green-Kubo and oscillatory estimators)
//!   and of the bodies chosen at run time, so a restarted run reports the uninterrupted
//!   run's numbers.
//! - [`outputs`]: an output plan (trajectory, log, checkpoints, restart) checked before any
//!   work and carried out while a simulation runs ([`run_with_outputs`], [`run_with_state`]
//!   with the observers' state in every checkpoint), files continued after a restart.
//!
//! Per particle, a GSD frame takes 44 bytes (position and velocity in float32, type id,
//! body, image; 46 with the index and log chunks of a frame of 400 particles), a checkpoint's
//! particle section 74 bytes in 2D and 98 in 3D (every array in f64, ids, species, groups;
//! 79 and 101 with the `trajectory` example's colloids) and a whole simulation's checkpoint,
//! with the neighbour list's reference positions, 92 bytes per particle for the 2D fluid and
//! 96 for the `trajectory` example's suspension; an extended XYZ frame about 95 bytes of text
//! in 2D and 130 in 3D.

pub mod checkpoint;
pub mod frames;
pub mod gsd;
pub mod observers;
pub mod outputs;
pub mod state;
pub mod thermo;
pub mod trajectory;
pub mod xyz;

pub use checkpoint::{crc32, Checkpoint, Decoder, Encoder, Persist, Section};
pub use frames::{BodyMembers, Cell, HoomdFrames, Labels};
pub use gsd::{Chunk, GsdFrame, GsdReader, GsdType, GsdWriter, LogEntry, FLUSH_SECONDS};
pub use outputs::{
    check_description, remaining, restore_states, run_path, run_with_outputs, run_with_state,
    run_with_state_reporting, state_section, Outputs, SaveState, SavedObserver, TrajectoryFormat,
    Writers, DESCRIPTION_SECTION,
};
pub use state::{check_restored, BodyCodec, RunState, StateDim, VerletState};
pub use thermo::{ThermoLog, DEFAULT_THERMO_COLUMNS, THERMO_COLUMNS};
pub use trajectory::{frame_log, GsdTrajectory};
pub use xyz::{parse_xyz, read_xyz, XyzColumn, XyzFrame, XyzWriter};
