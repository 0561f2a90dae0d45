//! The simulation: [`Simulation`], one type for every scene, its builder, the one step loop
//! ([`Simulation::run`]) and the operations it carries out on the way
//! ([`operations`]: writers, samplers, the checkpointer, the progress line).
//!
//! A simulation's box, pair force, integrator and bodies are chosen at run time and held
//! behind small traits ([`SimBox`], [`PairKernel`], [`Integrator`], [`BodyHooks`]); each is
//! called once per pass or per step. The pair loop and the neighbour list inside
//! [`Interactions`] stay compiled for the force and the box, so the choice costs nothing per
//! pair.

pub use crate::bodies::body_temperatures;
use crate::bodies::{BodyHooks, BodyState, NoBodies};
use crate::boundary::{Boundary, SimBox};
use crate::error::{DpdError, Result, invalid, positive};
use crate::forces::{Interactions, IntoKernel, PairKernel, VirialEnergy};
use crate::geometry::{Dim, Vect, Vector};
use crate::integrators::{Integrator, StepParts, VelocityVerlet};
use crate::noise::PairNoise;
use crate::parallel::{self, Pool, Threads};
use crate::system::Particles;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub mod operations;
mod restart;

pub use operations::{Flow, Handle, Operation, SavedOperation, Trigger};
// for the distributed run, which writes and reads the same sections
pub use restart::{BodiesRegistry, CHECKPOINT_SECTIONS, OperationRegistry, Setup};
#[cfg(feature = "mpi")]
pub(crate) use restart::{Continuation, RunState, SavedRun};

use operations::Operations;

/// What a builder made from a checkpoint carries beyond the components: what restores the
/// run's counters and neighbour list instead of starting afresh.
#[derive(Clone, Debug)]
pub(crate) struct Resume<D: Dim> {
    /// The neighbour list's last build.
    pub(crate) list: crate::neighbours::ListState<D>,
    /// Steps taken (keys the pair noise).
    pub(crate) step: u64,
    /// The temperature-runaway reference of the saved run.
    pub(crate) runaway_reference: f64,
    /// The last measured virial and energy.
    pub(crate) measure: VirialEnergy,
    /// Where the state came from (for errors).
    pub(crate) source: String,
}

/// What an operation sees after a step.
#[derive(Debug)]
pub struct Snapshot<'a, D: Dim> {
    /// Steps taken so far.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// The time step.
    pub dt: f64,
    /// The particles (storage order).
    pub particles: &'a Particles<D>,
    /// The box.
    pub boundary: &'a SimBox<D>,
    /// Virial and potential energy of every internal force at this step's force evaluation:
    /// the pairs' and the bodies' (tethers, constraint forces); measured on the steps an
    /// operation that [`Operation::needs_virial`] acts.
    pub measured: &'a VirialEnergy,
    /// Every body's centre, velocity and kinetic energies ([`BodyHooks::states`]; empty
    /// without bodies). [`Snapshot::body_temperatures`] reduces them.
    pub bodies: &'a [BodyState<D>],
    /// The bodies themselves (their members, for writers that label particles by body).
    pub body_set: &'a dyn BodyHooks<D>,
    /// The pair force and its neighbour list (whose pairs within `r_c + skin` an RDF of short
    /// range can count: [`crate::observe::RadialDistribution::sample_pair_list`]).
    pub interactions: &'a Interactions<D>,
    /// The thermostat's `kBT`, if the force has one.
    pub thermostat: Option<f64>,
    /// The threads an operation may use ([`Snapshot::in_pool`]); the crate's operations give
    /// the same bits for any count.
    pub threads: Threads,
    /// The simulation's thread pool (`None`: everything runs in place).
    pub pool: Option<&'a Pool>,
}

