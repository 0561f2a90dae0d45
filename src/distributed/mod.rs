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
//!   Warren's predicted velocity) are sent again, in the order fixed at the rebuild; the forces
//!   are computed on each rank for its particles and copies; the copies' forces are dropped. A
//!   pair that straddles two ranks is computed on both: the pair noise is keyed by (seed, step,
//!   ids), so both draw the same number and both get the serial pair force.
//! - **Rebuilds and migration.** When `2 d + s` reaches the skin (`d` the largest displacement
//!   of any particle since the rebuild in the laboratory frame, `s` how far the sliding offset
//!   moved; the largest found by one all-gather), every rank wraps its particles into the box,
//!   sends those that left its domain to their new owners (with their velocity and force) and
//!   rebuilds the halos. `DistributedSimulation::check_ids` checks that every id is owned once.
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
//! one process. A body migrates with its particles at a rebuild, as the bytes of its checkpoint
//! record ([`crate::io::BodyCodec`]).
//!
//! # Not (yet) distributed
//!
//! Shardlow's sweep, DPD-VV and `TetherSplit` run in one process only (Groot-Warren velocity
//! Verlet, any `lambda`, is distributed). The examples `fluid` and `shear` run distributed
//! under `mpirun`.
//!
//! # Checkpoints
//!
//! `DistributedSimulation::checkpoint` writes, from rank 0, the serial checkpoint format (the
//! state gathered there) with each rank's own state in one more section;
//! `DistributedSimulation::restore` continues it on any rank count, bit for bit on the rank
//! count and grid that wrote it, and continues a serial run's checkpoint too.
//! `docs/mpi.md` has the details.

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
mod operations;
#[cfg(feature = "mpi")]
pub use checkpoint::{read_checkpoint, DISTRIBUTED_SECTION};
#[cfg(feature = "mpi")]
pub use domain::{DistributedSimulation, DistributedThermo, ExchangeStats, DEFAULT_SKIN};
#[cfg(feature = "mpi")]
pub use operations::{DistributedOperation, RankView};

/// The MPI crate this module is built on (the standard Rust binding to the system's MPI),
/// re-exported so that programs use the same version.
#[cfg(feature = "mpi")]
pub use mpi;
