//! Checkpoints of a whole [`Simulation`] and bitwise-exact restarts from them.
//!
//! A checkpoint holds the sections [`CHECKPOINT_SECTIONS`] names: the run's [`Setup`] (what
//! the force, integrator, bodies, box and settings are), every array of the particles in
//! storage order, the box with its clock, the bodies' whole state, the step count, the
//! neighbour list's last build, the last measured virial, and every operation's state by name.
//! A restart rebuilds the neighbour list from the saved reference positions and sliding state
//! of its last build (so the storage order, the pairs and their summation order are those of
//! the saved run), takes the forces from the file rather than recomputing them (they were
//! computed with the last step's half-step velocities), and keys the pair noise with the saved
//! step count. The continuation is then bit for bit the uninterrupted run, on any thread count.
//!
//! There are two ways back:
//! - [`Simulation::from_checkpoint_with`] (and `Simulation::restore`, which supplies the
//!   crate's own kinds of bodies and operations) builds everything from the file;
//! - [`Simulation::continue_from`] takes the state into a simulation the program built again
//!   as it built the first (with its own force, integrator, bodies and operations, which may
//!   be written outside the crate), after checking that every setting is the saved run's:
//!   another `a`, `kBT`, integrator, body type, box or description is refused, naming it.

use super::operations::{Operation, Operations, SavedOperation};
use super::{Resume, Simulation, SimulationBuilder};
use crate::bodies::BodyHooks;
use crate::boundary::{Boundary, SimBox};
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::forces::{ForceSpec, VirialEnergy};
use crate::geometry::{Dim, Vector};
use crate::integrators::IntegratorKind;
use crate::io::Checkpoint;
use crate::neighbours::ListState;
use crate::system::Particles;
use std::path::Path;

/// The sections of a simulation's checkpoint, in file order: `setup` ([`Setup`]),
/// `particles` (every array in storage order, ids, species, groups), `boundary` (the box,
/// with the Lees-Edwards clock), `bodies` (of the bodies' kind), `run` (step count and the
/// runaway check's reference), `neighbours` (the list's last build, [`ListState`]),
/// `measure` (the last measured virial and energy) and `operations`
/// ([`SavedOperation`]s).
pub const CHECKPOINT_SECTIONS: [&str; 8] = [
    "setup",
    "particles",
    "boundary",
    "bodies",
    "run",
    "neighbours",
    "measure",
    "operations",
];

/// Rebuilds bodies of a kind it knows from their saved state (`None`: not one of its kinds).
pub type BodiesRegistry<D> = fn(&str, &[u8]) -> Option<Result<Box<dyn BodyHooks<D>>>>;

/// Rebuilds an operation of a kind it knows from its saved state, as of the checkpoint's step
/// (`None`: not one of its kinds).
pub type OperationRegistry<D> = fn(&str, &[u8], u64) -> Option<Result<Box<dyn Operation<D>>>>;

/// What a run is, beyond its state: the force, the integrator, the bodies' kind, the box and
/// the settings. A checkpoint holds it; [`Simulation::continue_from`] compares it field by
/// field with the simulation it continues in.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Setup {
    /// The pair force.
    pub force: ForceSpec,
    /// The integrator's name.
    pub integrator: String,
    /// The integrator by kind (`None` for one written outside the crate).
    pub integrator_kind: Option<IntegratorKind>,
    /// The bodies' kind ([`BodyHooks::kind`]).
    pub bodies: String,
    /// Particles in all.
    pub particles: usize,
    /// The box's kind (`periodic`, `lees-edwards`).
    pub boundary: String,
    /// The box's side lengths.
    pub lengths: Vec<f64>,
    /// The shear protocol of a Lees-Edwards box.
    pub protocol: Option<crate::boundary::ShearProtocol>,
    /// Time step.
    pub dt: f64,
    /// Seed of the pair noise.
    pub seed: u64,
    /// A fixed Verlet skin, `None` when it is chosen at every build.
    pub skin: Option<f64>,
    /// Largest displacement of a particle in one step.
    pub max_step_displacement: f64,
    /// Temperature-runaway factor.
    pub temperature_runaway: f64,
    /// The run's description ([`SimulationBuilder::describe`]).
    pub description: Option<String>,
}

/// The step count and the runaway check's reference.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct RunState {
    pub(crate) step: u64,
    pub(crate) runaway_reference: f64,
}

