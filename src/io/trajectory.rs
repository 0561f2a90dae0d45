//! A GSD trajectory as an [`Observer`]: a frame every `interval` steps with the HOOMD
//! schema's particle data and `log/` chunks of the run's thermodynamics.

use super::frames::{HoomdFrames, Labels};
use super::gsd::{GsdFrame, GsdReader, GsdWriter, LogEntry};
use crate::boundary::Boundary;
use crate::error::Result;
use crate::geometry::Dim;
use crate::observe::{kinetic_temperature, pressure_tensor};
use crate::simulation::{Observer, Snapshot};
use std::path::Path;

/// The `log/` entries of a frame: `log/step`, `log/time`, `log/kbt`, `log/pressure`,
/// `log/pressure_tensor` (6 values `xx, xy, xz, yy, yz, zz`, HOOMD's order; the `z` ones 0 in
/// 2D), `log/shear_offset` and `log/strain` (0 when periodic). The pressure needs the step's
/// measured virial (see [`crate::simulation::Observer`]).
pub fn frame_log<D: Dim, B: Boundary<D>>(s: &Snapshot<'_, D, B>) -> Vec<LogEntry> {
    let t = pressure_tensor(s.particles, s.boundary, s.pair);
    let p = (0..D::D).map(|a| t[a][a]).sum::<f64>() / D::D as f64;
    vec![
        LogEntry::scalar("step", s.step as f64),
        LogEntry::scalar("time", s.time),
        LogEntry::scalar("kbt", kinetic_temperature(s.particles, s.boundary)),
        LogEntry::scalar("pressure", p),
        LogEntry::column(
            "pressure_tensor",
            &[t[0][0], t[0][1], t[0][2], t[1][1], t[1][2], t[2][2]],
        ),
        LogEntry::scalar("shear_offset", s.boundary.image_offset()),
        LogEntry::scalar("strain", s.boundary.strain()),
    ]
}

/// Writes a GSD trajectory, a frame every `interval` steps (as an observer) or whenever
/// [`GsdTrajectory::write`] is called.
#[derive(Debug)]
pub struct GsdTrajectory<D: Dim> {
    writer: GsdWriter,
    frames: HoomdFrames<D>,
    interval: u64,
    last: Option<GsdFrame>,
}

impl<D: Dim> GsdTrajectory<D> {
    /// Create (or overwrite) the trajectory `path` of the particles `labels` describes, a
    /// frame every `interval` steps (at least 1).
    pub fn create(path: impl AsRef<Path>, labels: Labels, interval: u64) -> Result<Self> {
        Ok(Self {
            writer: GsdWriter::create(path, concat!("dpd-core ", env!("CARGO_PKG_VERSION")))?,
            frames: HoomdFrames::new(labels),
            interval: interval.max(1),
            last: None,
        })
    }

    /// Continue the trajectory `path` after step `step` (a run restarted from a checkpoint of
    /// that step): frames after `step` are dropped ([`GsdWriter::resume`]) and the image
    /// counts continue from the last frame kept ([`HoomdFrames::resume`]). Rejects a file
    /// whose frames hold another particle count than `labels`.
    pub fn resume(
        path: impl AsRef<Path>,
        labels: Labels,
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        let writer = GsdWriter::resume(path.as_ref(), step)?;
        let (frames, last) = match writer.n_frames() {
            0 => (HoomdFrames::new(labels), None),
            n => {
                let last = GsdReader::open(path.as_ref())?.read_frame(n - 1)?;
                (HoomdFrames::resume(labels, &last)?, Some(last))
            }
        };
        Ok(Self {
            writer,
            frames,
            interval: interval.max(1),
            last,
        })
    }

    /// Flush the frames written so far to the disk ([`GsdWriter::flush`]).
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush()
    }

    /// Write the frame of `snapshot` with [`frame_log`]'s entries.
    pub fn write<B: Boundary<D>>(&mut self, s: &Snapshot<'_, D, B>) -> Result<()> {
        let mut frame = self.frames.frame(s.step, s.particles, s.boundary)?;
        frame.log = frame_log(s);
        self.writer.write_frame(&frame)?;
        self.last = Some(frame);
        Ok(())
    }

    /// The last frame written, as written.
    pub fn last_frame(&self) -> Option<&GsdFrame> {
        self.last.as_ref()
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.writer.n_frames()
    }

    /// The file writer (to make frames not flushed to the disk each time, say).
    pub fn writer_mut(&mut self) -> &mut GsdWriter {
        &mut self.writer
    }
}

impl<D: Dim, B: Boundary<D>> Observer<D, B> for GsdTrajectory<D> {
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, snapshot: &Snapshot<'_, D, B>) -> Result<()> {
        self.write(snapshot)
    }
}
