//! The pair loop: the one place where pairs are visited.
//!
//! It owns the images (ghosts carry them, so a pair is a plain difference of two stored
//! positions), Newton's third law (each pair once, the force added to `i` and subtracted from
//! `j`) and, when asked, the virial and the potential energy. [`brute_force`] visits all
//! `N (N - 1) / 2` pairs through the boundary's minimum image and is the reference the list
//! loop is tested against.
//!
//! # Why the result does not depend on the thread count
//!
//! A pass runs the blocks of the neighbour list ([`crate::neighbours::VerletList`]) colour by
//! colour. A block is a slab of cells across the last axis, one list range thick; its rows
//! touch only the particles and ghosts of that slab and of the next one (a row lists only
//! particles stored later, and storage is sorted by cell with the last axis slowest), and the
//! slabs of one colour are every other slab, so within a colour no two blocks write the same
//! force: they run in parallel without locks or atomics. Each particle's force is then a sum
//! whose order is fixed by the data alone: colour after colour, at most one block of each
//! colour, and inside a block the pairs in row order. Ghost forces are folded into their sources at the end, ghost by
//! ghost. The block measures (virial, energy) are added up in block order. So the same state
//! gives the same bits with one thread, with seven, and without the `parallel` feature. The
//! vectorised kernels compute each pair with the same operations as the scalar one (no fused
//! multiply-add, correctly rounded square roots and divisions), so they also give the same bits
//! as each other.
//!
//! # How a block is computed
//!
//! Three phases over chunks of `CHUNK` pairs: (1) the candidates of consecutive rows are
//! filtered to those within `r_c`, compacted without branches (about 60 % of the candidates
//! are in range, a coin flip a branch would mispredict); (2) the forces of the compacted pairs,
//! a loop without memory dependences that the compiler vectorises (square roots, weights,
//! the noise hash); (3) the forces added to `i` and subtracted from `j`, in pair order.

use super::{PairContext, PairForce, PairIds};
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::neighbours::VerletList;
use crate::parallel::{self, Disjoint, Threads};
use crate::simd::Simd;
use crate::system::Particles;
use std::mem::MaybeUninit;

/// Pairs handled per chunk of the pair loop (stack buffers).
const CHUNK: usize = 256;

/// What the pair loop measures when asked: `sum_{i<j} r_ij (x) F_ij` and `sum_{i<j} U_ij`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairMeasure {
    /// Pair virial `sum_{i<j} r_ij (x) F_ij` (all pair terms).
    pub virial: Tensor,
    /// Conservative potential energy `sum_{i<j} a r_c (1 - r/r_c)^2 / 2`.
    pub energy: f64,
}

impl PairMeasure {
    /// Add another measure (virial and energy) to this one.
    pub fn accumulate(&mut self, other: &PairMeasure) {
        for (row, orow) in self.virial.iter_mut().zip(&other.virial) {
            for (x, o) in row.iter_mut().zip(orow) {
                *x += o;
            }
        }
        self.energy += other.energy;
    }

    #[inline(always)]
    fn add<D: Dim>(&mut self, d: Vect<D>, f: Vect<D>, energy: f64) {
        Vect::<D>::add_outer(&mut self.virial, d, f);
        self.energy += energy;
    }
}

/// Which pair terms a pass of [`pair_forces`] computes and how it writes them: a bit set used
/// as a const parameter, so that a pass compiles to exactly the work it needs.
pub mod pass {
    /// The conservative term (eq. 4) and its energy.
    pub const CONSERVATIVE: u8 = 1;
    /// The dissipative term (eq. 5).
    pub const DISSIPATIVE: u8 = 2;
    /// The random term (eq. 6).
    pub const RANDOM: u8 = 4;
    /// Add to the forces instead of overwriting them.
    pub const ACCUMULATE: u8 = 8;
    /// Leave out the boundary's velocity shift: the velocities given are increments, in which
    /// a Lees-Edwards shift cancels.
    pub const NO_SHIFT: u8 = 16;
    /// The full force (eq. 3).
    pub const ALL: u8 = CONSERVATIVE | DISSIPATIVE | RANDOM;
    /// The dissipative force of velocity increments, added: DPD-VV's correction
    /// `F_D(v_new) - F_D(v_old) = F_D(v_new - v_old)` (the term is linear in the velocity).
    pub const DISSIPATIVE_INCREMENT: u8 = DISSIPATIVE | ACCUMULATE | NO_SHIFT;
}

/// The extended arrays of a pass (particles, then the ghosts' sources), the ghosts' shifts now,
/// and the force accumulator; kept between passes so that a step allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct PassScratch<D: Dim> {
    pos: Vec<Vect<D>>,
    vel: Vec<Vect<D>>,
    /// Per ghost: the first shift of the separation (the lattice vector, and under Lees-Edwards
    /// the sliding offset along x), the second (whole periods along x, Lees-Edwards only), and
    /// the shift of the velocity difference along x.
    shift: Vec<Vect<D>>,
    shift_x: Vec<f64>,
    shift_v: Vec<f64>,
    force: Vec<Vect<D>>,
    measures: Vec<PairMeasure>,
    /// Share of each pair's virial and energy by particle id (see
    /// [`PassScratch::set_measure_weights`]); empty: every pair counts whole.
    weight_by_id: Vec<f64>,
}

impl<D: Dim> PassScratch<D> {
    /// Count each pair's virial and energy with weight `(w_i + w_j) / 2`, `w` indexed by
    /// particle id (an empty vector: weight 1 for every pair, the default). A rank of a domain
    /// decomposition gives its own particles 1 and the copies of other ranks' particles 0, so
    /// that a pair across two ranks is counted half on each and the ranks' sums add up to the
    /// whole box's measure.
    pub fn set_measure_weights(&mut self, weight_by_id: Vec<f64>) {
        self.weight_by_id = weight_by_id;
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Vect<D>>()
            * (self.pos.capacity()
                + self.vel.capacity()
                + self.shift.capacity()
                + self.force.capacity())
            + 8 * (self.shift_x.capacity() + self.shift_v.capacity())
            + std::mem::size_of::<PairMeasure>() * self.measures.capacity()
            + 8 * self.weight_by_id.capacity()
    }