/// Everything the sections [`CHECKPOINT_SECTIONS`] hold, borrowed from a run: what
/// [`Simulation::to_checkpoint`] writes, and what a distributed run writes from its state
/// gathered on one rank, so that both files are read alike.
pub(crate) struct SavedRun<'a, D: Dim> {
    pub(crate) setup: Setup,
    /// In the storage order of the list's last build.
    pub(crate) particles: &'a Particles<D>,
    pub(crate) boundary: &'a SimBox<D>,
    pub(crate) bodies: &'a dyn BodyHooks<D>,
    pub(crate) run: RunState,
    pub(crate) list: ListState<D>,
    pub(crate) measure: &'a VirialEnergy,
    pub(crate) operations: Vec<SavedOperation>,
}

impl<D: Dim> SavedRun<'_, D> {
    /// The checkpoint of these sections.
    pub(crate) fn checkpoint(&self) -> Result<Checkpoint> {
        let mut c = Checkpoint::new::<D>();
        c.put("setup", &self.setup)?;
        c.put("particles", self.particles)?;
        c.set_count("particles", self.particles.len() as u64);
        c.put("boundary", self.boundary)?;
        c.put_section("bodies", &self.bodies.kind(), 1, self.bodies.save()?)?;
        c.put("run", &self.run)?;
        c.put("neighbours", &self.list)?;
        c.put("measure", self.measure)?;
        c.put("operations", &self.operations)?;
        Ok(c)
    }
}

/// The state a run continues from ([`Simulation::continue_from`], and a distributed run's),
/// read from a checkpoint and checked against the run that continues it.
pub(crate) struct Continuation<D: Dim> {
    pub(crate) run: RunState,
    pub(crate) particles: Particles<D>,
    pub(crate) boundary: SimBox<D>,
    pub(crate) list: ListState<D>,
    pub(crate) measure: VirialEnergy,
    pub(crate) saved: Vec<SavedOperation>,
    /// The run's bodies with the saved state.
    pub(crate) bodies: Box<dyn BodyHooks<D>>,
}

impl<D: Dim> Continuation<D> {
    /// Read `c` for a run of setup `here` with the operations `ops` and the bodies `bodies`:
    /// every setting must be the saved one ([`expect_setup`]), the particles and list must fit
    /// the box, an operation's saved state must be of its kind, and the bodies must take
    /// theirs. Nothing of the run changes.
    pub(crate) fn read(
        c: &Checkpoint,
        here: &Setup,
        ops: &Operations<D>,
        bodies: &dyn BodyHooks<D>,
    ) -> Result<Self> {
        c.expect_dimension::<D>()?;
        expect_setup(here, c)?;
        let (run, particles, boundary) = (c.get("run")?, c.get("particles")?, c.get("boundary")?);
        let (list, measure) = (c.get("neighbours")?, c.get("measure")?);
        let saved: Vec<SavedOperation> = c.get("operations")?;
        check_restored(&particles, &list, &boundary, c.source())?;
        ops.check_saved(&saved, c)?;
        let mut bodies = bodies.clone_bodies();
        bodies
            .load(c.section("bodies")?.data())
            .map_err(|e| c.located(e))?;
        Ok(Self {
            run,
            particles,
            boundary,
            list,
            measure,
            saved,
            bodies,
        })
    }
}

/// Reject a saved state whose particles and list do not fit each other or the box: the
/// list's reference positions must be one per particle and inside the box, every position
/// finite.
pub(crate) fn check_restored<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    list: &ListState<D>,
    boundary: &B,
    source: &str,
) -> Result<()> {
    let bad = |expected: &str, found: String| DpdError::Incompatible {
        path: source.into(),
        what: "particles and box".into(),
        expected: expected.into(),
        found,
    };
    if list.reference.len() != particles.len() {
        return Err(bad(
            "one reference position per particle",
            format!("{} for {} particles", list.reference.len(), particles.len()),
        ));
    }
    if let Some((k, r)) = list
        .reference
        .iter()
        .enumerate()
        .find(|&(_, &r)| !boundary.contains(r))
    {
        return Err(bad(
            "every reference position inside the box",
            format!("reference position {r} of particle {k} (storage index)"),
        ));
    }
    if let Some((k, r)) = particles
        .positions()
        .iter()
        .enumerate()
        .find(|(_, r)| !r.is_finite())
    {
        return Err(bad(
            "every position finite",
            format!("position {r} of particle {k} (storage index)"),
        ));
    }
    Ok(())
}

/// The first place where `a` and `b` differ, as a dotted path with both values.
pub(crate) fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                match y.get(k) {
                    Some(vb) => {
                        if let Some(d) = first_difference(va, vb, &join(k)) {
                            return Some(d);
                        }
                    }
                    None => return Some((join(k), va.to_string(), "(nothing)".into())),
                }
            }
            y.iter()
                .find(|(k, _)| !x.contains_key(*k))
                .map(|(k, vb)| (join(k), "(nothing)".into(), vb.to_string()))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(k, (va, vb))| first_difference(va, vb, &format!("{path}[{k}]"))),
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

