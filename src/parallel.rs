//! Threads inside a process, with results that do not depend on the thread count.
//!
//! Every parallel loop of the crate goes through the few functions here. Each of them splits
//! its work into pieces that are fixed by the data alone (a chunk size that is a constant, the
//! blocks of the neighbour list), never by the number of threads, and combines the pieces'
//! results in the order of the pieces. Floating-point sums therefore happen in the same order
//! whatever the thread count, and a run with one thread, with seven, or built without the
//! `parallel` feature gives the same bits. There are no atomics on floats and no reduction whose
//! order depends on scheduling.
//!
//! With one thread (or without the `parallel` feature) the loops run in place, with no thread
//! pool and no task overhead. Small loops run in place too: their result is the same either way,
//! and below a few thousand items the cost of waking a thread exceeds the work.
//!
//! The pair loop's own scheme (slabs of cells in two colours, so that the blocks of one colour
//! never write the same particle) is described in [`crate::forces::pair_loop`].

use crate::error::invalid;
use crate::error::{DpdError, Result};

/// Items per piece of an element-wise loop or a reduction. A constant, so that the pieces, and
/// the order in which their partial results are combined, never depend on the thread count.
pub const CHUNK: usize = 2048;

/// How many threads a simulation uses. `Copy`, passed to every loop that may run in parallel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Threads {
    n: usize,
}

impl Default for Threads {
    fn default() -> Self {
        Self::serial()
    }
}

impl Threads {
    /// One thread: every loop runs in place.
    pub const fn serial() -> Self {
        Self { n: 1 }
    }

    /// `n` threads (`n >= 1`). Without the `parallel` feature any `n` runs serially.
    pub fn new(n: usize) -> Result<Self> {
        if n == 0 || n > 4096 {
            return Err(invalid(
                "threads",
                n.to_string(),
                "must be between 1 and 4096",
            ));
        }
        Ok(Self { n })
    }

    /// As many threads as the machine has cores (1 without the `parallel` feature).
    pub fn all_cores() -> Self {
        let n = if cfg!(feature = "parallel") {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            1
        };
        Self { n }
    }

    /// The number of threads asked for.
    pub fn count(&self) -> usize {
        self.n
    }

    /// True when loops of `items` items should be spread over threads.
    #[inline]
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    pub(crate) fn spread(&self, items: usize) -> bool {
        cfg!(feature = "parallel") && self.n > 1 && items >= 2 * CHUNK
    }
}

/// A thread pool of a given size, or none (serial). Runs a closure with every parallel loop
/// inside it on this pool.
#[derive(Debug, Default)]
pub struct Pool {
    #[cfg(feature = "parallel")]
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    threads: Threads,
}

impl Clone for Pool {
    fn clone(&self) -> Self {
        Self {
            #[cfg(feature = "parallel")]
            pool: self.pool.clone(),
            threads: self.threads,
        }
    }
}

impl Pool {
    /// A pool for `threads` (none when one thread is asked for).
    pub fn new(threads: Threads) -> Result<Self> {
        #[cfg(feature = "parallel")]
        {
            let pool = if threads.n > 1 {
                let p = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.n)
                    .thread_name(|k| format!("dpd-core-{k}"))
                    .build()
                    .map_err(|e| DpdError::Io {
                        path: "thread pool".into(),
                        message: e.to_string(),
                    })?;
                Some(std::sync::Arc::new(p))
            } else {
                None
            };
            Ok(Self { pool, threads })
        }
        #[cfg(not(feature = "parallel"))]
        Ok(Self { threads })
    }

    /// The threads this pool runs.
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// Run `f` with every parallel loop inside it on this pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        #[cfg(feature = "parallel")]
        if let Some(p) = &self.pool {
            return p.install(f);
        }
        f()
    }
}

/// A raw view of a slice that several threads write at provably disjoint indices.
///
/// The pair loop hands one to the blocks of one colour: no two of them touch the same particle
/// (see [`crate::forces::pair_loop`]). Every write goes through the `unsafe` accessors, whose
/// callers state why the index is theirs alone.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Disjoint<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: a `Disjoint` is only a pointer and a length; the accessors' contracts require the
// callers to use disjoint indices from different threads.
unsafe impl<T: Send> Send for Disjoint<T> {}
unsafe impl<T: Send> Sync for Disjoint<T> {}

