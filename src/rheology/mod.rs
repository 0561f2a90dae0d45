//! Rheology: what a sheared suspension measures, in the library so that another crate can
//! compose it.
//!
//! - [`RheologySampler`]: an observer that block-averages the temperature of the domain and of
//!   groups of species, the pressure tensor with every virial, the velocity profile, the
//!   bodies' temperatures and the radial distribution around the bodies.
//! - [`shear_viscosity`]: the Lees-Edwards estimator `eta = -<P_xy> / rate`;
//!   [`relative_viscosity`] and [`SharedReference`]: `eta_r = eta / eta_0` with propagated and
//!   correlated errors; [`hydrodynamic_radius`]: the dilute Einstein fit for `r_h`
//!   ([`hydrodynamic_radius_second_order`] with Batchelor's `phi^2` term).
//! - [`hasimoto_diffusion`] and [`stokes_einstein_radius`]: Stokes-Einstein with Hasimoto's
//!   periodic-box correction, both ways.
//! - Reference curves: [`einstein`] (`1 + 2 phi` in 2D, `1 + 2.5 phi` in 3D), [`batchelor`]
//!   (`1 + 2.5 phi + 6.2 phi^2`), [`de_kruif`] (hard spheres measured:
//!   `1 + 2.5 phi + 4 phi^2 + 42 phi^3`), [`krieger_dougherty`]
//!   (`(1 - phi/phi_m)^(-[eta] phi_m)`) and [`quemada`] (`(1 - phi/phi_m)^-2`).
//! - [`fraction_of`] and [`bodies_for_fraction`]: between a number of bodies and an area or
//!   volume fraction; [`exclusion_radius`]: the radius solvent keeps from a body (paper eq. 25).
//!
//! A sheared suspension of spring colloids that reports its relative viscosity (README, "Use
//! from another crate"), at a few hundred steps:
//!
//! ```
//! use dpd_core::prelude::*;
//! use dpd_core::rheology::{bodies_for_fraction, relative_viscosity};
//!
//! let rate = 0.1;
//! let eta = |n_bodies: usize| -> Result<Estimate> {
//!     let boundary = LeesEdwards::<D2>::steady(10.0, rate)?;
//!     let spec = SuspensionSpec { n_bodies, seed: 1, ..SuspensionSpec::new(SiteLayout::square(0.25)?) };
//!     let (mut particles, mut bodies) = spec.springs(&boundary)?;
//!     bodies.start_on_flow(&mut particles, &boundary);
//!     let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
//!         .bodies(bodies)
//!         .build()?;
//!     let sampler = sim.add(RheologySampler::new(10)?);
//!     sim.run(300)?;
//!     sim.operation(&sampler)?.shear_viscosity(rate, 5)
//! };
//! let n = bodies_for_fraction(2, 0.1, 0.38, 100.0)?;
//! let eta_r = relative_viscosity(eta(n)?, eta(0)?)?;
//! assert!(eta_r.mean.is_finite() && eta_r.stderr.is_some_and(|se| se > 0.0));
//! # Ok::<(), dpd_core::DpdError>(())
//! ```

mod curves;
mod sampler;
mod viscosity;

pub use curves::{
    DISK_PACKINGS, INTRINSIC_2D, INTRINSIC_3D, PackingCurve, PackingFit,
    SPHERE_RANDOM_CLOSE_PACKING, batchelor, de_kruif, einstein, fit_max_packing,
    hasimoto_diffusion, intrinsic_viscosity, krieger_dougherty, quemada, stokes_einstein_radius,
};
pub use sampler::{GroupSeries, RheologySampler};
pub use viscosity::{
    DilutePoint, HydrodynamicFit, SharedReference, bodies_for_fraction, fraction_of,
    hydrodynamic_radius, hydrodynamic_radius_second_order, relative_viscosity, shear_viscosity,
};

use crate::error::Result;
use crate::error::invalid;
use crate::geometry::Dim;
use crate::observe::{EXCLUSION_THRESHOLD, RadialDistribution};

/// The exclusion radius of a body from the radial distribution of solvent around its centre
/// (paper eq. 25, Fig. 4): the smallest `q` with `g(q) >= EXCLUSION_THRESHOLD` (0.01), the
/// lower edge of its bin. An error when `g` never reaches the threshold (a run too short to
/// see any solvent near the body).
pub fn exclusion_radius<D: Dim>(rdf: &RadialDistribution<D>) -> Result<f64> {
    rdf.exclusion_radius(EXCLUSION_THRESHOLD).ok_or_else(|| {
        invalid(
            "rdf",
            format!("{} samples", rdf.samples()),
            "g(q) never reaches the exclusion threshold 0.01: sample longer",
        )
    })
}
