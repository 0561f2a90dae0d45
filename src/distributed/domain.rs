//! A simulation split over MPI ranks by space (see the module documentation of
//! [`crate::distributed`] for the design): construction, the step, halos, migration, the
//! reductions and the gather of the whole state on rank 0.

use super::bodies::{BodySet, body_set, body_set_mut, extent, not_distributed};
use super::comm::Comm;
use super::grid::RankGrid;
use super::operations::Mode;
use crate::bodies::{BodyHooks, RigidDim};
use crate::boundary::{Boundary, SimBox};
use crate::error::{DpdError, Result, invalid};
use crate::forces::{Interactions, PairContext, Pass, VirialEnergy};
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::integrators::{GrootWarren, StepParts, all_forces, kick_and_drift};
use crate::integrators::{IntegratorKind, Scheme, Tethers};
use crate::noise::PairNoise;
use crate::parallel::Threads;
use crate::simulation::operations::Operations;
use crate::simulation::{Setup, SimulationBuilder};
use crate::system::{NO_GROUP, ParticleArrays, Particles};
use mpi::topology::SimpleCommunicator;

/// What one rank exchanged (counts of this rank; [`DistributedSimulation::gather_stats`]
/// collects every rank's on rank 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExchangeStats {
    /// Particles this rank owns.
    pub owned: usize,
    /// Halo copies it holds (other ranks' particles within the halo width of its domain).
    pub halo: usize,
    /// Halo copies it sends to other ranks at every step.
    pub halo_sent: usize,
    /// Bytes it sent in the last step (halo positions and velocities; at a rebuild also the
    /// migrating particles and bodies and the new halo copies).
    pub bytes_sent_last_step: usize,
    /// Bytes it sent in all steps so far (a program's average over some steps is the
    /// difference of two readings).
    pub bytes_sent: u64,
    /// Halo rebuilds (with migration) so far.
    pub rebuilds: u64,
    /// Particles that left this rank at rebuilds so far.
    pub migrated: u64,
    /// Bodies this rank owns.
    pub bodies: usize,
    /// Width of the halo at the last rebuild: `r_c + skin` plus the largest distance of a
    /// body's particle from its centre.
    pub halo_width: f64,
}

/// Whole-box measures reduced over the ranks (summed in rank order on every rank).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistributedThermo<D: Dim> {
    /// Kinetic temperature `sum m |u|^2 / (d (N - 1))`, `u` the velocity relative to the
    /// streaming profile and the centre-of-mass drift.
    pub kbt: f64,
    /// Pressure tensor `(sum m u (x) u + W) / V` with the virial `W` of the last measured
    /// step (pairs and bodies).
    pub pressure_tensor: Tensor,
    /// Scalar pressure `tr(P) / d`.
    pub pressure: f64,
    /// Total momentum `sum m v`.
    pub momentum: Vect<D>,
    /// Potential energy of the last measured step.
    pub energy: f64,
}

/// The skin of a distributed run built without one, as a fraction of `r_c`: the serial
/// run's first skin (a serial run then chooses it at every build; a distributed run keeps it,
/// since its halo width and rebuild rule follow it).
pub const DEFAULT_SKIN: f64 = 0.3;

/// The Groot-Warren scheme `kind` names, or why it is not distributed.
pub(super) fn groot_warren_of(kind: Option<IntegratorKind>, name: &str) -> Result<GrootWarren> {
    let refuse = || {
        invalid(
            "integrator",
            name,
            "is not distributed: under MPI only velocity-verlet and groot-warren[-LAMBDA] \
                 without tether substeps run (DPD-VV, Shardlow and TetherSplit run in one process)",
        )
    };
    match kind {
        Some(IntegratorKind {
            scheme,
            tethers: Tethers::Off,
        }) => match scheme {
            Scheme::VelocityVerlet => GrootWarren::new(0.5),
            Scheme::GrootWarren { lambda } => GrootWarren::new(lambda),
            _ => Err(refuse()),
        },
        _ => Err(refuse()),
    }
}

/// The state a restarted run continues from, beyond the particles and bodies.
#[derive(Clone, Copy, Debug)]
pub(super) struct Resumed {
    pub(super) step: u64,
    /// The whole box's last measured virial and energy.
    pub(super) measure: VirialEnergy,
}

