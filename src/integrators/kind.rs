//! The integrators by name: [`IntegratorKind`] reads and writes `velocity-verlet`,
//! `groot-warren[-LAMBDA]`, `dpd-vv`, `shardlow-s1`, each optionally with `+tethers[/N]`, and
//! builds the scheme it names.
//!
//! ```
//! use dpd_core::integrators::IntegratorKind;
//! let i: IntegratorKind = "shardlow-s1+tethers".parse()?;
//! assert_eq!(i.to_string(), "shardlow-s1+tethers");
//! assert!("leapfrog".parse::<IntegratorKind>().is_err());
//! # Ok::<(), dpd_core::DpdError>(())
//! ```

use super::{DpdVv, GrootWarren, Integrator, Shardlow, TetherSplit, VelocityVerlet};
use crate::error::invalid;
use crate::error::{DpdError, Result};
use crate::geometry::Dim;
use std::fmt::{self, Display};
use std::str::FromStr;

fn unknown(name: &'static str, value: &str, reason: &'static str) -> DpdError {
    invalid(name, format!("`{value}`"), reason)
}

/// Harmonic error allowed per tether substep, `(w h)^2 / 4`, when [`Tethers::Auto`] picks the
/// substep count ([`TetherSplit::substeps_for`]).
pub const TETHER_TOLERANCE: f64 = 1e-3;

/// A time-stepping scheme by name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// `velocity-verlet`: Groot-Warren with `lambda = 1/2`.
    VelocityVerlet,
    /// `groot-warren-LAMBDA` (plain `groot-warren`: `lambda = 0.65`, Groot and Warren's choice
    /// for `a = 25`).
    GrootWarren {
        /// The predictor's `lambda`.
        lambda: f64,
    },
    /// `dpd-vv`.
    DpdVv,
    /// `shardlow-s1`.
    Shardlow,
}

/// Tether substeps around a scheme ([`TetherSplit`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tethers {
    /// None (the tethers are forces like any other).
    Off,
    /// `+tethers`: the count that keeps the harmonic error below [`TETHER_TOLERANCE`].
    Auto,
    /// `+tethers/N`: `N` substeps.
    Substeps(u32),
}

/// An integrator by name: `velocity-verlet`, `groot-warren`, `groot-warren-LAMBDA`, `dpd-vv` or
/// `shardlow-s1`, optionally followed by `+tethers` or `+tethers/N`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorKind {
    /// The scheme.
    pub scheme: Scheme,
    /// Tether substeps around it.
    pub tethers: Tethers,
}

impl Default for IntegratorKind {
    fn default() -> Self {
        Self {
            scheme: Scheme::VelocityVerlet,
            tethers: Tethers::Off,
        }
    }
}

/// The names [`IntegratorKind`] reads.
pub const INTEGRATOR_NAMES: &str =
    "velocity-verlet | groot-warren[-LAMBDA] | dpd-vv | shardlow-s1, optionally +tethers[/N]";

impl FromStr for IntegratorKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        let (base, tethers) = match s.split_once('+') {
            None => (s, Tethers::Off),
            Some((b, "tethers")) => (b, Tethers::Auto),
            Some((b, t)) => match t.strip_prefix("tethers/").map(str::parse::<u32>) {
                Some(Ok(n)) if n > 0 => (b, Tethers::Substeps(n)),
                _ => {
                    return Err(unknown(
                        "integrator",
                        s,
                        "the suffix must be +tethers or +tethers/N with N >= 1",
                    ));
                }
            },
        };
        let scheme = match base {
            "velocity-verlet" => Scheme::VelocityVerlet,
            "groot-warren" => Scheme::GrootWarren { lambda: 0.65 },
            "dpd-vv" => Scheme::DpdVv,
            "shardlow-s1" => Scheme::Shardlow,
            other => match other.strip_prefix("groot-warren-").map(str::parse::<f64>) {
                Some(Ok(lambda)) if lambda.is_finite() => Scheme::GrootWarren { lambda },
                _ => {
                    return Err(unknown(
                        "integrator",
                        s,
                        "unknown integrator (velocity-verlet | groot-warren[-LAMBDA] | dpd-vv | shardlow-s1, optionally +tethers[/N])",
                    ));
                }
            },
        };
        Ok(Self { scheme, tethers })
    }
}

impl Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = match self.scheme {
            Scheme::VelocityVerlet => "velocity-verlet".to_string(),
            Scheme::GrootWarren { lambda } => format!("groot-warren-{lambda}"),
            Scheme::DpdVv => "dpd-vv".into(),
            Scheme::Shardlow => "shardlow-s1".into(),
        };
        let tethers = match self.tethers {
            Tethers::Off => String::new(),
            Tethers::Auto => "+tethers".into(),
            Tethers::Substeps(n) => format!("+tethers/{n}"),
        };
        // `pad`, so that widths and alignment apply (`{:<24}` in tables)
        f.pad(&format!("{scheme}{tethers}"))
    }
}

impl IntegratorKind {
    /// The integrator, for tethers of `stiffness` between constituents of mass `mass` at time
    /// step `dt` (which [`Tethers::Auto`] needs to pick the substeps).
    pub fn build<D: Dim>(
        &self,
        stiffness: f64,
        mass: f64,
        dt: f64,
    ) -> Result<Box<dyn Integrator<D>>> {
        let substeps = match self.tethers {
            Tethers::Off => None,
            Tethers::Auto => Some(TetherSplit::<()>::substeps_for(
                stiffness,
                mass,
                dt,
                TETHER_TOLERANCE,
            )?),
            Tethers::Substeps(n) => Some(n),
        };
        fn boxed<D: Dim, I: Integrator<D> + Clone + 'static>(
            inner: I,
            substeps: Option<u32>,
        ) -> Result<Box<dyn Integrator<D>>> {
            Ok(match substeps {
                None => Box::new(inner),
                Some(n) => Box::new(TetherSplit::new(inner, n)?),
            })
        }
        match self.scheme {
            Scheme::VelocityVerlet => boxed(VelocityVerlet, substeps),
            Scheme::GrootWarren { lambda } => boxed(GrootWarren::new(lambda)?, substeps),
            Scheme::DpdVv => boxed(DpdVv::new(), substeps),
            Scheme::Shardlow => boxed(Shardlow::new(), substeps),
        }
    }
}

crate::serde_by_name!(IntegratorKind);
