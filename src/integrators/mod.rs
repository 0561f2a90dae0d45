//! Time integrators.
//!
//! An [`Integrator`] advances the whole state by one step of `dt`: particles, the boundary's
//! clock and, through [`StepParts`], whatever else the scene holds. A simulation holds its
//! integrator behind the trait (one virtual call per step); the pair loop it drives is
//! compiled for the force and the box ([`crate::forces::PairKernel`]). [`IntegratorKind`]
//! names the crate's schemes at run time.
//!
//! Which to pick (measured by the `accuracy_vs_cost` and `stability_map` examples; errors
//! against a `dt = 0.001` reference, 300 time units each):
//!
//! | scene | pick | why |
//! |---|---|---|
//! | the paper's spring colloids (`H = 3000`) | [`TetherSplit`] around [`Shardlow`] | constituents' kBT within 0.7 % and tether energy within 2.5 % up to `dt = 0.02`; stable to 0.09 (every scheme without substeps: below 0.035); velocity Verlet at 0.01 stretches the tethers 7.7 % too much |
//! | the 2D paper fluid (`s = 1/2`, strong friction) | [`Shardlow`] | kBT within 0.25 % up to `dt = 0.05`; [`DpdVv`] and Groot-Warren 0.65 run 3 % and 2 % cold at 0.01 |
//! | the 3D standard fluid (`a = 25`, `s = 2`) | [`GrootWarren`] with `lambda = 0.65` | kBT within 0.3 % up to `dt = 0.04` at the cost of velocity Verlet |
//!
//! Cost per step relative to velocity Verlet (2D, N = 40,000): [`DpdVv`] 1.57, [`Shardlow`]
//! 2.10; nine tether substeps add 0.78 of a step to the paper's box with 40 colloids.

mod dpd_vv;
mod groot_warren;
mod kind;
mod shardlow;
mod tether_split;

pub use dpd_vv::DpdVv;
pub use groot_warren::{GrootWarren, VelocityVerlet};
pub use kind::{INTEGRATOR_NAMES, IntegratorKind, Scheme, TETHER_TOLERANCE, Tethers};
pub use shardlow::Shardlow;
pub use tether_split::TetherSplit;

use crate::bodies::BodyHooks;
use crate::boundary::{Boundary, SimBox};
use crate::error::{DpdError, Result};
use crate::forces::{Interactions, PairContext, Pass};
use crate::geometry::{Dim, Vect, Vector};
use crate::noise::PairNoise;
use crate::parallel::{self, Threads};
use crate::system::Particles;
use std::fmt::Debug;

/// Everything one step may change or read, borrowed from the simulation.
#[derive(Debug)]
pub struct StepParts<'a, D: Dim> {
    /// The particles.
    pub particles: &'a mut Particles<D>,
    /// The bodies ([`crate::bodies::NoBodies`] when there are none: [`BodyHooks::active`] is
    /// false and the helpers skip them).
    pub bodies: &'a mut dyn BodyHooks<D>,
    /// The box.
    pub boundary: &'a mut SimBox<D>,
    /// The pair force and its neighbour list.
    pub interactions: &'a mut Interactions<D>,
    /// The noise source.
    pub noise: PairNoise,
    /// Index of the step being taken: the step goes from `step` to `step + 1`.
    pub step: u64,
    /// Time step.
    pub dt: f64,
    /// Whether the force evaluation at the end of the step must measure the virial and energy.
    pub measure: bool,
    /// Largest displacement of one particle in one step before the run is declared unstable.
    pub max_displacement: f64,
    /// The threads the step's loops may use (the result does not depend on it).
    pub threads: Threads,
    /// A per-particle scratch array the integrator may fill and use within a step (predicted
    /// velocities, velocity increments); nothing in it is kept from one step to the next, so
    /// integrators need not carry the dimension for scratch space of their own.
    pub scratch: &'a mut Vec<Vect<D>>,
}

