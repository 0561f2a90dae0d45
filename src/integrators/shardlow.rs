//! Shardlow's S1 splitting: the thermostat pair by pair, then the conservative forces by
//! velocity Verlet.

use super::{
    Integrator, IntegratorKind, Scheme, StepParts, Tethers, all_forces, half_kick, kick_and_drift,
    prepare_forces,
};
use crate::error::Result;
use crate::forces::{PairContext, Pass};
use crate::geometry::Dim;

/// Shardlow's S1 splitting (SIAM J. Sci. Comput. 24, 1267, 2003), as in the "DPD-S1" of
/// Nikunen, Karttunen and Vattulainen (Comput. Phys. Commun. 153, 407, 2003):
///
/// 1. the fluctuation-dissipation part (eqs. 5-6) over `dt`, pair by pair in the neighbour
///    list's fixed order, each pair's Ornstein-Uhlenbeck velocity update solved exactly
///    ([`crate::forces::pair_loop::fluctuation_dissipation_sweep`]); bodies then take up the
///    impulses on their constituents ([`crate::bodies::BodyHooks::after_impulses`]);
/// 2. velocity Verlet with the conservative force (eq. 4) and the bodies' forces.
///
/// Each pair update conserves momentum exactly and leaves the pair's Maxwell-Boltzmann
/// distribution invariant at any `dt`, so the temperature error comes only from the
/// conservative step. The sweep uses the minimum image and velocity shift of the boundary, so
/// the scheme works under Lees-Edwards (LAMMPS's Shardlow needs an orthogonal box without
/// shear). With `gamma = sigma = 0` it is velocity Verlet, trajectory for trajectory. It is
/// sequential by construction: the same seed gives the same trajectory because the order of
/// the pairs is the list's, which depends only on the particles.
///
/// ```
/// use dpd_core::prelude::*;
/// // the paper's fluid under Lees-Edwards shear, where Shardlow's sweep uses the velocity shift
/// let boundary = LeesEdwards::<D2>::steady(6.0, 0.1)?;
/// let mut particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 3)?;
/// particles.add_streaming_velocity(&boundary);
/// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
///     .integrator(Shardlow::new())
///     .dt(0.03)
///     .build()?;
/// sim.run(20)?;
/// assert_eq!(Integrator::<D2>::name(sim.integrator()), "shardlow-s1");
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shardlow;

impl Shardlow {
    /// The scheme.
    pub fn new() -> Self {
        Self
    }
}

impl<D: Dim> Integrator<D> for Shardlow {
    fn name(&self) -> String {
        "shardlow-s1".into()
    }

    fn kind(&self) -> Option<IntegratorKind> {
        Some(IntegratorKind {
            scheme: Scheme::Shardlow,
            tethers: Tethers::Off,
        })
    }

    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        prepare_forces(s, Pass::Conservative)
    }

    fn step(&mut self, mut s: StepParts<'_, D>) -> Result<()> {
        let dt = s.dt;
        let next = s.step + 1;
        let bodies = s.bodies.active();
        // the list is valid for the current positions: the last step refreshed it there
        let sweep = if s.interactions.kernel().uses_velocity() {
            if bodies {
                s.scratch.clear();
                s.scratch.extend_from_slice(&s.particles.vel);
            }
            let ctx = PairContext::new(s.noise, s.step, dt);
            let m = s
                .interactions
                .sweep(s.particles, s.boundary, &ctx, dt, s.measure)?;
            if bodies {
                s.bodies
                    .after_impulses(s.particles, s.boundary, s.scratch)?;
            }
            Some(m)
        } else {
            None
        };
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
            Pass::Conservative,
            s.measure,
        )?;
        if let (true, Some(m)) = (s.measure, sweep) {
            s.interactions.measure_mut().accumulate(&m);
        }
        half_kick(p, dt, s.threads);
        if bodies {
            s.bodies.after_kick(p, s.boundary, dt)?;
        }
        Ok(())
    }
}