impl<T> Disjoint<T> {
    pub(crate) fn new(slice: &mut [T]) -> Self {
        Self {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// # Safety
    /// `k < len`, the slice outlives every use, and no other thread reads or writes index `k`
    /// while this reference lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn get_mut(&self, k: usize) -> &mut T {
        debug_assert!(k < self.len);
        // SAFETY: the caller's contract
        unsafe { &mut *self.ptr.add(k) }
    }
}

/// The one place the crate calls rayon: `task(k)` for every `k` in `0..tasks`, spread over the
/// installed pool when `spread` (each thread takes runs of at least `min_len` and at most
/// `max_len` consecutive tasks), in place otherwise. Every helper below is a thin generic
/// wrapper over it, so that rayon's scheduling code is compiled once for the crate, not once
/// per loop and per monomorphised simulation (it had been half of the library's LLVM code).
fn run_tasks(
    spread: bool,
    tasks: usize,
    min_len: usize,
    max_len: usize,
    task: &(dyn Fn(usize) + Sync),
) {
    #[cfg(feature = "parallel")]
    if spread {
        use rayon::prelude::*;
        (0..tasks)
            .into_par_iter()
            .with_min_len(min_len.max(1))
            .with_max_len(max_len.max(1))
            .for_each(task);
        return;
    }
    let _ = (spread, min_len, max_len);
    (0..tasks).for_each(task);
}

/// `f(k)` for every `k` in `0..tasks` through [`run_tasks`], the results in the order of `k`.
fn map_tasks_indexed<R: Send>(
    spread: bool,
    tasks: usize,
    min_len: usize,
    max_len: usize,
    f: &(dyn Fn(usize) -> R + Sync),
) -> Vec<R> {
    if !spread {
        return (0..tasks).map(f).collect();
    }
    let mut slots: Vec<Option<R>> = (0..tasks).map(|_| None).collect();
    let out = Disjoint::new(&mut slots);
    run_tasks(true, tasks, min_len, max_len, &|k| {
        // SAFETY: each task writes its own slot k < tasks, and `slots` outlives the loop
        unsafe { *out.get_mut(k) = Some(f(k)) }
    });
    // every slot was written (a panicking task propagates before this)
    slots.into_iter().flatten().collect()
}

/// Apply `f(offset, piece)` to consecutive pieces of `data` of [`CHUNK`] items, in parallel when
/// it pays: `f(p CHUNK, &mut data[p CHUNK..min((p + 1) CHUNK, n)])` for every piece `p`, each
/// item in exactly one piece. `offset` is the index of the piece's first item. The pieces do
/// not depend on `threads`, so an element-wise loop gives the same bits on any thread count.
pub fn for_chunks_mut<T: Send>(
    threads: Threads,
    data: &mut [T],
    f: impl Fn(usize, &mut [T]) + Sync + Send,
) {
    for_pieces_mut(threads.spread(data.len()), data, CHUNK, 1, &f);
}

/// `f(offset, piece)` over consecutive pieces of `piece_len` items of `data`, through
/// [`run_tasks`] when `spread`.
fn for_pieces_mut<T: Send>(
    spread: bool,
    data: &mut [T],
    piece_len: usize,
    max_len: usize,
    f: &(dyn Fn(usize, &mut [T]) + Sync),
) {
    let n = data.len();
    if !spread {
        for (k, piece) in data.chunks_mut(piece_len).enumerate() {
            f(k * piece_len, piece);
        }
        return;
    }
    let all = Disjoint::new(data);
    run_tasks(true, n.div_ceil(piece_len), 1, max_len, &|k| {
        let (lo, hi) = (k * piece_len, ((k + 1) * piece_len).min(n));
        // SAFETY: the pieces are disjoint ranges of `data`, which outlives the loop
        let piece = unsafe { std::slice::from_raw_parts_mut(all.get_mut(lo), hi - lo) };
        f(lo, piece);
    });
}

/// `f` over the index ranges `[k CHUNK, (k + 1) CHUNK)` covering `0..n`, in parallel when it pays;
/// the results in the order of the ranges.
pub(crate) fn map_chunks<R: Send>(
    threads: Threads,
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> R + Sync + Send,
) -> Vec<R> {
    let range = |k: usize| k * CHUNK..((k + 1) * CHUNK).min(n);
    map_tasks_indexed(threads.spread(n), n.div_ceil(CHUNK), 1, usize::MAX, &|k| {
        f(range(k))
    })
}

/// `f` over the index ranges `[k piece, (k + 1) piece)` covering `0..n`, in parallel when
/// there are at least two and more than one thread; the results in the order of the ranges.
/// `piece` must be fixed by the data, never by the thread count.
pub(crate) fn map_pieces<R: Send>(
    threads: Threads,
    n: usize,
    piece: usize,
    f: impl Fn(std::ops::Range<usize>) -> R + Sync + Send,
) -> Vec<R> {
    let piece = piece.max(1);
    let pieces = n.div_ceil(piece);
    let range = |k: usize| k * piece..((k + 1) * piece).min(n);
    let spread = cfg!(feature = "parallel") && threads.n > 1 && pieces > 1;
    map_tasks_indexed(spread, pieces, 1, usize::MAX, &|k| f(range(k)))
}

/// Particles below which a simulation steps on one thread whatever it was given: handing a
/// step to a pool and waking its threads costs tens of microseconds, more than half of a small
/// system's step (measured with the example `scaling`). The results do not change.
pub const MIN_PARALLEL_PARTICLES: usize = 16_384;

/// Work (in particles) below which a set of tasks runs in place: waking a thread costs about
/// as much as a few hundred particles' pair forces.
#[cfg_attr(not(feature = "parallel"), allow(dead_code))]
pub(crate) const MIN_TASK_WORK: usize = 512;

/// `f(k)` for every task `k` in `tasks`, in parallel when `work` (a measure of the total work,
/// in particles) pays for it; results in the order of `tasks`. The tasks must not write the
/// same memory (the caller's invariant). How the tasks are shared out between threads does
/// not change any result: each task's result depends on the task alone.
pub(crate) fn map_tasks<R: Send>(
    threads: Threads,
    tasks: &[u32],
    work: usize,
    f: impl Fn(u32) -> R + Sync + Send,
) -> Vec<R> {
    let spread =
        cfg!(feature = "parallel") && threads.n > 1 && work >= MIN_TASK_WORK && tasks.len() > 1;
    let per_task = (work / tasks.len().max(1)).max(1);
    let batch = (MIN_TASK_WORK / 2 / per_task).max(1);
    map_tasks_indexed(spread, tasks.len(), batch, usize::MAX, &|k| f(tasks[k]))
}

/// `f(k, &mut items[k])` for every item, in parallel when `work` (a measure of the total work,
/// in particles) pays for it.
pub(crate) fn for_each_mut<T: Send>(
    threads: Threads,
    items: &mut [T],
    work: usize,
    f: impl Fn(usize, &mut T) + Sync + Send,
) {
    let spread =
        cfg!(feature = "parallel") && threads.n > 1 && work >= MIN_TASK_WORK && items.len() > 1;
    // one item per task: the items are few and heavy (bodies, blocks)
    for_pieces_mut(spread, items, 1, 1, &|k, piece: &mut [T]| {
        f(k, &mut piece[0])
    });
}

/// `f(offset, piece)` for consecutive pieces of `piece_len` items of `items`, in parallel when
/// there are at least two pieces and more than one thread; returns the first error in piece
/// order, whatever the scheduling (what the other pieces did is then undefined: an error ends
/// the run).
pub(crate) fn try_for_pieces_mut<T: Send>(
    threads: Threads,
    items: &mut [T],
    piece_len: usize,
    f: impl Fn(usize, &mut [T]) -> Result<()> + Sync + Send,
) -> Result<()> {
    let piece_len = piece_len.max(1);
    let n = items.len();
    let spread = cfg!(feature = "parallel") && threads.n > 1 && n >= 2 * piece_len;
    if !spread {
        for (k, piece) in items.chunks_mut(piece_len).enumerate() {
            f(k * piece_len, piece)?;
        }
        return Ok(());
    }
    let all = Disjoint::new(items);
    let results = map_tasks_indexed(true, n.div_ceil(piece_len), 1, usize::MAX, &|k| {
        let (lo, hi) = (k * piece_len, ((k + 1) * piece_len).min(n));
        // SAFETY: the pieces are disjoint ranges of `items`, which outlives the loop
        let piece = unsafe { std::slice::from_raw_parts_mut(all.get_mut(lo), hi - lo) };
        f(lo, piece)
    });
    results.into_iter().collect()
}

/// A sum over `0..n` of `f(range)` computed per piece of [`CHUNK`] items and combined in the
/// pieces' order, `((f(r_0) + f(r_1)) + f(r_2)) + ...` with `r_p = p CHUNK..min((p + 1) CHUNK,
/// n)`, so the bits do not depend on the thread count (the pieces run in parallel when it
/// pays).
pub fn sum_chunks<R: Send + Default + std::ops::AddAssign>(
    threads: Threads,
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> R + Sync + Send,
) -> R {
    let mut total = R::default();
    for part in map_chunks(threads, n, f) {
        total += part;
    }
    total
}
