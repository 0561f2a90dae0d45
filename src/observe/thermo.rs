//! Temperature, pressure tensor, momentum and energy.

use crate::boundary::Boundary;
use crate::forces::VirialEnergy;
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::parallel::{self, Threads};
use crate::system::Particles;

/// Total momentum `sum_i m_i v_i`.
pub fn total_momentum<D: Dim>(particles: &Particles<D>) -> Vect<D> {
    particles.momentum()
}

/// The streaming-frame drift every kinetic observable removes: total mass `M` and the
/// mass-weighted mean of `v - v_stream(r)`. Every sum here and below runs over fixed pieces of
/// particles combined in piece order ([`crate::parallel`]), so its bits do not depend on the
/// thread count, and a group holding every particle sums its mass in the same order as `M`
/// (its share `M_S / M` is then exactly 1).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Drift<D: Dim> {
    mass: f64,
    mean: Vect<D>,
}

/// `v - v_stream(r)` of particle `k`.
#[inline]
fn relative<D: Dim, B: Boundary<D>>(p: &Particles<D>, b: &B, k: usize) -> Vect<D> {
    p.vel[k] - b.streaming_velocity(p.pos[k])
}

pub(crate) fn drift<D: Dim, B: Boundary<D>>(p: &Particles<D>, b: &B, threads: Threads) -> Drift<D> {
    let parts = parallel::map_chunks(threads, p.len(), |range| {
        let (mut m, mut mom) = (0.0, Vect::<D>::ZERO);
        for k in range {
            m += p.mass[k];
            mom += relative(p, b, k) * p.mass[k];
        }
        (m, mom)
    });
    let (mut mass, mut momentum) = (0.0, Vect::<D>::ZERO);
    for (m, mom) in parts {
        mass += m;
        momentum += mom;
    }
    let mean = if mass > 0.0 {
        momentum / mass
    } else {
        Vect::<D>::ZERO
    };
    Drift { mass, mean }
}

/// Temperature of the group `in_group` from its sums (see [`kinetic_temperature_of`]).
pub(crate) fn group_temperature<D: Dim, B: Boundary<D>>(
    p: &Particles<D>,
    b: &B,
    drift: Drift<D>,
    threads: Threads,
    in_group: impl Fn(usize) -> bool + Sync + Send,
) -> f64 {
    let parts = parallel::map_chunks(threads, p.len(), |range| {
        let (mut e, mut n, mut ms) = (0.0, 0usize, 0.0);
        for k in range.filter(|&k| in_group(k)) {
            let u = relative(p, b, k) - drift.mean;
            e += p.mass[k] * u.length_squared();
            n += 1;
            ms += p.mass[k];
        }
        (e, n, ms)
    });
    let (mut twice_ke, mut n, mut m) = (0.0, 0usize, 0.0);
    for (e, c, ms) in parts {
        twice_ke += e;
        n += c;
        m += ms;
    }
    if n == 0 || drift.mass <= 0.0 {
        return 0.0;
    }
    // `m / drift.mass` is exactly 1 for the whole system: same values, same order of summation
    let share = n as f64 - m / drift.mass;
    if share <= 0.0 {
        return 0.0;
    }
    twice_ke / (D::D as f64 * share)
}

/// `sum_i m_i u_i (x) u_i` over peculiar velocities (the kinetic part of the pressure tensor,
/// times the volume).
pub(crate) fn kinetic_tensor<D: Dim, B: Boundary<D>>(
    p: &Particles<D>,
    b: &B,
    drift: Drift<D>,
    threads: Threads,
) -> Tensor {
    let parts = parallel::map_chunks(threads, p.len(), |range| {
        let mut t = [[0.0; 3]; 3];
        for k in range {
            let u = relative(p, b, k) - drift.mean;
            Vect::<D>::add_outer(&mut t, u * p.mass[k], u);
        }
        t
    });
    let mut t = [[0.0; 3]; 3];
    for part in parts {
        for (row, prow) in t.iter_mut().zip(&part) {
            for (x, y) in row.iter_mut().zip(prow) {
                *x += y;
            }
        }
    }
    t
}

/// The pressure tensor from a kinetic tensor and the pair virial.
pub(crate) fn pressure_from<D: Dim, B: Boundary<D>>(
    kinetic: &Tensor,
    boundary: &B,
    pair: &VirialEnergy,
) -> Tensor {
    let mut t = pair.virial;
    let inv_v = 1.0 / boundary.volume();
    for (row, krow) in t.iter_mut().zip(kinetic) {
        for (x, k) in row.iter_mut().zip(krow) {
            *x = (*x + k) * inv_v;
        }
    }
    t
}

/// Kinetic temperature `kBT = sum_i m_i |u_i|^2 / (d (N - 1))` from peculiar velocities `u`
/// (`d` degrees of freedom are lost to the fixed centre of mass); 0 for fewer than 2 particles.
///
/// This is [`kinetic_temperature_of`] with every particle selected, through the same code.
pub fn kinetic_temperature<D: Dim, B: Boundary<D>>(particles: &Particles<D>, boundary: &B) -> f64 {
    kinetic_temperature_of(particles, boundary, |_| true)
}