/// A DPD simulation split over the ranks of an MPI communicator by space: each rank owns the
/// particles in its domain of a [`RankGrid`] and the bodies whose centre is there, holds
/// copies of the others' particles within the halo width of it, computes the forces on its own
/// particles with the crate's one pair loop, and integrates them with Groot-Warren velocity
/// Verlet. The noise is keyed by (seed, step, ids), so the run is the serial one up to the
/// order of floating-point sums.
///
/// It is made from the [`SimulationBuilder`] of the serial run
/// ([`DistributedSimulation::new`]), runs with operations ([`DistributedSimulation::run`];
/// see [`super::DistributedOperation`] for how they act under MPI), and checkpoints in the
/// serial format.
///
/// The methods that communicate (construction, the run, the reductions, the gathers, the
/// checkpoints) are collective, and say so: every rank calls them alike. The others read this
/// rank's state. Every rank attaches the same operations.
pub struct DistributedSimulation<D: RigidDim> {
    pub(super) comm: Comm,
    pub(super) grid: RankGrid<D>,
    pub(super) boundary: SimBox<D>,
    /// Owned particles and halo copies (storage order is the local list's).
    pub(super) particles: Particles<D>,
    pub(super) interactions: Interactions<D>,
    /// The bodies this rank owns (their particles are all owned here too).
    pub(super) bodies: Box<dyn BodyHooks<D>>,
    /// Groot-Warren velocity Verlet at the builder's `lambda`.
    pub(super) integrator: GrootWarren,
    /// The threads of each rank.
    pub(super) threads: Threads,
    /// What the run is, as a serial run of the same builder records it (its checkpoints'
    /// `setup`: so that either continues the other's checkpoints).
    pub(super) setup: Setup,
    pub(super) noise: PairNoise,
    /// The skin in use.
    pub(super) skin: f64,
    pub(super) max_displacement: f64,
    /// The reference of the serial run's temperature-runaway check (kept for checkpoints).
    pub(super) runaway_reference: f64,
    pub(super) step: u64,
    pub(super) n_global: usize,
    /// By id: 1 for a particle this rank owns, 0 otherwise (also the virial weights).
    pub(super) owned: Vec<f64>,
    /// By id: position of an owned particle at the last rebuild.
    pub(super) reference: Vec<Vect<D>>,
    /// By id: true for a particle of a body.
    pub(super) body_member: Vec<bool>,
    pub(super) strain_at_rebuild: f64,
    /// Per rank: the ids of owned particles sent to it at every step, in the order sent.
    pub(super) send_ids: Vec<Vec<u32>>,
    /// Per rank: the ids of the halo copies received from it, in the order received.
    pub(super) recv_ids: Vec<Vec<u32>>,
    pub(super) scratch: Vec<Vect<D>>,
    pub(super) stats: ExchangeStats,
    pub(super) rebuilt: bool,
    pub(super) ops: Operations<D>,
    /// How each operation acts, by its id.
    pub(super) modes: Vec<(u64, Mode<D>)>,
}

impl<D: RigidDim> std::fmt::Debug for DistributedSimulation<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistributedSimulation")
            .field("rank", &self.comm.rank())
            .field("size", &self.comm.size())
            .field("grid", &self.grid)
            .field("step", &self.step)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Floats per migrating particle: id, species, group, mass, position, velocity, force.
fn migrant_len<D: Dim>() -> usize {
    4 + 3 * D::D
}

/// Floats per new halo copy: id, species, mass, position, velocity.
fn halo_record_len<D: Dim>() -> usize {
    3 + 2 * D::D
}

fn push_vec<D: Dim>(out: &mut Vec<f64>, v: Vect<D>) {
    out.extend((0..D::D).map(|a| v.get(a)));
}

fn read_vec<D: Dim>(s: &[f64]) -> Vect<D> {
    Vect::<D>::from_fn(|a| s[a])
}

/// The owner of the body of particle `id` among `members` ([`DistributedSimulation::body_owners`]).
fn owner_of(members: &[(u32, usize)], id: u32) -> Option<usize> {
    let k = members.binary_search_by_key(&id, |&(m, _)| m).ok()?;
    Some(members[k].1)
}

/// Drop the forces of the halo copies in `p` (`owned`: the ownership flags by id).
fn zero_halo_forces<D: Dim>(p: &mut Particles<D>, owned: &[f64]) {
    for k in 0..p.pos.len() {
        if owned[p.id[k] as usize] != 1.0 {
            p.force[k] = Vect::<D>::ZERO;
        }
    }
}

/// The error of an id the decomposition lost track of.
pub(super) fn lost(what: &'static str, id: u32) -> DpdError {
    invalid(
        what,
        id,
        "is not held by this rank (the decomposition lost track of it)",
    )
}