impl<D: Dim> Snapshot<'_, D> {
    /// Run `f(threads)` on the simulation's pool (in place without one, or with one thread),
    /// so that an operation's parallel sums ([`crate::parallel`]) use the simulation's threads.
    pub fn in_pool<R: Send>(&self, f: impl FnOnce(Threads) -> R + Send) -> R {
        let threads = self.threads;
        match self.pool {
            Some(pool) if threads.count() > 1 => pool.install(move || f(threads)),
            _ => f(Threads::serial()),
        }
    }

    /// Translational and rotational temperature of the bodies ([`body_temperatures`]),
    /// `None` without bodies.
    pub fn body_temperatures(&self) -> Option<(f64, f64)> {
        (!self.bodies.is_empty()).then(|| body_temperatures(self.bodies))
    }
}

/// Builds a [`Simulation`]; every value is checked in [`SimulationBuilder::build`]. Clone it
/// to start several runs from one scene.
#[derive(Clone, Debug)]
pub struct SimulationBuilder<D: Dim> {
    pub(crate) boundary: SimBox<D>,
    pub(crate) particles: Particles<D>,
    pub(crate) bodies: Box<dyn BodyHooks<D>>,
    pub(crate) kernel: Box<dyn PairKernel<D>>,
    pub(crate) integrator: Box<dyn Integrator<D>>,
    pub(crate) dt: f64,
    pub(crate) seed: u64,
    /// Fixed skin (`None`: chosen at every build from the measured motion).
    pub(crate) skin: Option<f64>,
    pub(crate) max_displacement: Option<f64>,
    pub(crate) runaway: f64,
    /// Threads asked for (`None`: all cores).
    pub(crate) threads: Option<usize>,
    /// Particles from which the steps use the threads.
    pub(crate) parallel_from: usize,
    /// What run this is, in any stable text (a scene's description): saved in checkpoints and
    /// compared by [`Simulation::continue_from`].
    pub(crate) description: Option<String>,
    /// Set when the builder was made from a checkpoint.
    pub(crate) resume: Option<Box<Resume<D>>>,
    /// Add the box's streaming velocity to the particles and bodies at the build.
    pub(crate) on_flow: bool,
}

/// Default [`SimulationBuilder::temperature_runaway`] factor.
pub const DEFAULT_RUNAWAY_FACTOR: f64 = 10.0;

impl<D: Dim> SimulationBuilder<D> {
    /// Start from a box ([`crate::boundary::Periodic`], [`crate::boundary::LeesEdwards`] or a
    /// [`SimBox`]), its particles and the pair force (any [`crate::forces::PairForce`], or a
    /// [`PairKernel`] made from runtime parameters: [`crate::forces::DpdSpec::kernel`]).
    /// Defaults: no bodies, velocity Verlet, `dt = 0.01`, seed 0, the neighbour skin chosen at
    /// every build (starting at `0.3 r_c`), largest step displacement `r_c / 2`.
    pub fn new(
        boundary: impl Into<SimBox<D>>,
        particles: Particles<D>,
        force: impl IntoKernel<D>,
    ) -> Self {
        Self {
            boundary: boundary.into(),
            particles,
            bodies: Box::new(NoBodies),
            kernel: force.into_kernel(),
            integrator: Box::new(VelocityVerlet),
            dt: 0.01,
            seed: 0,
            skin: None,
            max_displacement: None,
            runaway: DEFAULT_RUNAWAY_FACTOR,
            threads: None,
            parallel_from: parallel::MIN_PARALLEL_PARTICLES,
            description: None,
            resume: None,
            on_flow: false,
        }
    }

    /// Start the particles and the bodies on the box's streaming profile at the build: every
    /// particle gets `u(r)` ([`Particles::add_streaming_velocity`]) and every body `u(R)` at
    /// its centre ([`BodyHooks::add_streaming_velocity`]), so that a sheared run skips the
    /// start-up of its flow (a diffusion time `L^2 n / eta`, about 130 time units in the
    /// paper's box). Nothing changes in a periodic box or in a builder from a checkpoint.
    pub fn start_on_flow(mut self) -> Self {
        self.on_flow = true;
        self
    }

    /// Use integrator `integrator`.
    pub fn integrator(self, integrator: impl Integrator<D> + 'static) -> Self {
        self.integrator_boxed(Box::new(integrator))
    }

