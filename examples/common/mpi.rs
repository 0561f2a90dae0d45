//! The examples under `mpirun` (feature `mpi`): the launch, and the per-rank counts a
//! distributed run reports in its JSON. The run itself, with its trajectory, log,
//! checkpoints, restart and samplers, is the library's (`DistributedSimulation::run` with the
//! same operations as in one process).

use dpd_core::distributed::ExchangeStats;
use dpd_core::distributed::mpi;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// The MPI job this process belongs to, of `size` ranks; the universe is kept alive until the
/// end of `main` (dropping it finalises MPI).
pub struct Job {
    pub universe: mpi::environment::Universe,
    pub size: usize,
}

impl Job {
    /// The communicator of every rank of the job.
    pub fn world(&self) -> SimpleCommunicator {
        self.universe.world()
    }
}

/// Initialise MPI; `Some` when launched on two or more ranks (one rank runs the serial code).
/// A panic on any rank aborts the job (the others would wait forever in a collective).
pub fn launched() -> Option<Job> {
    let universe = mpi::initialize()?;
    let size = universe.world().size() as usize;
    if size < 2 {
        return None;
    }
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        report(info);
        std::process::abort();
    }));
    Some(Job { universe, size })
}

/// Every rank's counts over a run's production (`DistributedSimulation::gather_stats` at its
/// start and its end, on rank 0), the production steps between them and the rank grid.
pub struct RankCounts {
    pub start: Vec<ExchangeStats>,
    pub end: Vec<ExchangeStats>,
    pub steps: u64,
    pub grid: [usize; 3],
}

impl RankCounts {
    /// Bytes each rank sent per production step, on average.
    pub fn bytes_per_step(&self) -> Vec<f64> {
        let steps = self.steps.max(1) as f64;
        let sent = self.start.iter().zip(&self.end);
        sent.map(|(a, b)| (b.bytes_sent - a.bytes_sent) as f64 / steps)
            .collect()
    }

    /// Halo rebuilds per production step (the ranks rebuild together).
    pub fn rebuilds_per_step(&self) -> f64 {
        match (self.start.first(), self.end.first()) {
            (Some(a), Some(b)) => (b.rebuilds - a.rebuilds) as f64 / self.steps.max(1) as f64,
            _ => 0.0,
        }
    }

    /// Halo copies each rank holds at the end.
    pub fn halo(&self) -> Vec<usize> {
        self.end.iter().map(|s| s.halo).collect()
    }

    /// The line the examples print.
    pub fn line(&self) -> String {
        let bytes = self.bytes_per_step();
        let bytes: Vec<String> = bytes.iter().map(|b| format!("{b:.0}")).collect();
        let halo = self.halo();
        format!("{halo:?} copies per rank, {bytes:?} bytes sent per step per rank")
    }
}

/// The MPI part of an example's JSON: ranks, grid, halo copies, halo fraction and bytes sent
/// per step, per rank.
pub fn json(j: &mut super::Json, c: &RankCounts) {
    // rounded as the text before: 4 decimals of a fraction, 1 of a byte count
    let rounded = |x: f64, digits: usize| format!("{x:.digits$}").parse::<f64>().unwrap_or(x);
    let owned: Vec<usize> = c.end.iter().map(|s| s.owned).collect();
    let fraction = |s: &ExchangeStats| rounded(s.halo as f64 / s.owned.max(1) as f64, 4);
    let fraction: Vec<f64> = c.end.iter().map(fraction).collect();
    let bytes: Vec<f64> = c.bytes_per_step().iter().map(|&b| rounded(b, 1)).collect();
    let width = c.end.first().map_or(0.0, |s| s.halo_width);
    j.int("mpi_ranks", c.end.len() as u64)
        .value("mpi_rank_grid", &c.grid)
        .value("mpi_owned_per_rank", &owned)
        .value("mpi_halo_particles_per_rank", &c.halo())
        .value("mpi_halo_fraction_per_rank", &fraction)
        .value("mpi_bytes_sent_per_step_per_rank", &bytes)
        .num("mpi_halo_width", width)
        .num("mpi_rebuilds_per_step", c.rebuilds_per_step());
}
