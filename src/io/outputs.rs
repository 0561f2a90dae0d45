//! The files of a run: an output plan ([`Outputs`]: trajectory, thermo log, checkpoints,
//! restart) checked before any work and attached to a simulation as operations
//! ([`Outputs::attach`]), the checkpointer ([`Checkpointer`]), a progress callback
//! ([`Progress`]), and [`Simulation::restore`], which rebuilds a run with every operation of
//! the crate it held.
//!
//! A trajectory's format follows its extension: `.gsd` (GSD 2.x, HOOMD schema,
//! [`GsdTrajectory`]) or `.xyz` (extended XYZ, [`XyzWriter`]); both open in OVITO. The log is
//! a CSV thermo log ([`ThermoLog`], [`DEFAULT_THERMO_COLUMNS`]). Checkpoints are written
//! atomically whenever the step count is a multiple of `checkpoint_every` and at the end of a
//! run, after the trajectory and the log are flushed to the disk.
//!
//! # Restarts and the files already written
//!
//! A checkpoint holds every operation's state: the samplers' series, and the writers' paths,
//! intervals and labels. Continued from it, the trajectory and the log are continued after
//! the checkpoint's step: frames and rows written after it (before the kill) are dropped, and
//! the continued run appends exactly what the uninterrupted run wrote from there on. A file
//! that is missing is created. Which files: a program that continues a run
//! ([`Simulation::continue_from`], or [`Outputs::prepare`] with a restart file) gives each
//! writer it attached the saved state but keeps the path it gave that writer (the same
//! files, when it is started again with the same plan); [`Simulation::restore`], which
//! re-creates the operations from the checkpoint alone, writes the files the checkpoint
//! names.
//!
//! # Sweeps
//!
//! A study of several runs writes one set of files per run, run `k` at
//! [`run_path`]`(path, k)` ([`Outputs::for_run`]); restarted, each run continues from its own
//! checkpoint, and a run that had not started before the kill (no checkpoint) starts afresh
//! ([`Outputs::for_run_continuing`]). A run that had finished continues from its last
//! checkpoint with no step left: its results come back from its saved operations.

use super::decode;
use super::thermo::{DEFAULT_THERMO_COLUMNS, LogFile, ThermoLog};
use super::trajectory::{GsdFile, GsdTrajectory};
use super::writer::{Writer, Writes, check_output_path};
use super::xyz::{XyzFile, XyzWriter};
use crate::bodies::RigidDim;
use crate::error::{Result, invalid};
use crate::geometry::Dim;
use crate::simulation::operations::Operations;
use crate::simulation::{Flow, Operation, Simulation, Snapshot, Trigger};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The format of a trajectory file, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// `.gsd`: GSD 2.x in the HOOMD schema.
    Gsd,
    /// `.xyz`: extended XYZ.
    Xyz,
}

impl TrajectoryFormat {
    /// The format of `path` by its extension, or [`crate::DpdError::InvalidParameter`] naming
    /// `trajectory`.
    pub fn of(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("gsd") => Ok(Self::Gsd),
            Some(e) if e.eq_ignore_ascii_case("xyz") => Ok(Self::Xyz),
            _ => Err(invalid(
                "trajectory",
                path.display(),
                "the extension must be .gsd or .xyz",
            )),
        }
    }
}

/// Which files a run writes. Every interval must be at least 1 and every output file's folder
/// must exist ([`Self::validate`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// Trajectory file (`.gsd` or `.xyz`).
    pub trajectory: Option<PathBuf>,
    /// Steps between trajectory frames.
    pub trajectory_every: u64,
    /// Thermo log (CSV).
    pub log: Option<PathBuf>,
    /// Steps between log rows.
    pub log_every: u64,
    /// Checkpoint file, rewritten atomically.
    pub checkpoint: Option<PathBuf>,
    /// Steps between checkpoints (one is also written at the end of the run).
    pub checkpoint_every: u64,
    /// Checkpoint to continue from instead of starting afresh.
    pub restart: Option<PathBuf>,
}

impl Default for Outputs {
    fn default() -> Self {
        Self {
            trajectory: None,
            trajectory_every: 100,
            log: None,
            log_every: 100,
            checkpoint: None,
            checkpoint_every: 10_000,
            restart: None,
        }
    }
}

/// `path` with `.runK` before its extension (`a/x.gsd` becomes `a/x.run3.gsd`).
pub fn run_path(path: &Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(e) => format!("{stem}.run{k}.{}", e.to_string_lossy()),
        None => format!("{stem}.run{k}"),
    };
    path.with_file_name(name)
}

impl Outputs {
    /// Whether the plan writes nothing and restores nothing.
    pub fn is_empty(&self) -> bool {
        [&self.trajectory, &self.log, &self.checkpoint, &self.restart]
            .iter()
            .all(|p| p.is_none())
    }

    /// Check the plan before any work: every interval `>= 1`, a known trajectory extension,
    /// every output file's folder existing, and the restart file existing. Errors are
    /// [`crate::DpdError::InvalidParameter`] naming the setting (`trajectory_every`, `log`,
    /// ...).
    pub fn validate(&self) -> Result<()> {
        self.validate_restart(self.restart.clone(), "no such checkpoint file")
    }

