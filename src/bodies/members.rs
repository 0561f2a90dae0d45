//! What the body types share: finding their members, placing constituents, the momenta and
//! impulses of a set of members, and adding a body's virial to the step's measure. Public so
//! that a body type written in another crate can use the same pieces.

use super::layout::SiteLayout;
use super::rotation::RigidDim;
use crate::boundary::Boundary;
use crate::error::{positive, DpdError, Result};
use crate::forces::VirialEnergy;
use crate::geometry::{Tensor, Vect, Vector};
use crate::system::{gaussian, Particles};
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

/// Momentum and angular momentum (about the body's centre, arms `arms[k]`) that pair impulses
/// gave the particles `members`: `sum m_i (v_i - before_i)` and `sum arm_i x m_i (v_i - before_i)`.
pub fn impulses<D: RigidDim>(
    particles: &Particles<D>,
    members: &[u32],
    arms: impl Iterator<Item = Vect<D>>,
    before: &[Vect<D>],
) -> Result<(Vect<D>, D::AngularVelocity)> {
    if before.len() != particles.len() {
        return Err(crate::error::DpdError::LengthMismatch {
            name: "velocities before the impulses",
            found: before.len(),
            expected: particles.len(),
        });
    }
    let mut p = Vect::<D>::ZERO;
    let mut l = D::AngularVelocity::default();
    for (&id, arm) in members.iter().zip(arms) {
        let i = index(particles, id)?;
        let dv = particles.vel[i] - before[i];
        let dp = dv * particles.mass[i];
        p += dp;
        l += D::torque(arm, dp);
    }
    Ok((p, l))
}
/// Storage index of particle `id`, or an error naming it.
pub fn index<D: crate::geometry::Dim>(particles: &Particles<D>, id: u32) -> Result<usize> {
    particles
        .index_of(id)
        .ok_or_else(|| DpdError::InvalidParameter {
            name: "member id",
            value: id.to_string(),
            reason: "no particle has this id",
        })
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
        return Err(DpdError::InvalidParameter {
            name: "rotation",
            value: format!("{rotation:?}"),
            reason: "must be a finite rotation of unit length (e.g. RigidDim::IDENTITY)",
        });
    }
    let width = 2.0 * layout.max_radius();
    let half_box = 0.5 * boundary.lengths().min_element();
    if width > half_box {
        return Err(DpdError::InvalidParameter {
            name: "body width",
            value: format!("{width}"),
            reason: "a body must be narrower than half the smallest box side",
        });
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

/// Centre-of-mass velocity of `members` and their angular momentum about `centre`, each
/// member seen through the boundary's minimum image from `centre` (position and velocity: a
/// member across a sliding face moves with that image).
pub fn momenta<D: RigidDim, B: Boundary<D>>(
    particles: &Particles<D>,
    boundary: &B,
    members: &[u32],
    centre: Vect<D>,
) -> Result<(Vect<D>, D::AngularVelocity)> {
    let seen = |id: u32| -> Result<(Vect<D>, Vect<D>, f64)> {
        let i = index(particles, id)?;
        let (arm, shift) = boundary.minimum_image(particles.positions()[i] - centre);
        Ok((
            arm,
            particles.velocities()[i] + shift,
            particles.masses()[i],
        ))
    };
    let (mut p, mut m_total) = (Vect::<D>::ZERO, 0.0);
    for &id in members {
        let (_, v, m) = seen(id)?;
        p += v * m;
        m_total += m;
    }
    let v_cm = p / m_total;
    let mut l = D::AngularVelocity::default();
    for &id in members {
        let (arm, v, m) = seen(id)?;
        l += D::torque(arm, (v - v_cm) * m);
    }
    Ok((v_cm, l))
}
