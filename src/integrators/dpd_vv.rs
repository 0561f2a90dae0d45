//! DPD-VV: velocity Verlet with the dissipative force brought up to date after the final kick.

use super::{
    Integrator, IntegratorKind, Scheme, StepParts, Tethers, all_forces, half_kick, kick_and_drift,
    prepare_forces,
};
use crate::error::Result;
use crate::forces::{PairContext, Pass};
use crate::geometry::Dim;

/// Besold, Vattulainen, Karttunen and Polson's DPD-VV (Phys. Rev. E 62, R7611, 2000):
///
/// ```text
/// v  <- v + dt f / 2m,   r <- r + dt v
/// f  <- F_C(r) + F_R(r) + F_D(r, v)
/// v  <- v + dt f / 2m
/// f  <- F_C(r) + F_R(r) + F_D(r, v)      (the dissipative part again, with the new v)
/// ```
///
/// The second evaluation costs only the dissipative term: it is linear in the velocity, so the
/// update is `F_D(v_new) - F_D(v_old) = F_D(v_new - v_old)`, one pass over the pairs with the
/// kick as velocities (in which a Lees-Edwards velocity shift cancels) and no noise, added to the
/// forces. The forces the next step starts from, and the measured virial, then hold the
/// dissipative force at the final velocity, and bodies gather the updated force on their
/// constituents ([`crate::bodies::BodyHooks::after_force_update`]). With `gamma = sigma = 0` the scheme is
/// velocity Verlet, trajectory for trajectory.
///
/// ```
/// use dpd_core::prelude::*;
/// let boundary = Periodic::<D2>::cube(6.0)?;
/// let particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 2)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
///     .integrator(DpdVv::new())
///     .build()?;
/// let p0 = total_momentum(sim.particles());
/// sim.run(20)?;
/// assert!((total_momentum(sim.particles()) - p0).length() < 1e-10);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DpdVv;

impl DpdVv {
    /// The scheme.
    pub fn new() -> Self {
        Self
    }
}

impl<D: Dim> Integrator<D> for DpdVv {
    fn name(&self) -> String {
        "dpd-vv".into()
    }

    fn kind(&self) -> Option<IntegratorKind> {
        Some(IntegratorKind {
            scheme: Scheme::DpdVv,
            tethers: Tethers::Off,
        })
    }

    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        prepare_forces(s, Pass::All)
    }

    fn step(&mut self, mut s: StepParts<'_, D>) -> Result<()> {
        let dt = s.dt;
        let next = s.step + 1;
        kick_and_drift(&mut s)?;
        let p = &mut *s.particles;
        s.interactions.refresh(p, s.boundary, next)?;
        let ctx = PairContext::new(s.noise, next, dt);
        all_forces(
            s.interactions,
            s.bodies,
            p,
            None,
            s.boundary,
            &ctx,
            Pass::All,
            s.measure,
        )?;
        // the increments are the velocity changes as they happened, bodies' included (a rigid
        // body's constituents are put back on rigid velocities in `after_kick`)
        s.scratch.clear();
        s.scratch.extend_from_slice(&p.vel);
        half_kick(p, dt, s.threads);
        let bodies = s.bodies.active();
        if bodies {
            s.bodies.after_kick(p, s.boundary, dt)?;
        }
        if s.interactions.kernel().uses_velocity() {
            for (k, v) in s.scratch.iter_mut().zip(&p.vel) {
                *k = *v - *k;
            }
            s.interactions.compute(
                p,
                Some(s.scratch),
                s.boundary,
                &ctx,
                Pass::DissipativeIncrement,
                s.measure,
            )?;
            if bodies {
                s.bodies.after_force_update(p, s.boundary)?;
            }
        }
        Ok(())
    }
}
