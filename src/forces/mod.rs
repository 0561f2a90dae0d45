//! Pair forces: weight functions, the DPD terms, per-species coefficients, and the one pair loop.
//!
//! A pair force is a small value type implementing [`PairForce`]: given one pair's separation and
//! relative velocity it returns magnitudes along `r_ij`. Everything about *which* pairs, minimum
//! images, Newton's third law and the virial lives in [`pair_loop`], once.

pub mod coefficients;
pub mod dpd;
pub mod interactions;
pub mod kernel;
pub mod pair_loop;
pub mod terms;
pub mod weight;

pub use coefficients::{Coefficients, MAX_SPECIES, OneSpecies, PairCoefficients, SpeciesTable};
pub use dpd::{
    CoefficientSpec, Dpd, DpdParams, DpdRadial, DpdSpec, ForceSpec, PaperDpd, StandardDpd,
};
pub use interactions::Interactions;
pub use kernel::{IntoKernel, PairKernel, Pass, PassInput};
pub use pair_loop::{PairMeasure as VirialEnergy, PassScratch, pass};
pub use terms::{Conservative, Dissipative, Off, PairGeometry, PairTerm, RandomTerm};
pub use weight::{WeightFunction, WeightGeneral, WeightS1, WeightS2, WeightSHalf};

use crate::geometry::{Dim, Vect};
use crate::noise::{PairNoise, StepNoise};
use std::fmt::Debug;

/// Per-step inputs of a pair force that do not depend on the pair.
#[derive(Clone, Copy, Debug)]
pub struct PairContext {
    /// The pair noise of this step.
    pub noise: StepNoise,
    /// `1 / sqrt(dt)`.
    pub inv_sqrt_dt: f64,
}

impl PairContext {
    /// The context of time step `step` of length `dt` with noise source `noise`.
    pub fn new(noise: PairNoise, step: u64, dt: f64) -> Self {
        Self {
            noise: noise.at_step(step),
            inv_sqrt_dt: 1.0 / dt.sqrt(),
        }
    }
}

/// Identity of the two particles of a pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairIds {
    /// Species of `i`.
    pub species_i: u16,
    /// Species of `j`.
    pub species_j: u16,
    /// Id of `i` (keys the noise).
    pub id_i: u32,
    /// Id of `j`.
    pub id_j: u32,
}

/// The force on `i` from `j` of one pair, split by term, each as a factor of `r_ij`
/// (`F_ij = factor * r_ij`, so no normalisation of `e_ij` is needed), and the pair's
/// conservative potential energy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairValue {
    /// Conservative part, factor of `r_ij`.
    pub conservative: f64,
    /// Dissipative part, factor of `r_ij`.
    pub dissipative: f64,
    /// Random part, factor of `r_ij`.
    pub random: f64,
    /// Conservative potential energy `a r_c x^2 / 2` of the pair.
    pub energy: f64,
}

impl PairValue {
    /// Total factor of `r_ij` (eq. 3 for one pair).
    #[inline(always)]
    pub fn total(&self) -> f64 {
        self.conservative + self.dissipative + self.random
    }
}

/// The fluctuation-dissipation part of one pair at its distance, as Shardlow's splitting needs
/// it: `F_D + F_R = (-gamma_wd (e_ij . v_ij) + sigma_wr theta_ij / sqrt(dt)) e_ij` (eqs. 5-6).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluctuationDissipation {
    /// `gamma w_D(r)`.
    pub gamma_wd: f64,
    /// `sigma w_R(r)`.
    pub sigma_wr: f64,
}

/// A central pair force with finite range.
///
/// Evaluation is split in two: [`PairForce::radial`] computes what depends only on the distance
/// (square roots, weights) and [`PairForce::evaluate`] the rest. The pair loop runs `radial`
/// over a whole batch of pairs first, a pass without memory dependences in which the
/// long-latency square roots of many pairs overlap (and vectorise).
pub trait PairForce<D: Dim>: Clone + Debug + Send + Sync + 'static {
    /// Distance-only quantities of one pair.
    type Radial: Copy + Default + Debug;
    /// True when the force depends on velocities (a thermostat is present).
    const USES_VELOCITY: bool;
    /// Interaction range `r_c`.
    fn cutoff(&self) -> f64;
    /// Largest species index plus one that this force has coefficients for.
    fn n_species(&self) -> usize;
    /// The thermostat's temperature `kBT = sigma^2 / (2 gamma)` (eq. 10), `None` without one.
    fn temperature(&self) -> Option<f64>;
    /// Distance-only part for a pair at squared distance `0 < r2 < cutoff^2`.
    fn radial(&self, r2: f64) -> Self::Radial;
    /// Force on `i` from `j`, given the pair's [`Self::radial`], separation `d = r_i - r_j`
    /// (minimum image) and relative velocity `dv = v_i - v_j` (with the boundary's velocity
    /// shift).
    fn evaluate(
        &self,
        radial: Self::Radial,
        d: Vect<D>,
        dv: Vect<D>,
        ids: PairIds,
        ctx: &PairContext,
    ) -> PairValue;
    /// The pair's dissipative and random amplitudes at the distance of `radial`, for
    /// integrators that treat the thermostat apart from the conservative force (zeros for a
    /// force without one).
    fn fluctuation_dissipation(&self, radial: Self::Radial, ids: PairIds)
    -> FluctuationDissipation;
    /// The force as data, for checkpoints and the comparison a restart makes. The default
    /// names the type: a checkpoint of a force written outside the crate continues only in a
    /// simulation built with that force ([`crate::simulation::Simulation::continue_from`]).
    fn spec(&self) -> ForceSpec {
        ForceSpec::Custom {
            name: std::any::type_name::<Self>().into(),
        }
    }
}
