//! The pair loop: the one place where pairs are visited.
//!
//! It owns minimum imaging (through the [`Boundary`]), Newton's third law (each pair once, the
//! force added to `i` and subtracted from `j`) and, when asked, the virial and the potential energy.
//! [`brute_force`] visits all `N (N - 1) / 2` pairs with the same rule and serves as the reference
//! the neighbour-list loop is tested against.

use super::{PairContext, PairForce, PairIds};
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::neighbours::VerletList;
use crate::system::Particles;

/// Candidates handled per pass of the pair loop (stack buffers).
const CHUNK: usize = 256;

/// What the pair loop measures when asked: `sum_{i<j} r_ij (x) F_ij` and `sum_{i<j} U_ij`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// Candidate pairs of one chunk within range, compacted.
struct Compacted<D: Dim, R> {
    ij: [[u32; 2]; CHUNK],
    ds: [Vect<D>; CHUNK],
    shifts: [Vect<D>; CHUNK],
    r2s: [f64; CHUNK],
    radial: [R; CHUNK],
    len: usize,
}

impl<D: Dim, R: Copy + Default> Compacted<D, R> {
    fn new() -> Self {
        Self {
            ij: [[0u32; 2]; CHUNK],
            ds: [Vect::<D>::ZERO; CHUNK],
            shifts: [Vect::<D>::ZERO; CHUNK],
            r2s: [0.0f64; CHUNK],
            radial: [R::default(); CHUNK],
            len: 0,
        }
    }

    /// Keep the pairs of `chunk` (at most [`CHUNK`]) within range and compute their radial
    /// parts.
    ///
    /// # Safety
    /// Every index in `chunk` must be below `pos.len()`.
    #[inline(always)]
    unsafe fn fill<B: Boundary<D>, F: PairForce<D, Radial = R>>(
        &mut self,
        chunk: &[[u32; 2]],
        pos: &[Vect<D>],
        boundary: &B,
        force: &F,
        rc2: f64,
    ) {
        // Compact those within range without branching, then work only on them. The in-range
        // test is close to a coin flip (about 60 % of the Verlet candidates are within r_c),
        // so branching on it would cost more than the force.
        let mut m = 0usize;
        for &[i, j] in chunk {
            // SAFETY: i, j < pos.len() (caller) and m < chunk.len() <= CHUNK.
            unsafe {
                let (d, shift) = boundary
                    .minimum_image(*pos.get_unchecked(i as usize) - *pos.get_unchecked(j as usize));
                let r2 = d.length_squared();
                *self.ij.get_unchecked_mut(m) = [i, j];
                *self.ds.get_unchecked_mut(m) = d;
                *self.r2s.get_unchecked_mut(m) = r2;
                if B::SHEARED {
                    *self.shifts.get_unchecked_mut(m) = shift;
                }
                // `&` rather than `&&`: no branch
                m += ((r2 < rc2) & (r2 > 0.0)) as usize;
            }
        }
        self.len = m;
        // distance-only work: independent iterations, so the square roots overlap
        for (rad, &r2) in self.radial.iter_mut().zip(&self.r2s).take(m) {
            *rad = force.radial(r2);
        }
    }
}

/// Check that every per-particle array has the length of the positions and the list.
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

/// Overwrite `particles.force` with the pair forces, visiting the pairs of `list`.
///
/// `TERMS` (a set of [`pass`] bits) selects the terms computed and whether they overwrite or
/// add to the forces. `velocities` replaces the particles' own velocities in the dissipative
/// term when given (the predicted velocity of Groot-Warren, or DPD-VV's increments). With
/// `MEASURE = false` nothing but forces is computed. Fails if `list` was built for another
/// number of particles or `velocities` has the wrong length.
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
    boundary: &B,
    force: &F,
    ctx: &PairContext,
) -> Result<PairMeasure> {
    let Particles {
        pos,
        vel,
        force: out,
        species,
        id,
        ..
    } = particles;
    let vel: &[Vect<D>] = velocities.unwrap_or(vel);
    let n = pos.len();
    check_lengths(
        n,
        &[
            ("neighbour list", list.n_particles()),
            ("velocities", vel.len()),
            ("forces", out.len()),
            ("species", species.len()),
            ("ids", id.len()),
        ],
    )?;
    // From here on every index is in bounds: pair indices are below `list.n_particles() == n`
    // (the list is built from these arrays), and `k < m <= CHUNK`. The pair loop is dominated
    // by bounds checks otherwise (a fifth of its instructions, by callgrind).
    let (with_c, with_d, with_r) = (
        TERMS & pass::CONSERVATIVE != 0,
        TERMS & pass::DISSIPATIVE != 0 && F::USES_VELOCITY,
        TERMS & pass::RANDOM != 0,
    );
    let shifted = B::SHEARED && TERMS & pass::NO_SHIFT == 0;
    let rc2 = force.cutoff() * force.cutoff();
    let mut measure = PairMeasure::default();
    if TERMS & pass::ACCUMULATE == 0 {
        out.iter_mut().for_each(|f| *f = Vect::<D>::ZERO);
    }
    let mut c = Compacted::<D, F::Radial>::new();
    for chunk in list.pairs().chunks(CHUNK) {
        // SAFETY: pair indices are below n (see above).
        unsafe { c.fill(chunk, pos, boundary, force, rc2) };
        for k in 0..c.len {
            // SAFETY: k < c.len <= CHUNK and i, j < n (see above).
            unsafe {
                let [i, j] = *c.ij.get_unchecked(k);
                let (i, j) = (i as usize, j as usize);
                let d = *c.ds.get_unchecked(k);
                let dv = if with_d {
                    let dv = *vel.get_unchecked(i) - *vel.get_unchecked(j);
                    if shifted {
                        dv + *c.shifts.get_unchecked(k)
                    } else {
                        dv
                    }
                } else {
                    Vect::<D>::ZERO
                };
                let ids = PairIds {
                    species_i: *species.get_unchecked(i),
                    species_j: *species.get_unchecked(j),
                    id_i: *id.get_unchecked(i),
                    id_j: *id.get_unchecked(j),
                };
                // unused terms are pure arithmetic the compiler removes
                let p = force.evaluate(*c.radial.get_unchecked(k), d, dv, ids, ctx);
                let mut factor = 0.0;
                if with_c {
                    factor += p.conservative;
                }
                if with_d {
                    factor += p.dissipative;
                }
                if with_r {
                    factor += p.random;
                }
                let fij = d * factor;
                *out.get_unchecked_mut(i) += fij;
                *out.get_unchecked_mut(j) -= fij;
                if MEASURE {
                    measure.add::<D>(d, fij, if with_c { p.energy } else { 0.0 });
                }
            }
        }
    }
    Ok(measure)
}