    /// The particles' positions followed by the ghosts' sources', and the shifts that turn
    /// `r_i - r_src` into the separation from the ghost now, in the order the boundary's
    /// minimum image applies them: `((r_i - r_src) + s_1) + s_2`, with
    /// `s_1 = (-k delta, -k L_y, -n_z L_z)` and `s_2 = -m L_x` under Lees-Edwards (`delta` the
    /// offset as the boundary represents it now, `m` the ghost's whole periods along x now),
    /// and `s_1 = -(m_x L_x, k L_y, n_z L_z)` in a periodic box.
    fn fill_positions<B: Boundary<D>>(
        &mut self,
        list: &VerletList<D>,
        pos: &[Vect<D>],
        boundary: &B,
    ) {
        let g = &list.ghosts;
        let l = boundary.lengths();
        self.pos.clear();
        self.pos.extend_from_slice(pos);
        self.pos.extend(g.src.iter().map(|&s| pos[s as usize]));
        self.shift.clear();
        self.shift_x.clear();
        let (offset, wraps) = if B::SHEARED {
            (
                boundary.image_offset(),
                list.offset_wraps(boundary) - list.wraps_at_build(),
            )
        } else {
            (0.0, 0.0)
        };
        for k in 0..g.src.len() {
            let (face, mx, nz) = (g.face[k], g.periods_x[k], g.periods_z[k]);
            let mut s1 = Vect::<D>::ZERO;
            *s1.get_mut(1) = -(face * l.get(1));
            if D::D == 3 {
                *s1.get_mut(2) = -(nz * l.get(2));
            }
            if B::SHEARED {
                *s1.get_mut(0) = -(face * offset);
                self.shift_x.push(-((mx + face * wraps) * l.get(0)));
            } else {
                *s1.get_mut(0) = -(mx * l.get(0));
            }
            self.shift.push(s1);
        }
    }

    /// The particles' velocities followed by the ghosts' sources', and the shift of the
    /// velocity difference to each ghost (`-k U` across a sliding face; none when `shifted` is
    /// false: increments carry no shift).
    fn fill_velocities<B: Boundary<D>>(
        &mut self,
        list: &VerletList<D>,
        vel: &[Vect<D>],
        boundary: &B,
        shifted: bool,
    ) {
        let g = &list.ghosts;
        self.vel.clear();
        self.vel.extend_from_slice(vel);
        self.vel.extend(g.src.iter().map(|&s| vel[s as usize]));
        self.shift_v.clear();
        if B::SHEARED {
            let u = if shifted {
                boundary.image_velocity()
            } else {
                0.0
            };
            self.shift_v.extend(g.face.iter().map(|&f| -(f * u)));
        }
    }
}

