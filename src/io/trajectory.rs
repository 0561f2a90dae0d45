//! A GSD trajectory as an [`Operation`]: a frame every `interval` steps with the HOOMD
//! schema's particle data and `log/` chunks of the run's thermodynamics.

use super::frames::{HoomdFrames, Labels};
use super::gsd::{GsdFrame, GsdReader, GsdWriter, LogEntry};
use super::outputs::check_output_path;
use crate::boundary::Boundary;
use crate::error::Result;
use crate::geometry::Dim;
use crate::observe::{kinetic_temperature, pressure_tensor};
use crate::simulation::{Flow, Operation, Snapshot, Trigger};
use std::path::{Path, PathBuf};

/// The type names a trajectory gives the species of the crate's suspensions.
pub const DEFAULT_TYPE_NAMES: [&str; 2] = ["solvent", "constituent"];

/// The `log/` entries of a frame: `log/step`, `log/time`, `log/kbt`, `log/pressure`,
/// `log/pressure_tensor` (6 values `xx, xy, xz, yy, yz, zz`, HOOMD's order; the `z` ones 0 in
/// 2D), `log/shear_offset` and `log/strain` (0 when periodic). The pressure needs the step's
/// measured virial ([`Snapshot::measured`]).
pub fn frame_log<D: Dim>(s: &Snapshot<'_, D>) -> Vec<LogEntry> {
    let t = pressure_tensor(s.particles, s.boundary, s.measured);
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

/// What a trajectory is, without its open file: what a checkpoint holds of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Plan {
    path: PathBuf,
    interval: u64,
    names: Vec<String>,
    /// Fixed at the first frame (or given).
    labels: Option<Labels>,
}

/// The open file.
#[derive(Debug)]
struct Open<D: Dim> {
    writer: GsdWriter,
    frames: HoomdFrames<D>,
}

/// Writes a GSD trajectory, a frame every `interval` steps (as an operation) or whenever
/// [`GsdTrajectory::write`] is called.
///
/// [`GsdTrajectory::new`] opens its file when the run starts: afresh, or, in a run restarted
/// from a checkpoint, continued after the checkpoint's step (frames after it are dropped and
/// the image counts continue from the last frame kept). A checkpoint holds the path, the
/// interval and the labels, so a restart re-attaches it.
#[derive(Debug)]
pub struct GsdTrajectory<D: Dim> {
    plan: Plan,
    open: Option<Open<D>>,
    /// Continue the file after this step when it is opened.
    resume_at: Option<u64>,
    durable: bool,
    last: Option<GsdFrame>,
}

impl<D: Dim> GsdTrajectory<D> {
    /// A trajectory `path` (`.gsd`, in a folder that exists), a frame every `interval` steps
    /// (at least 1), its particles labelled at the first frame by species
    /// ([`DEFAULT_TYPE_NAMES`]) and body; the file is opened when the run starts.
    pub fn new(path: impl AsRef<Path>, interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        check_output_path("trajectory", &path)?;
        Ok(Self {
            plan: Plan {
                path,
                interval: interval.max(1),
                names: DEFAULT_TYPE_NAMES.map(String::from).to_vec(),
                labels: None,
            },
            open: None,
            resume_at: None,
            durable: false,
            last: None,
        })
    }

    /// Name the species `names[s]` instead of [`DEFAULT_TYPE_NAMES`].
    pub fn with_type_names(mut self, names: &[&str]) -> Self {
        self.plan.names = names.iter().map(|s| s.to_string()).collect();
        self
    }

    /// Label the particles with `labels` instead of by species and body.
    pub fn with_labels(mut self, labels: Labels) -> Self {
        self.plan.labels = Some(labels);
        self
    }

    /// Create (or overwrite) the trajectory `path` of the particles `labels` describes, a
    /// frame every `interval` steps (at least 1), now.
    pub fn create(path: impl AsRef<Path>, labels: Labels, interval: u64) -> Result<Self> {
        let mut t = Self::new(path, interval)?.with_labels(labels);
        t.open_file()?;
        Ok(t)
    }

