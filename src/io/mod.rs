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
//! - [`writer`]: what every file writer shares ([`Writer`]: a plan saved in checkpoints, the
//!   file opened when the run starts or continued after a restart's step, the operation);
//!   [`trajectory`] (GSD), [`xyz`] (extended XYZ as OVITO reads it, and its parser) and
//!   [`thermo`] (a CSV thermo log in the manner of LAMMPS's) are its formats.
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
pub mod writer;
pub mod xyz;

pub use checkpoint::{Checkpoint, Section, crc32, decode, encode};
pub use frames::{Cell, HoomdFrames, Labels};
pub use gsd::{
    Chunk, ChunkValue, FLUSH_SECONDS, GsdFrame, GsdReader, GsdType, GsdWriter, LogEntry,
};
pub use outputs::{Checkpointer, Outputs, Progress, TrajectoryFormat, crate_operations, run_path};
pub use thermo::{DEFAULT_THERMO_COLUMNS, THERMO_COLUMNS, ThermoLog};
pub use trajectory::{DEFAULT_TYPE_NAMES, GsdTrajectory, frame_log};
pub use writer::{Format, Writer, WriterPlan, Writes};
pub use xyz::{XyzColumn, XyzFrame, XyzWriter, parse_xyz, read_xyz};

use crate::error::{DpdError, Result};
use std::path::Path;

/// [`DpdError::MalformedSection`] of file `path`.
pub(crate) fn malformed(path: &str, section: &str, reason: impl Into<String>) -> DpdError {
    DpdError::MalformedSection {
        path: path.into(),
        section: section.into(),
        reason: reason.into(),
    }
}

/// [`DpdError::Truncated`]: file `path` ends before `what`, which needs `needed` bytes.
pub(crate) fn truncated(path: &str, what: impl Into<String>, needed: u64, found: u64) -> DpdError {
    DpdError::Truncated {
        path: path.into(),
        what: what.into(),
        needed,
        found,
    }
}

/// An i/o result, its error named by the file it concerns.
pub(crate) trait At<T> {
    /// The value, or [`DpdError::Io`] naming `path`.
    fn at(self, path: &Path) -> crate::Result<T>;
}

impl<T> At<T> for std::io::Result<T> {
    fn at(self, path: &Path) -> crate::Result<T> {
        self.map_err(|e| DpdError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }
}

/// [`DpdError::WrongMagic`] (the bytes found in hexadecimal) unless the first bytes of file
/// `path`, `start`, begin the `format`'s magic number `magic` (all of it when the file is
/// long enough).
pub(crate) fn expect_magic(
    path: &str,
    format: &'static str,
    start: &[u8],
    magic: &[u8],
) -> Result<()> {
    let start = &start[..start.len().min(magic.len())];
    if start == &magic[..start.len()] {
        return Ok(());
    }
    let found = start.iter().map(|b| format!("{b:02x}")).collect::<String>();
    let found = if found.is_empty() {
        "nothing (the file is empty)".into()
    } else {
        format!("0x{found}")
    };
    Err(DpdError::WrongMagic {
        path: path.into(),
        format,
        found,
    })
}