/// Check that every per-particle array has the length of the positions.
fn check_lengths(n: usize, lens: &[(&'static str, usize)]) -> Result<()> {
    for &(name, len) in lens {
        if len != n {
            return Err(DpdError::LengthMismatch {
                name,
                found: len,
                expected: n,
            });
        }
    }
    Ok(())
}

/// Everything a block's kernel reads, and where it writes; the force is behind `eval`, the
/// one part of a pass compiled for each force type.
struct Kernel<'a, D: Dim> {
    /// Particles, then the ghosts' sources (extended index space).
    pos: &'a [Vect<D>],
    vel: &'a [Vect<D>],
    id: &'a [u32],
    species: &'a [u16],
    /// The ghosts' shifts now (by ghost index).
    shift: &'a [Vect<D>],
    shift_x: &'a [f64],
    shift_v: &'a [f64],
    /// Number of particles: extended index `j >= n` is ghost `j - n`.
    n: usize,
    row_start: &'a [u32],
    row_ghosts: &'a [u32],
    nbrs: &'a [u32],
    /// The force, for `eval` (a `*const F` of the `F` `eval` was compiled for).
    force: *const (),
    /// Phase 2 of a chunk: the force factors (and energies) of its pairs.
    eval: EvalFn<D>,
    ctx: &'a PairContext,
    rc2: f64,
    /// Measure weights by id (empty: 1).
    weight_by_id: &'a [f64],
    out: Disjoint<Vect<D>>,
}

// SAFETY: `force` points to a `PairForce` (which is `Sync`) that outlives the kernel; the
// rest are shared slices and the disjoint output
unsafe impl<D: Dim> Sync for Kernel<'_, D> {}

/// Phase 2 of a chunk for one force type, pass and instruction set ([`eval_fn`]).
type EvalFn<D> = unsafe fn(&Kernel<'_, D>, &mut Chunk);

/// Room a chunk keeps beyond `CHUNK`: a vector compaction stores whole vectors.
const SLACK: usize = 8;
/// A chunk's array length.
const CAP: usize = CHUNK + SLACK;

/// The compacted pairs of one chunk, one array per quantity (so that the vector paths store
/// whole vectors and the force loop reads them contiguously).
struct Chunk {
    i: [MaybeUninit<u32>; CAP],
    j: [MaybeUninit<u32>; CAP],
    /// The separation's components.
    d: [[MaybeUninit<f64>; CAP]; 3],
    r2: [MaybeUninit<f64>; CAP],
    /// Shift of the velocity difference along x (Lees-Edwards ghosts; 0 otherwise).
    shift_v: [MaybeUninit<f64>; CAP],
    factor: [MaybeUninit<f64>; CAP],
    energy: [MaybeUninit<f64>; CAP],
    len: usize,
}

impl Chunk {
    #[inline(always)]
    fn new() -> Self {
        Self {
            i: [const { MaybeUninit::uninit() }; CAP],
            j: [const { MaybeUninit::uninit() }; CAP],
            d: [const { [const { MaybeUninit::uninit() }; CAP] }; 3],
            r2: [const { MaybeUninit::uninit() }; CAP],
            shift_v: [const { MaybeUninit::uninit() }; CAP],
            factor: [const { MaybeUninit::uninit() }; CAP],
            energy: [const { MaybeUninit::uninit() }; CAP],
            len: 0,
        }
    }

    /// The separation of pair `p` (component by component: a closure over the axis keeps the
    /// compiler from vectorising the loops that call this).
    ///
    /// # Safety
    /// `p < self.len`.
    #[inline(always)]
    unsafe fn d<D: Dim>(&self, p: usize) -> Vect<D> {
        let mut d = Vect::<D>::ZERO;
        // SAFETY: written by a compaction (caller)
        unsafe {
            *d.get_mut(0) = self.d[0].get_unchecked(p).assume_init();
            *d.get_mut(1) = self.d[1].get_unchecked(p).assume_init();
            if D::D == 3 {
                *d.get_mut(2) = self.d[2].get_unchecked(p).assume_init();
            }
        }
        d
    }

    /// Append a candidate (kept when `keep`; otherwise the next one overwrites it).
    ///
    /// # Safety
    /// `self.len < CAP`.
    #[inline(always)]
    unsafe fn push<D: Dim, const SHIFTED: bool>(
        &mut self,
        i: u32,
        j: u32,
        d: Vect<D>,
        r2: f64,
        shift_v: f64,
        keep: bool,
    ) {
        let m = self.len;
        // SAFETY: m < CAP (caller)
        unsafe {
            self.i.get_unchecked_mut(m).write(i);
            self.j.get_unchecked_mut(m).write(j);
            for a in 0..D::D {
                self.d
                    .get_unchecked_mut(a)
                    .get_unchecked_mut(m)
                    .write(d.get(a));
            }
            self.r2.get_unchecked_mut(m).write(r2);
            if SHIFTED {
                self.shift_v.get_unchecked_mut(m).write(shift_v);
            }
        }
        // no branch: the test is close to a coin flip
        self.len = m + keep as usize;
    }

    /// Append the candidates `js` (particles of the box) of row `i` that are within range.
    ///
    /// # Safety
    /// `i` and every `j` are below `k.pos.len()`; `self.len + js.len() <= CHUNK`.
    #[inline(always)]
    unsafe fn compact<D: Dim, const SHIFTED: bool>(
        &mut self,
        k: &Kernel<'_, D>,
        i: u32,
        ri: Vect<D>,
        js: &[u32],
    ) {
        for &j in js {
            // SAFETY: j < pos.len() and len < CHUNK (caller)
            unsafe {
                let d = ri - *k.pos.get_unchecked(j as usize);
                let r2 = d.length_squared();
                self.push::<D, SHIFTED>(i, j, d, r2, 0.0, (r2 < k.rc2) & (r2 > 0.0));
            }
        }
    }

    /// Append the ghost candidates `js` of row `i` that are within range: the separation is
    /// `((r_i - r_src) + s_1) + s_2`, as the boundary's minimum image forms it.
    ///
    /// # Safety
    /// As [`Self::compact`]; every `j >= k.n`.
    #[inline(always)]
    unsafe fn compact_ghosts<D: Dim, const SHEARED: bool, const SHIFTED: bool>(
        &mut self,
        k: &Kernel<'_, D>,
        i: u32,
        ri: Vect<D>,
        js: &[u32],
    ) {
        for &j in js {
            // SAFETY: n <= j < pos.len() and len < CHUNK (caller)
            unsafe {
                let g = j as usize - k.n;
                let mut d = (ri - *k.pos.get_unchecked(j as usize)) + *k.shift.get_unchecked(g);
                if SHEARED {
                    *d.get_mut(0) += *k.shift_x.get_unchecked(g);
                }
                let r2 = d.length_squared();
                let sv = if SHIFTED {
                    *k.shift_v.get_unchecked(g)
                } else {
                    0.0
                };
                self.push::<D, SHIFTED>(i, j, d, r2, sv, (r2 < k.rc2) & (r2 > 0.0));
            }
        }
    }

    /// [`Self::compact`] and [`Self::compact_ghosts`] with AVX-512: eight candidates at a time,
    /// their positions gathered, those within range compressed into the chunk in order (the
    /// same values, in the same order, as the scalar paths).
    ///
    /// # Safety
    /// As [`Self::compact`] (and [`Self::compact_ghosts`] when `GHOSTS`); AVX-512 F and VL are
    /// available.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn compact_avx512<
        D: Dim,
        const GHOSTS: bool,
        const SHEARED: bool,
        const SHIFTED: bool,
    >(
        &mut self,
        k: &Kernel<'_, D>,
        i: u32,
        ri: Vect<D>,
        js: &[u32],
    ) {
        use std::arch::x86_64::*;
        let dim = D::D;
        // SAFETY: the caller's contract: every gathered index is in bounds, and the chunk has
        // room for `js.len()` more pairs plus a vector of slack
        unsafe {
            let pos = k.pos.as_ptr().cast::<f64>();
            let shift = k.shift.as_ptr().cast::<f64>();
            let zero = _mm512_setzero_pd();
            let rc2 = _mm512_set1_pd(k.rc2);
            let centre = [
                _mm512_set1_pd(ri.get(0)),
                _mm512_set1_pd(ri.get(1)),
                _mm512_set1_pd(if dim == 3 { ri.get(2) } else { 0.0 }),
            ];
            let iv = _mm256_set1_epi32(i as i32);
            let nv = _mm256_set1_epi32(k.n as i32);
            let dimv = _mm256_set1_epi32(dim as i32);
            let mut p = 0usize;
            while p < js.len() {
                let rem = js.len() - p;
                let take: u8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
                let jv = _mm256_maskz_loadu_epi32(take, js.as_ptr().add(p).cast());
                let base = _mm256_mullo_epi32(jv, dimv);
                let gv = _mm256_sub_epi32(jv, nv);
                let gbase = _mm256_mullo_epi32(gv, dimv);
                let mut d = [zero; 3];
                for (a, da) in d.iter_mut().enumerate().take(dim) {
                    let off = _mm256_set1_epi32(a as i32);
                    let x =
                        _mm512_mask_i32gather_pd::<8>(zero, take, _mm256_add_epi32(base, off), pos);
                    *da = _mm512_sub_pd(centre[a], x);
                    if GHOSTS {
                        let s = _mm512_mask_i32gather_pd::<8>(
                            zero,
                            take,
                            _mm256_add_epi32(gbase, off),
                            shift,
                        );
                        *da = _mm512_add_pd(*da, s);
                        if SHEARED && a == 0 {
                            let s2 =
                                _mm512_mask_i32gather_pd::<8>(zero, take, gv, k.shift_x.as_ptr());
                            *da = _mm512_add_pd(*da, s2);
                        }
                    }
                }
                let mut r2 = _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1]));
                if dim == 3 {
                    r2 = _mm512_add_pd(r2, _mm512_mul_pd(d[2], d[2]));
                }
                let keep = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(take, r2, rc2)
                    & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r2, zero);
                let m = self.len;
                _mm256_storeu_si256(self.i.as_mut_ptr().add(m).cast(), iv);
                _mm256_storeu_si256(
                    self.j.as_mut_ptr().add(m).cast(),
                    _mm256_maskz_compress_epi32(keep, jv),
                );
                for (a, &da) in d.iter().enumerate().take(dim) {
                    _mm512_storeu_pd(
                        self.d[a].as_mut_ptr().add(m).cast(),
                        _mm512_maskz_compress_pd(keep, da),
                    );
                }
                _mm512_storeu_pd(
                    self.r2.as_mut_ptr().add(m).cast(),
                    _mm512_maskz_compress_pd(keep, r2),
                );
                if SHIFTED {
                    let sv = if GHOSTS {
                        _mm512_mask_i32gather_pd::<8>(zero, take, gv, k.shift_v.as_ptr())
                    } else {
                        zero
                    };
                    _mm512_storeu_pd(
                        self.shift_v.as_mut_ptr().add(m).cast(),
                        _mm512_maskz_compress_pd(keep, sv),
                    );
                }
                self.len = m + keep.count_ones() as usize;
                p += 8;
            }
        }
    }
}