    /// Use the integrator `integrator` (chosen at run time:
    /// [`crate::integrators::IntegratorKind::build`]).
    pub fn integrator_boxed(mut self, integrator: Box<dyn Integrator<D>>) -> Self {
        self.integrator = integrator;
        self
    }

    /// The scene's bodies (their constituents must already be among the particles).
    pub fn bodies(self, bodies: impl BodyHooks<D>) -> Self {
        self.bodies_boxed(Box::new(bodies))
    }

    /// The scene's bodies, chosen at run time.
    pub fn bodies_boxed(mut self, bodies: Box<dyn BodyHooks<D>>) -> Self {
        self.bodies = bodies;
        self
    }

    /// Run on `n` threads (default: all cores; 1 runs every loop in place, without a thread
    /// pool). The trajectory, the bodies and the measured stress are bitwise the same for every
    /// `n` (see [`crate::parallel`]). `n = 0` is rejected at [`Self::build`].
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = Some(n);
        self
    }

    /// Use the threads only for systems of at least `n` particles (default
    /// [`parallel::MIN_PARALLEL_PARTICLES`]; smaller ones step in place, where a pool costs
    /// more than it gives). `0` spreads every system: the thread-count tests use it to run the
    /// parallel path on small systems. The results do not depend on it.
    pub fn parallel_from(mut self, n: usize) -> Self {
        self.parallel_from = n;
        self
    }

    /// Time step (finite, `> 0`).
    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// Seed of the pair noise.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// A fixed Verlet skin (finite, `>= 0`): larger means fewer rebuilds and more candidate
    /// pairs. Without it the skin is chosen at every build from the measured motion
    /// ([`crate::neighbours::VerletList::set_auto_skin`]).
    pub fn skin(mut self, skin: f64) -> Self {
        self.skin = Some(skin);
        self
    }

    /// Largest distance one particle may move in one step before the run stops with
    /// [`DpdError::Unstable`] (default `r_c / 2`; `> 0`, and `f64::INFINITY` switches the check
    /// off). The neighbour list stays valid whatever it is, because staleness is checked every
    /// step.
    pub fn max_step_displacement(mut self, limit: f64) -> Self {
        self.max_displacement = Some(limit);
        self
    }

    /// Stop with [`DpdError::Unstable`] when the kinetic temperature (velocities relative to
    /// the streaming profile) exceeds `factor` times the reference: the larger of the
    /// thermostat's `kBT` and the temperature at the start (no check when both are zero). Default
    /// [`DEFAULT_RUNAWAY_FACTOR`]; `factor > 1`, and `f64::INFINITY` switches the check off.
    pub fn temperature_runaway(mut self, factor: f64) -> Self {
        self.runaway = factor;
        self
    }

    /// Describe the run (its settings, in any stable text): every checkpoint holds the
    /// description, and [`Simulation::continue_from`] refuses a checkpoint of another one.
    pub fn describe(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    /// The checks of the settings every run makes (a distributed one too), and the flow added
    /// to a new run started on it ([`Self::start_on_flow`]); returns the first skin.
    pub(crate) fn check_settings(&mut self) -> Result<f64> {
        positive("dt", self.dt)?;
        if self.on_flow && self.resume.is_none() {
            self.particles.add_streaming_velocity(&self.boundary);
            self.bodies.add_streaming_velocity(&self.boundary);
        }
        let rc = self.kernel.cutoff();
        positive("r_c", rc)?;
        let skin = match self.skin {
            Some(s) => crate::error::non_negative("skin", s)?,
            // the first lifetime's skin (the box must allow it)
            None => 0.3 * rc,
        };
        if let Some(l) = self.max_displacement
            && l != f64::INFINITY
        {
            positive("max_step_displacement", l)?;
        }
        if self.runaway.is_nan() || self.runaway <= 1.0 {
            return Err(invalid(
                "temperature_runaway",
                format!("{}", self.runaway),
                "must be > 1 (f64::INFINITY switches the check off)",
            ));
        }
        Ok(skin)
    }

    /// The reference temperature of the runaway check: the saved run's (not the temperature
    /// at a restart), else the larger of the thermostat's and the particles' (a run may start
    /// hotter than its thermostat, a quench).
    pub(crate) fn runaway_reference(&self) -> f64 {
        if let Some(r) = &self.resume {
            return r.runaway_reference;
        }
        let initial = crate::observe::kinetic_temperature(&self.particles, &self.boundary);
        match self.kernel.temperature() {
            Some(t) if t > 0.0 => t.max(initial),
            _ => initial,
        }
    }

    /// Check everything and compute the initial forces.
    pub fn build(mut self) -> Result<Simulation<D>> {
        let skin = self.check_settings()?;
        let rc = self.kernel.cutoff();
        self.boundary.check_range(rc + skin)?;
        match &self.resume {
            // between list builds a position may stand outside the box
            Some(r) => {
                restart::check_restored(&self.particles, &r.list, &self.boundary, &r.source)?
            }
            None => self.particles.check_inside(&self.boundary)?,
        }
        self.particles.check_species(self.kernel.n_species())?;
        let reference = self.runaway_reference();
        let setup = self.setup();
        let dof = D::D as f64 * (self.particles.len().max(2) - 1) as f64;
        // the check compares twice the kinetic energy with this bound
        let runaway_bound = if reference > 0.0 && self.runaway.is_finite() {
            self.runaway * reference * dof
        } else {
            f64::INFINITY
        };
        let threads = match self.threads {
            Some(n) => Threads::new(n)?,
            None => Threads::all_cores(),
        };
        let pool = Pool::new(threads)?;
        let mut interactions = Interactions::new(self.kernel, &self.boundary, skin)?;
        interactions.set_threads(threads);
        interactions.set_auto_skin(self.skin.is_none());
        let resume = self.resume;
        let mut sim = Simulation {
            runaway: Runaway {
                factor: self.runaway,
                reference,
                bound: runaway_bound,
                dof,
            },
            particles: self.particles,
            bodies: self.bodies,
            boundary: self.boundary,
            interactions,
            integrator: self.integrator,
            noise: PairNoise::new(self.seed),
            dt: self.dt,
            step: resume.as_ref().map_or(0, |r| r.step),
            max_displacement: self.max_displacement.unwrap_or(0.5 * rc),
            pool,
            parallel_from: self.parallel_from,
            scratch: Vec::new(),
            body_states: Vec::new(),
            setup,
            ops: Operations::default(),
            interrupt: None,
        };
        let threads = sim.step_threads();
        sim.interactions.set_threads(threads);
        sim.guard(threads)?;
        let pool = sim.pool.clone();
        match resume {
            Some(r) => {
                // the list as it was at its last build, the forces as saved (they were
                // computed with the last step's half-step velocities): no preparation
                let (particles, boundary) = (&sim.particles, &sim.boundary);
                let interactions = &mut sim.interactions;
                pool.install(|| interactions.restore_list(particles, boundary, &r.list))?;
                *sim.interactions.measure_mut() = r.measure;
            }
            None => pool.install(|| {
                let (integrator, parts) = sim.split(true, threads);
                integrator.prepare(parts)
            })?,
        }
        sim.update_body_states();
        Ok(sim)
    }
}

