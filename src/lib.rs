//! # dpd-core
//!
//! Dissipative Particle Dynamics (DPD) with suspended solid bodies, in 2D and 3D, after
//! Mai-Duy, Phan-Thien, Khoo and Tran-Cong, *Modelling of solid bodies in dissipative particle
//! dynamics* (equation numbers in the docs refer to that paper).
//!
//! The crate is layered; each layer uses only those above it:
//!
//! | module | holds |
//! |---|---|
//! | [`simd`] | vector instructions chosen at run time (AVX-512, AVX2, portable), same bits on every path |
//! | [`geometry`] | `Dim`, `D2`, `D3`: one source for both dimensions over glam's f64 vectors |
//! | [`boundary`] | the `Boundary` trait, the `Periodic` box, `LeesEdwards` sliding images, `SimBox` (either, chosen at run time) |
//! | [`neighbours`] | cell grid and half Verlet list with skin, particle reordering by cell |
//! | [`noise`] | stateless symmetric pair noise keyed by (seed, step, ids) |
//! | [`forces`] | weight functions, DPD terms, coefficient tables, the one pair loop; `PairKernel`, a force behind one dispatch per pass |
//! | [`bodies`] | rotations per dimension, site layouts, best rigid fit, `Rotor`; the `BodyHooks` trait, `SpringColloid`, `FrozenColloid`, suspensions |
//! | [`integrators`] | the `Integrator` trait and its step helpers; velocity Verlet, Groot-Warren, DPD-VV, Shardlow S1, sub-stepped tethers |
//! | [`system`] | particle storage (structure of arrays) |
//! | [`simulation`] | the one `Simulation` type, its builder, the run loop, operations and their triggers, checkpoints and restarts |
//! | [`observe`] | temperatures (whole and by species), pressure tensor, momentum, velocity profile, RDF, diffusion, Green-Kubo, block averages |
//! | [`rheology`] | the sampler of a sheared run, `eta = -<P_xy> / rate`, relative viscosities with propagated errors, the dilute fit of the hydrodynamic radius, reference curves |
//! | [`io`] | the checkpoint container and `serde` state (postcard, CRC-32, atomic writes); GSD and extended XYZ trajectories; a CSV thermo log; the output plan of a run |
//! | [`scene`] | a whole run as data, validated, read from TOML; its report as JSON |
//! | [`study`] | the paper's studies (Figs. 3-6) and independent runs spread over threads and MPI ranks |
//! | [`parallel`] | threads (rayon, feature `parallel`) whose results do not depend on the thread count |
//! | [`distributed`] | domain decomposition over MPI ranks (feature `mpi`): rank grids, halos, migration, Lees-Edwards across ranks |
//!
//! The simulation's box, force, integrator and bodies are chosen at run time and dispatched
//! once per pass over the particles, never per pair; inside, the pair loop is compiled for
//! each weight and set of terms, so a scene without a conservative force or at zero
//! temperature runs a loop without those terms. `docs/ARCHITECTURE.md` tells who may use whom
//! and how to add a force, an integrator, a body or an operation.
//!
//! ```
//! use dpd_core::prelude::*;
//!
//! // the paper's 2D fluid: 10 x 10, n = 4, a = 18.75, sigma = 3, kBT = 1, s = 1/2
//! let boundary = Periodic::<D2>::cube(10.0)?;
//! let particles = Particles::random_fluid(&boundary, 400, 1.0, 1.0, 42)?;
//! let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?)
//!     .dt(0.01)
//!     .seed(7)
//!     .build()?;
//! let mut kbt = BlockAverage::new();
//! sim.run(200)?;
//! for _ in 0..10 {
//!     sim.run(10)?;
//!     kbt.push(kinetic_temperature(sim.particles(), sim.boundary()));
//! }
//! assert!((kbt.estimate(5).mean - 1.0).abs() < 0.2);
//! # Ok::<(), dpd_core::DpdError>(())
//! ```

#![deny(missing_docs)]
#![warn(clippy::unwrap_used)]

pub mod bodies;
pub mod boundary;
pub mod distributed;
pub mod error;
pub mod forces;
pub mod geometry;
pub mod integrators;
pub mod io;
pub mod neighbours;
pub mod noise;
pub mod observe;
pub mod parallel;
pub mod rheology;
pub mod scene;
pub mod simd;
pub mod simulation;
pub mod study;
pub mod system;

