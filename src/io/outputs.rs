//! An output plan: which trajectory, thermo log and checkpoint files a run writes and how
//! often, checked before any work ([`Outputs::validate`]) and carried out by
//! [`run_with_outputs`] while the simulation steps.
//!
//! A trajectory's format follows its extension: `.gsd` (GSD 2.x, HOOMD schema, [`GsdTrajectory`])
//! or `.xyz` (extended XYZ, [`XyzWriter`]); both open in OVITO. The log is a CSV thermo log
//! ([`ThermoLog`], [`DEFAULT_THERMO_COLUMNS`]). Checkpoints are written atomically
//! ([`crate::simulation::Simulation::checkpoint`]) every `checkpoint_every` steps (by the
//! step count) and at the end of the run.

use super::frames::Labels;
use super::thermo::{ThermoLog, DEFAULT_THERMO_COLUMNS};
use super::trajectory::GsdTrajectory;
use super::xyz::XyzWriter;
use super::Persist;
use crate::bodies::BodyHooks;
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::forces::PairForce;
use crate::geometry::Dim;
use crate::integrators::Integrator;
use crate::simulation::{Observer, Simulation, SimulationBuilder};
use std::path::{Path, PathBuf};

/// The format of a trajectory file, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// `.gsd`: GSD 2.x in the HOOMD schema.
    Gsd,
    /// `.xyz`: extended XYZ.
    Xyz,
}

impl TrajectoryFormat {
    /// The format of `path` by its extension, or [`DpdError::InvalidParameter`] naming
    /// `trajectory`.
    pub fn of(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("gsd") => Ok(Self::Gsd),
            Some(e) if e.eq_ignore_ascii_case("xyz") => Ok(Self::Xyz),
            _ => Err(DpdError::InvalidParameter {
                name: "trajectory",
                value: path.display().to_string(),
                reason: "the extension must be .gsd or .xyz",
            }),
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
        .map(|s| s.to_string_lossy().into_owned())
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
        self.trajectory.is_none()
            && self.log.is_none()
            && self.checkpoint.is_none()
            && self.restart.is_none()
    }