/// A running simulation: particles in a box with a pair force, an integrator, bodies, and the
/// operations it carries out while it runs.
///
/// ```
/// use dpd_core::prelude::*;
/// use dpd_core::io::ThermoLog;
///
/// // the paper's 2D fluid, a thermo log every 100 steps
/// let boundary = Periodic::<D2>::cube(8.0)?;
/// let particles = Particles::random_fluid(&boundary, 256, 1.0, 1.0, 3)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?).build()?;
/// let log = sim.add(ThermoLog::in_memory(100)?);
/// sim.run(500)?;
/// assert_eq!(sim.operation(&log)?.rows(), 5);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Debug)]
pub struct Simulation<D: Dim> {
    particles: Particles<D>,
    bodies: Box<dyn BodyHooks<D>>,
    boundary: SimBox<D>,
    interactions: Interactions<D>,
    integrator: Box<dyn Integrator<D>>,
    noise: PairNoise,
    dt: f64,
    step: u64,
    max_displacement: f64,
    runaway: Runaway,
    pool: Pool,
    /// Particles from which the steps use the pool.
    parallel_from: usize,
    /// The integrator's per-step scratch array ([`StepParts::scratch`]).
    scratch: Vec<Vect<D>>,
    /// The bodies' states after the last measured step.
    body_states: Vec<BodyState<D>>,
    /// What the run is (its checkpoints' `setup`; its description too).
    setup: restart::Setup,
    pub(crate) ops: Operations<D>,
    interrupt: Option<Arc<AtomicBool>>,
}