impl<D: RigidDim> DistributedSimulation<D> {
    /// Split the run `builder` describes (the whole particle set and bodies, built the same
    /// way on every rank) over the ranks of `comm` on `grid` (`None`: [`RankGrid::choose`] for
    /// the communicator's size, the box and the halo `r_c + skin`), and compute the forces of
    /// step 0 (collective). A body goes to the rank that holds its centre, with all its
    /// particles; any other particle to the rank that holds it. The builder's settings are the
    /// run's: the integrator (velocity Verlet or Groot-Warren, any `lambda`), `dt`, seed, skin
    /// (default [`DEFAULT_SKIN`]` r_c`, fixed), step displacement limit, a start on the flow,
    /// description, and its threads in each rank (default 1).
    ///
    /// Errors (on every rank): an integrator or body type that is not distributed
    /// ([`DpdError::InvalidParameter`]), a grid that does not fit the communicator or the box,
    /// a box too small for `r_c + skin`, and the builder's own checks.
    pub fn new(
        comm: SimpleCommunicator,
        grid: Option<RankGrid<D>>,
        mut builder: SimulationBuilder<D>,
    ) -> Result<Self> {
        let integrator = groot_warren_of(builder.integrator.kind(), &builder.integrator.name())?;
        let skin = builder.check_settings()?;
        let threads = match builder.threads {
            Some(n) => Threads::new(n)?,
            // one thread per rank unless asked: ranks usually fill the cores
            None => Threads::serial(),
        };
        let setup = builder.setup();
        if body_set(&*builder.bodies).is_none() {
            return Err(not_distributed(&*builder.bodies));
        }
        // the contact acts between bodies of different ranks, which no rank sees together
        if builder.bodies.contact().is_some() {
            return Err(invalid(
                "bodies.contact",
                "set",
                "is not split by space yet (run it in one process, or use the independent-runs farm)",
            ));
        }
        let resume = builder.resume.as_ref().map(|r| Resumed {
            step: r.step,
            measure: r.measure,
        });
        let runaway_reference = builder.runaway_reference();
        let (comm, boundary, kernel) = (Comm::new(comm), builder.boundary, builder.kernel);
        let rc = kernel.cutoff();
        let size = comm.size();
        let grid = match grid {
            Some(g) => g,
            None => RankGrid::choose(size, boundary.lengths(), rc + skin)?,
        };
        if grid.n_ranks() != size {
            return Err(invalid(
                "rank grid",
                format!("{:?}", grid.dims()),
                "must have as many domains as the communicator has ranks",
            ));
        }
        if grid.lengths() != boundary.lengths() {
            return Err(invalid(
                "rank grid",
                grid.lengths(),
                "must be made for the box of the boundary",
            ));
        }
        boundary.check_range(rc + skin)?;
        let mut interactions = Interactions::new(kernel, &boundary, skin)?;
        interactions.set_threads(threads);
        let mut sim = Self {
            grid,
            boundary,
            particles: Particles::new(),
            interactions,
            bodies: Box::new(crate::bodies::NoBodies),
            noise: PairNoise::new(setup.seed),
            integrator,
            threads,
            skin,
            max_displacement: setup.max_step_displacement,
            setup,
            runaway_reference,
            step: 0,
            n_global: 0,
            owned: Vec::new(),
            reference: Vec::new(),
            body_member: Vec::new(),
            strain_at_rebuild: 0.0,
            send_ids: vec![Vec::new(); size],
            recv_ids: vec![Vec::new(); size],
            scratch: Vec::new(),
            stats: ExchangeStats::default(),
            rebuilt: true,
            ops: Operations::default(),
            modes: Vec::new(),
            comm,
        };
        sim.distribute(&builder.particles, builder.bodies, resume)?;
        Ok(sim)
    }

    /// Take this rank's share of the whole set `particles` and `bodies` (the same on every
    /// rank): the bodies whose centre is in its domain, their particles, and the other
    /// particles in its domain. A fresh run (`resume` `None`) prepares the bodies and computes
    /// the forces of step 0; a restarted one keeps the particles' forces (computed with the
    /// last step's predicted velocities), the bodies' state, the step count and, on rank 0
    /// (so that the ranks' sum is the whole box's), the last measure.
    pub(super) fn distribute(
        &mut self,
        particles: &Particles<D>,
        mut bodies: Box<dyn BodyHooks<D>>,
        resume: Option<Resumed>,
    ) -> Result<()> {
        let (rank, size) = (self.comm.rank(), self.comm.size());
        let n_global = particles.len();
        particles.check_species(self.interactions.kernel().n_species())?;
        let threads = self.threads;
        let Some(set) = body_set_mut(&mut *bodies) else {
            return Err(not_distributed(&*bodies));
        };
        let (owners, members) = self.body_owners(&*set);
        let keep: Vec<bool> = owners.iter().map(|&o| o == rank).collect();
        set.rebuild(&keep, &[], threads)?;
        let mut mine = ParticleArrays::<D>::default();
        let mut owned = vec![0.0; n_global];
        for k in 0..particles.len() {
            let Some((r, v)) = particles.wrapped(&self.boundary, k) else {
                continue;
            };
            if !r.is_finite() {
                return Err(DpdError::ParticleOutsideBox {
                    index: particles.id[k] as usize,
                    position: format!("{r}"),
                });
            }
            let id = particles.id[k];
            let to = owner_of(&members, id).unwrap_or_else(|| self.grid.owner(r));
            if to == rank {
                let force = resume.map_or(Vect::<D>::ZERO, |_| particles.force[k]);
                mine.push_from(particles, k, r, v, force);
                owned[id as usize] = 1.0;
            }
        }
        self.bodies = bodies;
        self.n_global = n_global;
        self.owned = owned;
        self.reference = vec![Vect::<D>::ZERO; n_global];
        self.body_member = vec![false; n_global];
        for &(id, _) in &members {
            if let Some(m) = self.body_member.get_mut(id as usize) {
                *m = true;
            }
        }
        self.strain_at_rebuild = 0.0;
        self.send_ids = vec![Vec::new(); size];
        self.recv_ids = vec![Vec::new(); size];
        self.stats = ExchangeStats::default();
        self.rebuilt = true;
        // a new list: nothing of a previous distribution is kept
        self.interactions = self.fresh_interactions()?;
        self.step = resume.map_or(0, |r| r.step);
        let total = self.comm.sum_in_rank_order(&[mine.pos.len() as f64])[0];
        if total != n_global as f64 {
            return Err(invalid(
                "particles",
                format!("{total} owned of {n_global}"),
                "every rank must be given the same whole set",
            ));
        }
        if let Some(r) = resume {
            let outcome = self.build_local(mine, false, false);
            if rank == 0 {
                *self.interactions.measure_mut() = r.measure;
            }
            return self.comm.agree(outcome);
        }
        let outcome = self.build_local(mine, false, true).and_then(|()| {
            self.interactions
                .refresh(&mut self.particles, &self.boundary, 0)?;
            let ctx = PairContext::new(self.noise, 0, self.setup.dt);
            all_forces(
                &mut self.interactions,
                &mut *self.bodies,
                &mut self.particles,
                None,
                &self.boundary,
                &ctx,
                Pass::All,
                true,
            )?;
            zero_halo_forces(&mut self.particles, &self.owned);
            Ok(())
        });
        self.comm.agree(outcome)
    }