    /// Check the plan before any work: every interval `>= 1`, a known trajectory extension,
    /// every output file's folder existing, and the restart file existing. Errors are
    /// [`DpdError::InvalidParameter`] naming the setting (`trajectory_every`, `log`, ...).
    pub fn validate(&self) -> Result<()> {
        for (name, n) in [
            ("trajectory_every", self.trajectory_every),
            ("log_every", self.log_every),
            ("checkpoint_every", self.checkpoint_every),
        ] {
            if n == 0 {
                return Err(DpdError::InvalidParameter {
                    name,
                    value: "0".into(),
                    reason: "must be at least 1",
                });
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
            let Some(p) = path else { continue };
            if p.file_name().is_none() || p.is_dir() {
                return Err(DpdError::InvalidParameter {
                    name,
                    value: p.display().to_string(),
                    reason: "must name a file, not a folder",
                });
            }
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
            if let Some(d) = parent {
                if !d.is_dir() {
                    return Err(DpdError::InvalidParameter {
                        name,
                        value: p.display().to_string(),
                        reason: "its folder does not exist",
                    });
                }
            }
        }
        if let Some(r) = &self.restart {
            if !r.is_file() {
                return Err(DpdError::InvalidParameter {
                    name: "restart",
                    value: r.display().to_string(),
                    reason: "no such checkpoint file",
                });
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

    /// The builder to start from: `fresh` as it is, or, with a restart file, the saved run
    /// ([`SimulationBuilder::restore_file`]) with the pair force `force` and `fresh`'s
    /// thread count left to the caller. A checkpoint of another kind of run is
    /// [`DpdError::Incompatible`].
    pub fn builder<D, B, F, I, C>(
        &self,
        fresh: SimulationBuilder<D, B, F, I, C>,
        force: F,
    ) -> Result<SimulationBuilder<D, B, F, I, C>>
    where
        D: Dim,
        B: Boundary<D> + Persist,
        F: PairForce<D>,
        I: Integrator<D> + Persist,
        C: BodyHooks<D> + Persist,
    {
        match &self.restart {
            Some(p) => SimulationBuilder::restore_file(p, force),
            None => Ok(fresh),
        }
    }

    /// Open the trajectory and the log (created anew, also after a restart) for particles
    /// `labels` describes.
    pub fn open<D: Dim>(&self, labels: Labels) -> Result<Writers<D>> {
        self.validate()?;
        let (mut gsd, mut xyz) = (None, None);
        if let Some(t) = &self.trajectory {
            match TrajectoryFormat::of(t)? {
                TrajectoryFormat::Gsd => {
                    gsd = Some(GsdTrajectory::create(t, labels, self.trajectory_every)?)
                }
                TrajectoryFormat::Xyz => {
                    xyz = Some(XyzWriter::create(t, labels, self.trajectory_every)?)
                }
            }
        }
        let log = match &self.log {
            Some(p) => Some(ThermoLog::create(
                p,
                DEFAULT_THERMO_COLUMNS,
                self.log_every,
            )?),
            None => None,
        };
        Ok(Writers {
            gsd,
            xyz,
            log,
            checkpoint: self.checkpoint.clone(),
            checkpoint_every: self.checkpoint_every,
        })
    }
}

/// The open files of an [`Outputs`] plan.
#[derive(Debug)]
pub struct Writers<D: Dim> {
    gsd: Option<GsdTrajectory<D>>,
    xyz: Option<XyzWriter<D>>,
    log: Option<ThermoLog>,
    checkpoint: Option<PathBuf>,
    checkpoint_every: u64,
}

impl<D: Dim> Writers<D> {
    /// No files (what an empty plan opens).
    pub fn none() -> Self {
        Self {
            gsd: None,
            xyz: None,
            log: None,
            checkpoint: None,
            checkpoint_every: u64::MAX,
        }
    }

    /// Trajectory frames written so far.
    pub fn frames(&self) -> u64 {
        self.gsd.as_ref().map_or(0, |g| g.n_frames())
            + self.xyz.as_ref().map_or(0, |x| x.n_frames())
    }

    /// Log rows written so far.
    pub fn log_rows(&self) -> u64 {
        self.log.as_ref().map_or(0, |l| l.rows())
    }
}

/// What is left of consecutive phases of `phases[k]` steps each (equilibration, production)
/// after `done` steps: a run restarted at step `done` runs only these.
pub fn remaining<const N: usize>(done: u64, phases: [u64; N]) -> [u64; N] {
    let mut start = 0u64;
    phases.map(|len| {
        let end = start.saturating_add(len);
        let left = end.saturating_sub(done.max(start));
        start = end;
        left
    })
}

/// Run `steps` steps of `sim` with `observers`, writing the plan's files on the way:
/// trajectory frames and log rows when due (as observers), a checkpoint whenever the step
/// count is a multiple of the checkpoint interval and at the end.
pub fn run_with_outputs<D, B, F, I, C>(
    sim: &mut Simulation<D, B, F, I, C>,
    steps: u64,
    observers: &mut [&mut dyn Observer<D, B>],
    writers: &mut Writers<D>,
) -> Result<()>
where
    D: Dim,
    B: Boundary<D> + Persist,
    F: PairForce<D>,
    I: Integrator<D> + Persist,
    C: BodyHooks<D> + Persist,
{
    let end = sim.step_count().saturating_add(steps);
    while sim.step_count() < end {
        let now = sim.step_count();
        let next = match &writers.checkpoint {
            Some(_) => {
                let every = writers.checkpoint_every.max(1);
                (now / every)
                    .saturating_add(1)
                    .saturating_mul(every)
                    .min(end)
            }
            None => end,
        };
        {
            let mut all: Vec<&mut dyn Observer<D, B>> = Vec::with_capacity(observers.len() + 3);
            for o in observers.iter_mut() {
                all.push(&mut **o);
            }
            if let Some(g) = writers.gsd.as_mut() {
                all.push(g);
            }
            if let Some(x) = writers.xyz.as_mut() {
                all.push(x);
            }
            if let Some(l) = writers.log.as_mut() {
                all.push(l);
            }
            sim.run(next - now, &mut all)?;
        }
        if let Some(p) = &writers.checkpoint {
            sim.checkpoint(p)?;
        }
    }
    Ok(())
}
