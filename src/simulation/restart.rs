//! Checkpoints of a whole [`Simulation`] and bitwise-exact restarts from them.
//!
//! A checkpoint holds the sections [`CHECKPOINT_SECTIONS`] names, each a
//! [`Persist`] codec of [`crate::io::state`]. A restart rebuilds the neighbour list from the
//! saved reference positions and sliding state of its last build (so the storage order, the
//! pairs and their summation order are those of the saved run), takes the forces from the file
//! rather than recomputing them (they were computed with the last step's half-step
//! velocities), and keys the pair noise with the saved step count. The continuation is then
//! bit for bit the uninterrupted run, on any thread count (`tests/restart.rs`).

use super::{Resume, Simulation, SimulationBuilder};
use crate::bodies::BodyHooks;
use crate::boundary::Boundary;
use crate::error::Result;
use crate::forces::{PairForce, VirialEnergy};
use crate::geometry::Dim;
use crate::integrators::Integrator;
use crate::io::{Checkpoint, Persist, RunState};
use crate::neighbours::ListState;
use crate::system::Particles;
use std::path::Path;

/// The sections of a simulation's checkpoint, in file order: `particles` (every array in
/// storage order, ids, species, groups), `boundary` (the box, with the Lees-Edwards clock),
/// `bodies`, `integrator`, `run` ([`RunState`]), `neighbours` (the list's last build,
/// [`ListState`]) and `measure` (the last measured pair virial and energy).
pub const CHECKPOINT_SECTIONS: [&str; 7] = [
    "particles",
    "boundary",
    "bodies",
    "integrator",
    "run",
    "neighbours",
    "measure",
];

impl<D, B, F, I, C> Simulation<D, B, F, I, C>
where
    D: Dim,
    B: Boundary<D> + Persist,
    F: PairForce<D>,
    I: Integrator<D> + Persist,
    C: BodyHooks<D> + Persist,
{
    /// The state as a checkpoint (sections [`CHECKPOINT_SECTIONS`]): everything a bitwise
    /// continuation needs ([`SimulationBuilder::restore`]). The thread count is not part of
    /// it (results do not depend on it).
    pub fn to_checkpoint(&self) -> Result<Checkpoint> {
        let mut c = Checkpoint::new::<D>();
        c.put("particles", &self.particles)?;
        c.put("boundary", &self.boundary)?;
        c.put("bodies", &self.bodies)?;
        c.put("integrator", &self.integrator)?;
        let list = self.interactions.list();
        let run = RunState {
            step: self.step,
            dt: self.dt,
            seed: self.noise.seed(),
            skin: list.skin(),
            max_step_displacement: self.max_displacement,
            runaway_factor: self.runaway.factor,
            runaway_reference: self.runaway.reference,
            n_species: self.interactions.force().n_species() as u64,
            auto_skin: self.auto_skin,
        };
        c.put("run", &run)?;
        // `build` always builds the list once, so there is a state to save
        let state = list
            .state()
            .ok_or_else(|| crate::error::DpdError::InvalidParameter {
                name: "neighbour list",
                value: "never built".into(),
                reason: "a checkpoint needs the list's last build",
            })?;
        c.put("neighbours", &state)?;
        c.put("measure", self.interactions.measure())?;
        Ok(c)
    }

    /// Write [`Self::to_checkpoint`] to `path` atomically ([`Checkpoint::save_atomic`]): a
    /// failure or a kill during the write leaves any previous file at `path` as it was.
    pub fn checkpoint(&self, path: impl AsRef<Path>) -> Result<()> {
        self.to_checkpoint()?.save_atomic(path)
    }
}

impl<D, B, F, I, C> SimulationBuilder<D, B, F, I, C>
where
    D: Dim,
    B: Boundary<D> + Persist,
    F: PairForce<D>,
    I: Integrator<D> + Persist,
    C: BodyHooks<D> + Persist,
{
    /// A builder that continues the run saved in `checkpoint` ([`Simulation::to_checkpoint`])
    /// with the pair force `force` (not saved: it is code). Its [`Self::build`] restores the
    /// neighbour list and forces instead of computing them, so the run continues bit for bit.
    /// Set [`Self::threads`] as wanted; changing `dt`, the seed, the skin or the checks
    /// gives a valid run that is no longer the continuation.
    ///
    /// Errors: [`crate::DpdError::Incompatible`] for a checkpoint of another dimension, box,
    /// body type or integrator (its section kinds differ), or another species count than
    /// `force` has; [`crate::DpdError::MissingSection`] and the container's errors
    /// ([`crate::io::checkpoint`]) for a damaged file.
    pub fn restore(checkpoint: &Checkpoint, force: F) -> Result<Self> {
        let c = checkpoint;
        c.expect_dimension::<D>()?;
        let run: RunState = c.get("run")?;
        c.expect_equal(
            "species of the pair force",
            force.n_species() as u64,
            run.n_species,
        )?;
        let particles: Particles<D> = c.get("particles")?;
        let boundary: B = c.get("boundary")?;
        let bodies: C = c.get("bodies")?;
        let integrator: I = c.get("integrator")?;
        let list: ListState<D> = c.get("neighbours")?;
        let measure: VirialEnergy = c.get("measure")?;
        Ok(Self {
            boundary,
            particles,
            bodies,
            force,
            integrator,
            dt: run.dt,
            seed: run.seed,
            skin: (!run.auto_skin).then_some(run.skin),
            max_displacement: Some(run.max_step_displacement),
            runaway: run.runaway_factor,
            threads: None,
            parallel_from: crate::parallel::MIN_PARALLEL_PARTICLES,
            resume: Some(Box::new(Resume {
                list,
                step: run.step,
                runaway_reference: run.runaway_reference,
                measure,
                source: c.source().to_string(),
            })),
        })
    }

    /// [`Self::restore`] from the file at `path` ([`Checkpoint::load`]).
    pub fn restore_file(path: impl AsRef<Path>, force: F) -> Result<Self> {
        Self::restore(&Checkpoint::load(path)?, force)
    }
}