/// For each 4-bit mask of kept lanes, the 32-bit lanes of a vector of four doubles that pack
/// the kept ones to the front, in order: the lanes of the 32-bit packing table
/// [`crate::simd::x86::PACK`] (AVX2 has no compress instruction), each as its two halves.
#[cfg(target_arch = "x86_64")]
const PACK_DOUBLES: [[u32; 8]; 16] = {
    let bytes = crate::simd::x86::PACK;
    let mut t = [[0u32; 8]; 16];
    let mut mask = 0;
    while mask < 16 {
        let mut k = 0;
        while k < 4 {
            // a lane beyond the kept ones reads 0x80 (zeroed); any lane will do there
            let lane = (bytes[mask][4 * k] as u32 / 4) % 4;
            t[mask][2 * k] = 2 * lane;
            t[mask][2 * k + 1] = 2 * lane + 1;
            k += 1;
        }
        mask += 1;
    }
    t
};

impl Chunk {
    /// [`Self::compact`] with AVX2: four candidates at a time, their positions loaded as
    /// whole vectors and transposed (AVX2's gathers are slower than plain loads on the
    /// processors measured), those within range packed into the chunk in order through
    /// the lane-packing tables: the same values, in the same order, as the scalar path. Ghost
    /// candidates (a few per cent of them) keep the scalar path.
    ///
    /// # Safety
    /// As [`Self::compact`]; AVX2 is available.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn compact_avx2<D: Dim, const SHIFTED: bool>(
        &mut self,
        k: &Kernel<'_, D>,
        i: u32,
        ri: Vect<D>,
        js: &[u32],
    ) {
        use std::arch::x86_64::*;
        let dim = D::D;
        // SAFETY: the caller's contract: every index in `js` is in bounds, lanes past the end
        // of `js` repeat its last index (read, then dropped by the mask), and the chunk has
        // room for `js.len()` more pairs plus a vector of slack
        unsafe {
            let pos = k.pos.as_ptr().cast::<f64>();
            let zero = _mm256_setzero_pd();
            let rc2 = _mm256_set1_pd(k.rc2);
            let cx = _mm256_set1_pd(ri.get(0));
            let cy = _mm256_set1_pd(ri.get(1));
            let cz = _mm256_set1_pd(if dim == 3 { ri.get(2) } else { 0.0 });
            let iv = _mm_set1_epi32(i as i32);
            let lanes = _mm_setr_epi32(0, 1, 2, 3);
            // four candidates from `$p` on, `$rem` of them real; `$tail`: fewer than four
            macro_rules! quad {
                ($p:expr, $rem:expr, $tail:expr) => {{
                    let (take32, take) = if $tail {
                        let t = _mm_cmpgt_epi32(_mm_set1_epi32($rem as i32), lanes);
                        (t, _mm256_castsi256_pd(_mm256_cvtepi32_epi64(t)))
                    } else {
                        (
                            _mm_set1_epi32(-1),
                            _mm256_castsi256_pd(_mm256_set1_epi64x(-1)),
                        )
                    };
                    let last = $rem - 1;
                    let at = |l: usize| {
                        let q = if $tail { $p + l.min(last) } else { $p + l };
                        pos.add(*js.get_unchecked(q) as usize * dim)
                    };
                    let (a0, a1, a2, a3) = (at(0), at(1), at(2), at(3));
                    // [x0 y0 x2 y2] and [x1 y1 x3 y3], then unpacked into x and y
                    let lo = _mm256_insertf128_pd::<1>(
                        _mm256_castpd128_pd256(_mm_loadu_pd(a0)),
                        _mm_loadu_pd(a2),
                    );
                    let hi = _mm256_insertf128_pd::<1>(
                        _mm256_castpd128_pd256(_mm_loadu_pd(a1)),
                        _mm_loadu_pd(a3),
                    );
                    let dx = _mm256_sub_pd(cx, _mm256_unpacklo_pd(lo, hi));
                    let dy = _mm256_sub_pd(cy, _mm256_unpackhi_pd(lo, hi));
                    let mut r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
                    let dz = if dim == 3 {
                        let z = _mm256_setr_pd(*a0.add(2), *a1.add(2), *a2.add(2), *a3.add(2));
                        let dz = _mm256_sub_pd(cz, z);
                        r2 = _mm256_add_pd(r2, _mm256_mul_pd(dz, dz));
                        dz
                    } else {
                        zero
                    };
                    let keep = _mm256_and_pd(
                        _mm256_and_pd(take, _mm256_cmp_pd::<_CMP_LT_OQ>(r2, rc2)),
                        _mm256_cmp_pd::<_CMP_GT_OQ>(r2, zero),
                    );
                    let mask = _mm256_movemask_pd(keep) as usize;
                    let words =
                        _mm_loadu_si128(crate::simd::x86::PACK.get_unchecked(mask).as_ptr().cast());
                    let doubles =
                        _mm256_loadu_si256(PACK_DOUBLES.get_unchecked(mask).as_ptr().cast());
                    // a macro, not a closure: a closure would not inherit the caller's AVX2
                    macro_rules! pack {
                        ($v:expr) => {
                            _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(
                                _mm256_castpd_si256($v),
                                doubles,
                            ))
                        };
                    }
                    let m = self.len;
                    let jv = if $tail {
                        _mm_maskload_epi32(js.as_ptr().add($p).cast(), take32)
                    } else {
                        _mm_loadu_si128(js.as_ptr().add($p).cast())
                    };
                    _mm_storeu_si128(self.i.as_mut_ptr().add(m).cast(), iv);
                    _mm_storeu_si128(
                        self.j.as_mut_ptr().add(m).cast(),
                        _mm_shuffle_epi8(jv, words),
                    );
                    _mm256_storeu_pd(self.d[0].as_mut_ptr().add(m).cast(), pack!(dx));
                    _mm256_storeu_pd(self.d[1].as_mut_ptr().add(m).cast(), pack!(dy));
                    if dim == 3 {
                        _mm256_storeu_pd(self.d[2].as_mut_ptr().add(m).cast(), pack!(dz));
                    }
                    _mm256_storeu_pd(self.r2.as_mut_ptr().add(m).cast(), pack!(r2));
                    if SHIFTED {
                        // particles of the box take no image velocity
                        _mm256_storeu_pd(self.shift_v.as_mut_ptr().add(m).cast(), zero);
                    }
                    self.len = m + mask.count_ones() as usize;
                }};
            }
            let full = js.len() & !3;
            let mut p = 0usize;
            while p < full {
                quad!(p, 4usize, false);
                p += 4;
            }
            if p < js.len() {
                quad!(p, js.len() - p, true);
            }
        }
    }
}