/// Shardlow's S1 fluctuation-dissipation sweep (Shardlow, SIAM J. Sci. Comput. 24, 1267, 2003):
/// the dissipative and random terms of every pair within range, solved pair by pair in the
/// list's fixed order over a step of `dt`, each pair exactly.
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
#[inline(never)]
pub fn fluctuation_dissipation_sweep<
    D: Dim,
    B: Boundary<D>,
    F: PairForce<D>,
    const MEASURE: bool,
>(
    particles: &mut Particles<D>,
    list: &VerletList<D>,
    boundary: &B,
    force: &F,
    ctx: &PairContext,
    dt: f64,
) -> Result<PairMeasure> {
    let Particles {
        pos,
        vel,
        inv_mass,
        species,
        id,
        ..
    } = particles;
    let n = pos.len();
    check_lengths(
        n,
        &[
            ("neighbour list", list.n_particles()),
            ("velocities", vel.len()),
            ("inverse masses", inv_mass.len()),
            ("species", species.len()),
            ("ids", id.len()),
        ],
    )?;
    let mut measure = PairMeasure::default();
    if !F::USES_VELOCITY {
        return Ok(measure);
    }
    let rc2 = force.cutoff() * force.cutoff();
    let inv_dt = 1.0 / dt;
    let mut c = Compacted::<D, F::Radial>::new();
    for chunk in list.pairs().chunks(CHUNK) {
        // SAFETY: pair indices are below n (the list was built for these arrays).
        unsafe { c.fill(chunk, pos, boundary, force, rc2) };
        for k in 0..c.len {
            // SAFETY: k < c.len <= CHUNK and i, j < n (see above).
            unsafe {
                let [i, j] = *c.ij.get_unchecked(k);
                let (i, j) = (i as usize, j as usize);
                let ids = PairIds {
                    species_i: *species.get_unchecked(i),
                    species_j: *species.get_unchecked(j),
                    id_i: *id.get_unchecked(i),
                    id_j: *id.get_unchecked(j),
                };
                let fd = force.fluctuation_dissipation(*c.radial.get_unchecked(k), ids);
                if fd.gamma_wd <= 0.0 {
                    continue;
                }
                let d = *c.ds.get_unchecked(k);
                let e = d * (1.0 / c.r2s.get_unchecked(k).sqrt());
                let (mi, mj) = (*inv_mass.get_unchecked(i), *inv_mass.get_unchecked(j));
                let inv_mu = mi + mj;
                let mut dv = *vel.get_unchecked(i) - *vel.get_unchecked(j);
                if B::SHEARED {
                    dv += *c.shifts.get_unchecked(k);
                }
                let u = e.dot(dv);
                let kappa = fd.gamma_wd * inv_mu;
                // one exponential: e^(-kappa dt) - 1 without cancellation at small kappa dt,
                // and 1 - e^(-2 kappa dt) = -em1 (2 + em1)
                let em1 = (-kappa * dt).exp_m1();
                let spread = (-em1 * (2.0 + em1) / (2.0 * kappa)).sqrt();
                let theta = ctx.noise.theta(ids.id_i, ids.id_j);
                let du = u * em1 + fd.sigma_wr * inv_mu * spread * theta;
                let impulse = e * (du / inv_mu);
                *vel.get_unchecked_mut(i) += impulse * mi;
                *vel.get_unchecked_mut(j) -= impulse * mj;
                if MEASURE {
                    measure.add::<D>(d, impulse * inv_dt, 0.0);
                }
            }
        }
    }
    Ok(measure)
}

/// Forces by visiting every pair, `O(N^2)`: the reference for [`pair_forces`]. Pairs inside
/// one rigid group are skipped, as the neighbour list skips them.
/// Returns the forces in storage order and the measure.
pub fn brute_force<D: Dim, B: Boundary<D>, F: PairForce<D>>(
    particles: &Particles<D>,
    velocities: Option<&[Vect<D>]>,
    boundary: &B,
    force: &F,
    ctx: &PairContext,
) -> (Vec<Vect<D>>, PairMeasure) {
    let vel = velocities.unwrap_or(&particles.vel);
    let rc2 = force.cutoff() * force.cutoff();
    let n = particles.len();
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
    (out, measure)
}
