//! The integrators the comparison examples run, by name, and the dispatch from a runtime
//! choice to a statically composed integrator.

/// The integrators compared by `accuracy_vs_cost` and `stability_map`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    VelocityVerlet,
    GrootWarren,
    DpdVv,
    Shardlow,
    VelocityVerletTethers,
    ShardlowTethers,
}

/// Every scheme; the last two differ from their inner scheme only when there are tethers.
pub const ALL: [Scheme; 6] = [
    Scheme::VelocityVerlet,
    Scheme::GrootWarren,
    Scheme::DpdVv,
    Scheme::Shardlow,
    Scheme::VelocityVerletTethers,
    Scheme::ShardlowTethers,
];

/// The schemes that differ on a scene without tethers.
pub const WITHOUT_TETHERS: [Scheme; 4] = [
    Scheme::VelocityVerlet,
    Scheme::GrootWarren,
    Scheme::DpdVv,
    Scheme::Shardlow,
];

/// Harmonic error allowed per tether substep, `(w h)^2 / 4` (it picks the substep count).
pub const TETHER_TOLERANCE: f64 = 1e-3;

impl Scheme {
    pub fn name(self) -> &'static str {
        match self {
            Scheme::VelocityVerlet => "velocity-verlet",
            Scheme::GrootWarren => "groot-warren-0.65",
            Scheme::DpdVv => "dpd-vv",
            Scheme::Shardlow => "shardlow-s1",
            Scheme::VelocityVerletTethers => "velocity-verlet+tethers",
            Scheme::ShardlowTethers => "shardlow-s1+tethers",
        }
    }
}

/// `with_integrator!(scheme, D, dt, stiffness, |i| body)`: evaluate `body` (a
/// `dpd_core::Result`) with `i` bound to the integrator of `scheme` in dimension `D`; the tether
/// variants take the substeps that keep the harmonic error of tethers of `stiffness` (unit
/// mass) at `dt` below [`TETHER_TOLERANCE`].
#[allow(unused_macros)]
macro_rules! with_integrator {
    ($scheme:expr, $d:ty, $dt:expr, $stiffness:expr, |$i:ident| $body:expr) => {{
        use dpd_core::prelude::{DpdVv, GrootWarren, Shardlow, TetherSplit};
        use $crate::common::schemes::{Scheme, TETHER_TOLERANCE};
        let substeps = || TetherSplit::<()>::substeps_for($stiffness, 1.0, $dt, TETHER_TOLERANCE);
        match $scheme {
            Scheme::VelocityVerlet => {
                let $i = GrootWarren::velocity_verlet();
                $body
            }
            Scheme::GrootWarren => match GrootWarren::new(0.65) {
                Ok($i) => $body,
                Err(e) => Err(e),
            },
            Scheme::DpdVv => {
                let $i = DpdVv::new();
                $body
            }
            Scheme::Shardlow => {
                let $i = Shardlow::new();
                $body
            }
            Scheme::VelocityVerletTethers => {
                match substeps().and_then(|n| TetherSplit::new(GrootWarren::velocity_verlet(), n)) {
                    Ok($i) => $body,
                    Err(e) => Err(e),
                }
            }
            Scheme::ShardlowTethers => {
                match substeps().and_then(|n| TetherSplit::new(Shardlow::new(), n)) {
                    Ok($i) => $body,
                    Err(e) => Err(e),
                }
            }
        }
    }};
}
#[allow(unused_imports)]
pub(crate) use with_integrator;