/// Phase 2 of a chunk: the forces of its pairs, a loop without memory dependences in which
/// the square roots of many pairs overlap (and vectorise); the force factors (and, with
/// `MEASURE`, the energies) are written into the chunk.
///
/// # Safety
/// `k.force` points to an `F`; every index in `c` is below the length of the kernel's arrays.
#[inline(always)]
unsafe fn phase2<
    D: Dim,
    F: PairForce<D>,
    const MEASURE: bool,
    const TERMS: u8,
    const SHIFTED: bool,
>(
    k: &Kernel<'_, D>,
    c: &mut Chunk,
) {
    // SAFETY: the caller's contract
    let force = unsafe { &*k.force.cast::<F>() };
    let (with_c, with_d, with_r) = (
        TERMS & pass::CONSERVATIVE != 0,
        TERMS & pass::DISSIPATIVE != 0 && F::USES_VELOCITY,
        TERMS & pass::RANDOM != 0,
    );
    let m = c.len;
    // phase 2: independent iterations; the square roots of many pairs overlap (and vectorise).
    // Plain slices of what the compaction wrote, so the compiler sees the loop's reads and
    // writes apart.
    // SAFETY: the first m entries of each array were written by a compaction
    let (ii, jj, r2s, sv, dx, dy, dz) = unsafe {
        let init =
            |a: &[MaybeUninit<f64>; CAP]| std::slice::from_raw_parts(a.as_ptr().cast::<f64>(), m);
        (
            std::slice::from_raw_parts(c.i.as_ptr().cast::<u32>(), m),
            std::slice::from_raw_parts(c.j.as_ptr().cast::<u32>(), m),
            init(&c.r2),
            if SHIFTED {
                init(&c.shift_v)
            } else {
                init(&c.r2)
            },
            init(&c.d[0]),
            init(&c.d[1]),
            init(&c.d[2]),
        )
    };
    let factors = &mut c.factor[..m];
    let energies = &mut c.energy[..m];
    for p in 0..m {
        // SAFETY: p < m; indices in bounds (caller)
        unsafe {
            let r2 = *r2s.get_unchecked(p);
            let i = *ii.get_unchecked(p) as usize;
            let j = *jj.get_unchecked(p) as usize;
            let mut d = Vect::<D>::ZERO;
            *d.get_mut(0) = *dx.get_unchecked(p);
            *d.get_mut(1) = *dy.get_unchecked(p);
            if D::D == 3 {
                *d.get_mut(2) = *dz.get_unchecked(p);
            }
            let dv = if with_d {
                let mut dv = *k.vel.get_unchecked(i) - *k.vel.get_unchecked(j);
                if SHIFTED {
                    *dv.get_mut(0) += *sv.get_unchecked(p);
                }
                dv
            } else {
                Vect::<D>::ZERO
            };
            let ids = PairIds {
                species_i: *k.species.get_unchecked(i),
                species_j: *k.species.get_unchecked(j),
                id_i: *k.id.get_unchecked(i),
                id_j: *k.id.get_unchecked(j),
            };
            // unused terms are pure arithmetic the compiler removes
            let v = force.evaluate(force.radial(r2), d, dv, ids, k.ctx);
            let mut factor = 0.0;
            if with_c {
                factor += v.conservative;
            }
            if with_d {
                factor += v.dissipative;
            }
            if with_r {
                factor += v.random;
            }
            factors.get_unchecked_mut(p).write(factor);
            if MEASURE {
                energies
                    .get_unchecked_mut(p)
                    .write(if with_c { v.energy } else { 0.0 });
            }
        }
    }
}

