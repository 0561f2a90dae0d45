//! Observables: small functions and types that read a state and return a number.
//!
//! Temperatures and the kinetic stress use *peculiar* velocities: relative to the boundary's
//! streaming profile and to the centre-of-mass velocity.
//!
//! [`RadialDistribution`] measures `g(q)` around body centres (paper eq. 25) and among fluid
//! particles, with per-bin error bars. [`StressAutocorrelation`] (Green-Kubo) and
//! [`OscillatoryShear`] (`G'`, `G''`) measure the viscosity without steady shear.
//! [`CentreDiffusion`] measures the bodies' self-diffusion (for Peclet numbers) and
//! [`LeakCheck`] whether a body's shell keeps the solvent out; [`BodyPairs`] how bodies meet
//! (their centres' `g(r)`, closest approach, and the stress of the forces between them).

mod block;
mod diffusion;
mod leaks;
mod pairs;
mod profile;
mod rdf;
mod rdf_cells;
mod springs;
pub(crate) mod thermo;
mod viscosity;

pub use block::{BlockAverage, Estimate};
pub use diffusion::CentreDiffusion;
pub use leaks::{LEAK_DEPTH, LeakCheck};
pub use pairs::{BodyPairs, BodyPairsReport};
pub use profile::{LinearFit, VelocityProfile};
pub use rdf::{
    DEFAULT_DQ, EXCLUSION_THRESHOLD, RadialDistribution, rdf_l2_difference, shell_volume,
};
pub use springs::SpringForces;
pub use thermo::{
    kinetic_energy, kinetic_temperature, kinetic_temperature_of, kinetic_temperature_where,
    pressure, pressure_tensor, total_energy, total_momentum,
};
pub use viscosity::{MAX_LAGS, OscillatoryShear, StressAutocorrelation, StressComponents};