    /// This rank's index in the communicator (not collective).
    pub fn rank(&self) -> usize {
        self.comm.rank()
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.comm.size()
    }

    /// The rank grid.
    pub fn grid(&self) -> &RankGrid<D> {
        &self.grid
    }

    /// The box (every rank holds the same clock).
    pub fn boundary(&self) -> &SimBox<D> {
        &self.boundary
    }

    /// The bodies this rank owns (not collective).
    pub fn local_bodies(&self) -> &dyn BodyHooks<D> {
        &*self.bodies
    }

    /// The pair force and this rank's neighbour list (not collective).
    pub fn interactions(&self) -> &Interactions<D> {
        &self.interactions
    }

    /// The integrator: Groot-Warren velocity Verlet.
    pub fn integrator(&self) -> GrootWarren {
        self.integrator
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time `steps * dt`.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.setup.dt
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.setup.dt
    }

    /// Seed of the pair noise.
    pub fn seed(&self) -> u64 {
        self.setup.seed
    }

    /// The Verlet skin (fixed; the halo is `r_c + skin` wide, plus the bodies' extent).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// The threads of each rank (the results do not depend on them).
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// The run's description ([`SimulationBuilder::describe`]).
    pub fn description(&self) -> Option<&str> {
        self.setup.description.as_deref()
    }

    /// Total number of particles.
    pub fn n_particles(&self) -> usize {
        self.n_global
    }

    /// This rank's particles and halo copies (not collective; [`Self::is_owned`] tells them
    /// apart).
    pub fn local_particles(&self) -> &Particles<D> {
        &self.particles
    }

    /// True when this rank owns the particle with id `id` (not collective).
    pub fn is_owned(&self, id: u32) -> bool {
        self.owned.get(id as usize) == Some(&1.0)
    }

    /// What this rank exchanged (not collective).
    pub fn stats(&self) -> ExchangeStats {
        self.stats
    }

    /// True when the last step rebuilt the halos (and migrated particles).
    pub fn rebuilt_last_step(&self) -> bool {
        self.rebuilt
    }

    /// Every rank's [`ExchangeStats`], in rank order, on rank 0 (`None` elsewhere;
    /// collective).
    pub fn gather_stats(&self) -> Option<Vec<ExchangeStats>> {
        let s = self.stats;
        let mine = [
            s.owned as f64,
            s.halo as f64,
            s.halo_sent as f64,
            s.bytes_sent_last_step as f64,
            s.bytes_sent as f64,
            s.rebuilds as f64,
            s.migrated as f64,
            s.bodies as f64,
            s.halo_width,
        ];
        let all = self.comm.all_gather(&mine);
        (self.comm.rank() == 0).then(|| {
            all.chunks(mine.len())
                .map(|c| ExchangeStats {
                    owned: c[0] as usize,
                    halo: c[1] as usize,
                    halo_sent: c[2] as usize,
                    bytes_sent_last_step: c[3] as usize,
                    bytes_sent: c[4] as u64,
                    rebuilds: c[5] as u64,
                    migrated: c[6] as u64,
                    bodies: c[7] as usize,
                    halo_width: c[8],
                })
                .collect()
        })
    }

    /// The sum over the ranks of `values` (the same length on every rank), added in rank
    /// order: the same bits on every rank, whatever order messages arrive in (collective).
    pub fn sum_in_rank_order(&self, values: &[f64]) -> Vec<f64> {
        self.comm.sum_in_rank_order(values)
    }