/// Phase 2 of a chunk compiled for each instruction set: an [`EvalFn`].
macro_rules! phase2_for {
    ($name:ident, $($feature:literal)?) => {
        $(#[target_feature(enable = $feature)])?
        unsafe fn $name<
            D: Dim,
            F: PairForce<D>,
            const MEASURE: bool,
            const TERMS: u8,
            const SHIFTED: bool,
        >(
            k: &Kernel<'_, D>,
            c: &mut Chunk,
        ) {
            // SAFETY: the caller's contract of `phase2`
            unsafe { phase2::<D, F, MEASURE, TERMS, SHIFTED>(k, c) }
        }
    };
}
#[cfg(target_arch = "x86_64")]
phase2_for!(
    phase2_avx512,
    "avx512f,avx512dq,avx512vl,avx512bw,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
);
#[cfg(target_arch = "x86_64")]
phase2_for!(phase2_avx2, "avx2,fma,bmi1,bmi2,lzcnt,popcnt");
phase2_for!(phase2_portable,);

/// The phase 2 of `F` for this pass, on the instruction set the processor has.
fn eval_fn<D: Dim, F: PairForce<D>, const MEASURE: bool, const TERMS: u8, const SHIFTED: bool>()
-> EvalFn<D> {
    match Simd::detect() {
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => phase2_avx512::<D, F, MEASURE, TERMS, SHIFTED>,
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => phase2_avx2::<D, F, MEASURE, TERMS, SHIFTED>,
        _ => phase2_portable::<D, F, MEASURE, TERMS, SHIFTED>,
    }
}

/// Phases 2 and 3 of a chunk: the forces of its pairs ([`Kernel::eval`]), then their
/// accumulation.
///
/// # Safety
/// Every index in `c` is below the length of the kernel's arrays and of `k.out`, and no other
/// thread writes the particles this chunk touches.
#[inline(always)]
unsafe fn flush<D: Dim, const MEASURE: bool>(
    k: &Kernel<'_, D>,
    c: &mut Chunk,
    measure: &mut PairMeasure,
) {
    let m = c.len;
    // SAFETY: the caller's contract (the force is the eval's own)
    unsafe { (k.eval)(k, c) };
    // phase 3: in pair order; the pairs of a row share `i`, whose sum is kept in a register
    // (adding into memory pair after pair would chain every pair through a store and a load)
    if m > 0 {
        // SAFETY: as above; the writes are this block's alone (caller)
        unsafe {
            let mut row_i = c.i.get_unchecked(0).assume_init() as usize;
            let mut row_sum = Vect::<D>::ZERO;
            for p in 0..m {
                let i = c.i.get_unchecked(p).assume_init() as usize;
                let j = c.j.get_unchecked(p).assume_init() as usize;
                let d = c.d::<D>(p);
                let f = d * c.factor.get_unchecked(p).assume_init();
                if i != row_i {
                    *k.out.get_mut(row_i) += row_sum;
                    row_sum = Vect::<D>::ZERO;
                    row_i = i;
                }
                row_sum += f;
                *k.out.get_mut(j) -= f;
                if MEASURE {
                    let e = c.energy.get_unchecked(p).assume_init();
                    if k.weight_by_id.is_empty() {
                        measure.add::<D>(d, f, e);
                    } else {
                        let w = 0.5
                            * (k.weight_by_id[*k.id.get_unchecked(i) as usize]
                                + k.weight_by_id[*k.id.get_unchecked(j) as usize]);
                        measure.add::<D>(d, f * w, e * w);
                    }
                }
            }
            *k.out.get_mut(row_i) += row_sum;
        }
    }
    c.len = 0;
}

/// The pairs of the rows in `runs` (one block), accumulated into `k.out`. `SHEARED`: the
/// ghosts' separations take the second, Lees-Edwards shift; `SHIFTED`: their velocity
/// differences take the image velocity.
///
/// # Safety
/// The list was validated for the kernel's arrays; no other thread writes the particles the
/// block touches (another block of the same colour never does).
#[inline(always)]
unsafe fn block_body<
    D: Dim,
    const MEASURE: bool,
    const SHEARED: bool,
    const SHIFTED: bool,
    const AVX512: bool,
    const AVX2: bool,
>(
    k: &Kernel<'_, D>,
    runs: &[[u32; 2]],
) -> PairMeasure {
    let mut measure = PairMeasure::default();
    let mut c = Chunk::new();
    for &[lo, hi] in runs {
        for i in lo..hi {
            // SAFETY: i < n (runs come from the list built for these arrays)
            unsafe {
                let iu = i as usize;
                let ri = *k.pos.get_unchecked(iu);
                let (s, g, e) = (
                    *k.row_start.get_unchecked(iu) as usize,
                    *k.row_ghosts.get_unchecked(iu) as usize,
                    *k.row_start.get_unchecked(iu + 1) as usize,
                );
                for piece in k.nbrs.get_unchecked(s..g).chunks(CHUNK) {
                    if c.len + piece.len() > CHUNK {
                        flush::<D, MEASURE>(k, &mut c, &mut measure);
                    }
                    #[cfg(target_arch = "x86_64")]
                    if AVX512 {
                        c.compact_avx512::<D, false, SHEARED, SHIFTED>(k, i, ri, piece);
                        continue;
                    }
                    #[cfg(target_arch = "x86_64")]
                    if AVX2 {
                        c.compact_avx2::<D, SHIFTED>(k, i, ri, piece);
                        continue;
                    }
                    c.compact::<D, SHIFTED>(k, i, ri, piece);
                }
                for piece in k.nbrs.get_unchecked(g..e).chunks(CHUNK) {
                    if c.len + piece.len() > CHUNK {
                        flush::<D, MEASURE>(k, &mut c, &mut measure);
                    }
                    #[cfg(target_arch = "x86_64")]
                    if AVX512 {
                        c.compact_avx512::<D, true, SHEARED, SHIFTED>(k, i, ri, piece);
                        continue;
                    }
                    c.compact_ghosts::<D, SHEARED, SHIFTED>(k, i, ri, piece);
                }
            }
        }
    }
    // SAFETY: as above
    unsafe { flush::<D, MEASURE>(k, &mut c, &mut measure) };
    measure
}

type BlockFn<D> = unsafe fn(&Kernel<'_, D>, &[[u32; 2]]) -> PairMeasure;

#[cfg(target_arch = "x86_64")]
#[target_feature(
    enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
)]
unsafe fn block_avx512<D: Dim, const MEASURE: bool, const SHEARED: bool, const SHIFTED: bool>(
    k: &Kernel<'_, D>,
    runs: &[[u32; 2]],
) -> PairMeasure {
    // SAFETY: the caller's contract of `block_body`
    unsafe { block_body::<D, MEASURE, SHEARED, SHIFTED, true, false>(k, runs) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn block_avx2<D: Dim, const MEASURE: bool, const SHEARED: bool, const SHIFTED: bool>(
    k: &Kernel<'_, D>,
    runs: &[[u32; 2]],
) -> PairMeasure {
    // SAFETY: the caller's contract of `block_body`
    unsafe { block_body::<D, MEASURE, SHEARED, SHIFTED, false, true>(k, runs) }
}

unsafe fn block_portable<D: Dim, const MEASURE: bool, const SHEARED: bool, const SHIFTED: bool>(
    k: &Kernel<'_, D>,
    runs: &[[u32; 2]],
) -> PairMeasure {
    // SAFETY: the caller's contract of `block_body`
    unsafe { block_body::<D, MEASURE, SHEARED, SHIFTED, false, false>(k, runs) }
}

fn block_fn<D: Dim, const MEASURE: bool, const SHEARED: bool, const SHIFTED: bool>() -> BlockFn<D> {
    match Simd::detect() {
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => block_avx512::<D, MEASURE, SHEARED, SHIFTED>,
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => block_avx2::<D, MEASURE, SHEARED, SHIFTED>,
        _ => block_portable::<D, MEASURE, SHEARED, SHIFTED>,
    }
}

/// Set `particles.force` to the pair forces (or add them, with [`pass::ACCUMULATE`]), visiting
/// the pairs of `list`.
///
/// `TERMS` (a set of [`pass`] bits) selects the terms computed. `velocities` replaces the
/// particles' own velocities in the dissipative term when given (the predicted velocity of
/// Groot-Warren, or DPD-VV's increments). With `MEASURE = false` nothing but forces is
/// computed. Fails if `list` is not current for `particles` or `velocities` has the wrong
/// length.
///
/// Only the forces of the pairs of a chunk (its phase 2) are compiled for `F` and `TERMS`;
/// the walk over the list, the compaction and the accumulation are compiled once per box
/// type and dimension, and call that phase once per chunk of pairs.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn pair_forces<
    D: Dim,
    B: Boundary<D>,
    F: PairForce<D>,
    const MEASURE: bool,
    const TERMS: u8,
>(
    particles: &mut Particles<D>,
    velocities: Option<&[Vect<D>]>,
    list: &VerletList<D>,
    scratch: &mut PassScratch<D>,
    boundary: &B,
    force: &F,
    ctx: &PairContext,
    threads: Threads,
) -> Result<PairMeasure> {
    let with_d = TERMS & pass::DISSIPATIVE != 0 && F::USES_VELOCITY;
    // a ghost's velocity difference takes the image velocity only under shear, and only
    // where the dissipative term reads it
    let eval = if B::SHEARED && with_d {
        eval_fn::<D, F, MEASURE, TERMS, true>()
    } else {
        eval_fn::<D, F, MEASURE, TERMS, false>()
    };
    let pass = PassKind {
        with_d,
        shifted_velocities: TERMS & pass::NO_SHIFT == 0,
        accumulate: TERMS & pass::ACCUMULATE != 0,
        rc2: force.cutoff() * force.cutoff(),
        force: (force as *const F).cast(),
        eval,
    };
    // SAFETY: `pass.force` is `force`, of the type `eval` was compiled for, alive for the call
    unsafe {
        pass_body::<D, B, MEASURE>(
            particles, velocities, list, scratch, boundary, ctx, threads, pass,
        )
    }
}

/// What a pass needs of its force and terms, with the force's phase 2 behind a pointer.
struct PassKind<D: Dim> {
    with_d: bool,
    shifted_velocities: bool,
    accumulate: bool,
    rc2: f64,
    force: *const (),
    eval: EvalFn<D>,
}

/// The body of [`pair_forces`], compiled once per box type and dimension.
///
/// # Safety
/// `pass.force` points to the force `pass.eval` was compiled for, alive for the call.
#[allow(clippy::too_many_arguments)]
unsafe fn pass_body<D: Dim, B: Boundary<D>, const MEASURE: bool>(
    particles: &mut Particles<D>,
    velocities: Option<&[Vect<D>]>,
    list: &VerletList<D>,
    scratch: &mut PassScratch<D>,
    boundary: &B,
    ctx: &PairContext,
    threads: Threads,
    pass: PassKind<D>,
) -> Result<PairMeasure> {
    let n = particles.len();
    list.check_current(particles, boundary)?;
    let vel: &[Vect<D>] = velocities.unwrap_or(&particles.vel);
    check_lengths(
        n,
        &[
            ("neighbour list", list.n_particles()),
            ("velocities", vel.len()),
            ("forces", particles.force.len()),
        ],
    )?;
    let with_d = pass.with_d;
    scratch.fill_positions(list, &particles.pos, boundary);
    if with_d {
        scratch.fill_velocities(list, vel, boundary, pass.shifted_velocities);
    }
    let n_ext = n + list.n_ghosts();
    scratch.force.clear();
    scratch.force.resize(n_ext, Vect::<D>::ZERO);
    let (n_blocks, _) = list.blocks();
    scratch.measures.clear();
    scratch.measures.resize(n_blocks, PairMeasure::default());
    let kernel = Kernel {
        pos: &scratch.pos,
        vel: if with_d { &scratch.vel } else { &scratch.pos },
        id: &list.ext_id,
        species: &list.ext_species,
        shift: &scratch.shift,
        shift_x: &scratch.shift_x,
        shift_v: &scratch.shift_v,
        n,
        row_start: list.row_starts(),
        row_ghosts: list.row_ghost_starts(),
        nbrs: list.neighbours(),
        force: pass.force,
        eval: pass.eval,
        ctx,
        rc2: pass.rc2,
        weight_by_id: &scratch.weight_by_id,
        out: Disjoint::new(&mut scratch.force),
    };
    debug_assert_eq!(kernel.out.len(), n_ext);
    let run = if B::SHEARED {
        if with_d {
            block_fn::<D, MEASURE, true, true>()
        } else {
            block_fn::<D, MEASURE, true, false>()
        }
    } else {
        block_fn::<D, MEASURE, false, false>()
    };
    for colour in list.colours() {
        let results = parallel::map_tasks(threads, colour, list.work(colour), |b| {
            // SAFETY: the list was built for these arrays (checked above, every index below
            // n + ghosts), blocks of one colour write disjoint particles and ghosts, and the
            // kernel's force is its eval's (the caller's contract)
            unsafe { run(&kernel, list.block(b)) }
        });
        if MEASURE {
            for (&b, m) in colour.iter().zip(results) {
                scratch.measures[b as usize] = m;
            }
        }
    }
    // ghost forces back to their sources, ghost by ghost
    let (own, ghost) = scratch.force.split_at_mut(n);
    for (&s, f) in list.ghosts.src.iter().zip(ghost.iter()) {
        own[s as usize] += *f;
    }
    if pass.accumulate {
        parallel::for_chunks_mut(threads, &mut particles.force, |off, out| {
            for (o, f) in out.iter_mut().zip(&own[off..]) {
                *o += *f;
            }
        });
    } else {
        scratch.force.truncate(n);
        std::mem::swap(&mut particles.force, &mut scratch.force);
    }
    let mut measure = PairMeasure::default();
    if MEASURE {
        for m in &scratch.measures {
            measure.accumulate(m);
        }
    }
    Ok(measure)
}

/// Shardlow's S1 fluctuation-dissipation sweep (Shardlow, SIAM J. Sci. Comput. 24, 1267, 2003):
/// the dissipative and random terms of every pair within range, solved pair by pair over a step
/// of `dt`, each pair exactly, in a fixed order: the blocks colour by colour (blocks of one
/// colour in parallel, each in row order) for the pairs inside the box, then the pairs through
/// ghosts one after the other (they reach across the box, where another block may be working).
///
/// For one pair the velocity difference along `e_ij`, `u = e_ij . v_ij` (with the boundary's
/// velocity shift, so this works under Lees-Edwards), is an Ornstein-Uhlenbeck process
/// `du = -kappa u dt + (sigma w_R / mu) dW` with `kappa = gamma w_D / mu` and reduced mass
/// `mu`; its exact update is
/// `u' = u e^(-kappa dt) + (sigma w_R / mu) sqrt((1 - e^(-2 kappa dt)) / (2 kappa)) theta_ij`,
/// and the pair exchanges the momentum `mu (u' - u) e_ij`, so total momentum is conserved
/// exactly and the stationary `<u^2> = kBT / mu` holds at any `dt` (eq. 10). `theta_ij` is this
/// step's pair noise (unit variance). Returns the virial of the impulses divided by `dt`
/// (their mean force) when `MEASURE`.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn fluctuation_dissipation_sweep<
    D: Dim,
    B: Boundary<D>,
    F: PairForce<D>,
    const MEASURE: bool,
>(
    particles: &mut Particles<D>,
    list: &VerletList<D>,
    scratch: &mut PassScratch<D>,
    boundary: &B,
    force: &F,
    ctx: &PairContext,
    dt: f64,
    threads: Threads,
) -> Result<PairMeasure> {
    let n = particles.len();
    list.check_current(particles, boundary)?;
    check_lengths(n, &[("neighbour list", list.n_particles())])?;
    let mut measure = PairMeasure::default();
    if !F::USES_VELOCITY {
        return Ok(measure);
    }
    scratch.fill_positions(list, &particles.pos, boundary);
    if B::SHEARED {
        // the velocity shifts only (the velocities themselves change pair by pair)
        scratch.shift_v.clear();
        let u = boundary.image_velocity();
        scratch
            .shift_v
            .extend(list.ghosts.face.iter().map(|&f| -(f * u)));
    }
    let (n_blocks, _) = list.blocks();
    scratch.measures.clear();
    scratch.measures.resize(n_blocks, PairMeasure::default());
    let rc2 = force.cutoff() * force.cutoff();
    let sweep = Sweep::<D, F, B> {
        pos: &scratch.pos,
        id: &list.ext_id,
        species: &list.ext_species,
        inv_mass: &particles.inv_mass,
        ghost_src: &list.ghosts.src,
        shift: &scratch.shift,
        shift_x: &scratch.shift_x,
        shift_v: &scratch.shift_v,
        boundary: std::marker::PhantomData,
        n,
        force,
        ctx,
        dt,
        rc2,
        vel: Disjoint::new(&mut particles.vel),
    };
    for colour in list.colours() {
        let results = parallel::map_tasks(threads, colour, list.work(colour), |b| {
            let mut m = PairMeasure::default();
            for &[lo, hi] in list.block(b) {
                for i in lo as usize..hi as usize {
                    // SAFETY: direct pairs of a block touch only its own and neighbouring
                    // blocks' particles, which no other block of this colour touches
                    unsafe { sweep.row::<MEASURE, false>(i, list.row_parts(i).0, &mut m) };
                }
            }
            m
        });
        if MEASURE {
            for (&b, m) in colour.iter().zip(results) {
                scratch.measures[b as usize] = m;
            }
        }
    }
    // the pairs through ghosts, in row order, alone
    let mut m_ghosts = PairMeasure::default();
    for i in 0..n {
        // SAFETY: single-threaded here
        unsafe { sweep.row::<MEASURE, true>(i, list.row_parts(i).1, &mut m_ghosts) };
    }
    if MEASURE {
        for m in &scratch.measures {
            measure.accumulate(m);
        }
        measure.accumulate(&m_ghosts);
    }
    Ok(measure)
}

/// What Shardlow's sweep reads, and the velocities it updates.
struct Sweep<'a, D: Dim, F, B> {
    pos: &'a [Vect<D>],
    id: &'a [u32],
    species: &'a [u16],
    inv_mass: &'a [f64],
    ghost_src: &'a [u32],
    shift: &'a [Vect<D>],
    shift_x: &'a [f64],
    shift_v: &'a [f64],
    boundary: std::marker::PhantomData<B>,
    n: usize,
    force: &'a F,
    ctx: &'a PairContext,
    dt: f64,
    rc2: f64,
    vel: Disjoint<Vect<D>>,
}

impl<D: Dim, F: PairForce<D>, B: Boundary<D>> Sweep<'_, D, F, B> {
    /// The exact pair updates of `row`, a part of row `i`: its particles of the box
    /// (`GHOSTS = false`) or its ghosts (`GHOSTS = true`).
    ///
    /// # Safety
    /// No other thread touches the velocities of `i` and of the row's particles meanwhile.
    #[inline(always)]
    unsafe fn row<const MEASURE: bool, const GHOSTS: bool>(
        &self,
        i: usize,
        row: &[u32],
        measure: &mut PairMeasure,
    ) {
        let ri = self.pos[i];
        let inv_dt = 1.0 / self.dt;
        for &j in row {
            let j = j as usize;
            let mut d = ri - self.pos[j];
            if GHOSTS {
                // as the boundary's minimum image forms it (see `PassScratch::fill_positions`)
                let g = j - self.n;
                d += self.shift[g];
                if B::SHEARED {
                    *d.get_mut(0) += self.shift_x[g];
                }
            }
            let r2 = d.length_squared();
            if !(r2 < self.rc2 && r2 > 0.0) {
                continue;
            }
            let ids = PairIds {
                species_i: self.species[i],
                species_j: self.species[j],
                id_i: self.id[i],
                id_j: self.id[j],
            };
            let fd = self
                .force
                .fluctuation_dissipation(self.force.radial(r2), ids);
            if fd.gamma_wd <= 0.0 {
                continue;
            }
            // the particle behind a ghost, and the velocity of the image seen
            let (s, shift) = if GHOSTS {
                let g = j - self.n;
                let sv = if B::SHEARED { self.shift_v[g] } else { 0.0 };
                (self.ghost_src[g] as usize, sv)
            } else {
                (j, 0.0)
            };
            let e = d * (1.0 / r2.sqrt());
            let (mi, mj) = (self.inv_mass[i], self.inv_mass[s]);
            let inv_mu = mi + mj;
            // SAFETY: i and s are this caller's (contract)
            let (vi, vs) = unsafe { (*self.vel.get_mut(i), *self.vel.get_mut(s)) };
            let mut dv = vi - vs;
            if GHOSTS && B::SHEARED {
                *dv.get_mut(0) += shift;
            }
            let u = e.dot(dv);
            let kappa = fd.gamma_wd * inv_mu;
            // one exponential: e^(-kappa dt) - 1 without cancellation at small kappa dt,
            // and 1 - e^(-2 kappa dt) = -em1 (2 + em1)
            let em1 = (-kappa * self.dt).exp_m1();
            let spread = (-em1 * (2.0 + em1) / (2.0 * kappa)).sqrt();
            let theta = self.ctx.noise.theta(ids.id_i, ids.id_j);
            let du = u * em1 + fd.sigma_wr * inv_mu * spread * theta;
            let impulse = e * (du / inv_mu);
            // SAFETY: as above
            unsafe {
                *self.vel.get_mut(i) = vi + impulse * mi;
                *self.vel.get_mut(s) = vs - impulse * mj;
            }
            if MEASURE {
                measure.add::<D>(d, impulse * inv_dt, 0.0);
            }
        }
    }
}

