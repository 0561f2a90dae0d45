//! The MPI collectives of the decomposition, in one place: every whole-box number is a sum of
//! the ranks' parts added in rank order, every rank learns of another's failure at the next
//! collective, and variable-length data moves as counts then contents.
//!
//! Every buffer handed to MPI has an allocation even when it is empty: an empty vector's
//! dangling pointer is `0x1`, which MPI reads as `MPI_IN_PLACE`.

use crate::error::{DpdError, Result, invalid};
use mpi::Count;
use mpi::datatype::{Equivalence, Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// A communicator with its rank and size.
/// The tag of the halo updates' point-to-point messages (nothing else is sent point to point).
const HALO_TAG: mpi::Tag = 17;

pub(super) struct Comm {
    comm: SimpleCommunicator,
    rank: usize,
    size: usize,
}

impl std::fmt::Debug for Comm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Comm")
            .field("rank", &self.rank)
            .field("size", &self.size)
            .finish()
    }
}

/// The error the other ranks return when rank `r` failed.
pub(super) fn failed_elsewhere(r: usize) -> DpdError {
    invalid(
        "rank",
        r,
        "failed in this step (its error is reported there)",
    )
}

/// A vector of `n` copies of `T::default()` with room for at least one (see the module docs).
fn buffer<T: Copy + Default>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n.max(1));
    v.resize(n, T::default());
    v
}

/// Offsets of consecutive parts of lengths `counts`.
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |at, &c| {
            let d = *at;
            *at += c;
            Some(d)
        })
        .collect()
}

impl Comm {
    pub(super) fn new(comm: SimpleCommunicator) -> Self {
        let rank = comm.rank() as usize;
        let size = comm.size() as usize;
        Self { comm, rank, size }
    }

    pub(super) fn rank(&self) -> usize {
        self.rank
    }

    pub(super) fn size(&self) -> usize {
        self.size
    }

    /// Every rank's `values` (the same length on every rank), concatenated in rank order.
    pub(super) fn all_gather(&self, values: &[f64]) -> Vec<f64> {
        if values.is_empty() {
            return Vec::new();
        }
        let mut out = vec![0.0; values.len() * self.size];
        self.comm.all_gather_into(values, &mut out[..]);
        out
    }

    /// The sum over the ranks of `values`, added in rank order: the same bits on every rank,
    /// whatever order the messages arrive in.
    pub(super) fn sum_in_rank_order(&self, values: &[f64]) -> Vec<f64> {
        let all = self.all_gather(values);
        let mut sum = vec![0.0; values.len()];
        for part in all.chunks(values.len().max(1)) {
            for (s, x) in sum.iter_mut().zip(part) {
                *s += x;
            }
        }
        sum
    }

    /// `outcome` on every rank when no rank failed; else an error on every rank: the failing
    /// rank its own, the others one naming the first rank that failed (so that no rank is
    /// left waiting in a collective for one that stopped).
    pub(super) fn agree<T>(&self, outcome: Result<T>) -> Result<T> {
        let (_, first) = self.max_and_first_failure(0.0, outcome.is_err());
        match (outcome, first) {
            (Ok(_), Some(r)) => Err(failed_elsewhere(r)),
            (outcome, _) => outcome,
        }
    }

    /// The largest `value` over the ranks and the first rank (the lowest number) whose
    /// `failed` is set, in one `MPI_Allreduce` of two numbers: a failure travels as minus the
    /// rank's number (minus infinity for none), so that the max finds the lowest. `value` must
    /// not be NaN (MPI's max does not order it).
    pub(super) fn max_and_first_failure(&self, value: f64, failed: bool) -> (f64, Option<usize>) {
        let mark = if failed {
            -(self.rank as f64)
        } else {
            f64::NEG_INFINITY
        };
        let mut out = [0.0; 2];
        self.comm.all_reduce_into(
            &[value, mark][..],
            &mut out[..],
            mpi::collective::SystemOperation::max(),
        );
        (
            out[0],
            (out[1] > f64::NEG_INFINITY).then(|| (-out[1]) as usize),
        )
    }

    /// Send `send[q]` to every rank `q` (nothing to oneself); returns what arrived, in rank
    /// order, and how many items came from each rank.
    pub(super) fn exchange<T: Equivalence + Copy + Default>(
        &self,
        send: &[Vec<T>],
    ) -> (Vec<T>, Vec<usize>) {
        let counts: Vec<Count> = send.iter().map(|s| s.len() as Count).collect();
        let mut recv_counts = vec![0 as Count; self.size];
        self.comm.all_to_all_into(&counts[..], &mut recv_counts[..]);
        let displs = displacements(&counts);
        let recv_displs = displacements(&recv_counts);
        let mut flat = buffer(0);
        for s in send {
            flat.extend_from_slice(s);
        }
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut recv = buffer(total);
        {
            let sp = Partition::new(&flat[..], &counts[..], &displs[..]);
            let mut rp = PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
            self.comm.all_to_all_varcount_into(&sp, &mut rp);
        }
        (recv, recv_counts.iter().map(|&c| c as usize).collect())
    }