/// Kinetic temperature of the particles whose species satisfies `select` (e.g. solvent only or
/// body constituents only): [`kinetic_temperature_of`] with the particles at storage index `k`
/// selected by `select(species[k])`. Unbiased for any group; with every species selected it
/// equals [`kinetic_temperature`] bit for bit.
pub fn kinetic_temperature_where<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    select: impl Fn(u16) -> bool + Sync + Send,
) -> f64 {
    let species = &particles.species;
    kinetic_temperature_of(particles, boundary, |k| select(species[k]))
}

/// Kinetic temperature of any group `S` of particles, `in_group(k)` selecting the particle at
/// storage index `k` (select by id through [`Particles::ids`], by species through
/// [`kinetic_temperature_where`]); 0 when `S` holds no degree of freedom:
///
/// `kBT_S = sum_{i in S} m_i |u_i|^2 / (d (N_S - M_S / M))`
///
/// with the peculiar velocities `u` of [`kinetic_temperature`], `N_S` and `M_S` the number and
/// mass of the selected particles and `M` the total mass. For equal masses the divisor is
/// `d (N_S - N_S / N)`; for the whole system it is `d (N - 1)`.
///
/// *Why this divisor* (the constrained-momentum count `d N - d` of Allen and Tildesley,
/// *Computer Simulation of Liquids*, shared out over the particles). The velocities are taken relative to the streaming profile and to the
/// centre-of-mass velocity of the **whole system**, not the group's own: the `d` degrees of
/// freedom fixed by momentum conservation belong to the whole system, and a group's drift
/// relative to the rest (a body's Brownian motion carried by its constituents) is thermal
/// motion that must count. The canonical distribution with the total momentum fixed is that of
/// `u_i = v_i - V`, the `v_i` independent Maxwell-Boltzmann velocities (variance `kBT / m_i` per
/// component) and `V = sum_j m_j v_j / M` their centre-of-mass velocity, which is independent
/// of every `u_i`. Per component `Var(v_i - V) = kBT / m_i - 2 kBT / M + kBT / M`, so
///
/// `E[m_i u_i u_i^T] = kBT (1 - m_i / M) I`:
///
/// equipartition gives each particle `kBT / 2` per component, less its share `m_i / M` of the
/// `d` components the fixed momentum removes. Summing over `S` and the `d` components gives the
/// divisor above, so `E[kBT_S] = kBT` for every group, whatever its size or masses (dividing by
/// `d N_S` instead reads `kBT (1 - 1/N)` for equal masses: -0.25 % at `N = 400`). The shares add
/// up to `N - 1` over all particles, so for any split into disjoint groups `S_1, S_2, ...`
///
/// `sum_g (N_g - M_g / M) kBT_g = (N - 1) kBT`
///
/// exactly, `kBT` from [`kinetic_temperature`]. Under Lees-Edwards the pushes at the sliding
/// faces change the laboratory momentum but not the peculiar one (the streaming profile is
/// removed first), so the same count holds.
pub fn kinetic_temperature_of<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    in_group: impl Fn(usize) -> bool + Sync + Send,
) -> f64 {
    let serial = Threads::serial();
    let d = drift(particles, boundary, serial);
    group_temperature(particles, boundary, d, serial, in_group)
}

/// Kinetic energy `sum_i m_i |v_i|^2 / 2` (laboratory frame).
pub fn kinetic_energy<D: Dim>(particles: &Particles<D>) -> f64 {
    0.5 * particles
        .vel
        .iter()
        .zip(&particles.mass)
        .map(|(v, m)| m * v.length_squared())
        .sum::<f64>()
}

/// Kinetic plus conservative potential energy, the latter from the last measured step.
pub fn total_energy<D: Dim>(particles: &Particles<D>, pair: &VirialEnergy) -> f64 {
    kinetic_energy(particles) + pair.energy
}

/// Pressure tensor `P_ab = (1/V) [sum_i m u_a u_b + sum_{i<j} r_ij,a F_ij,b]` with peculiar
/// velocities `u` and the pair virial of the last measured step. Only the `d x d` block is set.
pub fn pressure_tensor<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    pair: &VirialEnergy,
) -> Tensor {
    let serial = Threads::serial();
    let d = drift(particles, boundary, serial);
    pressure_from(
        &kinetic_tensor(particles, boundary, d, serial),
        boundary,
        pair,
    )
}

/// Scalar pressure `tr(P) / d`.
pub fn pressure<D: Dim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    pair: &VirialEnergy,
) -> f64 {
    let t = pressure_tensor(particles, boundary, pair);
    (0..D::D).map(|a| t[a][a]).sum::<f64>() / D::D as f64
}
