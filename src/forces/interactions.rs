//! A pair force together with the neighbour list that serves it.

use super::PairContext;
use super::kernel::{PairKernel, Pass, PassInput};
use super::pair_loop::{PairMeasure as VirialEnergy, PassScratch};
use crate::boundary::{SimBox, on_box};
use crate::error::Result;
use crate::geometry::{Dim, Vect};
use crate::neighbours::VerletList;
use crate::parallel::Threads;
use crate::system::Particles;

/// The interactions of a scene: a pair force ([`PairKernel`]), its neighbour list, the scratch
/// of its passes, and what the last measured evaluation found.
#[derive(Clone, Debug)]
pub struct Interactions<D: Dim> {
    kernel: Box<dyn PairKernel<D>>,
    list: VerletList<D>,
    scratch: PassScratch<D>,
    measure: VirialEnergy,
    threads: Threads,
}

impl<D: Dim> Interactions<D> {
    /// Interactions of `kernel` with a Verlet list of `skin` for the box of `boundary` (the
    /// list checks at every use that it serves a box of the same size).
    pub fn new(kernel: Box<dyn PairKernel<D>>, boundary: &SimBox<D>, skin: f64) -> Result<Self> {
        let list = on_box!(boundary, b => VerletList::new(b, kernel.cutoff(), skin))?;
        Ok(Self {
            kernel,
            list,
            scratch: PassScratch::default(),
            measure: VirialEnergy::default(),
            threads: Threads::serial(),
        })
    }

    /// Let the neighbour list choose its skin at every build (see
    /// [`VerletList::set_auto_skin`]), or keep the one given to [`Self::new`].
    pub fn set_auto_skin(&mut self, auto: bool) {
        self.list.set_auto_skin(auto);
    }

    /// Run the passes on `threads` (the results do not depend on it).
    pub fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
    }

    /// The threads the passes run on.
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// The pair force.
    pub fn kernel(&self) -> &dyn PairKernel<D> {
        &*self.kernel
    }

    /// The neighbour list.
    pub fn list(&self) -> &VerletList<D> {
        &self.list
    }

    /// Bytes held by the list and the scratch of the passes.
    pub fn memory_bytes(&self) -> usize {
        self.list.memory_bytes() + self.scratch.memory_bytes()
    }

    /// Count each pair's virial and energy with weight `(w_i + w_j) / 2`, `w` indexed by
    /// particle id (empty: every pair whole); see [`PassScratch::set_measure_weights`].
    pub fn set_measure_weights(&mut self, weight_by_id: Vec<f64>) {
        self.scratch.set_measure_weights(weight_by_id);
    }

    /// Virial and energy of the last evaluation made with `measure = true`.
    pub fn measure(&self) -> &VirialEnergy {
        &self.measure
    }

    /// The measure, for the bodies to add their virial to (see
    /// [`crate::integrators::all_forces`], which hands it to [`crate::bodies::BodyHooks::add_forces`]).
    pub fn measure_mut(&mut self) -> &mut VirialEnergy {
        &mut self.measure
    }

    /// Rebuild the neighbour list if stale; may reorder `particles` (and wraps them into the
    /// box when it does). Integrators call this before filling any per-particle scratch array
    /// for the force evaluation.
    pub fn refresh(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        step: u64,
    ) -> Result<bool> {
        // particles added since the last build: their species must have coefficients
        if particles.len() != self.list.n_particles() {
            let n_species = self.kernel.n_species();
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
        let threads = self.threads;
        on_box!(boundary, b => self.list.update(particles, b, step, threads))
    }

    /// Rebuild the neighbour list as it was when `state` was taken, for `particles` in the
    /// storage order of that build (a restart; see [`VerletList::restore`]).
    pub fn restore_list(
        &mut self,
        particles: &Particles<D>,
        boundary: &SimBox<D>,
        state: &crate::neighbours::ListState<D>,
    ) -> Result<()> {
        let threads = self.threads;
        on_box!(boundary, b => self.list.restore(particles, b, state, threads))
    }

    /// The pass `pass` over the pairs in context `ctx` (which carries the step's noise):
    /// overwrites the particles' forces, or adds to them for a pass that
    /// [`Pass::accumulates`]. `velocities` replaces the particles' velocities in the
    /// dissipative term. With `measure` the virial and energy are recorded in
    /// [`Self::measure`] (added to it by an accumulating pass). Fails if the list was not
    /// refreshed for these particles (or `velocities` has the wrong length).
    pub fn compute(
        &mut self,
        particles: &mut Particles<D>,
        velocities: Option<&[Vect<D>]>,
        boundary: &SimBox<D>,
        ctx: &PairContext,
        pass: Pass,
        measure: bool,
    ) -> Result<()> {
        let input = PassInput {
            particles,
            velocities,
            list: &self.list,
            scratch: &mut self.scratch,
            boundary,
            ctx,
            threads: self.threads,
        };
        let m = self.kernel.pass(input, pass, measure)?;
        if measure {
            if pass.accumulates() {
                self.measure.accumulate(&m);
            } else {
                self.measure = m;
            }
        }
        Ok(())
    }

    /// Shardlow's fluctuation-dissipation sweep over a step of `dt`
    /// ([`super::pair_loop::fluctuation_dissipation_sweep`]): updates the velocities in
    /// place. With `measure` it returns the impulses' virial divided by `dt` (zero otherwise),
    /// for the integrator to add to the step's measure once the forces are known.
    pub fn sweep(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &SimBox<D>,
        ctx: &PairContext,
        dt: f64,
        measure: bool,
    ) -> Result<VirialEnergy> {
        let input = PassInput {
            particles,
            velocities: None,
            list: &self.list,
            scratch: &mut self.scratch,
            boundary,
            ctx,
            threads: self.threads,
        };
        self.kernel.sweep(input, dt, measure)
    }
}