    /// Make every rank return an error when any rank has one: the failing rank returns its
    /// own, the others one naming it (collective). For a program's own work between runs
    /// (writing a file on rank 0, say), so that no rank is left waiting for one that stopped.
    pub fn agree(&self, outcome: Result<()>) -> Result<()> {
        self.comm.agree(outcome)
    }

    /// The velocity the force evaluation uses for the particle at storage index `k`:
    /// Groot-Warren's prediction ([`GrootWarren`]'s own), or `v` itself when `predicted` is
    /// false or `lambda = 1/2`.
    fn force_velocity(&self, k: usize, predicted: bool) -> Vect<D> {
        let p = &self.particles;
        match self.integrator.predictor::<D>(self.setup.dt) {
            Some(predict) if predicted => predict(p.vel[k], p.force[k], p.inv_mass[k]),
            _ => p.vel[k],
        }
    }

    /// The parts of this rank's state a step works on, and the ownership flags by id.
    fn parts(&mut self, measure: bool) -> (StepParts<'_, D>, &[f64]) {
        let parts = StepParts {
            particles: &mut self.particles,
            bodies: &mut *self.bodies,
            boundary: &mut self.boundary,
            interactions: &mut self.interactions,
            noise: self.noise,
            step: self.step,
            dt: self.setup.dt,
            measure,
            max_displacement: self.max_displacement,
            threads: self.threads,
            scratch: &mut self.scratch,
        };
        (parts, &self.owned)
    }

    /// A new list (never built) for the run's force, skin and threads.
    pub(super) fn fresh_interactions(&self) -> Result<Interactions<D>> {
        let kernel = self.interactions.kernel().clone_kernel();
        let mut interactions = Interactions::new(kernel, &self.boundary, self.skin)?;
        interactions.set_threads(self.threads);
        Ok(interactions)
    }

    /// Where the bodies of `set` go: each body's owner (the rank whose domain holds its
    /// wrapped centre), and every member's id with its body's owner, sorted ([`owner_of`]).
    fn body_owners(&self, set: &dyn BodySet<D>) -> (Vec<usize>, Vec<(u32, usize)>) {
        let (mut owners, mut members) = (Vec::with_capacity(set.count()), Vec::new());
        for b in 0..set.count() {
            let mut c = set.centre_of(b);
            self.boundary.wrap(&mut c);
            let to = self.grid.owner(c);
            owners.push(to);
            members.extend(set.members_of(b).iter().map(|&id| (id, to)));
        }
        members.sort_unstable();
        (owners, members)
    }

    /// Storage indices of the owned particles, in storage order.
    pub(super) fn owned_indices(&self) -> Vec<usize> {
        (0..self.particles.len())
            .filter(|&k| self.owned[self.particles.id[k] as usize] == 1.0)
            .collect()
    }

    /// The decomposition's view of this rank's bodies.
    pub(super) fn body_set(&self) -> Result<&dyn BodySet<D>> {
        body_set(&*self.bodies).ok_or_else(|| not_distributed(&*self.bodies))
    }

    /// Move every owned body whose wrapped centre left this rank's domain, with all its
    /// particles, to its new owner, and every other owned particle whose wrapped position left
    /// it; returns this rank's owned particles afterwards (those kept, in storage order, then
    /// the arrivals in rank order) and the bytes sent.
    fn migrate(&mut self) -> Result<(ParticleArrays<D>, usize)> {
        let (rank, size) = (self.comm.rank(), self.comm.size());
        let active = self.bodies.active();
        // the bodies first: their particles go where their centre goes
        let mut body_to = vec![Vec::<u8>::new(); size];
        let set = self.body_set()?;
        let (owners, members) = self.body_owners(set);
        let keep: Vec<bool> = owners.iter().map(|&o| o == rank).collect();
        for (b, &to) in owners.iter().enumerate().filter(|&(_, &to)| to != rank) {
            let bytes = set.encode_one(b)?;
            body_to[to].extend((bytes.len() as u64).to_le_bytes());
            body_to[to].extend(bytes);
        }
        let mut kept = ParticleArrays::<D>::default();
        let mut send = vec![Vec::new(); size];
        let mut left = 0;
        for k in self.owned_indices() {
            let p = &self.particles;
            let mut r = p.pos[k];
            let v = p.vel[k] + self.boundary.wrap(&mut r);
            let id = p.id[k];
            // a body's particle goes with its body
            let to = match owner_of(&members, id) {
                Some(to) => to,
                None if self.body_member[id as usize] => rank,
                None => self.grid.owner(r),
            };
            if to == rank {
                kept.push_from(p, k, r, v, p.force[k]);
            } else {
                let s = &mut send[to];
                s.extend([id as f64, p.species[k] as f64, p.group[k] as f64, p.mass[k]]);
                push_vec::<D>(s, r);
                push_vec::<D>(s, v);
                push_vec::<D>(s, p.force[k]);
                self.owned[id as usize] = 0.0;
                left += 1;
            }
        }
        let bytes = 8 * send.iter().map(Vec::len).sum::<usize>()
            + body_to.iter().map(Vec::len).sum::<usize>();
        let (recv, _) = self.comm.exchange(&send);
        for rec in recv.chunks(migrant_len::<D>()) {
            let id = rec[0] as u32;
            let d = D::D;
            kept.id.push(id);
            kept.species.push(rec[1] as u16);
            kept.group.push(rec[2] as u32);
            kept.mass.push(rec[3]);
            kept.inv_mass.push(1.0 / rec[3]);
            kept.pos.push(read_vec::<D>(&rec[4..]));
            kept.vel.push(read_vec::<D>(&rec[4 + d..]));
            kept.force.push(read_vec::<D>(&rec[4 + 2 * d..]));
            self.owned[id as usize] = 1.0;
        }
        if active {
            let (recv, _) = self.comm.exchange(&body_to);
            let mut arrivals = Vec::new();
            let mut at = 0;
            while at + 8 <= recv.len() {
                let mut len = [0u8; 8];
                len.copy_from_slice(&recv[at..at + 8]);
                let len = u64::from_le_bytes(len) as usize;
                arrivals.push(&recv[at + 8..at + 8 + len]);
                at += 8 + len;
            }
            let threads = self.threads;
            let Some(set) = body_set_mut(&mut *self.bodies) else {
                return Err(not_distributed(&*self.bodies));
            };
            set.rebuild(&keep, &arrivals, threads)?;
        }
        self.stats.migrated += left as u64;
        Ok((kept, bytes))
    }