    /// [`Self::validate`] for a sweep of runs written by [`Self::for_run`]: the restart file
    /// must be that of run 0 (`run_path(restart, 0)`), the first to start, instead of
    /// `restart` itself. Errors name the setting as [`Self::validate`]'s do.
    pub fn validate_sweep(&self) -> Result<()> {
        let first = self.restart.as_deref().map(|r| run_path(r, 0));
        let reason = "no checkpoint of run 0 (a sweep's run K restarts from PATH with .runK before its extension)";
        self.validate_restart(first, reason)
    }

    /// The files' own settings ([`Self::validate_files`]), and `restart`, which must exist.
    fn validate_restart(&self, restart: Option<PathBuf>, reason: &'static str) -> Result<()> {
        self.validate_files()?;
        match (&self.restart, restart) {
            (Some(r), Some(file)) if !file.is_file() => {
                Err(invalid("restart", r.display(), reason))
            }
            _ => Ok(()),
        }
    }

    /// [`Self::validate`] without the restart file (the files' own settings).
    fn validate_files(&self) -> Result<()> {
        for (name, n) in [
            ("trajectory_every", self.trajectory_every),
            ("log_every", self.log_every),
            ("checkpoint_every", self.checkpoint_every),
        ] {
            if n == 0 {
                return Err(invalid(name, "0", "must be at least 1"));
            }
        }
        if let Some(t) = &self.trajectory {
            TrajectoryFormat::of(t)?;
        }
        for (name, path) in [
            ("trajectory", &self.trajectory),
            ("log", &self.log),
            ("checkpoint", &self.checkpoint),
        ] {
            if let Some(p) = path {
                check_output_path(name, p)?;
            }
        }
        Ok(())
    }

    /// The plan of run `k` of several: every file name gets `.runK` before its extension
    /// ([`run_path`]), the restart file's too.
    pub fn for_run(&self, k: usize) -> Self {
        let f = |p: &Option<PathBuf>| p.as_deref().map(|p| run_path(p, k));
        Self {
            trajectory: f(&self.trajectory),
            log: f(&self.log),
            checkpoint: f(&self.checkpoint),
            restart: f(&self.restart),
            ..self.clone()
        }
    }

    /// [`Self::for_run`], with the restart file kept only where it exists: in a sweep that
    /// was killed, the runs that had not started yet start afresh.
    pub fn for_run_continuing(&self, k: usize) -> Self {
        let mut plan = self.for_run(k);
        plan.restart = plan.restart.filter(|p| p.is_file());
        plan
    }

    /// Attach the plan's writers to `sim` as operations: the trajectory (`gsd` or `xyz`), the
    /// thermo log (`thermo-log`, [`DEFAULT_THERMO_COLUMNS`]) and the checkpointer
    /// (`checkpoint`, every `checkpoint_every` steps and at the end of every run). The
    /// restart file is [`Self::prepare`]'s.
    pub fn attach<D: Dim>(&self, sim: &mut Simulation<D>) -> Result<()> {
        self.attach_to(&mut sim.ops)
    }

    /// [`Self::attach`] to a list of operations (a serial or a distributed run's).
    pub(crate) fn attach_to<D: Dim>(&self, ops: &mut Operations<D>) -> Result<()> {
        self.validate_files()?;
        if let Some(t) = &self.trajectory {
            let every = self.trajectory_every;
            match TrajectoryFormat::of(t)? {
                TrajectoryFormat::Gsd => {
                    ops.add(GsdTrajectory::<D>::new(t, every)?);
                }
                TrajectoryFormat::Xyz => {
                    ops.add(XyzWriter::<D>::new(t, every)?);
                }
            }
        }
        if let Some(l) = &self.log {
            ops.add(ThermoLog::new(l, DEFAULT_THERMO_COLUMNS, self.log_every)?);
        }
        if let Some(c) = &self.checkpoint {
            ops.add(Checkpointer::new(c, self.checkpoint_every)?);
        }
        Ok(())
    }

    /// Attach the plan's writers to `sim` ([`Self::attach`]) and, with a restart file,
    /// continue the run saved there ([`Simulation::continue_from`]): the program builds its
    /// run and its operations as for a fresh start and calls this, and a restarted run is the
    /// uninterrupted one, bit for bit. The checkpoint must be of a run built the same way
    /// (every setting and the description are compared; the first that differs is refused,
    /// named).
    pub fn prepare<D: Dim>(&self, sim: &mut Simulation<D>) -> Result<()> {
        self.attach(sim)?;
        match &self.restart {
            Some(r) => sim.continue_from(r),
            None => Ok(()),
        }
    }
}

/// Writes a checkpoint of the whole simulation, every operation's state included, every
/// `every` steps and at the end of every run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Checkpointer {
    path: PathBuf,
    every: u64,
}

impl Checkpointer {
    /// Checkpoints to `path` (in a folder that exists) every `every` steps (at least 1).
    pub fn new(path: impl AsRef<Path>, every: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        check_output_path("checkpoint", &path)?;
        if every == 0 {
            return Err(invalid("checkpoint_every", "0", "must be at least 1"));
        }
        Ok(Self { path, every })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl<D: Dim> Operation<D> for Checkpointer {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every).and_at_end()
    }