pub use error::{DpdError, Result};

/// Serde through the names of `FromStr` and `Display`, so that a scene file says
/// `integrator = "shardlow-s1+tethers"`.
macro_rules! serde_by_name {
    ($($t:ty),*) => {$(
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<De: serde::Deserializer<'de>>(d: De) -> std::result::Result<Self, De::Error> {
                let text = String::deserialize(d)?;
                text.parse().map_err(|e: $crate::DpdError| serde::de::Error::custom(e))
            }
        }
    )*};
}
pub(crate) use serde_by_name;

/// The [`simulation::Operation::save`] and [`simulation::Operation::load`] of an operation
/// whose whole value is its state (a `serde` type).
macro_rules! whole_state {
    () => {
        fn save(&self) -> $crate::Result<Option<Vec<u8>>> {
            $crate::io::encode(self).map(Some)
        }
        fn load(&mut self, bytes: &[u8], _step: u64) -> $crate::Result<()> {
            *self = $crate::io::decode(bytes, "operation")?;
            Ok(())
        }
    };
}
pub(crate) use whole_state;

/// The [`simulation::Operation`] of an observer that takes a sample through its own
/// `observe(snapshot)` every `interval` steps (an expression of the observer `$s`), saved
/// whole in checkpoints ([`whole_state`]); `reads_no_virial` for one that reads neither the
/// virial nor the energy, so that its steps skip measuring them.
macro_rules! sampler_operation {
    ($ty:ty, $kind:literal, |$s:ident| $interval:expr $(, $no_virial:ident)?) => {
        impl<D: $crate::geometry::Dim> $crate::simulation::Operation<D> for $ty {
            fn trigger(&self) -> $crate::simulation::Trigger {
                let $s = self;
                $crate::simulation::Trigger::every($interval)
            }
            fn kind(&self) -> &'static str {
                $kind
            }
            $(
                fn needs_virial(&self) -> bool {
                    let $no_virial = false;
                    $no_virial
                }
            )?
            $crate::whole_state!();
            fn act(
                &mut self,
                s: &$crate::simulation::Snapshot<'_, D>,
            ) -> $crate::Result<$crate::simulation::Flow> {
                self.observe(s)?;
                Ok($crate::simulation::Flow::Continue)
            }
        }
    };
}
pub(crate) use sampler_operation;

/// The names most programs need.
pub mod prelude {
    pub use crate::bodies::{
        Bodies, Body, BodyHooks, BodyModel, FrozenColloid, FrozenColloidSpec, FrozenColloids,
        LayoutKind, NoBodies, SiteLayout, SitePolicy, SpringColloid, SpringColloidSpec,
        SpringColloids, SuspensionSpec,
    };
    pub use crate::boundary::{Boundary, LeesEdwards, Periodic, ShearProtocol, SimBox};
    pub use crate::error::{DpdError, Result};
    pub use crate::forces::{
        Conservative, Dissipative, Dpd, DpdParams, DpdSpec, Off, OneSpecies, PairCoefficients,
        PairForce, PaperDpd, RandomTerm, SpeciesTable, StandardDpd, VirialEnergy, WeightGeneral,
        WeightS1, WeightS2, WeightSHalf,
    };
    pub use crate::geometry::{D2, D3, Dim, Vector};
    pub use crate::integrators::{
        DpdVv, GrootWarren, Integrator, IntegratorKind, Shardlow, TetherSplit, VelocityVerlet,
    };
    pub use crate::observe::{
        BlockAverage, EXCLUSION_THRESHOLD, Estimate, RadialDistribution, kinetic_temperature,
        kinetic_temperature_of, kinetic_temperature_where, pressure, pressure_tensor,
        total_momentum,
    };
    pub use crate::rheology::{RheologySampler, relative_viscosity, shear_viscosity};
    pub use crate::simulation::{Operation, Simulation, SimulationBuilder, Snapshot, Trigger};
    pub use crate::system::Particles;
}

/// The README's code examples, compiled and run as doc tests so that they stay true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The code examples of `docs/library.md` (moved there from the README), doc tests too.
#[cfg(doctest)]
#[doc = include_str!("../docs/library.md")]
pub struct LibraryDoctests;
