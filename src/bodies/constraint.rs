//! What a set of bodies does inside a time step, so that any integrator can drive any body type.

use super::rotation::RigidDim;
use crate::boundary::Boundary;
use crate::error::Result;
use crate::forces::PairMeasure;
use crate::geometry::{Dim, Tensor, Vect, Vector};
use crate::system::Particles;
use std::fmt::Debug;

/// The bodies of a scene, seen by an integrator. A velocity-Verlet-like step calls, in order:
///
/// 0. (Shardlow's splitting only) the pair impulses of the thermostat, then
///    [`Constraint::after_impulses`];
/// 1. the particles' half kick, [`Constraint::before_drift`] (bodies that sub-step their
///    tethers run the substeps here), the drift (constituents included), then
///    [`Constraint::after_drift`] (bodies place their sites or their constituents for the new
///    positions);
/// 2. the pair forces, then [`Constraint::add_forces`] (bodies gather the force and torque on
///    themselves, add tether or constraint forces to their constituents, and their virial);
/// 3. the particles' second half kick, then [`Constraint::after_kick`] (bodies finish their
///    own step).
///
/// [`NoBodies`] has `ACTIVE = false` and costs nothing.
pub trait Constraint<D: Dim>: Clone + Debug + Send + Sync {
    /// `false` when there are no bodies: integrators skip every call.
    const ACTIVE: bool;

    /// Called once before the first force evaluation.
    fn prepare<B: Boundary<D>>(&mut self, particles: &mut Particles<D>, boundary: &B)
        -> Result<()>;

    /// After the particles' first half kick, before they drift by `dt`.
    fn before_drift<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()>;

    /// After velocities were changed by pair impulses (Shardlow's sweep); `before` holds every
    /// particle's velocity before them, in storage order. Bodies take up the impulses on their
    /// constituents: a rigid body absorbs them and puts its constituents back on rigid
    /// velocities, a Newton-Euler base is kicked by them.
    fn after_impulses<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        before: &[Vect<D>],
    ) -> Result<()>;

    /// Integrate tethers with `substeps` velocity-Verlet substeps of `dt / substeps` inside
    /// each step ([`crate::integrators::TetherSplit`]); 1 (the default) leaves the tether forces
    /// among the particles' forces like any other. Bodies without tethers ignore it.
    fn set_tether_substeps(&mut self, substeps: u32) -> Result<()>;

    /// After the particles drifted by `dt` (and were wrapped).
    fn after_drift<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()>;

    /// After the pair forces were computed: add the bodies' own forces to the particles, and
    /// their contribution to the virial and the potential energy when `measure` is given.
    fn add_forces<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        measure: Option<&mut PairMeasure>,
    ) -> Result<()>;

    /// The pair forces on the particles changed after [`Constraint::add_forces`] (DPD-VV's
    /// dissipative update): bodies that gather the force and torque on themselves gather them
    /// again (without adding anything to the particles).
    fn after_force_update<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
    ) -> Result<()>;

    /// After the particles' final half kick of a step of `dt`.
    fn after_kick<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()>;
}

/// A scene without bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoBodies;

impl<D: Dim> Constraint<D> for NoBodies {
    const ACTIVE: bool = false;
    fn prepare<B: Boundary<D>>(&mut self, _: &mut Particles<D>, _: &B) -> Result<()> {
        Ok(())
    }
    fn before_drift<B: Boundary<D>>(&mut self, _: &mut Particles<D>, _: &B, _: f64) -> Result<()> {
        Ok(())
    }
    fn after_impulses<B: Boundary<D>>(
        &mut self,
        _: &mut Particles<D>,
        _: &B,
        _: &[Vect<D>],
    ) -> Result<()> {
        Ok(())
    }
    fn set_tether_substeps(&mut self, _: u32) -> Result<()> {
        Ok(())
    }
    fn after_drift<B: Boundary<D>>(&mut self, _: &mut Particles<D>, _: &B, _: f64) -> Result<()> {
        Ok(())
    }
    fn add_forces<B: Boundary<D>>(
        &mut self,
        _: &mut Particles<D>,
        _: &B,
        _: Option<&mut PairMeasure>,
    ) -> Result<()> {
        Ok(())
    }
    fn after_force_update<B: Boundary<D>>(&mut self, _: &mut Particles<D>, _: &B) -> Result<()> {
        Ok(())
    }
    fn after_kick<B: Boundary<D>>(&mut self, _: &mut Particles<D>, _: &B, _: f64) -> Result<()> {
        Ok(())
    }
}

