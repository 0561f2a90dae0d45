//! Domain decomposition over MPI ranks (the `mpi` feature; [`RankGrid`] is always built).
//!
//! Beyond one machine a run is split by space: threads inside a rank ([`crate::parallel`]),
//! MPI between ranks (the `mpi` crate over the system's OpenMPI or MPICH).
//!
//! # Design
//!
//! - **Ownership by position.** A [`RankGrid`] cuts the box into `n_x x n_y (x n_z)` domains
//!   (slabs or bricks), chosen from the rank count, the box shape and the halo width
//!   ([`RankGrid::choose`]: the fewest halo copies per rank) or given. A rank owns the particles whose
//!   wrapped position is in its domain; it integrates them and nothing else.
//! - **Halos by images.** At a rebuild every rank computes, for each particle it owns, the
//!   periodic images that fall within `r_c + skin` of another rank's domain and sends the
//!   particle to that rank (one all-to-all). Under Lees-Edwards the images across the sliding
//!   faces are shifted by the current offset, so the ranks a sliding face connects change as
//!   the offset moves, for slabs and bricks alike, without a special neighbour table (the
//!   limit of ESPResSo's decomposition that needs a fully connected sliding boundary does not
//!   arise). The copies are stored in the box, at the owner's position: each rank's neighbour
//!   list and pair loop ([`crate::forces::pair_loop`]) then image them exactly as in a serial
//!   run, Lees-Edwards shifts of separation and velocity included.
//! - **Every step**, the halo copies' positions and the velocities the force uses (Groot and
//!   Warren's predicted velocity) are sent again, in the order fixed at the rebuild, as
//!   point-to-point messages to and from the ranks the rebuild connected (no collective:
//!   the counts are known on both sides); the forces are computed on each rank for its
//!   particles and copies; the copies' forces are dropped. A pair that straddles two ranks is
//!   computed on both: the pair noise is keyed by (seed, step, ids), so both draw the same
//!   number and both get the serial pair force.
//! - **Rebuilds and migration.** When `2 d + s` reaches the skin (`d` the largest displacement
//!   of any particle since the rebuild in the laboratory frame, `s` how far the sliding offset
//!   moved; the largest found by one all-reduce, which also carries a failed rank), every rank
//!   wraps its particles into the box, sends those that left its domain to their new owners
//!   (with their velocity and force) and rebuilds the halos.
//!   `DistributedSimulation::check_ids` checks that every id is owned once.
//! - **Reductions.** Every whole-box measure is a sum of per-rank sums gathered on every rank
//!   and added in rank order (`DistributedSimulation::sum_in_rank_order`); a pair across two
//!   ranks adds half its virial on each
//!   ([`crate::forces::PassScratch::set_measure_weights`]).
//!
//! # Same results as one process
//!
//! The noise and the arithmetic of each pair are those of the serial run; what differs is the
//! order in which a particle's pair forces are added (its neighbours are stored differently on
//! a rank) and hence the last bits, which DPD's chaos then grows. Trajectories agree with the
//! serial one to round-off at first (the MPI tests measure the difference after 100 steps) and
//! their statistics agree after that. The same rank count and grid give the same bits run after
//! run.
//!
//! # Bodies
//!
//! A body (spring or frozen colloid) is owned by the rank that holds its centre, with all its
//! particles wherever they stand; the halo is widened by the largest distance of a body's
//! particle from its centre, so the DPD forces on every constituent are complete on the owner,
//! whose body hooks (springs, constraints, the base's motion, the body's virial) then run as in
//! one process. A body migrates with its particles at a rebuild as its serde bytes
//! ([`crate::io::encode`]), so it arrives bit for bit as it left. The crate's body sets
//! ([`crate::bodies::SpringColloids`], [`crate::bodies::FrozenColloids`],
//! [`crate::bodies::NoBodies`]) are distributed; another body type is refused.
//!
//! # The run and its operations
//!
//! A `DistributedSimulation` is made from the [`crate::simulation::SimulationBuilder`] of
//! the serial run (`DistributedSimulation::new`) and runs with operations, as a serial
//! [`crate::simulation::Simulation`] does: `DistributedSimulation::run` (or `run_until`) is
//! its one loop, and a program attaches the same operations in one process and under MPI
//! (`attach`, `add`; the files of an [`crate::io::Outputs`] plan with
//! `DistributedSimulation::prepare`). Every rank holds the same operations (the loop checks
//! that the ranks agree on their names, kinds and triggers), so every rank knows the steps
//! they act on. An operation acts in one of two ways:
//!
//! - **On rank 0, on the gathered state** (any [`crate::simulation::Operation`]: the
//!   trajectory writers, the thermo log, a program's own): at the steps it is due, every rank
//!   sends its particles and bodies to rank 0 (one gather, `O(N)` memory there) and rank 0
//!   hands the operation a [`crate::simulation::Snapshot`] of the whole box as a serial run
//!   would: the particles wrapped into the box, sorted into the cell order of a serial
//!   neighbour list built for them there (the snapshot's `interactions`), the whole box's
//!   measured virial (the ranks' shares summed in rank order), every body's state and the
//!   whole body set. The
//!   other ranks never call it (they open no file), and its results are on rank 0 only.
//! - **On every rank, from reductions** (`DistributedOperation`), with no gather: the crate's
//!   [`crate::rheology::RheologySampler`] (without a radial distribution) samples the whole-box
//!   temperature, pressure tensor, the groups' temperatures, the velocity profile and the
//!   bodies' temperatures from sums over each rank's own particles and bodies added in rank
//!   order, so every rank holds the same series (the temperature and the tensor are
//!   `DistributedSimulation::thermo`'s, the numbers the examples reported before); the
//!   [`crate::io::Checkpointer`] asks for a checkpoint; [`crate::io::Progress`] tells every
//!   rank's callback the step. `attach` takes these three this way by their type; a program's
//!   own reduction is attached with `DistributedSimulation::attach_on_ranks`.
//!
//! What an operation asks of the loop ([`crate::simulation::Flow`]: a checkpoint, a stop) is
//! rank 0's word, sent to every rank, so that all checkpoint and stop together. A failure of
//! an operation on any rank is every rank's error once the step's operations acted.