/// Two sums reduced together.
#[derive(Clone, Copy, Debug, Default)]
struct Sums2(f64, f64);

impl std::ops::AddAssign for Sums2 {
    fn add_assign(&mut self, o: Self) {
        self.0 += o.0;
        self.1 += o.1;
    }
}

impl From<Sums2> for (f64, f64) {
    fn from(s: Sums2) -> Self {
        (s.0, s.1)
    }
}

/// The temperature-runaway check's settings.
#[derive(Clone, Copy, Debug)]
struct Runaway {
    factor: f64,
    reference: f64,
    /// `factor * reference * dof`, compared with twice the kinetic energy.
    bound: f64,
    dof: f64,
}

impl<D: Dim> Simulation<D> {
    /// Split the simulation into the integrator and the parts a step borrows.
    fn split(
        &mut self,
        measure: bool,
        threads: Threads,
    ) -> (&mut dyn Integrator<D>, StepParts<'_, D>) {
        if self.bodies.active() {
            self.bodies.set_threads(threads);
        }
        (
            &mut *self.integrator,
            StepParts {
                particles: &mut self.particles,
                bodies: &mut *self.bodies,
                boundary: &mut self.boundary,
                interactions: &mut self.interactions,
                noise: self.noise,
                step: self.step,
                dt: self.dt,
                measure,
                max_displacement: self.max_displacement,
                threads,
                scratch: &mut self.scratch,
            },
        )
    }

    /// Read the bodies' states for operations.
    fn update_body_states(&mut self) {
        if self.bodies.active() {
            self.bodies.states(&self.boundary, &mut self.body_states);
        }
    }

    /// One step (and the operations due after it).
    pub fn step(&mut self) -> Result<()> {
        self.run(1)
    }

    /// One step that also measures the pair virial and energy ([`Self::measured`]) and reads
    /// the bodies' states ([`Self::snapshot`]), and the operations due after it.
    pub fn step_measured(&mut self) -> Result<&VirialEnergy> {
        let end = self.step + 1;
        self.run_to(end, true)?;
        // the bodies' states of this measured step, for `snapshot` (an operation due at this
        // step has read them already)
        self.update_body_states();
        Ok(self.interactions.measure())
    }

    fn advance(&mut self, measure: bool) -> Result<()> {
        let threads = self.step_threads();
        // the passes' threads follow the particle count too (a plain copy)
        self.interactions.set_threads(threads);
        let pool = self.pool.clone();
        let mut step = || {
            let (integrator, parts) = self.split(measure, threads);
            integrator.step(parts)?;
            self.step += 1;
            self.guard(threads)
        };
        if threads.count() == 1 {
            // in place: no hand-over to the pool's threads, whose wake-up costs more than a
            // small system's step
            return step();
        }
        pool.install(step)
    }

    /// The threads this step runs on: the pool's, or one for a system below
    /// [`SimulationBuilder::parallel_from`] particles. The results are the same either way
    /// (every loop's pieces are fixed by the data, see [`crate::parallel`]); only the time
    /// differs.
    fn step_threads(&self) -> Threads {
        if self.particles.len() < self.parallel_from {
            Threads::serial()
        } else {
            self.pool.threads()
        }
    }