/// Forces by visiting every pair through the boundary's minimum image, `O(N^2)`: the reference
/// for [`pair_forces`]. Pairs inside one rigid group are skipped, as the neighbour list skips
/// them. Returns the forces in storage order and the measure; fails when `velocities` does not
/// have one entry per particle.
pub fn brute_force<D: Dim, B: Boundary<D>, F: PairForce<D>>(
    particles: &Particles<D>,
    velocities: Option<&[Vect<D>]>,
    boundary: &B,
    force: &F,
    ctx: &PairContext,
) -> Result<(Vec<Vect<D>>, PairMeasure)> {
    let vel = velocities.unwrap_or(&particles.vel);
    let n = particles.len();
    check_lengths(n, &[("velocities", vel.len())])?;
    let rc2 = force.cutoff() * force.cutoff();
    let mut out = vec![Vect::<D>::ZERO; n];
    let mut measure = PairMeasure::default();
    for i in 0..n {
        for j in i + 1..n {
            if particles.same_group(i, j) {
                continue;
            }
            let (d, shift) = boundary.minimum_image(particles.pos[i] - particles.pos[j]);
            let r2 = d.length_squared();
            if r2 < rc2 && r2 > 0.0 {
                let ids = PairIds {
                    species_i: particles.species[i],
                    species_j: particles.species[j],
                    id_i: particles.id[i],
                    id_j: particles.id[j],
                };
                let p = force.evaluate(force.radial(r2), d, vel[i] - vel[j] + shift, ids, ctx);
                let fij = d * p.total();
                out[i] += fij;
                out[j] -= fij;
                measure.add::<D>(d, fij, p.energy);
            }
        }
    }
    Ok((out, measure))
}
