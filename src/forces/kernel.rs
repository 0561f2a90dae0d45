//! The pair force of a simulation behind one object-safe trait, [`PairKernel`], so that a
//! simulation chooses its force at run time while the pair loop stays compiled for each force
//! and box type: a [`PairKernel`] call is one virtual call per pass over the pairs, never per
//! pair.
//!
//! Every [`PairForce`] is a kernel (a blanket implementation), so a force written in another
//! crate drives the same engine as the crate's own ([`super::Dpd`]).

use super::pair_loop::{
    PairMeasure, PassScratch, fluctuation_dissipation_sweep, pair_forces, pass,
};
use super::{ForceSpec, PairContext, PairForce};
use crate::boundary::{Boundary, SimBox, on_box};
use crate::error::Result;
use crate::geometry::{Dim, Vect};
use crate::neighbours::VerletList;
use crate::parallel::Threads;
use crate::system::Particles;
use std::fmt::Debug;

/// Which terms a pass over the pairs computes and how it writes them (the three passes the
/// integrators use).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// The whole pair force (eq. 3), overwriting the particles' forces.
    All,
    /// The conservative force only (eq. 4), overwriting: Shardlow's splitting treats the
    /// thermostat apart.
    Conservative,
    /// The dissipative force of velocity increments, added to the forces: DPD-VV's correction
    /// `F_D(v_new) - F_D(v_old) = F_D(v_new - v_old)` (eq. 5 is linear in the velocity).
    DissipativeIncrement,
}

impl Pass {
    /// Whether the pass adds to the forces (and to the measure) instead of overwriting them.
    pub fn accumulates(self) -> bool {
        matches!(self, Pass::DissipativeIncrement)
    }
}

/// What one pass over the pairs reads and writes.
#[derive(Debug)]
pub struct PassInput<'a, D: Dim> {
    /// The particles (forces written).
    pub particles: &'a mut Particles<D>,
    /// Velocities that replace the particles' own in the dissipative term.
    pub velocities: Option<&'a [Vect<D>]>,
    /// The neighbour list, current for `particles`.
    pub list: &'a VerletList<D>,
    /// Scratch arrays kept between passes.
    pub scratch: &'a mut PassScratch<D>,
    /// The box.
    pub boundary: &'a SimBox<D>,
    /// The step's noise and `1 / sqrt(dt)`.
    pub ctx: &'a PairContext,
    /// Threads of the pass (the result does not depend on them).
    pub threads: Threads,
}