    /// The threads the simulation runs on.
    pub fn threads(&self) -> Threads {
        self.pool.threads()
    }

    /// The blow-up check after every step, before anyone sees the state: every position and
    /// velocity finite, and the kinetic temperature below the runaway bound.
    fn guard(&self, threads: Threads) -> Result<()> {
        let p = &self.particles;
        let boundary = &self.boundary;
        let sheared = boundary.sheared();
        let (twice_ke, positions) = parallel::sum_chunks(threads, p.len(), |range| {
            let mut sums = Sums2::default();
            for k in range {
                let (r, v) = (p.pos[k], p.vel[k]);
                let u = if sheared {
                    v - boundary.streaming_velocity(r)
                } else {
                    v
                };
                sums.0 += p.mass[k] * u.length_squared();
                sums.1 += r.dot(Vect::<D>::splat(1.0));
            }
            sums
        })
        .into();
        if !(twice_ke.is_finite() && positions.is_finite()) {
            let k = (0..p.len())
                .find(|&k| !(p.pos[k].is_finite() && p.vel[k].is_finite()))
                .unwrap_or(0);
            return Err(DpdError::Unstable {
                step: self.step,
                particle: p.id[k],
                what: format!(
                    "non-finite state: position {}, velocity {}",
                    p.pos[k], p.vel[k]
                ),
            });
        }
        if twice_ke > self.runaway.bound {
            let k = (0..p.len())
                .max_by(|&a, &b| {
                    let e = |k: usize| p.mass[k] * p.vel[k].length_squared();
                    e(a).total_cmp(&e(b))
                })
                .unwrap_or(0);
            return Err(DpdError::Unstable {
                step: self.step,
                particle: p.id[k],
                what: format!(
                    "kinetic temperature {:.4} exceeds {} times the reference {:.4} \
                     (temperature_runaway); this particle is the fastest, velocity {}",
                    twice_ke / self.runaway.dof,
                    self.runaway.factor,
                    self.runaway.reference,
                    p.vel[k]
                ),
            });
        }
        Ok(())
    }

    /// Run `steps` steps, carrying out every operation at the steps its trigger names (those at
    /// the end of a run after the last one). This is the one loop of the crate.
    ///
    /// An operation may end the run early ([`Flow::Stop`]); an interrupt
    /// ([`Self::set_interrupt`]) ends it with [`DpdError::Interrupted`] at a step boundary.
    /// Either way every operation's files are flushed and the simulation stays usable.
    pub fn run(&mut self, steps: u64) -> Result<()> {
        let end = self.step.saturating_add(steps);
        self.run_to(end, false)
    }

    /// Run until the step count reaches `step` (nothing when it has): how a restarted run
    /// finishes what it was started for.
    pub fn run_until(&mut self, step: u64) -> Result<()> {
        self.run_to(step, false)
    }

    fn run_to(&mut self, end: u64, measure_all: bool) -> Result<()> {
        if self.step >= end {
            return Ok(());
        }
        self.start_operations()?;
        let result = self.steps_to(end, measure_all);
        let flushed = self.ops.flush();
        result.and(flushed)
    }

    fn steps_to(&mut self, end: u64, measure_all: bool) -> Result<()> {
        while self.step < end {
            if let Some(flag) = &self.interrupt
                && flag.swap(false, Ordering::Relaxed)
            {
                return Err(DpdError::Interrupted { step: self.step });
            }
            let next = self.step + 1;
            let last = next == end;
            let (any, measure) = self.ops.due(next, last);
            self.advance(measure || measure_all)?;
            if any {
                self.update_body_states();
                if self.act(last)? {
                    break;
                }
            }
        }
        Ok(())
    }

    /// Hand every operation the state at the start of a run.
    fn start_operations(&mut self) -> Result<()> {
        if self.ops.entries.is_empty() {
            return Ok(());
        }
        self.update_body_states();
        // the operations are taken out while they look at the rest of the simulation
        let mut ops = std::mem::take(&mut self.ops);
        let snapshot = snapshot_of(self);
        let started = ops
            .entries
            .iter_mut()
            .try_for_each(|e| e.op.start(&snapshot));
        self.ops = ops;
        started
    }

