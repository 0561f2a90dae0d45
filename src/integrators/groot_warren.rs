//! Groot-Warren modified velocity Verlet.

use super::{
    Integrator, IntegratorKind, Scheme, StepParts, Tethers, all_forces, half_kick, kick_and_drift,
    prepare_forces,
};
use crate::error::{Result, finite};
use crate::forces::{PairContext, Pass};
use crate::geometry::{Dim, Vect};
use crate::system::Particles;

/// Groot and Warren's modified velocity Verlet (J. Chem. Phys. 107, 4423, 1997):
///
/// ```text
/// r(t+dt) = r(t) + dt v(t) + dt^2 f(t) / 2m
/// v~      = v(t) + lambda dt f(t) / m
/// f(t+dt) = f(r(t+dt), v~)
/// v(t+dt) = v(t) + dt (f(t) + f(t+dt)) / 2m
/// ```
///
/// `lambda = 1/2` is plain velocity Verlet (the predicted velocity is then the half-step
/// velocity and no extra array is used); Groot and Warren recommend 0.65 for `a = 25`.
/// Under a sheared boundary the predicted velocity gets the same shift as the velocity when a
/// particle crosses a face, because it is derived from the already shifted velocity.
///
/// ```
/// use dpd_core::prelude::*;
/// // Groot and Warren's 3D fluid (a = 25, s = 2) with their lambda = 0.65
/// let boundary = Periodic::<D3>::cube(4.0)?;
/// let particles = Particles::random_fluid(&boundary, 192, 1.0, 1.0, 1)?;
/// let force = StandardDpd::new(WeightS2, OneSpecies(DpdParams::groot_warren().coefficients()?), 1.0)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, force)
///     .integrator(GrootWarren::new(0.65)?)
///     .dt(0.04)
///     .build()?;
/// sim.run(20)?;
/// assert_eq!(Integrator::<D3>::name(sim.integrator()), "groot-warren-0.65");
/// assert!(GrootWarren::new(f64::NAN).is_err());
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GrootWarren {
    lambda: f64,
}

impl GrootWarren {
    /// The scheme with parameter `lambda` (finite).
    pub fn new(lambda: f64) -> Result<Self> {
        Ok(Self {
            lambda: finite("lambda", lambda)?,
        })
    }

    /// The parameter `lambda`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// The velocity a step's forces use, `v~ = v + (lambda - 1/2) dt f / m` of the kicked
    /// velocity `v`, as a function of `(v, f, 1/m)`; `None` at `lambda = 1/2`, where it is `v`.
    pub(crate) fn predictor<D: Dim>(
        &self,
        dt: f64,
    ) -> Option<impl Fn(Vect<D>, Vect<D>, f64) -> Vect<D> + use<D>> {
        let extra = (self.lambda - 0.5) * dt;
        (self.lambda != 0.5).then_some(move |v: Vect<D>, f: Vect<D>, im: f64| v + f * (extra * im))
    }

    /// The step after [`kick_and_drift`]: the list, the forces at the predicted velocities,
    /// `between` (where a distributed run drops its halo copies' forces), the last half kick.
    pub(crate) fn forces_and_kick<D: Dim>(
        &self,
        s: &mut StepParts<'_, D>,
        between: impl FnOnce(&mut Particles<D>),
    ) -> Result<()> {
        let (dt, next) = (s.dt, s.step + 1);
        let p = &mut *s.particles;
        s.interactions.refresh(p, s.boundary, next)?;
        let predicted = match self.predictor::<D>(dt) {
            None => None,
            Some(predict) => {
                s.scratch.clear();
                let (v, f, im) = (&p.vel, &p.force, &p.inv_mass);
                let each = v
                    .iter()
                    .zip(f)
                    .zip(im)
                    .map(|((&v, &f), &im)| predict(v, f, im));
                s.scratch.extend(each);
                Some(s.scratch.as_slice())
            }
        };
        let ctx = PairContext::new(s.noise, next, dt);
        let (measure, threads) = (s.measure, s.threads);
        let (boundary, bodies) = (&*s.boundary, &mut *s.bodies);
        all_forces(
            s.interactions,
            bodies,
            p,
            predicted,
            boundary,
            &ctx,
            Pass::All,
            measure,
        )?;
        between(p);
        half_kick(p, dt, threads);
        if bodies.active() {
            bodies.after_kick(p, boundary, dt)?;
        }
        Ok(())
    }
}

/// Plain velocity Verlet: Groot-Warren's scheme at `lambda = 1/2` (the predicted velocity is
/// the half-step velocity), the simulation's default integrator, under its own name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct VelocityVerlet;

impl<D: Dim> Integrator<D> for VelocityVerlet {
    fn name(&self) -> String {
        "velocity-verlet".into()
    }

    fn kind(&self) -> Option<IntegratorKind> {
        Some(IntegratorKind::default())
    }

    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        prepare_forces(s, Pass::All)
    }

    fn step(&mut self, s: StepParts<'_, D>) -> Result<()> {
        Integrator::<D>::step(&mut GrootWarren { lambda: 0.5 }, s)
    }
}

impl<D: Dim> Integrator<D> for GrootWarren {
    fn name(&self) -> String {
        if self.lambda == 0.5 {
            "velocity-verlet".into()
        } else {
            format!("groot-warren-{}", self.lambda)
        }
    }

    fn kind(&self) -> Option<IntegratorKind> {
        let scheme = if self.lambda == 0.5 {
            Scheme::VelocityVerlet
        } else {
            Scheme::GrootWarren {
                lambda: self.lambda,
            }
        };
        Some(IntegratorKind {
            scheme,
            tethers: Tethers::Off,
        })
    }

    fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
        prepare_forces(s, Pass::All)
    }

    fn step(&mut self, mut s: StepParts<'_, D>) -> Result<()> {
        kick_and_drift(&mut s)?;
        self.forces_and_kick(&mut s, |_| {})
    }
}