/// A pair force as the simulation drives it: its range and species, its description, and the
/// passes over the pairs. Implemented for every [`PairForce`].
pub trait PairKernel<D: Dim>: Debug + Send + Sync {
    /// Interaction range `r_c`.
    fn cutoff(&self) -> f64;
    /// Species the force has coefficients for.
    fn n_species(&self) -> usize;
    /// The thermostat's `kBT` (eq. 10), `None` without one.
    fn temperature(&self) -> Option<f64>;
    /// Whether the force depends on velocities (it has a dissipative term).
    fn uses_velocity(&self) -> bool;
    /// What the force is, as data (saved in checkpoints, compared at a restart).
    fn spec(&self) -> ForceSpec;
    /// One pass over the pairs of `input.list` (the terms of `pass`); returns the virial and
    /// energy when `measure`.
    fn pass(&self, input: PassInput<'_, D>, pass: Pass, measure: bool) -> Result<PairMeasure>;
    /// Shardlow's fluctuation-dissipation sweep over a step of `dt`
    /// ([`fluctuation_dissipation_sweep`]); returns the impulses' virial divided by `dt` when
    /// `measure`.
    fn sweep(&self, input: PassInput<'_, D>, dt: f64, measure: bool) -> Result<PairMeasure>;
    /// A copy behind a new box.
    fn clone_kernel(&self) -> Box<dyn PairKernel<D>>;
}

/// What a simulation builder takes as its pair force: a [`super::Dpd`] force (compiled where
/// its type is named), or a kernel already behind a box: one chosen at run time
/// ([`super::DpdSpec::kernel`]) or any other [`PairForce`] (`Box::new(force)`).
pub trait IntoKernel<D: Dim> {
    /// The force behind a box.
    fn into_kernel(self) -> Box<dyn PairKernel<D>>;
}

impl<D, W, T, C, Di, R> IntoKernel<D> for super::Dpd<W, T, C, Di, R>
where
    D: Dim,
    super::Dpd<W, T, C, Di, R>: PairForce<D>,
{
    fn into_kernel(self) -> Box<dyn PairKernel<D>> {
        Box::new(self)
    }
}

impl<D: Dim> IntoKernel<D> for Box<dyn PairKernel<D>> {
    fn into_kernel(self) -> Box<dyn PairKernel<D>> {
        self
    }
}

impl<D: Dim> Clone for Box<dyn PairKernel<D>> {
    fn clone(&self) -> Self {
        self.clone_kernel()
    }
}

/// One pass of `force` in the box type `B`: the pass kinds and measuring are constants there.
fn pass_in<D: Dim, B: Boundary<D>, F: PairForce<D>>(
    force: &F,
    boundary: &B,
    i: PassInput<'_, D>,
    kind: Pass,
    measure: bool,
) -> Result<PairMeasure> {
    macro_rules! go {
        ($m:literal, $t:expr) => {
            pair_forces::<D, B, F, $m, { $t }>(
                i.particles,
                i.velocities,
                i.list,
                i.scratch,
                boundary,
                force,
                i.ctx,
                i.threads,
            )
        };
    }
    match (kind, measure) {
        (Pass::All, false) => go!(false, pass::ALL),
        (Pass::All, true) => go!(true, pass::ALL),
        (Pass::Conservative, false) => go!(false, pass::CONSERVATIVE),
        (Pass::Conservative, true) => go!(true, pass::CONSERVATIVE),
        (Pass::DissipativeIncrement, false) => go!(false, pass::DISSIPATIVE_INCREMENT),
        (Pass::DissipativeIncrement, true) => go!(true, pass::DISSIPATIVE_INCREMENT),
    }
}

fn sweep_in<D: Dim, B: Boundary<D>, F: PairForce<D>>(
    force: &F,
    boundary: &B,
    i: PassInput<'_, D>,
    dt: f64,
    measure: bool,
) -> Result<PairMeasure> {
    if measure {
        fluctuation_dissipation_sweep::<D, B, F, true>(
            i.particles,
            i.list,
            i.scratch,
            boundary,
            force,
            i.ctx,
            dt,
            i.threads,
        )
    } else {
        fluctuation_dissipation_sweep::<D, B, F, false>(
            i.particles,
            i.list,
            i.scratch,
            boundary,
            force,
            i.ctx,
            dt,
            i.threads,
        )
    }
}

impl<D: Dim, F: PairForce<D>> PairKernel<D> for F {
    fn cutoff(&self) -> f64 {
        PairForce::cutoff(self)
    }
    fn n_species(&self) -> usize {
        PairForce::n_species(self)
    }
    fn temperature(&self) -> Option<f64> {
        PairForce::temperature(self)
    }
    fn uses_velocity(&self) -> bool {
        F::USES_VELOCITY
    }
    fn spec(&self) -> ForceSpec {
        PairForce::spec(self)
    }
    fn pass(&self, input: PassInput<'_, D>, kind: Pass, measure: bool) -> Result<PairMeasure> {
        let boundary = input.boundary;
        on_box!(boundary, b => pass_in(self, b, input, kind, measure))
    }
    fn sweep(&self, input: PassInput<'_, D>, dt: f64, measure: bool) -> Result<PairMeasure> {
        let boundary = input.boundary;
        on_box!(boundary, b => sweep_in(self, b, input, dt, measure))
    }
    fn clone_kernel(&self) -> Box<dyn PairKernel<D>> {
        Box::new(self.clone())
    }
}
