//! A GSD trajectory as an operation ([`GsdTrajectory`]): a frame every `interval` steps with
//! the HOOMD schema's particle data and `log/` chunks of the run's thermodynamics; and the
//! plan every trajectory (GSD or extended XYZ) shares.

use super::frames::{HoomdFrames, Labels};
use super::gsd::{GsdFrame, GsdReader, GsdWriter, LogEntry};
use super::writer::{Format, Writer, WriterPlan, Writes, check_output_path};
use crate::boundary::Boundary;
use crate::error::Result;
use crate::geometry::Dim;
use crate::observe::{kinetic_temperature, pressure_tensor};
use crate::simulation::Snapshot;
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

/// What a trajectory (GSD or extended XYZ) is without its open file: its path, interval and
/// the names of its species, and its labels once fixed (at the first frame, or given).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryPlan {
    pub(crate) path: PathBuf,
    pub(crate) interval: u64,
    names: Vec<String>,
    pub(crate) labels: Option<Labels>,
    /// GSD: flush every frame to the disk (not saved).
    #[serde(skip)]
    durable: bool,
}

impl WriterPlan for TrajectoryPlan {
    fn interval(&self) -> u64 {
        self.interval
    }

    /// The path, and whether every frame is flushed to the disk.
    fn keep_own(&mut self, own: &Self) {
        (self.path, self.durable) = (own.path.clone(), own.durable);
    }
}

impl TrajectoryPlan {
    /// The labels, fixed now from the run's state `s` (species and bodies) if not given.
    pub(crate) fn labels<D: Dim>(&mut self, s: Option<&Snapshot<'_, D>>) -> Result<Labels> {
        if let (None, Some(s)) = (&self.labels, s) {
            self.labels = Some(Labels::of(s.particles, s.body_set, &self.names)?);
        }
        let reason = "a trajectory opened before its run needs labels";
        (self.labels.clone()).ok_or_else(|| crate::error::invalid("labels", "none", reason))
    }
}

/// The trajectory writers: GSD ([`GsdTrajectory`]) and extended XYZ ([`super::XyzWriter`]).
impl<F: Format<Plan = TrajectoryPlan>> Writer<F> {
    /// A trajectory `path` (in a folder that exists), a frame every `interval` steps (at least
    /// 1), its particles labelled at the first frame by species ([`DEFAULT_TYPE_NAMES`]) and
    /// body; the file is opened when the run starts.
    pub fn new(path: impl AsRef<Path>, interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        check_output_path("trajectory", &path)?;
        Ok(Self::planned(TrajectoryPlan {
            path,
            interval: interval.max(1),
            names: DEFAULT_TYPE_NAMES.map(String::from).to_vec(),
            labels: None,
            durable: false,
        }))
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
    pub fn create<D: Dim>(path: impl AsRef<Path>, labels: Labels, interval: u64) -> Result<Self>
    where
        F: Writes<D>,
    {
        Self::new(path, interval)?
            .with_labels(labels)
            .opened::<D>(None)
    }

    /// Continue the trajectory `path` after step `step` (a run restarted from a checkpoint of
    /// that step), now: what was written after `step` is dropped (GSD: [`GsdWriter::resume`],
    /// the image counts continued from the last frame kept, [`HoomdFrames::resume`]; XYZ: the
    /// frames after the last whose `Step=` is `<= step`, and a frame a killed run left
    /// unfinished, are cut off) and frames are appended from there. A missing file is
    /// created. Rejects a file whose frames hold another particle count than `labels`.
    pub fn resume<D: Dim>(
        path: impl AsRef<Path>,
        labels: Labels,
        interval: u64,
        step: u64,
    ) -> Result<Self>
    where
        F: Writes<D>,
    {
        Self::new(path, interval)?
            .with_labels(labels)
            .opened::<D>(Some(step))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.plan.path
    }
}

/// The open file of a [`GsdTrajectory`].
#[derive(Debug)]
pub struct GsdFile<D: Dim> {
    writer: GsdWriter,
    frames: HoomdFrames<D>,
    last: Option<GsdFrame>,
}

impl<D: Dim> Format for GsdFile<D> {
    const KIND: &'static str = "gsd";
    type Plan = TrajectoryPlan;

    fn flush(&mut self) -> Result<()> {
        self.writer.flush()
    }
}

impl<D: Dim> Writes<D> for GsdFile<D> {
    fn open(
        plan: &mut TrajectoryPlan,
        after: Option<u64>,
        s: Option<&Snapshot<'_, D>>,
    ) -> Result<Self> {
        let labels = plan.labels(s)?;
        let path = &plan.path;
        let mut file = match after {
            Some(step) if path.is_file() => {
                let writer = GsdWriter::resume(path, step)?;
                let last = match writer.n_frames() {
                    0 => None,
                    n => Some(GsdReader::open(path)?.read_frame(n - 1)?),
                };
                let frames = match &last {
                    Some(f) => HoomdFrames::resume(labels, f)?,
                    None => HoomdFrames::new(labels),
                };
                Self {
                    writer,
                    frames,
                    last,
                }
            }
            _ => Self {
                writer: GsdWriter::create(path, concat!("dpd-core ", env!("CARGO_PKG_VERSION")))?,
                frames: HoomdFrames::new(labels),
                last: None,
            },
        };
        file.writer.set_durable(plan.durable);
        Ok(file)
    }

    fn write(&mut self, _plan: &TrajectoryPlan, s: &Snapshot<'_, D>) -> Result<()> {
        let mut frame = self.frames.frame(s.step, s.particles, s.boundary)?;
        frame.log = frame_log(s);
        self.writer.write_frame(&frame)?;
        self.last = Some(frame);
        Ok(())
    }
}

/// Writes a GSD trajectory, a frame every `interval` steps (as an operation) or whenever
/// [`Writer::write`] is called, with [`frame_log`]'s entries. [`Writer::new`] opens its file
/// when the run starts: afresh, or, in a run restarted from a checkpoint, continued after the
/// checkpoint's step (frames after it are dropped and the image counts continue from the last
/// frame kept). A checkpoint holds the path, the interval and the labels, so a restart
/// re-attaches it.
pub type GsdTrajectory<D> = Writer<GsdFile<D>>;

impl<D: Dim> GsdTrajectory<D> {
    /// Flush every frame to the disk as it is written ([`GsdWriter::set_durable`]).
    pub fn set_durable(&mut self, durable: bool) {
        self.plan.durable = durable;
        if let Some(f) = self.file.as_mut() {
            f.writer.set_durable(durable);
        }
    }

    /// The last frame written, as written (after a restart: the last frame kept).
    pub fn last_frame(&self) -> Option<&GsdFrame> {
        self.file.as_ref()?.last.as_ref()
    }

    /// Frames in the file (0 before it is opened).
    pub fn n_frames(&self) -> u64 {
        self.file.as_ref().map_or(0, |f| f.writer.n_frames())
    }
}