    fn kind(&self) -> &'static str {
        "checkpoint"
    }

    fn needs_virial(&self) -> bool {
        false
    }

    fn save(&self) -> Result<Option<Vec<u8>>> {
        super::encode(self).map(Some)
    }

    /// The saved interval, but the file this checkpointer names (a program that continues a
    /// run writes its checkpoints where it says).
    fn load(&mut self, bytes: &[u8], _step: u64) -> Result<()> {
        self.every = decode::<Self>(bytes, "operation")?.every;
        Ok(())
    }

    fn act(&mut self, _s: &Snapshot<'_, D>) -> Result<Flow> {
        Ok(Flow::Checkpoint(self.path.clone()))
    }
}

/// Calls a function with the step count every `every` steps and at the end of every run (a
/// progress bar, a log line); not saved in checkpoints.
pub struct Progress {
    every: u64,
    tell: Arc<dyn Fn(u64) + Send + Sync>,
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("every", &self.every)
            .finish()
    }
}

impl Progress {
    /// Call `tell(step)` every `every` steps (at least 1) and at the end of every run.
    pub fn new(every: u64, tell: impl Fn(u64) + Send + Sync + 'static) -> Self {
        Self {
            every: every.max(1),
            tell: Arc::new(tell),
        }
    }
}

impl<D: Dim> Operation<D> for Progress {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every).and_at_end()
    }

    fn kind(&self) -> &'static str {
        "progress"
    }

    fn needs_virial(&self) -> bool {
        false
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        (self.tell)(s.step);
        Ok(Flow::Continue)
    }
}

/// The operations of the crate, rebuilt by kind from a checkpoint's state (written at step
/// `step`): what [`Simulation::restore`] re-attaches.
pub fn crate_operations<D: RigidDim>(
    kind: &str,
    state: &[u8],
    step: u64,
) -> Option<Result<Box<dyn Operation<D>>>> {
    fn whole<D: RigidDim, T: Operation<D> + serde::de::DeserializeOwned>(
        state: &[u8],
    ) -> Result<Box<dyn Operation<D>>> {
        Ok(Box::new(decode::<T>(state, "operation")?))
    }
    fn writer<D: RigidDim, F: Writes<D>>(state: &[u8], step: u64) -> Result<Box<dyn Operation<D>>> {
        Ok(Box::new(Writer::<F>::from_saved(state, step)?))
    }
    Some(match kind {
        "gsd" => writer::<D, GsdFile<D>>(state, step),
        "xyz" => writer::<D, XyzFile<D>>(state, step),
        "thermo-log" => writer::<D, LogFile>(state, step),
        "checkpoint" => whole::<D, Checkpointer>(state),
        "rheology" => whole::<D, crate::rheology::RheologySampler<D>>(state),
        "diffusion" => whole::<D, crate::observe::CentreDiffusion<D>>(state),
        "leaks" => whole::<D, crate::observe::LeakCheck>(state),
        "body-pairs" => whole::<D, crate::observe::BodyPairs<D>>(state),
        "springs" => whole::<D, crate::observe::SpringForces>(state),
        "green-kubo" => whole::<D, crate::observe::StressAutocorrelation<D>>(state),
        "oscillatory" => whole::<D, crate::observe::OscillatoryShear>(state),
        _ => return None,
    })
}
impl<D: RigidDim> Simulation<D> {
    /// The simulation saved at `path` ([`Simulation::checkpoint`] or a [`Checkpointer`]),
    /// rebuilt from the file alone and ready to continue bit for bit: the force, integrator,
    /// box and bodies of the saved run, and every operation of the crate it held (samplers,
    /// writers, which continue their files after the checkpoint's step, the checkpointer).
    /// The saved state of an operation written elsewhere waits for [`Simulation::attach`]
    /// under its name. Runs on all cores; [`Simulation::set_threads`] changes that.
    ///
    /// ```
    /// use dpd_core::prelude::*;
    ///
    /// let boundary = Periodic::<D2>::cube(8.0)?;
    /// let particles = Particles::random_fluid(&boundary, 256, 1.0, 1.0, 7)?;
    /// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
    ///     .threads(1)
    ///     .build()?;
    /// sim.run(50)?;
    /// let path = std::env::temp_dir().join("doc-restore.ckpt");
    /// sim.checkpoint(&path)?;
    /// let mut again = Simulation::<D2>::restore(&path)?;
    /// sim.run(50)?;
    /// again.run(50)?;
    /// assert_eq!(sim.particles().positions(), again.particles().positions());
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn restore(path: impl AsRef<Path>) -> Result<Self> {
        let c = super::Checkpoint::load(path)?;
        Self::from_checkpoint(&c)
    }

    /// [`Self::restore`] from a checkpoint in memory.
    pub fn from_checkpoint(c: &super::Checkpoint) -> Result<Self> {
        Self::from_checkpoint_with(c, crate::bodies::crate_bodies::<D>, crate_operations::<D>)
    }
}
