//! A pair force together with the neighbour list that serves it.

use super::pair_loop::{fluctuation_dissipation_sweep, pair_forces, pass, PairMeasure};
use super::{PairContext, PairForce};
use crate::boundary::Boundary;
use crate::error::Result;
use crate::geometry::{Dim, Vect};
use crate::neighbours::VerletList;
use crate::system::Particles;

/// The interactions of a scene: a pair force, its neighbour list, and what the last
/// measured evaluation found.
#[derive(Clone, Debug)]
pub struct Interactions<D: Dim, F> {
    force: F,
    list: VerletList<D>,
    measure: PairMeasure,
}

impl<D: Dim, F: PairForce<D>> Interactions<D, F> {
    /// Interactions of `force` with a Verlet list of `skin` over a box of sides `lengths`.
    pub fn new(force: F, lengths: Vect<D>, skin: f64) -> Result<Self> {
        let list = VerletList::new(lengths, force.cutoff(), skin)?;
        Ok(Self {
            force,
            list,
            measure: PairMeasure::default(),
        })
    }

    /// The pair force.
    pub fn force(&self) -> &F {
        &self.force
    }

    /// The neighbour list.
    pub fn list(&self) -> &VerletList<D> {
        &self.list
    }

    /// Virial and energy of the last evaluation made with `measure = true`.
    pub fn measure(&self) -> &PairMeasure {
        &self.measure
    }

    /// The measure, for the bodies to add their virial to.
    pub(crate) fn measure_mut(&mut self) -> &mut PairMeasure {
        &mut self.measure
    }

    /// Rebuild the neighbour list if stale; may reorder `particles`. Integrators call this
    /// before filling any per-particle scratch array for the force evaluation.
    pub fn refresh<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        step: u64,
    ) -> Result<bool> {
        // particles added since the last build: their species must have coefficients
        if particles.len() != self.list.n_particles() {
            let n_species = self.force.n_species();
            if let Some(k) = particles
                .species
                .iter()
                .position(|&s| s as usize >= n_species)
            {
                return Err(crate::error::DpdError::UnknownSpecies {
                    index: particles.id[k] as usize,
                    species: particles.species[k] as usize,
                    n_species,
                });
            }
        }
        self.list.update(particles, boundary, step)
    }

    /// Overwrite the particles' forces with the pair forces in context `ctx` (which carries
    /// the step's noise). `velocities` replaces the particles' velocities in the dissipative
    /// term. With `measure` the virial and energy are recorded in [`Self::measure`].
    /// Fails with [`crate::DpdError::LengthMismatch`] if the list was not refreshed for these
    /// particles (or `velocities` has the wrong length).
    pub fn compute<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        velocities: Option<&[Vect<D>]>,
        boundary: &B,
        ctx: &PairContext,
        measure: bool,
    ) -> Result<()> {
        self.compute_pass::<B, { pass::ALL }>(particles, velocities, boundary, ctx, measure)
    }

    /// [`Self::compute`] with only the terms of `TERMS` (a set of [`pass`] bits). A pass with
    /// [`pass::ACCUMULATE`] adds to the forces, and to [`Self::measure`] when measuring.
    pub fn compute_pass<B: Boundary<D>, const TERMS: u8>(
        &mut self,
        particles: &mut Particles<D>,
        velocities: Option<&[Vect<D>]>,
        boundary: &B,
        ctx: &PairContext,
        measure: bool,
    ) -> Result<()> {
        let (list, force) = (&self.list, &self.force);
        if measure {
            let m = pair_forces::<D, B, F, true, TERMS>(
                particles, velocities, list, boundary, force, ctx,
            )?;
            if TERMS & pass::ACCUMULATE != 0 {
                self.measure.accumulate(&m);
            } else {
                self.measure = m;
            }
        } else {
            pair_forces::<D, B, F, false, TERMS>(
                particles, velocities, list, boundary, force, ctx,
            )?;
        }
        Ok(())
    }

    /// Shardlow's fluctuation-dissipation sweep over a step of `dt`
    /// ([`fluctuation_dissipation_sweep`]): updates the velocities in place. With `measure`
    /// it returns the impulses' virial divided by `dt` (zero otherwise), for the integrator to
    /// add to the step's measure once the forces are known.
    pub fn sweep<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        ctx: &PairContext,
        dt: f64,
        measure: bool,
    ) -> Result<PairMeasure> {
        let (list, force) = (&self.list, &self.force);
        if measure {
            fluctuation_dissipation_sweep::<D, B, F, true>(
                particles, list, boundary, force, ctx, dt,
            )
        } else {
            fluctuation_dissipation_sweep::<D, B, F, false>(
                particles, list, boundary, force, ctx, dt,
            )
        }
    }
}
