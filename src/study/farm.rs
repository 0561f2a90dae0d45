//! The independent runs of a study, spread over the cores and, under `mpirun` (feature `mpi`),
//! over the ranks.
//!
//! A sweep of the paper's figures is dozens of runs of a box of 400 particles: far too small
//! to split by space (a rank's halo would be larger than its domain), and independent. So run
//! `j` goes to rank `j mod P`; on a rank, its threads take the rank's runs in turn; then every
//! rank receives every run's result, in run order (as [`crate::io::encode`]d bytes), and the
//! rest of the program runs alike on every rank. Each run is the serial run of its seed, so
//! the results, and the files written from them, are the same bits on any number of ranks and
//! threads. This is LAMMPS's multi-partition mode (`-partition`) for ensembles of small
//! systems; one large box is split by space instead ([`crate::distributed`]).

use crate::error::invalid;
use crate::error::{DpdError, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// This process's rank and the number of ranks of its MPI job; `(0, 1)` outside one (or
/// without the feature `mpi`, or before MPI is initialised).
pub fn ranks() -> (usize, usize) {
    #[cfg(feature = "mpi")]
    {
        use mpi::traits::Communicator;
        if mpi::environment::is_initialized() && !mpi::environment::is_finalized() {
            let world = mpi::topology::SimpleCommunicator::world();
            return (world.rank() as usize, world.size().max(1) as usize);
        }
    }
    (0, 1)
}

/// Run `one(j)` for `j` in `0..jobs` and return the results in job order, on every rank.
/// `workers` threads per rank take the rank's jobs in turn (default: the cores). The first
/// error, in job order, is returned (on every rank).
pub fn map<T: Serialize + DeserializeOwned + Send>(
    jobs: usize,
    workers: Option<usize>,
    one: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let (rank, size) = ranks();
    let mine: Vec<usize> = (rank..jobs).step_by(size.max(1)).collect();
    let local = threaded(&mine, workers, &one);
    if size > 1 {
        return gathered(jobs, size, local);
    }
    local.into_iter().collect()
}

/// `one` over `jobs` on `workers` threads, results in the order of `jobs`.
fn threaded<T: Send>(
    jobs: &[usize],
    workers: Option<usize>,
    one: &(impl Fn(usize) -> Result<T> + Sync),
) -> Vec<Result<T>> {
    let workers = workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, jobs.len().max(1));
    let next = AtomicUsize::new(0);
    let done: Vec<Mutex<Option<Result<T>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&j) = jobs.get(k) else { break };
                    let result = one(j);
                    if let Ok(mut slot) = done[k].lock() {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    done.into_iter()
        .map(|slot| {
            slot.into_inner().ok().flatten().unwrap_or(Err(invalid(
                "study",
                "a run",
                "did not finish (its thread panicked)",
            )))
        })
        .collect()
}

/// Every rank's results (this rank's are `local`, for jobs `rank, rank + size, ...`), in job
/// order; a rank's error travels as its message.
fn gathered<T: Serialize + DeserializeOwned>(
    jobs: usize,
    size: usize,
    local: Vec<Result<T>>,
) -> Result<Vec<T>> {
    let mine: Vec<std::result::Result<T, String>> = local
        .into_iter()
        .map(|r| r.map_err(|e| e.to_string()))
        .collect();
    let all = share_bytes(&crate::io::encode(&mine)?)?;
    let mut per_rank = Vec::with_capacity(size);
    for bytes in &all {
        let items: Vec<std::result::Result<T, String>> =
            crate::io::decode(bytes, "a rank's results")?;
        per_rank.push(items.into_iter());
    }
    (0..jobs)
        .map(|j| match per_rank[j % size].next() {
            Some(Ok(t)) => Ok(t),
            Some(Err(message)) => Err(DpdError::Remote {
                rank: j % size,
                message,
            }),
            None => Err(invalid(
                "study",
                format!("run {j}"),
                "a rank sent fewer results than it ran",
            )),
        })
        .collect()
}

/// Every rank's `bytes`, in rank order, on every rank (collective: the lengths, then the
/// bytes). One rank: its own bytes.
pub fn share_bytes(bytes: &[u8]) -> Result<Vec<Vec<u8>>> {
    #[cfg(feature = "mpi")]
    if ranks().1 > 1 {
        use mpi::datatype::PartitionMut;
        use mpi::traits::*;
        let world = mpi::topology::SimpleCommunicator::world();
        let size = world.size() as usize;
        let mut counts = vec![0i32; size];
        let n = i32::try_from(bytes.len()).map_err(|_| {
            invalid(
                "results",
                bytes.len().to_string(),
                "a rank's results exceed 2 GB",
            )
        })?;
        world.all_gather_into(&n, &mut counts[..]);
        let displs: Vec<i32> = counts
            .iter()
            .scan(0i32, |at, &c| {
                let d = *at;
                *at += c;
                Some(d)
            })
            .collect();
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut all = vec![0u8; total];
        {
            let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            world.all_gather_varcount_into(bytes, &mut part);
        }
        return Ok(counts
            .iter()
            .zip(&displs)
            .map(|(&c, &d)| all[d as usize..(d + c) as usize].to_vec())
            .collect());
    }
    Ok(vec![bytes.to_vec()])
}
