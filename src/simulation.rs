//! The simulation: a builder that composes the pieces a scene needs, and the step loop.

pub use crate::bodies::body_temperatures;
use crate::bodies::{BodyHooks, BodyState, NoBodies};
use crate::boundary::Boundary;
use crate::error::{positive, DpdError, Result};
use crate::forces::{Interactions, PairForce, VirialEnergy};
use crate::geometry::{Dim, Vect, Vector};
use crate::integrators::{GrootWarren, Integrator, StepParts};
use crate::noise::PairNoise;
use crate::parallel::{self, Pool, Threads};
use crate::system::Particles;

mod restart;
pub use restart::CHECKPOINT_SECTIONS;

/// What a builder made from a checkpoint carries beyond the components: what restores the
/// run's counters and neighbour list instead of starting afresh ([`SimulationBuilder::restore`]).
#[derive(Clone, Debug)]
struct Resume<D: Dim> {
    /// The neighbour list's last build.
    list: crate::neighbours::ListState<D>,
    /// Steps taken (keys the pair noise).
    step: u64,
    /// The temperature-runaway reference of the saved run.
    runaway_reference: f64,
    /// The last measured virial and energy.
    measure: VirialEnergy,
    /// Where the state came from (for errors).
    source: String,
}

/// What an observer sees after a step.
#[derive(Debug)]
pub struct Snapshot<'a, D: Dim, B> {
    /// Steps taken so far.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// The particles (storage order).
    pub particles: &'a Particles<D>,
    /// The box.
    pub boundary: &'a B,
    /// Virial and potential energy of this step's force evaluation: the pairs' and the
    /// bodies' (tethers, constraint forces).
    pub pair: &'a VirialEnergy,
    /// Every body's centre, velocity and kinetic energies ([`BodyHooks::states`]; empty
    /// without bodies). [`Snapshot::body_temperatures`] reduces them.
    pub bodies: &'a [BodyState<D>],
    /// The threads an observer may use ([`Snapshot::in_pool`]); the crate's observers give
    /// the same bits for any count.
    pub threads: Threads,
    /// The simulation's thread pool (`None`: everything runs in place).
    pub pool: Option<&'a Pool>,
}

impl<D: Dim, B> Snapshot<'_, D, B> {
    /// Run `f(threads)` on the simulation's pool (in place without one, or with one thread),
    /// so that an observer's parallel sums ([`crate::parallel`]) use the simulation's threads.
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