impl<D: Dim> Simulation<D> {
    /// What this run is, beyond its state (see [`Setup`]).
    pub fn setup(&self) -> Setup {
        self.setup.clone()
    }

    /// The state as a checkpoint (sections [`CHECKPOINT_SECTIONS`]): everything a bitwise
    /// continuation needs, every operation's state included. The thread count is not part of
    /// it (results do not depend on it).
    pub fn to_checkpoint(&self) -> Result<Checkpoint> {
        // `build` always builds the list once, so there is a state to save
        let list = self.interactions.list().state().ok_or_else(|| {
            invalid(
                "neighbour list",
                "never built",
                "a checkpoint needs the list's last build",
            )
        })?;
        SavedRun {
            setup: self.setup(),
            particles: &self.particles,
            boundary: &self.boundary,
            bodies: &*self.bodies,
            run: RunState {
                step: self.step,
                runaway_reference: self.runaway.reference,
            },
            list,
            measure: self.interactions.measure(),
            operations: self.ops.saved()?,
        }
        .checkpoint()
    }

    /// Write [`Self::to_checkpoint`] to `path` atomically ([`Checkpoint::save_atomic`]), after
    /// flushing every operation's files: a failure or a kill during the write leaves any
    /// previous file at `path` as it was.
    pub fn checkpoint(&mut self, path: impl AsRef<Path>) -> Result<()> {
        self.write_checkpoint(path.as_ref())
    }

    pub(crate) fn write_checkpoint(&mut self, path: &Path) -> Result<()> {
        self.ops.flush()?;
        self.to_checkpoint()?.save_atomic(path)
    }

    /// The simulation saved in `checkpoint`, rebuilt from it alone: the force and the
    /// integrator from their descriptions, the bodies by `bodies` and the operations by
    /// `operations` (registries of the kinds they know; the saved state of an operation of
    /// another kind waits for [`Self::attach`] under its name). Set the threads afterwards
    /// with [`Self::set_threads`] if wanted.
    ///
    /// Errors: [`DpdError::Incompatible`] for a checkpoint of another dimension, a force,
    /// integrator or bodies written outside the crate (continue those with
    /// [`Self::continue_from`]), and the container's errors for a damaged file.
    pub fn from_checkpoint_with(
        c: &Checkpoint,
        bodies: BodiesRegistry<D>,
        operations: OperationRegistry<D>,
    ) -> Result<Self> {
        let builder = SimulationBuilder::from_checkpoint(c, bodies)?;
        let step = builder.resume.as_ref().map_or(0, |r| r.step);
        let mut sim = builder.build()?;
        sim.ops.restore(c, operations, step)?;
        Ok(sim)
    }

    /// Continue the run saved at `path` in this simulation, which the program built again
    /// as it built the run that wrote the checkpoint (the same force, integrator, bodies, box,
    /// settings and description, and its operations attached under the same names): every
    /// setting is compared with the saved [`Setup`] and the first that differs is refused,
    /// named ([`DpdError::Incompatible`], `what` a dotted path such as
    /// `setup.force.dpd.coefficients.uniform.a`); then the particles, box, bodies, step count,
    /// neighbour list and measure are the saved ones, and each operation takes its saved state
    /// (one of another kind under the same name is refused); the crate's writers and
    /// checkpointer keep the files the program gave them ([`crate::io::WriterPlan::keep_own`]),
    /// continued after the checkpoint's step. Saved states no operation here has wait for
    /// [`Self::attach`]. The continuation is the uninterrupted run, bit for bit,
    /// on any thread count.
    pub fn continue_from(&mut self, path: impl AsRef<Path>) -> Result<()> {
        let c = Checkpoint::load(path)?;
        self.continue_from_checkpoint(&c)
    }

    /// [`Self::continue_from`] with a checkpoint in memory.
    pub fn continue_from_checkpoint(&mut self, c: &Checkpoint) -> Result<()> {
        let saved = Continuation::read(c, &self.setup, &self.ops, &*self.bodies)?;
        let (run, list) = (saved.run, saved.list);
        self.particles = saved.particles;
        self.boundary = saved.boundary;
        self.bodies = saved.bodies;
        self.step = run.step;
        self.runaway.reference = run.runaway_reference;
        self.runaway.bound = if run.runaway_reference > 0.0 && self.runaway.factor.is_finite() {
            self.runaway.factor * run.runaway_reference * self.runaway.dof
        } else {
            f64::INFINITY
        };
        let threads = self.step_threads();
        self.interactions.set_threads(threads);
        let pool = self.pool.clone();
        let (particles, boundary, interactions) =
            (&self.particles, &self.boundary, &mut self.interactions);
        pool.install(|| interactions.restore_list(particles, boundary, &list))?;
        *self.interactions.measure_mut() = saved.measure;
        self.update_body_states();
        self.ops.load_saved(saved.saved, run.step, c)
    }