//! # Not (yet) distributed
//!
//! Shardlow's sweep, DPD-VV and `TetherSplit` run in one process only (Groot-Warren velocity
//! Verlet, any `lambda`, is distributed); so do the sampler's radial distribution (it then
//! runs on rank 0 on the gathered state) and the serial run's temperature-runaway check. The
//! examples `fluid` and `shear` run distributed under `mpirun`.
//!
//! # Checkpoints
//!
//! `DistributedSimulation::checkpoint` writes, from rank 0, the serial checkpoint sections
//! (the state gathered there, through the code a serial run writes them with) with each
//! rank's own state in one more section; `DistributedSimulation::restore` (from the file
//! alone) and `DistributedSimulation::continue_from` (into a run built alike) continue it on
//! any rank count, bit for bit on the rank count and grid that wrote it, and continue a serial
//! run's checkpoint too. `docs/mpi.md` has the details.

mod grid;
pub use grid::RankGrid;

#[cfg(feature = "mpi")]
mod bodies;
#[cfg(feature = "mpi")]
mod checkpoint;
#[cfg(feature = "mpi")]
mod comm;
#[cfg(feature = "mpi")]
mod domain;
#[cfg(feature = "mpi")]
mod gather;
#[cfg(feature = "mpi")]
mod operations;
#[cfg(feature = "mpi")]
pub use checkpoint::{DISTRIBUTED_SECTION, read_checkpoint};
#[cfg(feature = "mpi")]
pub use domain::{DEFAULT_SKIN, DistributedSimulation, DistributedThermo, ExchangeStats};
#[cfg(feature = "mpi")]
pub use operations::{DistributedOperation, RankView};

/// The MPI crate this module is built on (the standard Rust binding to the system's MPI),
/// re-exported so that programs use the same version.
#[cfg(feature = "mpi")]
pub use mpi;