/// A time-stepping scheme. Implement it in any crate from the public helpers
/// ([`prepare_forces`], [`kick_and_drift`], [`all_forces`], [`half_kick`]); velocity Verlet
/// takes a dozen lines:
///
/// ```
/// use dpd_core::forces::{Pass, PairContext};
/// use dpd_core::integrators::{all_forces, half_kick, kick_and_drift, prepare_forces, StepParts};
/// use dpd_core::prelude::*;
///
/// #[derive(Clone, Copy, Debug)]
/// struct MyVerlet;
///
/// impl<D: Dim> Integrator<D> for MyVerlet {
///     fn name(&self) -> String { "my-verlet".into() }
///     fn prepare(&mut self, s: StepParts<'_, D>) -> Result<()> {
///         prepare_forces(s, Pass::All)
///     }
///     fn step(&mut self, mut s: StepParts<'_, D>) -> Result<()> {
///         let (dt, next) = (s.dt, s.step + 1);
///         kick_and_drift(&mut s)?;
///         s.interactions.refresh(s.particles, s.boundary, next)?;
///         let ctx = PairContext::new(s.noise, next, dt);
///         all_forces(
///             s.interactions, s.bodies, s.particles, None, s.boundary, &ctx, Pass::All, s.measure,
///         )?;
///         half_kick(s.particles, dt, s.threads);
///         if s.bodies.active() {
///             s.bodies.after_kick(s.particles, s.boundary, dt)?;
///         }
///         Ok(())
///     }
/// }
///
/// let boundary = Periodic::<D2>::cube(6.0)?;
/// let particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 4)?;
/// let force = PaperDpd::paper(1.0)?;
/// let mut mine = SimulationBuilder::new(boundary, particles.clone(), force).integrator(MyVerlet).build()?;
/// let mut theirs = SimulationBuilder::new(boundary, particles, force).build()?;
/// mine.run(10)?;
/// theirs.run(10)?;
/// assert_eq!(mine.particles().positions(), theirs.particles().positions());
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub trait Integrator<D: Dim>: Debug + Send + Sync + CloneIntegrator<D> {
    /// Short name, for tables.
    fn name(&self) -> String;

    /// Compute whatever the first step needs (the forces at step 0).
    fn prepare(&mut self, parts: StepParts<'_, D>) -> Result<()>;

    /// Advance by one step.
    fn step(&mut self, parts: StepParts<'_, D>) -> Result<()>;

    /// The integrator by name, for checkpoints and the comparison a restart makes; `None` (the
    /// default) for a scheme written outside the crate, which a checkpoint then knows by its
    /// [`Self::name`] only.
    fn kind(&self) -> Option<IntegratorKind> {
        None
    }
}

/// Cloning behind a box, for every `Clone` integrator.
pub trait CloneIntegrator<D: Dim> {
    /// A copy behind a new box.
    fn clone_integrator(&self) -> Box<dyn Integrator<D>>;
}

impl<D: Dim, T: Integrator<D> + Clone + 'static> CloneIntegrator<D> for T {
    fn clone_integrator(&self) -> Box<dyn Integrator<D>> {
        Box::new(self.clone())
    }
}

impl<D: Dim> Clone for Box<dyn Integrator<D>> {
    fn clone(&self) -> Self {
        self.clone_integrator()
    }
}

/// The pair forces of `pass` (velocities `velocities` in the dissipative term when given:
/// Groot-Warren's predicted velocity), then the bodies' forces (tethers or constraints) with
/// their virial: the force evaluation every integrator uses. Call [`Interactions::refresh`]
/// first.
#[allow(clippy::too_many_arguments)]
pub fn all_forces<D: Dim>(
    interactions: &mut Interactions<D>,
    bodies: &mut dyn BodyHooks<D>,
    particles: &mut Particles<D>,
    velocities: Option<&[Vect<D>]>,
    boundary: &SimBox<D>,
    ctx: &PairContext,
    pass: Pass,
    measure: bool,
) -> Result<()> {
    interactions.compute(particles, velocities, boundary, ctx, pass, measure)?;
    if bodies.active() {
        let virial = if measure {
            Some(interactions.measure_mut())
        } else {
            None
        };
        bodies.add_forces(particles, boundary, virial)?;
    }
    Ok(())
}

/// What every integrator's [`Integrator::prepare`] does: the bodies' preparation, the
/// neighbour list, and the forces of step 0 (the terms of `pass`).
pub fn prepare_forces<D: Dim>(s: StepParts<'_, D>, pass: Pass) -> Result<()> {
    if s.bodies.active() {
        s.bodies.prepare(s.particles, s.boundary)?;
    }
    s.interactions.refresh(s.particles, s.boundary, s.step)?;
    let ctx = PairContext::new(s.noise, s.step, s.dt);
    all_forces(
        s.interactions,
        s.bodies,
        s.particles,
        None,
        s.boundary,
        &ctx,
        pass,
        s.measure,
    )
}

/// The start of every velocity-Verlet-like step: the first half kick `v += dt f / 2m`, the
/// bodies' [`BodyHooks::before_drift`], the boundary's clock, the drift `r += dt v`, the
/// displacement limit, and the bodies' [`BodyHooks::after_drift`]. Positions are not wrapped
/// here: the neighbour list wraps them when it rebuilds (applying, under Lees-Edwards, the
/// velocity shift of a particle that crossed a sliding face), and its ghost images follow the
/// particles in between.
pub fn kick_and_drift<D: Dim>(s: &mut StepParts<'_, D>) -> Result<()> {
    let dt = s.dt;
    let p = &mut *s.particles;
    if s.bodies.active() {
        // bodies may sub-step between the kick and the drift
        half_kick(p, dt, s.threads);
        s.bodies.before_drift(p, s.boundary, dt)?;
        s.boundary.advance(dt);
        drift::<D, false>(p, dt, s.max_displacement, s.step + 1, s.threads)?;
        s.bodies.after_drift(p, s.boundary, dt)
    } else {
        s.boundary.advance(dt);
        drift::<D, true>(p, dt, s.max_displacement, s.step + 1, s.threads)
    }
}

/// `r += dt v` for every particle, after the half kick when `KICK`; fails when a particle
/// moves farther than `limit` (or not by a finite amount).
fn drift<D: Dim, const KICK: bool>(
    p: &mut Particles<D>,
    dt: f64,
    limit: f64,
    step: u64,
    threads: Threads,
) -> Result<()> {
    let half_dt = 0.5 * dt;
    let n = p.pos.len();
    let (pos, vel, force, inv_mass) = (
        parallel::Disjoint::new(&mut p.pos),
        parallel::Disjoint::new(&mut p.vel),
        &p.force,
        &p.inv_mass,
    );
    let maxima = parallel::map_chunks(threads, n, |range| {
        let mut max_disp2 = 0.0f64;
        for k in range {
            // SAFETY: the chunks of `map_chunks` are disjoint index ranges below n
            let (r, v) = unsafe { (pos.get_mut(k), vel.get_mut(k)) };
            if KICK {
                *v += force[k] * (half_dt * inv_mass[k]);
            }
            let dr = *v * dt;
            // NaN-propagating: a NaN displacement makes the maximum NaN
            let d2 = dr.length_squared();
            max_disp2 = if d2 > max_disp2 || d2.is_nan() {
                d2
            } else {
                max_disp2
            };
            *r += dr;
        }
        max_disp2
    });
    let max_disp2 = maxima
        .into_iter()
        .fold(0.0f64, |a, b| if b > a || b.is_nan() { b } else { a });
    if max_disp2.is_nan() || max_disp2 > limit * limit {
        return Err(displacement_error(p, dt, limit, step));
    }
    Ok(())
}

/// `v += dt f / 2m` for every particle.
pub fn half_kick<D: Dim>(p: &mut Particles<D>, dt: f64, threads: Threads) {
    let half_dt = 0.5 * dt;
    let (force, inv_mass) = (&p.force, &p.inv_mass);
    parallel::for_chunks_mut(threads, &mut p.vel, |off, vel| {
        for ((v, &f), &im) in vel.iter_mut().zip(&force[off..]).zip(&inv_mass[off..]) {
            *v += f * (half_dt * im);
        }
    });
}

/// Report a particle that moved more than `limit` in one step.
pub fn displacement_error<D: Dim>(
    particles: &Particles<D>,
    dt: f64,
    limit: f64,
    step: u64,
) -> DpdError {
    let (k, d) = particles
        .vel
        .iter()
        .map(|v| v.length_squared().sqrt() * dt)
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (k, d)| {
            if d.is_nan() || d > best.1 {
                (k, d)
            } else {
                best
            }
        });
    DpdError::Unstable {
        step,
        particle: particles.id[k],
        what: format!(
            "moved {d:.4} in one step, more than the allowed {limit:.4} (max_step_displacement)"
        ),
    }
}
