//! What the body types share: finding their members, placing constituents, the momenta and
//! impulses of a body's constituents, and adding a body's virial to the step's measure. Public so
//! that a body type written in another crate can use the same pieces.

use super::constituents::Constituents;
use super::layout::SiteLayout;
use super::rotation::RigidDim;
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{Result, positive};
use crate::forces::VirialEnergy;
use crate::geometry::{Tensor, Vect, Vector};
use crate::system::{Particles, gaussian};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Add a body's virial `local` and potential energy `energy` into the step's measure (when
/// one is being taken).
pub fn add_virial(measure: Option<&mut VirialEnergy>, local: &Tensor, energy: f64) {
    if let Some(m) = measure {
        m.accumulate(&VirialEnergy {
            virial: *local,
            energy,
        });
    }
}

/// The centre of mass of `members` (position, mass), each taken at its minimum image from the
/// first so that a body across a periodic face is whole, wrapped into the box, and the total
/// mass; `None` without members.
pub fn centre_of_mass<D: crate::geometry::Dim, B: Boundary<D>>(
    boundary: &B,
    mut members: impl Iterator<Item = (Vect<D>, f64)>,
) -> Option<(Vect<D>, f64)> {
    let (first, m0) = members.next()?;
    let (mut sum, mut mass) = (Vect::<D>::ZERO, m0);
    for (r, m) in members {
        sum += boundary.minimum_image(r - first).0 * m;
        mass += m;
    }
    let mut centre = first + sum * (1.0 / mass);
    boundary.wrap(&mut centre);
    Some((centre, mass))
}

/// Momentum and angular momentum (about the body's centre, arms `arms[k]`) that pair impulses
/// gave the constituents `c`: `sum m_i (v_i - before_i)` and `sum arm_i x m_i (v_i - before_i)`,
/// with `before` every particle's velocity before the impulses, in storage order.
pub fn impulses<D: RigidDim>(
    c: &Constituents<'_, D>,
    arms: impl Iterator<Item = Vect<D>>,
    before: &[Vect<D>],
) -> (Vect<D>, D::AngularVelocity) {
    let mut p = Vect::<D>::ZERO;
    let mut l = D::AngularVelocity::default();
    for (k, arm) in (0..c.len()).zip(arms) {
        let dv = c.velocity(k) - before[c.storage_index(k)];
        let dp = dv * c.mass(k);
        p += dp;
        l += D::torque(arm, dp);
    }
    (p, l)
}

/// Storage index of particle `id`, or an error naming it.
pub fn index<D: crate::geometry::Dim>(particles: &Particles<D>, id: u32) -> Result<usize> {
    particles
        .index_of(id)
        .ok_or_else(|| invalid("member id", id.to_string(), "no particle has this id"))
}

/// Add one particle per site of `layout` placed at `centre` with orientation `rotation`, with
/// Maxwell-Boltzmann velocities at `kbt`; returns their ids. Rejects a non-positive `mass` and
/// a body wider than half the smallest box side.
#[allow(clippy::too_many_arguments)]
pub(crate) fn push_constituents<D: RigidDim, B: Boundary<D>>(
    particles: &mut Particles<D>,
    boundary: &B,
    layout: &SiteLayout<D>,
    centre: Vect<D>,
    rotation: D::Rotation,
    kbt: f64,
    mass: f64,
    species: u16,
    seed: u64,
) -> Result<Vec<u32>> {
    positive("mass", mass)?;
    crate::error::non_negative("kbt", kbt)?;
    if !D::is_unit(rotation) {
        return Err(invalid(
            "rotation",
            format!("{rotation:?}"),
            "must be a finite rotation of unit length (e.g. RigidDim::IDENTITY)",
        ));
    }
    let width = 2.0 * layout.max_radius();
    let half_box = 0.5 * boundary.lengths().min_element();
    if width > half_box {
        return Err(invalid(
            "body width",
            format!("{width}"),
            "a body must be narrower than half the smallest box side",
        ));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let scale = (kbt / mass).sqrt();
    let mut members = Vec::with_capacity(layout.len());
    for &b in layout.offsets() {
        let mut r = centre + D::rotate(rotation, b);
        let shift = boundary.wrap(&mut r);
        // a constituent placed across a sliding face moves with that image
        let v = Vect::<D>::from_fn(|_| gaussian(&mut rng) * scale) + shift;
        members.push(particles.push(r, v, mass, species)?);
    }
    Ok(members)
}

/// Centre-of-mass velocity of a body's members and their angular momentum about `centre`,
/// from each member's `(position, velocity, mass)` (e.g. [`Constituents::iter`]), each member
/// seen through the boundary's minimum image from `centre` (position and velocity: a member
/// across a sliding face moves with that image).
pub fn momenta<D: RigidDim, B: Boundary<D>>(
    boundary: &B,
    centre: Vect<D>,
    members: impl Iterator<Item = MemberState<D>> + Clone,
) -> (Vect<D>, D::AngularVelocity) {
    let seen = |(r, v, m): MemberState<D>| {
        let (arm, shift) = boundary.minimum_image(r - centre);
        (arm, v + shift, m)
    };
    let (mut p, mut m_total) = (Vect::<D>::ZERO, 0.0);
    for (_, v, m) in members.clone().map(seen) {
        p += v * m;
        m_total += m;
    }
    let v_cm = p / m_total;
    let mut l = D::AngularVelocity::default();
    for (arm, v, m) in members.map(seen) {
        l += D::torque(arm, (v - v_cm) * m);
    }
    (v_cm, l)
}

/// A member's `(position, velocity, mass)`.
pub type MemberState<D> = (Vect<D>, Vect<D>, f64);

/// `(position, velocity, mass)` of the particles `members` (ids), in order: what the body
/// types' constructors read before the bodies join a set.
pub fn member_states<D: crate::geometry::Dim>(
    particles: &Particles<D>,
    members: &[u32],
) -> Result<Vec<MemberState<D>>> {
    members
        .iter()
        .map(|&id| {
            let i = index(particles, id)?;
            Ok((
                particles.positions()[i],
                particles.velocities()[i],
                particles.masses()[i],
            ))
        })
        .collect()
}