    /// Make this rank's particle set from its owned particles `mine` (wrapped into the box)
    /// and new halo copies: every owned particle is sent to each rank whose domain widened by
    /// the halo width contains one of its periodic (or Lees-Edwards) images. At the start
    /// (`prepare`) the bodies' [`BodyHooks::prepare`] runs on the owned set first (a frozen
    /// body places its particles on its sites): the copies must show its result.
    fn build_local(
        &mut self,
        mine: ParticleArrays<D>,
        predicted: bool,
        prepare: bool,
    ) -> Result<()> {
        let (rank, size) = (self.comm.rank(), self.comm.size());
        let active = self.bodies.active();
        let offset = self.boundary.image_offset();
        let mut send = vec![Vec::new(); size];
        for ids in &mut self.send_ids {
            ids.clear();
        }
        // the owned set becomes the particle set first, so that `force_velocity` reads it
        let n_own = mine.pos.len();
        self.particles = Particles::from_arrays_in(mine, self.n_global)?;
        if active {
            self.bodies.set_threads(self.threads);
            if prepare {
                self.bodies.prepare(&mut self.particles, &self.boundary)?;
            }
        }
        let extent = if active {
            let p = &self.particles;
            let local = extent(self.body_set()?, &self.boundary, |id| {
                p.index_of(id).map(|k| p.pos[k])
            })?;
            self.comm
                .all_gather(&[local])
                .into_iter()
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        let halo = self.interactions.kernel().cutoff() + self.skin + extent;
        // the destinations of each particle as a short list (not a flag per rank), so that
        // marking costs what the nearby bricks cost, whatever the rank count
        let mut dest = Vec::new();
        for k in 0..n_own {
            let r = self.particles.pos[k];
            self.grid.halo_ranks(r, offset, halo, &mut dest);
            let v = self.force_velocity(k, predicted);
            let id = self.particles.id[k];
            for &q in dest.iter().filter(|&&q| q != rank) {
                let s = &mut send[q];
                s.extend([
                    id as f64,
                    self.particles.species[k] as f64,
                    self.particles.mass[k],
                ]);
                push_vec::<D>(s, r);
                push_vec::<D>(s, v);
                self.send_ids[q].push(id);
            }
        }
        let bytes = 8 * send.iter().map(Vec::len).sum::<usize>();
        let (recv, counts) = self.comm.exchange(&send);
        let mut all = ParticleArrays::<D> {
            grouped: false,
            ..std::mem::take(&mut self.particles).into_arrays()
        };
        for (k, &id) in all.id.iter().enumerate() {
            self.reference[id as usize] = all.pos[k];
        }
        let len = halo_record_len::<D>();
        let mut at = 0;
        for (q, &c) in counts.iter().enumerate() {
            self.recv_ids[q].clear();
            for rec in recv[at..at + c].chunks(len) {
                let id = rec[0] as u32;
                all.id.push(id);
                all.species.push(rec[1] as u16);
                all.mass.push(rec[2]);
                all.inv_mass.push(1.0 / rec[2]);
                all.pos.push(read_vec::<D>(&rec[3..]));
                // a halo copy carries the velocity the force uses, and no force of its own
                all.vel.push(read_vec::<D>(&rec[3 + D::D..]));
                all.force.push(Vect::<D>::ZERO);
                all.group.push(NO_GROUP);
                self.recv_ids[q].push(id);
            }
            at += c;
        }
        let n_halo = all.pos.len() - n_own;
        self.particles = Particles::from_arrays_in(all, self.n_global)?;
        self.strain_at_rebuild = self.boundary.strain();
        self.interactions.set_measure_weights(self.owned.clone());
        self.stats.owned = n_own;
        self.stats.halo = n_halo;
        self.stats.bodies = self.body_set()?.count();
        self.stats.halo_width = halo;
        self.stats.halo_sent = self.send_ids.iter().map(Vec::len).sum();
        self.stats.bytes_sent_last_step += bytes;
        self.stats.rebuilds += 1;
        Ok(())
    }

    /// Send the halo copies' new positions and force velocities (the set chosen at the last
    /// rebuild) and write the ones received.
    fn update_halo(&mut self, predicted: bool) -> Result<()> {
        let mut send = vec![Vec::new(); self.comm.size()];
        for (q, ids) in self.send_ids.iter().enumerate() {
            let s = &mut send[q];
            s.reserve(ids.len() * 2 * D::D);
            for &id in ids {
                let k = self.particles.index_of(id).ok_or(lost("halo source", id))?;
                push_vec::<D>(s, self.particles.pos[k]);
                push_vec::<D>(s, self.force_velocity(k, predicted));
            }
        }
        self.stats.bytes_sent_last_step = 8 * send.iter().map(Vec::len).sum::<usize>();
        // the counts are those of the last rebuild: neighbour messages only
        let counts = self.recv_ids.iter().map(|ids| ids.len() * 2 * D::D);
        let recv = self.comm.exchange_fixed(&send, counts);
        let mut recs = recv.chunks(2 * D::D);
        let p = &mut self.particles;
        for ids in &self.recv_ids {
            for &id in ids {
                let rec = recs.next().ok_or(lost("halo copy", id))?;
                let k = p.index_of(id).ok_or(lost("halo copy", id))?;
                p.pos[k] = read_vec::<D>(rec);
                p.vel[k] = read_vec::<D>(&rec[D::D..]);
                p.force[k] = Vect::<D>::ZERO;
            }
        }
        Ok(())
    }

    /// True (on every rank) when some pair may have come within `r_c` that the halos do not
    /// hold: with `d` the largest displacement of an owned particle since the rebuild (in the
    /// laboratory frame: domains do not move with the flow) and, under Lees-Edwards, `s` how
    /// far the sliding offset moved, when `2 d + s` reaches the skin. Also carries whether any
    /// rank failed its drift (`local` is this rank's outcome).
    fn halos_stale(&self, local: &Result<()>) -> Result<bool> {
        let mut max2 = 0.0f64;
        for k in 0..self.particles.len() {
            let id = self.particles.id[k] as usize;
            if self.owned[id] == 1.0 {
                let d2 = (self.particles.pos[k] - self.reference[id]).length_squared();
                max2 = if d2 > max2 || d2.is_nan() { d2 } else { max2 };
            }
        }
        // one small reduction: the largest displacement (NaN, a particle gone astray, as
        // infinity: it rebuilds either way) and the first failed rank
        let own = if max2.is_nan() { f64::INFINITY } else { max2 };
        let (max2, first) = self.comm.max_and_first_failure(own, local.is_err());
        if let Some(r) = first.filter(|&r| r != self.comm.rank()) {
            return Err(super::comm::failed_elsewhere(r));
        }
        let slide = if self.boundary.sheared() {
            (self.boundary.strain() - self.strain_at_rebuild).abs() * self.boundary.lengths().get(1)
        } else {
            0.0
        };
        // NaN (a particle gone astray) rebuilds, and the drift check reports it
        let reach = 2.0 * max2.sqrt() + slide;
        Ok(reach.is_nan() || reach >= self.skin)
    }

    /// Advance by one step of Groot-Warren velocity Verlet (no operations act). With
    /// `measure` the step's virial and energy are recorded.
    pub(super) fn advance(&mut self, measure: bool) -> Result<()> {
        let next = self.step + 1;
        if self.bodies.active() {
            self.bodies.set_threads(self.threads);
        }
        let drifted = kick_and_drift(&mut self.parts(measure).0);
        let stale = self.halos_stale(&drifted)?;
        drifted?;
        self.stats.bytes_sent_last_step = 0;
        self.rebuilt = stale;
        let exchanged = if stale {
            self.migrate().and_then(|(mine, bytes)| {
                self.stats.bytes_sent_last_step = bytes;
                self.build_local(mine, true, false)
            })
        } else {
            self.update_halo(true)
        };
        let gw = self.integrator;
        let outcome = exchanged.and_then(|()| {
            let (mut parts, owned) = self.parts(measure);
            gw.forces_and_kick(&mut parts, |p| zero_halo_forces(p, owned))
        });
        self.comm.agree(outcome)?;
        self.stats.bytes_sent += self.stats.bytes_sent_last_step as u64;
        self.step = next;
        Ok(())
    }

    /// The last measured step's virial and energy of this rank's share (pairs across two
    /// ranks count half on each; the bodies it owns whole; not collective).
    pub fn local_measured(&self) -> &VirialEnergy {
        self.interactions.measure()
    }

    /// The whole box's virial and energy of the last measured step: the ranks' shares summed
    /// in rank order (the same bits on every rank; collective).
    pub fn measured(&self) -> VirialEnergy {
        let local = self.interactions.measure();
        let mine: Vec<f64> = local
            .virial
            .iter()
            .flatten()
            .chain([&local.energy])
            .copied()
            .collect();
        let s = self.comm.sum_in_rank_order(&mine);
        VirialEnergy {
            virial: std::array::from_fn(|a| std::array::from_fn(|b| s[3 * a + b])),
            energy: s[9],
        }
    }

    /// Whole-box temperature, pressure tensor, momentum and energy (the virial and energy are
    /// those of the last measured step). Each rank sums its own particles; the ranks' sums are
    /// added in rank order (collective).
    pub fn thermo(&self) -> DistributedThermo<D> {
        let p = &self.particles;
        let d = D::D;
        // mass, sum m u, sum m u u^T (9), sum m v (d), virial (9), energy
        let mut local = vec![0.0; 1 + d + 9 + d + 9 + 1];
        for k in 0..p.len() {
            if self.owned[p.id[k] as usize] != 1.0 {
                continue;
            }
            let m = p.mass[k];
            let u = p.vel[k] - self.boundary.streaming_velocity(p.pos[k]);
            local[0] += m;
            for a in 0..d {
                local[1 + a] += m * u.get(a);
                for b in 0..d {
                    local[1 + d + 3 * a + b] += m * u.get(a) * u.get(b);
                }
                local[1 + d + 9 + a] += m * p.vel[k].get(a);
            }
        }
        let w = self.interactions.measure();
        for a in 0..3 {
            for b in 0..3 {
                local[1 + 2 * d + 9 + 3 * a + b] = w.virial[a][b];
            }
        }
        local[1 + 2 * d + 18] = w.energy;
        let s = self.comm.sum_in_rank_order(&local);
        let mass = s[0];
        let mean = Vect::<D>::from_fn(|a| s[1 + a] / mass);
        let volume = self.boundary.volume();
        let mut tensor = [[0.0; 3]; 3];
        for a in 0..d {
            for b in 0..d {
                let kinetic = s[1 + d + 3 * a + b] - mass * mean.get(a) * mean.get(b);
                tensor[a][b] = (kinetic + s[1 + 2 * d + 9 + 3 * a + b]) / volume;
            }
        }
        let twice_ke: f64 = (0..d)
            .map(|a| s[1 + d + 3 * a + a] - mass * mean.get(a) * mean.get(a))
            .sum();
        let n = self.n_global as f64;
        DistributedThermo {
            kbt: twice_ke / (d as f64 * (n - 1.0)),
            pressure: (0..d).map(|a| tensor[a][a]).sum::<f64>() / d as f64,
            pressure_tensor: tensor,
            momentum: Vect::<D>::from_fn(|a| s[1 + d + 9 + a]),
            energy: s[1 + 2 * d + 18],
        }
    }

    /// Check that every particle is owned by exactly one rank (fails on every rank if not),
    /// that no rank holds an id twice, and, after a rebuild, that each rank owns only
    /// particles in its own domain and bodies whose centre is in it, with all their particles
    /// (collective).
    pub fn check_ids(&self) -> Result<()> {
        let rank = self.comm.rank();
        let mut outcome = Ok(());
        let n_owned = self.owned.iter().filter(|&&o| o == 1.0).count();
        let held = self.owned_indices().len();
        if held != n_owned {
            outcome = Err(invalid(
                "owned particles",
                format!("{held} held, {n_owned} marked"),
                "must agree (a particle is missing from this rank's storage)",
            ));
        }
        if self.rebuilt && outcome.is_ok() {
            // a body's particles go with the body: its centre is what must be here
            for k in self.owned_indices() {
                let p = &self.particles;
                if self.body_member[p.id[k] as usize] {
                    continue;
                }
                if let Some((r, _)) = p.wrapped(&self.boundary, k)
                    && self.grid.owner(r) != rank
                {
                    outcome = Err(invalid(
                        "particle id",
                        p.id[k],
                        "is owned by a rank whose domain does not hold it",
                    ));
                    break;
                }
            }
            if let Ok(set) = self.body_set() {
                for b in 0..set.count() {
                    let mut c = set.centre_of(b);
                    self.boundary.wrap(&mut c);
                    let members_here = set
                        .members_of(b)
                        .iter()
                        .all(|&id| self.is_owned(id) && self.particles.index_of(id).is_some());
                    if self.grid.owner(c) != rank || !members_here {
                        outcome = Err(invalid(
                            "body",
                            format!("centre {c}"),
                            "is held by a rank that does not hold its centre or particles",
                        ));
                        break;
                    }
                }
            }
        }
        // every rank takes part in the gather, which finds ids owned twice or by no rank
        let gathered = self.gather().map(|_| ());
        self.comm.agree(outcome.and(gathered))
    }
}