    /// The operations due at this step act; returns whether one stopped the run.
    fn act(&mut self, last: bool) -> Result<bool> {
        let step = self.step;
        let mut asked = operations::Requests::default();
        let mut ops = std::mem::take(&mut self.ops);
        let snapshot = snapshot_of(self);
        let acted = ops.entries.iter_mut().try_for_each(|e| {
            if e.trigger.acts(step, last) {
                asked.add(e.op.act(&snapshot)?);
            }
            Ok(())
        });
        self.ops = ops;
        acted?;
        for path in &asked.checkpoints {
            self.write_checkpoint(path)?;
        }
        Ok(asked.stop)
    }

    /// Stop the run at the next step boundary once `flag` is set (the flag is cleared when the
    /// run stops): how a signal handler or another thread interrupts a long run.
    pub fn set_interrupt(&mut self, flag: Arc<AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// Add `op` with its own trigger ([`Operation::trigger`]) under a name made from its kind
    /// (`rheology`, `rheology#2`, ...), after the operations already there.
    pub fn add<T: Operation<D>>(&mut self, op: T) -> Handle<T> {
        self.ops.add(op)
    }

    /// Add `op` under `name` with `trigger`. A saved state of that name waiting from a restart
    /// ([`Self::restore`], [`Self::continue_from`]) is loaded into it; a name already taken,
    /// or a saved state of another kind, is an error.
    pub fn attach<T: Operation<D>>(
        &mut self,
        name: &str,
        trigger: Trigger,
        op: T,
    ) -> Result<Handle<T>> {
        self.ops.insert(name.to_string(), trigger, op)
    }

    /// The operation `handle` names.
    pub fn operation<T: Operation<D>>(&self, handle: &Handle<T>) -> Result<&T> {
        self.ops.get(handle)
    }

    /// The operation `handle` names, mutably.
    pub fn operation_mut<T: Operation<D>>(&mut self, handle: &Handle<T>) -> Result<&mut T> {
        self.ops.get_mut(handle)
    }

    /// The operation of type `T` named `name` (one a restart re-attached).
    pub fn find<T: Operation<D>>(&self, name: &str) -> Option<&T> {
        self.ops.find(name)
    }

    /// A handle to the operation of type `T` named `name`.
    pub fn handle<T: Operation<D>>(&self, name: &str) -> Option<Handle<T>> {
        self.ops.handle(name)
    }

    /// Remove the operation `handle` names and hand it back.
    pub fn remove<T: Operation<D>>(&mut self, handle: Handle<T>) -> Result<T> {
        self.ops.remove(handle)
    }

    /// The names and kinds of the operations, in the order they act.
    pub fn operation_names(&self) -> Vec<(String, &'static str)> {
        self.ops.names()
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }

    /// The particles, mutable (velocities only may be changed through it).
    pub fn particles_mut(&mut self) -> &mut Particles<D> {
        &mut self.particles
    }

    /// Put the particles at `positions` (storage order, as [`Particles::positions`] lists
    /// them, each inside the box) and compute the forces there afresh, as
    /// [`SimulationBuilder::build`] does: the bodies' preparation (a frozen body places its
    /// constituents rigidly again), the neighbour list rebuilt, the forces and the virial of
    /// the current step. Velocities, the step count and the operations are kept. What a
    /// program that moves particles between runs calls (the Python package's
    /// `state.positions`).
    ///
    /// Errors, with the state left as it was: [`DpdError::LengthMismatch`] for a length other
    /// than the particle count, [`DpdError::ParticleOutsideBox`] for a position outside the
    /// box or not finite.
    ///
    /// ```
    /// use dpd_core::prelude::*;
    ///
    /// let boundary = Periodic::<D2>::cube(6.0)?;
    /// let particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 4)?;
    /// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?).build()?;
    /// let mut moved = sim.particles().positions().to_vec();
    /// let id = sim.particles().ids()[0];
    /// moved[0] = glam::DVec2::new(3.0, 3.0);
    /// sim.set_positions(&moved)?;
    /// // the rebuilt list may reorder the storage: find the particle by its id
    /// let k = sim.particles().index_of(id).expect("a particle of this id");
    /// assert_eq!(sim.particles().positions()[k], glam::DVec2::new(3.0, 3.0));
    /// moved[0] = glam::DVec2::new(7.0, 3.0);
    /// assert!(sim.set_positions(&moved).is_err());
    /// sim.run(10)?;
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn set_positions(&mut self, positions: &[Vect<D>]) -> Result<()> {
        if positions.len() != self.particles.len() {
            return Err(DpdError::LengthMismatch {
                name: "positions",
                found: positions.len(),
                expected: self.particles.len(),
            });
        }
        if let Some((k, r)) = positions
            .iter()
            .enumerate()
            .find(|&(_, &r)| !self.boundary.contains(r))
        {
            return Err(DpdError::ParticleOutsideBox {
                index: self.particles.id[k] as usize,
                position: format!("{r}"),
            });
        }
        self.particles.replace_positions(positions);
        let threads = self.step_threads();
        self.interactions.set_threads(threads);
        let pool = self.pool.clone();
        pool.install(|| {
            let (integrator, parts) = self.split(true, threads);
            integrator.prepare(parts)
        })?;
        self.update_body_states();
        Ok(())
    }

    /// The bodies.
    pub fn bodies(&self) -> &dyn BodyHooks<D> {
        &*self.bodies
    }

    /// The bodies as their type `T` (`None` for bodies of another type).
    pub fn bodies_as<T: BodyHooks<D>>(&self) -> Option<&T> {
        (&*self.bodies as &dyn std::any::Any).downcast_ref::<T>()
    }

    /// The box.
    pub fn boundary(&self) -> &SimBox<D> {
        &self.boundary
    }

    /// The pair force and neighbour list.
    pub fn interactions(&self) -> &Interactions<D> {
        &self.interactions
    }

    /// The integrator.
    pub fn integrator(&self) -> &dyn Integrator<D> {
        &*self.integrator
    }

    /// Virial and energy of every internal force at the last measured step.
    pub fn measured(&self) -> &VirialEnergy {
        self.interactions.measure()
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time `steps * dt`.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Seed of the pair noise.
    pub fn seed(&self) -> u64 {
        self.noise.seed()
    }

    /// The run's description ([`SimulationBuilder::describe`]).
    pub fn description(&self) -> Option<&str> {
        self.setup.description.as_deref()
    }

    /// A snapshot of the current state (with the last measured virial and the bodies' states
    /// of the last measured step).
    pub fn snapshot(&self) -> Snapshot<'_, D> {
        snapshot_of(self)
    }

    /// Approximate heap memory held, in bytes.
    pub fn memory_bytes(&self) -> usize {
        let n = self.particles.len();
        let v = std::mem::size_of::<crate::geometry::Vect<D>>();
        // pos, vel, force, scratch; mass, inv_mass, scratch; species and its scratch;
        // id, group, their scratch, index map
        n * (4 * v + 3 * 8 + 2 * 2 + 4 * 4) + self.interactions.memory_bytes()
    }
}

/// The snapshot of `sim` (a function of its fields, so that the operations can be borrowed
/// mutably beside it).
fn snapshot_of<D: Dim>(sim: &Simulation<D>) -> Snapshot<'_, D> {
    Snapshot {
        step: sim.step,
        time: sim.step as f64 * sim.dt,
        dt: sim.dt,
        particles: &sim.particles,
        boundary: &sim.boundary,
        measured: sim.interactions.measure(),
        bodies: &sim.body_states,
        body_set: &*sim.bodies,
        interactions: &sim.interactions,
        thermostat: sim.interactions.kernel().temperature(),
        threads: sim.step_threads(),
        pool: Some(&sim.pool),
    }
}
