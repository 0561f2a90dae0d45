//! `study::farm`, the independent runs of a study spread over threads (and MPI ranks): the
//! results come back in job order, the same bits on any number of workers, every job run
//! once, and a job's error returned (the first in job order), not panicked.

use crate::common::*;
use dpd_core::error::invalid;
use dpd_core::io::encode;
use dpd_core::prelude::*;
use dpd_core::study::farm;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The bytes of a small run of seed `seed`: the paper fluid in a 5 x 5 box, 20 steps on one
/// thread. Distinct seeds give distinct bytes, so a job returned in the wrong slot shows.
fn small_run(seed: u64) -> dpd_core::Result<Vec<u8>> {
    let (b, p) = fluid::<D2>(5.0, 4.0, 1.0, seed);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .seed(seed)
        .threads(1)
        .build()?;
    sim.run(20)?;
    encode(sim.particles())
}

/// `farm::map` over 7 small simulations returns job `j`'s own result in slot `j`, bit for bit
/// the one a direct call gives, on 1, 2 and 3 workers, on more workers than jobs and on the
/// default (the cores); the results differ from job to job (else the order would not be
/// tested).
#[test]
fn map_returns_every_jobs_result_in_job_order_on_any_number_of_workers() {
    let jobs = 7;
    let direct: Vec<Vec<u8>> = (0..jobs)
        .map(|j| small_run(100 + j as u64).expect("run"))
        .collect();
    for j in 1..jobs {
        assert_ne!(
            direct[j],
            direct[j - 1],
            "seeds {j} and {} gave the same run",
            j - 1
        );
    }
    for workers in [Some(1), Some(2), Some(3), Some(20), None] {
        let farmed = farm::map(jobs, workers, |j| small_run(100 + j as u64)).expect("map");
        assert_eq!(farmed.len(), jobs, "{workers:?} workers");
        for (j, (a, b)) in farmed.iter().zip(&direct).enumerate() {
            assert!(a == b, "{workers:?} workers: job {j} is not its own run");
        }
    }
}

/// Each job runs exactly once, whatever the number of workers (a worker that took a job twice,
/// or skipped one, fails the count); no jobs give an empty result.
#[test]
fn map_runs_every_job_exactly_once() {
    for workers in [1, 2, 3, 8] {
        let runs: Vec<AtomicUsize> = (0..23).map(|_| AtomicUsize::new(0)).collect();
        let out = farm::map(runs.len(), Some(workers), |j| {
            runs[j].fetch_add(1, Ordering::SeqCst);
            Ok(j * j)
        })
        .expect("map");
        assert_eq!(out, (0..23).map(|j| j * j).collect::<Vec<_>>());
        for (j, r) in runs.iter().enumerate() {
            assert_eq!(r.load(Ordering::SeqCst), 1, "{workers} workers: job {j}");
        }
    }
    let none: Vec<u8> = farm::map(0, Some(3), |_| Ok(1u8)).expect("no jobs");
    assert!(none.is_empty());
}

/// A job that fails makes `map` return that error, the first in job order (job 3, not job 5,
/// though a worker may finish job 5 first), on every number of workers; nothing panics.
#[test]
fn the_first_error_in_job_order_is_returned() {
    for workers in [1, 2, 3] {
        let result = farm::map(8, Some(workers), |j| {
            if j == 3 || j == 5 {
                Err(invalid("job", j, "fails on purpose"))
            } else {
                Ok(j)
            }
        });
        match result {
            Err(DpdError::InvalidParameter { name, value, .. }) => {
                assert_eq!((name, value.as_str()), ("job", "3"), "{workers} workers");
            }
            other => panic!("{workers} workers: expected job 3's error, got {other:?}"),
        }
    }
}

/// Outside an MPI job this process is rank 0 of 1, and sharing bytes hands back this rank's
/// own bytes alone.
#[test]
fn one_process_is_rank_zero_of_one_and_shares_its_own_bytes() {
    assert_eq!(farm::ranks(), (0, 1));
    let bytes = vec![1u8, 2, 3, 250];
    assert_eq!(farm::share_bytes(&bytes).expect("share"), vec![bytes]);
}
