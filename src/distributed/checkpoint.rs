//! Checkpoints of a distributed run, in the serial checkpoint format.
//!
//! [`DistributedSimulation::to_checkpoint`] gathers the whole state on rank 0 and writes there
//! the sections a serial [`crate::simulation::Simulation`] writes
//! ([`crate::simulation::CHECKPOINT_SECTIONS`], through the same code): the run's setup, the
//! particles (sorted into the cell order of a serial neighbour-list build made on rank 0,
//! with that build as the `neighbours` section), the box with its clock, every body in the
//! order of its first particle id, the step count, the whole-box measure and every operation's
//! state. So a checkpoint written on `P` ranks continues in one process
//! ([`crate::simulation::Simulation::restore`], or `continue_from` in a run built alike) and on
//! any number of ranks ([`DistributedSimulation::restore`],
//! [`DistributedSimulation::continue_from`]); and a serial run's checkpoint continues under
//! MPI.
//!
//! One more section, [`DISTRIBUTED_SECTION`], holds each rank's own state as it was: its
//! particles and halo copies in storage order, the reference positions and Lees-Edwards strain
//! of the last halo rebuild, the halo send and receive lists, its neighbour list's last build,
//! its share of the measure, its bodies and its counts. A restart on the same number of ranks
//! and the same grid takes it and continues bit for bit; on another count (or serially) it is
//! ignored and the state is split by position as [`DistributedSimulation::new`] splits a new
//! one, with the saved forces and no force evaluation, which continues the run to round-off
//! (the order of the force sums changes).
//!
//! No random-number state is saved beyond the seed and the step: the pair noise is a function
//! of (seed, step, ids) ([`crate::noise::PairNoise`]).
//!
//! Memory: rank 0 holds the whole state (and the per-rank sections) while it writes, `O(N)`.

use super::comm::Comm;
use super::domain::{DistributedSimulation, ExchangeStats, Resumed};
use super::gather::Gathered;
use super::grid::RankGrid;
use crate::bodies::{RigidDim, crate_bodies};
use crate::boundary::Boundary;
use crate::error::{DpdError, Result, invalid};
use crate::forces::VirialEnergy;
use crate::geometry::{Dim, Vect};
use crate::io::{Checkpoint, crate_operations, decode, encode};
use crate::neighbours::ListState;
use crate::simulation::{Continuation, RunState, SavedRun, Setup, SimulationBuilder};
use crate::system::{ParticleArrays, Particles};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::Path;

/// The section of a distributed run's checkpoint with every rank's own state (for a bitwise
/// restart on the same rank count and grid; a serial restart ignores it).
pub const DISTRIBUTED_SECTION: &str = "distributed";

/// Kind of [`DISTRIBUTED_SECTION`].
const DISTRIBUTED_KIND: &str = "distributed-ranks";

/// Layout version of [`DISTRIBUTED_SECTION`].
const DISTRIBUTED_VERSION: u32 = 1;

/// [`DISTRIBUTED_SECTION`]: the grid and every rank's [`RankState`] bytes, in rank order.
#[derive(serde::Serialize, serde::Deserialize)]
struct RanksSection {
    size: u32,
    dims: [u32; 3],
    n_global: u64,
    ranks: Vec<Vec<u8>>,
}

/// One rank's own state, everything a bitwise continuation on the same grid needs.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct RankState<D: Dim> {
    /// Its particles and halo copies in storage order (the bytes of [`Particles`], read back
    /// as a part of the whole set).
    particles: Vec<u8>,
    /// Ids it owns, ascending, and their positions at the last rebuild.
    owned: Vec<u32>,
    reference: Vec<Vect<D>>,
    strain_at_rebuild: f64,
    send_ids: Vec<Vec<u32>>,
    recv_ids: Vec<Vec<u32>>,
    list: Option<ListState<D>>,
    measure: VirialEnergy,
    /// Each body's bytes, in the set's order.
    bodies: Vec<Vec<u8>>,
    stats: ExchangeStats,
    rebuilt: bool,
}