    /// Every rank's `mine`, one part per rank in rank order, on rank 0 (`None` elsewhere).
    /// Fails on every rank when the parts do not fit MPI's counts (2^31 - 1 items in all).
    /// [`Comm::exchange`] when both sides already know the counts (the halo between
    /// rebuilds): point-to-point messages to and from the ranks with something to send or
    /// receive only, no collective, so a step costs what the neighbours cost and not the rank
    /// count. `recv_counts[q]` items come from rank `q`; the result is in rank order, as
    /// `exchange` gives it, so the bits are the same.
    pub(super) fn exchange_fixed<T: Equivalence + Copy + Default>(
        &self,
        send: &[Vec<T>],
        recv_counts: impl Iterator<Item = usize> + Clone,
    ) -> Vec<T> {
        let total = recv_counts.clone().sum();
        let mut recv = buffer(total);
        mpi::request::scope(|scope| {
            let mut requests = Vec::new();
            let mut rest = &mut recv[..];
            for (q, c) in recv_counts.enumerate() {
                let (part, tail) = std::mem::take(&mut rest).split_at_mut(c);
                rest = tail;
                if c > 0 {
                    let from = self.comm.process_at_rank(q as mpi::Rank);
                    requests.push(from.immediate_receive_into_with_tag(scope, part, HALO_TAG));
                }
            }
            for (q, s) in send.iter().enumerate() {
                if !s.is_empty() {
                    let to = self.comm.process_at_rank(q as mpi::Rank);
                    requests.push(to.immediate_send_with_tag(scope, &s[..], HALO_TAG));
                }
            }
            for r in requests {
                r.wait();
            }
        });
        recv
    }

    pub(super) fn gather_to_root<T: Equivalence + Copy + Default>(
        &self,
        mine: &[T],
    ) -> Result<Option<Vec<Vec<T>>>> {
        // the lengths first, on every rank: a part too large fails everywhere, not in MPI
        let lengths = self.all_gather(&[mine.len() as f64]);
        let total: f64 = lengths.iter().sum();
        if total > Count::MAX as f64 {
            return Err(invalid(
                "gathered items",
                total,
                "exceed the 2^31 - 1 one MPI gather carries",
            ));
        }
        let counts: Vec<Count> = lengths.iter().map(|&n| n as Count).collect();
        let root = self.comm.process_at_rank(0);
        let mut send = buffer(0);
        send.extend_from_slice(mine);
        if self.rank != 0 {
            root.gather_varcount_into(&send[..]);
            return Ok(None);
        }
        let displs = displacements(&counts);
        let mut all = buffer(total as usize);
        {
            let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            root.gather_varcount_into_root(&send[..], &mut part);
        }
        Ok(Some(
            counts
                .iter()
                .zip(&displs)
                .map(|(&c, &d)| all[d as usize..(d + c) as usize].to_vec())
                .collect(),
        ))
    }

    /// Rank 0's `bytes` (what `make` returns there; it runs on rank 0 only) on every rank.
    /// When `make` fails, rank 0 returns its error and the others one naming rank 0.
    pub(super) fn broadcast_from_root(
        &self,
        make: impl FnOnce() -> Result<Vec<u8>>,
    ) -> Result<Vec<u8>> {
        let root = self.comm.process_at_rank(0);
        let (mut bytes, mut error) = (buffer(0), None);
        if self.rank == 0 {
            match make() {
                Ok(b) => bytes = b,
                Err(e) => error = Some(e),
            }
        }
        // u64::MAX: rank 0 failed
        let mut len = if error.is_some() {
            u64::MAX
        } else {
            bytes.len() as u64
        };
        root.broadcast_into(&mut len);
        if let Some(e) = error {
            return Err(e);
        }
        if len == u64::MAX {
            return Err(failed_elsewhere(0));
        }
        let n = usize::try_from(len)
            .map_err(|_| invalid("broadcast length", len, "does not fit this machine"))?;
        if self.rank != 0 {
            bytes = buffer(n);
        }
        if n > 0 {
            root.broadcast_into(&mut bytes[..]);
        }
        Ok(bytes)
    }
}