    /// Continue the trajectory `path` after step `step` (a run restarted from a checkpoint of
    /// that step), now: frames after `step` are dropped ([`GsdWriter::resume`]) and the image
    /// counts continue from the last frame kept ([`HoomdFrames::resume`]). Rejects a file
    /// whose frames hold another particle count than `labels`.
    pub fn resume(
        path: impl AsRef<Path>,
        labels: Labels,
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        let mut t = Self::new(path, interval)?.with_labels(labels);
        t.resume_at = Some(step);
        t.open_file()?;
        Ok(t)
    }

    /// Open the file (created, or continued after [`Self::resume_at`]); the labels must be
    /// known.
    fn open_file(&mut self) -> Result<()> {
        let Some(labels) = self.plan.labels.clone() else {
            return Ok(());
        };
        let path = &self.plan.path;
        let open = match self.resume_at.take() {
            Some(step) if path.is_file() => {
                let writer = GsdWriter::resume(path, step)?;
                let frames = match writer.n_frames() {
                    0 => HoomdFrames::new(labels),
                    n => {
                        let last = GsdReader::open(path)?.read_frame(n - 1)?;
                        let frames = HoomdFrames::resume(labels, &last)?;
                        self.last = Some(last);
                        frames
                    }
                };
                Open { writer, frames }
            }
            _ => Open {
                writer: GsdWriter::create(path, concat!("dpd-core ", env!("CARGO_PKG_VERSION")))?,
                frames: HoomdFrames::new(labels),
            },
        };
        self.open = Some(open);
        self.set_durable(self.durable);
        Ok(())
    }

    /// Flush every frame to the disk as it is written ([`GsdWriter::set_durable`]).
    pub fn set_durable(&mut self, durable: bool) {
        self.durable = durable;
        if let Some(o) = self.open.as_mut() {
            o.writer.set_durable(durable);
        }
    }

    /// Write the frame of `snapshot` with [`frame_log`]'s entries (opening the file first if
    /// it is not open).
    pub fn write(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        if self.open.is_none() {
            if self.plan.labels.is_none() {
                self.plan.labels = Some(Labels::of(s.particles, s.body_set, &self.plan.names)?);
            }
            self.open_file()?;
        }
        let Some(open) = self.open.as_mut() else {
            return Ok(());
        };
        let mut frame = open.frames.frame(s.step, s.particles, s.boundary)?;
        frame.log = frame_log(s);
        open.writer.write_frame(&frame)?;
        self.last = Some(frame);
        Ok(())
    }

    /// The last frame written, as written.
    pub fn last_frame(&self) -> Option<&GsdFrame> {
        self.last.as_ref()
    }

    /// Frames in the file (0 before it is opened).
    pub fn n_frames(&self) -> u64 {
        self.open.as_ref().map_or(0, |o| o.writer.n_frames())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.plan.path
    }

    /// Rebuild from a checkpoint's state, to continue its file after step `step`.
    pub(crate) fn from_saved(bytes: &[u8], step: u64) -> Result<Self> {
        let plan: Plan = super::decode(bytes, "gsd")?;
        Ok(Self {
            plan,
            open: None,
            resume_at: Some(step),
            durable: false,
            last: None,
        })
    }
}

impl<D: Dim> Operation<D> for GsdTrajectory<D> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.plan.interval)
    }

    fn kind(&self) -> &'static str {
        "gsd"
    }

    fn start(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        if self.open.is_none() {
            if self.plan.labels.is_none() {
                self.plan.labels = Some(Labels::of(s.particles, s.body_set, &self.plan.names)?);
            }
            self.open_file()?;
        }
        Ok(())
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        self.write(s)?;
        Ok(Flow::Continue)
    }

    fn flush(&mut self) -> Result<()> {
        match self.open.as_mut() {
            Some(o) => o.writer.flush(),
            None => Ok(()),
        }
    }

    fn save(&self) -> Result<Option<Vec<u8>>> {
        super::encode(&self.plan).map(Some)
    }

    fn load(&mut self, bytes: &[u8], step: u64) -> Result<()> {
        *self = Self::from_saved(bytes, step)?;
        Ok(())
    }
}