/// Something that looks at the simulation every `interval()` steps.
///
/// On the steps an observer is due, the force evaluation also measures the pair virial and
/// energy; on other steps that work is skipped.
pub trait Observer<D: Dim, B: Boundary<D>> {
    /// Observe every this many steps (at least 1).
    fn interval(&self) -> u64 {
        1
    }
    /// Look at the state after a step.
    fn observe(&mut self, snapshot: &Snapshot<'_, D, B>) -> Result<()>;
}

/// Builds a [`Simulation`]; every value is checked in [`SimulationBuilder::build`]. Clone it
/// to start several runs from one scene.
#[derive(Clone, Debug)]
pub struct SimulationBuilder<D: Dim, B, F, I = GrootWarren, C = NoBodies> {
    boundary: B,
    particles: Particles<D>,
    bodies: C,
    force: F,
    integrator: I,
    dt: f64,
    seed: u64,
    /// Fixed skin (`None`: chosen at every build from the measured motion).
    skin: Option<f64>,
    max_displacement: Option<f64>,
    runaway: f64,
    /// Threads asked for (`None`: all cores).
    threads: Option<usize>,
    /// Particles from which the steps use the threads.
    parallel_from: usize,
    /// Set when the builder was made from a checkpoint.
    resume: Option<Box<Resume<D>>>,
}

/// A fluid without bodies: `Simulation<D, B, F, I, NoBodies>` with the paper's force and
/// velocity Verlet unless said.
pub type FluidSimulation<
    D,
    B = crate::boundary::Periodic<D>,
    F = crate::forces::PaperDpd,
    I = GrootWarren,
> = Simulation<D, B, F, I, NoBodies>;

/// A suspension of spring colloids, under Lees-Edwards shear with the paper's force and velocity
/// Verlet unless said.
pub type SpringSuspension<
    D,
    B = crate::boundary::LeesEdwards<D>,
    F = crate::forces::PaperDpd,
    I = GrootWarren,
> = Simulation<D, B, F, I, crate::bodies::SpringColloids<D>>;

/// A suspension of frozen colloids, under Lees-Edwards shear with the paper's force and
/// velocity Verlet unless said.
pub type FrozenSuspension<
    D,
    B = crate::boundary::LeesEdwards<D>,
    F = crate::forces::PaperDpd,
    I = GrootWarren,
> = Simulation<D, B, F, I, crate::bodies::FrozenColloids<D>>;

/// Default [`SimulationBuilder::temperature_runaway`] factor.
pub const DEFAULT_RUNAWAY_FACTOR: f64 = 10.0;

impl<D: Dim, B: Boundary<D>, F: PairForce<D>> SimulationBuilder<D, B, F, GrootWarren, NoBodies> {
    /// Start from a box, its particles and the pair force. Defaults: velocity Verlet,
    /// `dt = 0.01`, seed 0, the neighbour skin chosen at every build (starting at `0.3 r_c`),
    /// largest step displacement `r_c / 2`.
    pub fn new(boundary: B, particles: Particles<D>, force: F) -> Self {
        Self {
            boundary,
            particles,
            bodies: NoBodies,
            force,
            integrator: GrootWarren::velocity_verlet(),
            dt: 0.01,
            seed: 0,
            skin: None,
            max_displacement: None,
            runaway: DEFAULT_RUNAWAY_FACTOR,
            threads: None,
            parallel_from: parallel::MIN_PARALLEL_PARTICLES,
            resume: None,
        }
    }
}

impl<D: Dim, B: Boundary<D>, F: PairForce<D>, I: Integrator<D>, C: BodyHooks<D>>
    SimulationBuilder<D, B, F, I, C>
{
    /// Use integrator `integrator`.
    pub fn integrator<J: Integrator<D>>(self, integrator: J) -> SimulationBuilder<D, B, F, J, C> {
        SimulationBuilder {
            boundary: self.boundary,
            particles: self.particles,
            bodies: self.bodies,
            force: self.force,
            integrator,
            dt: self.dt,
            seed: self.seed,
            skin: self.skin,
            max_displacement: self.max_displacement,
            runaway: self.runaway,
            threads: self.threads,
            parallel_from: self.parallel_from,
            resume: self.resume,
        }
    }

    /// The scene's bodies (their constituents must already be among the particles).
    pub fn bodies<K: BodyHooks<D>>(self, bodies: K) -> SimulationBuilder<D, B, F, I, K> {
        SimulationBuilder {
            boundary: self.boundary,
            particles: self.particles,
            bodies,
            force: self.force,
            integrator: self.integrator,
            dt: self.dt,
            seed: self.seed,
            skin: self.skin,
            max_displacement: self.max_displacement,
            runaway: self.runaway,
            threads: self.threads,
            parallel_from: self.parallel_from,
            resume: self.resume,
        }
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

    /// Check everything and compute the initial forces.
    pub fn build(self) -> Result<Simulation<D, B, F, I, C>> {
        positive("dt", self.dt)?;
        let rc0 = self.force.cutoff();
        let skin = match self.skin {
            Some(s) => crate::error::non_negative("skin", s)?,
            // the first lifetime's skin (the box must allow it)
            None => 0.3 * rc0,
        };
        let rc = self.force.cutoff();
        positive("r_c", rc)?;
        if let Some(l) = self.max_displacement {
            if l != f64::INFINITY {
                positive("max_step_displacement", l)?;
            }
        }
        if self.runaway.is_nan() || self.runaway <= 1.0 {
            return Err(DpdError::InvalidParameter {
                name: "temperature_runaway",
                value: format!("{}", self.runaway),
                reason: "must be > 1 (f64::INFINITY switches the check off)",
            });
        }
        self.boundary.check_range(rc + skin)?;
        match &self.resume {
            // between list builds a position may stand outside the box
            Some(r) => {
                crate::io::check_restored(&self.particles, &r.list, &self.boundary, &r.source)?
            }
            None => self.particles.check_inside(&self.boundary)?,
        }
        let n_species = self.force.n_species();
        for (k, &s) in self.particles.species.iter().enumerate() {
            if s as usize >= n_species {
                return Err(DpdError::UnknownSpecies {
                    index: self.particles.id[k] as usize,
                    species: s as usize,
                    n_species,
                });
            }
        }
        // a run may start hotter than its thermostat (a quench): the larger one is the scale
        let initial = crate::observe::kinetic_temperature(&self.particles, &self.boundary);
        let reference = match (&self.resume, self.force.temperature()) {
            // the saved run's reference, not the temperature at the restart
            (Some(r), _) => r.runaway_reference,
            (None, Some(t)) if t > 0.0 => t.max(initial),
            (None, _) => initial,
        };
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
        let mut interactions = Interactions::new(self.force, &self.boundary, skin)?;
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
            auto_skin: self.skin.is_none(),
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

/// A running simulation of particles in a box with a pair force and an integrator.
#[derive(Clone, Debug)]
pub struct Simulation<D: Dim, B, F, I, C = NoBodies> {
    particles: Particles<D>,
    bodies: C,
    boundary: B,
    interactions: Interactions<D, F>,
    integrator: I,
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
    /// Whether the neighbour skin is chosen at every build (for checkpoints).
    auto_skin: bool,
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

impl<D: Dim, B: Boundary<D>, F: PairForce<D>, I: Integrator<D>, C: BodyHooks<D>>
    Simulation<D, B, F, I, C>
{
    /// Split the simulation into the integrator and the parts a step borrows.
    fn split(&mut self, measure: bool, threads: Threads) -> (&mut I, StepParts<'_, D, B, F, C>) {
        if C::ACTIVE {
            self.bodies.set_threads(threads);
        }
        (
            &mut self.integrator,
            StepParts {
                particles: &mut self.particles,
                bodies: &mut self.bodies,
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

    /// Read the bodies' states for observers.
    fn update_body_states(&mut self) {
        if C::ACTIVE {
            self.bodies.states(&self.boundary, &mut self.body_states);
        }
    }

    /// One step without measuring the virial.
    pub fn step(&mut self) -> Result<()> {
        self.advance(false)
    }

    /// One step that also measures the pair virial and energy ([`Self::pair_measure`]).
    pub fn step_measured(&mut self) -> Result<&VirialEnergy> {
        self.advance(true)?;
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
        let (twice_ke, positions) = parallel::sum_chunks(threads, p.len(), |range| {
            let mut sums = Sums2::default();
            for k in range {
                let (r, v) = (p.pos[k], p.vel[k]);
                let u = if B::SHEARED {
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

    /// Run `steps` steps, calling each observer when it is due.
    pub fn run(&mut self, steps: u64, observers: &mut [&mut dyn Observer<D, B>]) -> Result<()> {
        for _ in 0..steps {
            let next = self.step + 1;
            let due = |o: &&mut dyn Observer<D, B>| next.is_multiple_of(o.interval().max(1));
            let measure = observers.iter().any(due);
            self.advance(measure)?;
            if measure {
                self.update_body_states();
                let snapshot = Snapshot {
                    step: self.step,
                    time: self.time(),
                    particles: &self.particles,
                    boundary: &self.boundary,
                    pair: self.interactions.measure(),
                    bodies: &self.body_states,
                    threads: self.step_threads(),
                    pool: Some(&self.pool),
                };
                for o in observers.iter_mut() {
                    if self.step.is_multiple_of(o.interval().max(1)) {
                        o.observe(&snapshot)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }

    /// The particles, mutable (velocities only may be changed through it).
    pub fn particles_mut(&mut self) -> &mut Particles<D> {
        &mut self.particles
    }

    /// The bodies.
    pub fn bodies(&self) -> &C {
        &self.bodies
    }

    /// The box.
    pub fn boundary(&self) -> &B {
        &self.boundary
    }

    /// The pair force and neighbour list.
    pub fn interactions(&self) -> &Interactions<D, F> {
        &self.interactions
    }

    /// The integrator.
    pub fn integrator(&self) -> &I {
        &self.integrator
    }

    /// Pair virial and energy of the last measured step.
    pub fn pair_measure(&self) -> &VirialEnergy {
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

    /// A snapshot of the current state (with the last measured virial and the bodies' states
    /// of the last measured step).
    pub fn snapshot(&self) -> Snapshot<'_, D, B> {
        Snapshot {
            step: self.step,
            time: self.time(),
            particles: &self.particles,
            boundary: &self.boundary,
            pair: self.interactions.measure(),
            bodies: &self.body_states,
            threads: self.step_threads(),
            pool: Some(&self.pool),
        }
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
