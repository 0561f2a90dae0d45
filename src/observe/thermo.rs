//! Temperature, pressure tensor, momentum and energy.

use crate::boundary::Boundary;
use crate::forces::VirialEnergy;
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::system::Particles;

/// Total momentum `sum_i m_i v_i`.
pub fn total_momentum<D: Dim>(particles: &Particles<D>) -> Vect<D> {
    particles.momentum()
}

/// Total mass `M = sum_i m_i`, summed in storage order (the group sums below use the same order,
/// so that the whole system's share `M / M` is exactly 1).
fn total_mass<D: Dim>(particles: &Particles<D>) -> f64 {
    particles.mass.iter().fold(0.0, |acc, &m| acc + m)
}

/// Peculiar velocities `u_i = v_i - v_stream(r_i) - <v - v_stream>` (mass-weighted mean).
fn peculiar<'a, D: Dim, B: Boundary<D>>(
    particles: &'a Particles<D>,
    boundary: &'a B,
) -> impl Iterator<Item = (Vect<D>, f64)> + 'a {
    let rel = move |k: usize| particles.vel[k] - boundary.streaming_velocity(particles.pos[k]);
    let m_total = total_mass(particles);
    let mean = if m_total > 0.0 {
        (0..particles.len()).fold(Vect::<D>::ZERO, |acc, k| acc + rel(k) * particles.mass[k])
            / m_total
    } else {
        Vect::<D>::ZERO
    };
    (0..particles.len()).map(move |k| (rel(k) - mean, particles.mass[k]))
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
    select: impl Fn(u16) -> bool,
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
    in_group: impl Fn(usize) -> bool,
) -> f64 {
    let m_total = total_mass(particles);
    let (twice_ke, n, m) = peculiar(particles, boundary)
        .enumerate()
        .filter(|&(k, _)| in_group(k))
        .fold((0.0, 0usize, 0.0), |(e, n, ms), (_, (u, m))| {
            (e + m * u.length_squared(), n + 1, ms + m)
        });
    if n == 0 || m_total <= 0.0 {
        return 0.0;
    }
    // `m / m_total` is exactly 1 for the whole system: same values, same order of summation
    let share = n as f64 - m / m_total;
    if share <= 0.0 {
        return 0.0;
    }
    twice_ke / (D::D as f64 * share)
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
    let mut t = pair.virial;
    for (u, m) in peculiar(particles, boundary) {
        Vect::<D>::add_outer(&mut t, u * m, u);
    }
    let inv_v = 1.0 / boundary.volume();
    for row in t.iter_mut() {
        for x in row.iter_mut() {
            *x *= inv_v;
        }
    }
    t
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