/// One body: a [`Constraint`] of its own (the same four moments of a step), plus what a set
/// needs to report on it. [`Bodies`] drives a whole set of one type.
pub trait RigidBody<D: Dim>: Constraint<D> {
    /// Translational and rotational kinetic energy, twice: `M |V - u(R)|^2` (with `u` the
    /// streaming profile) and `w . I w`.
    fn twice_kinetic_energies<B: Boundary<D>>(&self, boundary: &B) -> (f64, f64);
    /// Add `dv` to the body's own velocity (after the particles were boosted by the same, e.g.
    /// by [`Particles::remove_drift`]).
    fn boost(&mut self, dv: crate::geometry::Vect<D>);
}

/// A set of bodies of one type, driven by any integrator through [`Constraint`].
#[derive(Clone, Debug, Default)]
pub struct Bodies<T> {
    /// The bodies.
    pub bodies: Vec<T>,
}

impl<T> Bodies<T> {
    /// Remove the particles' total momentum and boost every body with them, so that bodies
    /// holding their own velocity stay in step with their constituents.
    pub fn remove_drift<D: Dim>(&mut self, particles: &mut Particles<D>)
    where
        T: RigidBody<D>,
    {
        let v = particles.remove_drift();
        for b in &mut self.bodies {
            b.boost(-v);
        }
    }

    /// Translational and rotational temperatures of the bodies, `sum M |V - u|^2 / (d N_b)` and
    /// `sum w . I w / (n_rot N_b)` with `n_rot` = 1 in 2D and 3 in 3D (equipartition; no degrees
    /// of freedom removed for the total momentum).
    pub fn temperatures<D: Dim, B: Boundary<D>>(&self, boundary: &B) -> (f64, f64)
    where
        T: RigidBody<D>,
    {
        let (mut t, mut r) = (0.0, 0.0);
        for b in &self.bodies {
            let (et, er) = b.twice_kinetic_energies(boundary);
            t += et;
            r += er;
        }
        let n = self.bodies.len().max(1) as f64;
        let n_rot = if D::D == 2 { 1.0 } else { 3.0 };
        (t / (D::D as f64 * n), r / (n_rot * n))
    }
}

impl<D: Dim, T: RigidBody<D>> Constraint<D> for Bodies<T> {
    const ACTIVE: bool = true;

    fn prepare<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.prepare(particles, boundary))
    }

    fn before_drift<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.before_drift(particles, boundary, dt))
    }

    fn after_impulses<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        before: &[Vect<D>],
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.after_impulses(particles, boundary, before))
    }

    fn set_tether_substeps(&mut self, substeps: u32) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.set_tether_substeps(substeps))
    }

    fn after_drift<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.after_drift(particles, boundary, dt))
    }

    fn add_forces<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        mut measure: Option<&mut PairMeasure>,
    ) -> Result<()> {
        for b in &mut self.bodies {
            b.add_forces(particles, boundary, measure.as_deref_mut())?;
        }
        Ok(())
    }

    fn after_force_update<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.after_force_update(particles, boundary))
    }

    fn after_kick<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        dt: f64,
    ) -> Result<()> {
        self.bodies
            .iter_mut()
            .try_for_each(|b| b.after_kick(particles, boundary, dt))
    }
}

/// Add a body's virial `local` and potential energy `energy` into the step's measure (when
/// one is being taken).
pub(super) fn add_virial(measure: Option<&mut PairMeasure>, local: &Tensor, energy: f64) {
    if let Some(m) = measure {
        m.accumulate(&PairMeasure {
            virial: *local,
            energy,
        });
    }
}

/// Momentum and angular momentum (about the body's centre, arms `arms[k]`) that pair impulses
/// gave the particles `members`: `sum m_i (v_i - before_i)` and `sum arm_i x m_i (v_i - before_i)`.
pub(super) fn impulses<D: RigidDim>(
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
        let i = super::spring_colloid::index(particles, id)?;
        let dv = particles.vel[i] - before[i];
        let dp = dv * particles.mass[i];
        p += dp;
        l += D::torque(arm, dp);
    }
    Ok((p, l))
}