/// Read the checkpoint at `path` on rank 0 and hand its bytes to every rank of `comm`
/// (collective): the ranks need not share a file system. Fails on every rank when rank 0
/// cannot read it (the other ranks' error names rank 0) or the file is damaged.
pub fn read_checkpoint(comm: &SimpleCommunicator, path: impl AsRef<Path>) -> Result<Checkpoint> {
    read_on(&Comm::new(comm.duplicate()), path.as_ref())
}

fn read_on(comm: &Comm, path: &Path) -> Result<Checkpoint> {
    let source = path.display().to_string();
    let bytes = comm.broadcast_from_root(|| {
        std::fs::read(path).map_err(|e| DpdError::Io {
            path: source.clone(),
            message: e.to_string(),
        })
    })?;
    Checkpoint::from_bytes(&bytes, &source)
}

/// The per-rank section of `c`, if it has one this build reads.
fn ranks_section(c: &Checkpoint) -> Result<Option<RanksSection>> {
    match c.section(DISTRIBUTED_SECTION) {
        Ok(s) if s.kind() == DISTRIBUTED_KIND && s.version() <= DISTRIBUTED_VERSION => {
            decode(s.data(), DISTRIBUTED_SECTION)
                .map(Some)
                .map_err(|e| c.located(e))
        }
        Ok(_) | Err(DpdError::MissingSection { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// A malformed part of [`DISTRIBUTED_SECTION`].
fn malformed(source: &str, reason: String) -> DpdError {
    DpdError::MalformedSection {
        path: source.into(),
        section: DISTRIBUTED_SECTION.into(),
        reason,
    }
}

impl<D: RigidDim> DistributedSimulation<D> {
    /// What this run is, beyond its state: the [`Setup`] a serial run built with the same
    /// builder has (so that either continues the other's checkpoints). Not collective.
    pub fn setup(&self) -> Setup {
        self.setup.clone()
    }

    /// The whole state as a checkpoint in the serial format, every operation's state included
    /// (module docs), on rank 0 (`None` on the other ranks). Collective.
    pub fn to_checkpoint(&self) -> Result<Option<Checkpoint>> {
        let state = self.comm.agree(self.rank_state())?;
        let measure = self.measured();
        let gathered = self.gather_state()?;
        let ranks = self.comm.gather_to_root(&state)?;
        let made = match (gathered, ranks) {
            (Some(g), Some(ranks)) => self.assemble_checkpoint(&g, ranks, &measure).map(Some),
            _ => Ok(None),
        };
        self.comm.agree(made)
    }

    /// Write [`Self::to_checkpoint`] to `path` on rank 0, atomically
    /// ([`Checkpoint::save_atomic`]), after flushing every operation's files. Collective:
    /// every rank returns the outcome.
    pub fn checkpoint(&mut self, path: impl AsRef<Path>) -> Result<()> {
        self.flush_operations()?;
        let written = self.to_checkpoint().and_then(|c| match c {
            Some(c) => c.save_atomic(path.as_ref()),
            None => Ok(()),
        });
        self.comm.agree(written)
    }

    /// Rank 0: the checkpoint of the gathered state `g` with every rank's own state.
    fn assemble_checkpoint(
        &self,
        g: &Gathered<D>,
        ranks: Vec<Vec<u8>>,
        measure: &VirialEnergy,
    ) -> Result<Checkpoint> {
        // the particles are in the cell order of the serial list built for them on rank 0,
        // which a serial restart rebuilds its list from
        let list = g.interactions.list().state().ok_or_else(|| {
            invalid(
                "neighbour list",
                "never built",
                "a checkpoint needs the list's last build",
            )
        })?;
        let mut c = SavedRun {
            setup: self.setup(),
            particles: &g.particles,
            boundary: &self.boundary,
            bodies: &*g.bodies,
            run: RunState {
                step: self.step,
                runaway_reference: self.runaway_reference,
            },
            list,
            measure,
            operations: self.ops.saved()?,
        }
        .checkpoint()?;
        let dims = self.grid.dims().map(|n| n as u32);
        let section = RanksSection {
            size: self.comm.size() as u32,
            dims,
            n_global: self.n_global as u64,
            ranks,
        };
        c.put_section(
            DISTRIBUTED_SECTION,
            DISTRIBUTED_KIND,
            DISTRIBUTED_VERSION,
            encode(&section)?,
        )?;
        c.set_count("ranks", self.comm.size() as u64);
        Ok(c)
    }

    /// The run saved in `checkpoint` (by a distributed run on any rank count, or by a serial
    /// [`crate::simulation::Simulation`] with Groot-Warren velocity Verlet), rebuilt from it
    /// alone on the ranks of `comm`: the force and integrator from their descriptions, the
    /// crate's bodies and operations (writers, samplers, the checkpointer; the saved state of
    /// an operation of another kind waits for [`Self::attach`] under its name), with `threads`
    /// in each rank (`None`: 1). Collective; every rank passes the same checkpoint
    /// ([`read_checkpoint`]).
    ///
    /// On the rank count and grid that wrote it (`grid` `None` takes the saved grid when the
    /// count matches) each rank takes back its own state and the run continues bit for bit;
    /// otherwise the whole state is split by position, with the saved forces, bodies and step
    /// count, and the run continues to round-off.
    ///
    /// Errors: those of [`Checkpoint::get`] for a missing or damaged section,
    /// [`DpdError::Incompatible`] for another dimension, a force, body type or integrator
    /// that cannot be rebuilt or distributed, and those of [`Self::new`].
    pub fn restore(
        comm: SimpleCommunicator,
        grid: Option<RankGrid<D>>,
        checkpoint: &Checkpoint,
        threads: Option<usize>,
    ) -> Result<Self> {
        let c = checkpoint;
        let builder = SimulationBuilder::<D>::from_checkpoint(c, crate_bodies::<D>)?;
        let builder = builder.threads(threads.unwrap_or(1));
        let step = builder.resume.as_ref().map_or(0, |r| r.step);
        let grid = match (grid, ranks_section(c)?) {
            (Some(g), _) => Some(g),
            (None, Some(s)) if s.size as usize == comm.size() as usize => {
                let dims: Vec<usize> = s.dims[..D::D].iter().map(|&n| n as usize).collect();
                Some(RankGrid::new(&dims, builder.boundary.lengths())?)
            }
            (None, _) => None,
        };
        let mut sim = Self::new(comm, grid, builder)?;
        sim.take_own_state(c)?;
        sim.ops.restore(c, crate_operations::<D>, step)?;
        Ok(sim)
    }

    /// Continue the run saved at `path` (read on rank 0 and sent to every rank) in this
    /// simulation, which the program built again as it built the run that wrote the
    /// checkpoint, in one process or under MPI: every setting is compared with the saved
    /// [`Setup`] and the first that differs is refused, named ([`DpdError::Incompatible`]);
    /// then the particles, box, bodies, step count and measure are the saved ones (this rank
    /// takes back its own state when the checkpoint was written on this grid, else the whole
    /// state is split by position), and each operation takes its saved state by name. What
    /// [`crate::simulation::Simulation::continue_from`] does for a serial run. Collective.
    pub fn continue_from(&mut self, path: impl AsRef<Path>) -> Result<()> {
        let c = read_on(&self.comm, path.as_ref())?;
        self.continue_from_checkpoint(&c)
    }

    /// [`Self::continue_from`] with a checkpoint in memory (the same on every rank).
    pub fn continue_from_checkpoint(&mut self, c: &Checkpoint) -> Result<()> {
        let saved = Continuation::read(c, &self.setup, &self.ops, &*self.bodies)?;
        let (step, measure) = (saved.run.step, saved.measure);
        self.boundary = saved.boundary;
        self.runaway_reference = saved.run.runaway_reference;
        self.distribute(
            &saved.particles,
            saved.bodies,
            Some(Resumed { step, measure }),
        )?;
        self.take_own_state(c)?;
        self.ops.load_saved(saved.saved, step, c)
    }

    /// Take back this rank's own state from [`DISTRIBUTED_SECTION`] when `c` was written on
    /// this rank count and grid for this many particles (collective).
    fn take_own_state(&mut self, c: &Checkpoint) -> Result<()> {
        let Some(section) = ranks_section(c)? else {
            return Ok(());
        };
        let dims = self.grid.dims().map(|n| n as u32);
        let same = section.size as usize == self.comm.size()
            && section.dims == dims
            && section.n_global == self.n_global as u64
            && section.ranks.len() == self.comm.size();
        if !same {
            return Ok(());
        }
        let outcome = self.restore_rank(&section.ranks[self.comm.rank()], c.source());
        self.comm.agree(outcome)
    }

    /// This rank's own state for a checkpoint (not collective).
    fn rank_state(&self) -> Result<Vec<u8>> {
        let set = super::bodies::body_set(&*self.bodies)
            .ok_or_else(|| super::bodies::not_distributed(&*self.bodies))?;
        let bodies = (0..set.count())
            .map(|b| set.encode_one(b))
            .collect::<Result<Vec<_>>>()?;
        let owned: Vec<u32> = (0..self.n_global as u32)
            .filter(|&id| self.is_owned(id))
            .collect();
        let reference = owned
            .iter()
            .map(|&id| self.reference[id as usize])
            .collect();
        encode(&RankState::<D> {
            particles: encode(&self.particles)?,
            owned,
            reference,
            strain_at_rebuild: self.strain_at_rebuild,
            send_ids: self.send_ids.clone(),
            recv_ids: self.recv_ids.clone(),
            list: self.interactions.list().state(),
            measure: *self.interactions.measure(),
            bodies,
            stats: self.stats,
            rebuilt: self.rebuilt,
        })
    }

    /// Take back this rank's own state from its part of [`DISTRIBUTED_SECTION`] (not
    /// collective).
    fn restore_rank(&mut self, data: &[u8], source: &str) -> Result<()> {
        let located = |e: DpdError| match e {
            DpdError::MalformedSection { reason, .. } => malformed(source, reason),
            other => other,
        };
        let state: RankState<D> = decode(data, DISTRIBUTED_SECTION).map_err(located)?;
        let arrays: ParticleArrays<D> =
            decode(&state.particles, DISTRIBUTED_SECTION).map_err(located)?;
        let particles = Particles::from_arrays_in(arrays, self.n_global)
            .map_err(|e| malformed(source, e.to_string()))?;
        let size = self.comm.size();
        fn unheld<'a, D: Dim>(
            p: &Particles<D>,
            ids: impl IntoIterator<Item = &'a u32>,
        ) -> Option<u32> {
            ids.into_iter()
                .copied()
                .find(|&id| p.index_of(id).is_none())
        }
        let halo = state.send_ids.iter().chain(&state.recv_ids).flatten();
        let problem = if state.reference.len() != state.owned.len() {
            let (r, o) = (state.reference.len(), state.owned.len());
            Some(format!("{r} reference positions for {o} owned particles"))
        } else if state.send_ids.len() != size || state.recv_ids.len() != size {
            Some(format!("halo lists not for {size} ranks"))
        } else if let Some(id) = unheld(&particles, &state.owned) {
            Some(format!("owned particle {id} is not held"))
        } else if let Some(id) = unheld(&particles, halo) {
            Some(format!("halo particle {id} is not held"))
        } else {
            let out = state.owned.iter().find(|&&id| id as usize >= self.n_global);
            out.map(|id| format!("owned id {id} out of range"))
        };
        if let Some(reason) = problem {
            return Err(malformed(source, reason));
        }
        self.owned = vec![0.0; self.n_global];
        for (&id, &r) in state.owned.iter().zip(&state.reference) {
            self.owned[id as usize] = 1.0;
            self.reference[id as usize] = r;
        }
        self.particles = particles;
        self.strain_at_rebuild = state.strain_at_rebuild;
        self.send_ids = state.send_ids;
        self.recv_ids = state.recv_ids;
        self.interactions.set_measure_weights(self.owned.clone());
        if let Some(list) = &state.list {
            self.interactions
                .restore_list(&self.particles, &self.boundary, list)?;
        }
        *self.interactions.measure_mut() = state.measure;
        let threads = self.threads;
        let Some(set) = super::bodies::body_set_mut(&mut *self.bodies) else {
            return Err(super::bodies::not_distributed(&*self.bodies));
        };
        let keep = vec![false; set.count()];
        let bodies: Vec<&[u8]> = state.bodies.iter().map(Vec::as_slice).collect();
        set.rebuild(&keep, &bodies, threads)?;
        self.stats = state.stats;
        self.rebuilt = state.rebuilt;
        Ok(())
    }
}