    /// Run the next steps on `n` threads (the results do not depend on it).
    pub fn set_threads(&mut self, n: usize) -> Result<()> {
        self.pool = crate::parallel::Pool::new(crate::parallel::Threads::new(n)?)?;
        Ok(())
    }
}

impl<D: Dim> SimulationBuilder<D> {
    /// What the run this builder makes is ([`Setup`]; after [`Self::check_settings`]): what
    /// its checkpoints hold, for a serial run and a distributed one alike.
    pub(crate) fn setup(&self) -> Setup {
        let lengths = self.boundary.lengths();
        Setup {
            force: self.kernel.spec(),
            integrator: self.integrator.name(),
            integrator_kind: self.integrator.kind(),
            bodies: self.bodies.kind(),
            particles: self.particles.len(),
            boundary: self.boundary.kind().into(),
            lengths: (0..D::D).map(|a| lengths.get(a)).collect(),
            protocol: self.boundary.lees_edwards().map(|b| b.protocol()),
            dt: self.dt,
            seed: self.seed,
            skin: self.skin,
            max_step_displacement: self.max_displacement.unwrap_or(0.5 * self.kernel.cutoff()),
            temperature_runaway: self.runaway,
            description: self.description.clone(),
        }
    }

    /// The builder of the run saved in `c`, set to continue it (the force and the integrator
    /// from their descriptions, the bodies by the registry `bodies`; the operations are the
    /// caller's): what [`Simulation::from_checkpoint_with`] builds, and a distributed run
    /// restored from a file.
    pub(crate) fn from_checkpoint(c: &Checkpoint, bodies: BodiesRegistry<D>) -> Result<Self> {
        c.expect_dimension::<D>()?;
        let setup: Setup = c.get("setup")?;
        let run: RunState = c.get("run")?;
        let kernel = setup.force.kernel::<D>().map_err(|e| located(c, e))?;
        let integrator = match setup.integrator_kind {
            // the saved kind has its substeps as a number, so no stiffness is needed
            Some(k) => k.build::<D>(1.0, 1.0, setup.dt)?,
            None => {
                return Err(c.incompatible(
                    "integrator",
                    "an integrator of the crate (build the simulation with yours and use continue_from)".into(),
                    setup.integrator.clone(),
                ))
            }
        };
        let section = c.section("bodies")?;
        let body_set =
            match bodies(section.kind(), section.data()) {
                Some(b) => b.map_err(|e| located(c, e))?,
                None => return Err(c.incompatible(
                    "bodies",
                    "bodies of the crate (build the simulation with yours and use continue_from)"
                        .into(),
                    section.kind().into(),
                )),
            };
        Ok(SimulationBuilder {
            boundary: c.get("boundary")?,
            particles: c.get("particles")?,
            bodies: body_set,
            kernel,
            integrator,
            dt: setup.dt,
            seed: setup.seed,
            skin: setup.skin,
            max_displacement: Some(setup.max_step_displacement),
            runaway: setup.temperature_runaway,
            threads: None,
            parallel_from: crate::parallel::MIN_PARALLEL_PARTICLES,
            description: setup.description.clone(),
            resume: Some(Box::new(Resume {
                list: c.get("neighbours")?,
                step: run.step,
                runaway_reference: run.runaway_reference,
                measure: c.get("measure")?,
                source: c.source().to_string(),
            })),
            on_flow: false,
        })
    }
}

/// [`DpdError::Incompatible`] naming the first setting of `here` that differs from the
/// setup saved in `c`.
pub(crate) fn expect_setup(here: &Setup, c: &Checkpoint) -> Result<()> {
    let saved: Setup = c.get("setup")?;
    let here = serde_json::to_value(here).map_err(json_error)?;
    let there = serde_json::to_value(&saved).map_err(json_error)?;
    match first_difference(&here, &there, "setup") {
        Some((what, expected, found)) => Err(c.incompatible(&what, expected, found)),
        None => Ok(()),
    }
}

fn located(c: &Checkpoint, e: DpdError) -> DpdError {
    c.located(e)
}

fn json_error(e: serde_json::Error) -> DpdError {
    invalid("setup", e.to_string(), "cannot be written as JSON")
}
