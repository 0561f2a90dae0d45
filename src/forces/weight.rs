//! Weight functions of the dissipative and random forces (paper eqs. 9, 11, 12).
//!
//! A weight function gives `w_R(r)`; the dissipative weight is `w_D = w_R^2` by construction
//! (eq. 9), so fluctuation-dissipation cannot be broken by a mismatched pair of functions. The
//! conservative weight is always `w_C = 1 - r/r_c` (eq. 11). All are written in terms of
//! `x = 1 - r/r_c`, which the pair loop computes once.
//!
//! The generalised weight `w_D = x^s` (eq. 12) has specialised types for the common exponents, so
//! that the pair loop never calls `powf`: [`WeightS2`] (`s = 2`, the standard choice), [`WeightS1`]
//! and [`WeightSHalf`] (`s = 1/2`, the paper's). [`WeightGeneral`] covers any other `s` with `powf`.

use crate::error::{DpdError, Result, positive};
use std::fmt::{self, Debug, Display};
use std::str::FromStr;

/// `w_R` as a function of `x = 1 - r/r_c`, with `w_D = w_R^2` (eq. 9).
pub trait WeightFunction: Copy + Debug + Send + Sync + 'static {
    /// The exponent `s` of `w_D = (1 - r/r_c)^s` (eq. 12).
    fn s(&self) -> f64;
    /// Random-force weight `w_R = x^(s/2)` for `x = 1 - r/r_c` in `(0, 1]`.
    fn w_r(&self, x: f64) -> f64;
    /// Dissipative weight `w_D = w_R^2` (eq. 9).
    #[inline(always)]
    fn w_d(&self, x: f64) -> f64 {
        let w = self.w_r(x);
        w * w
    }
}

/// `s = 2`: `w_R = 1 - r/r_c`, the standard (Groot-Warren, LAMMPS `pair_style dpd`) choice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WeightS2;

/// `s = 1`: `w_R = (1 - r/r_c)^(1/2)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WeightS1;

/// `s = 1/2`: `w_R = (1 - r/r_c)^(1/4)`, the paper's choice (two square roots, no `powf`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WeightSHalf;

/// Any `s > 0`: `w_R = (1 - r/r_c)^(s/2)` through `powf`. Slower; prefer a specialised type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightGeneral {
    half_s: f64,
}

impl WeightGeneral {
    /// Weight with exponent `s` (finite, `> 0`).
    pub fn new(s: f64) -> Result<Self> {
        Ok(Self {
            half_s: 0.5 * positive("s", s)?,
        })
    }
}

impl WeightFunction for WeightS2 {
    fn s(&self) -> f64 {
        2.0
    }
    #[inline(always)]
    fn w_r(&self, x: f64) -> f64 {
        x
    }
}

impl WeightFunction for WeightS1 {
    fn s(&self) -> f64 {
        1.0
    }
    #[inline(always)]
    fn w_r(&self, x: f64) -> f64 {
        x.sqrt()
    }
    #[inline(always)]
    fn w_d(&self, x: f64) -> f64 {
        x
    }
}

impl WeightFunction for WeightSHalf {
    fn s(&self) -> f64 {
        0.5
    }
    #[inline(always)]
    fn w_r(&self, x: f64) -> f64 {
        x.sqrt().sqrt()
    }
    #[inline(always)]
    fn w_d(&self, x: f64) -> f64 {
        x.sqrt()
    }
}

impl WeightFunction for WeightGeneral {
    fn s(&self) -> f64 {
        2.0 * self.half_s
    }
    #[inline(always)]
    fn w_r(&self, x: f64) -> f64 {
        x.powf(self.half_s)
    }
}

/// The weight exponent `s` of `w_D = (1 - r/r_c)^s` (eq. 12) by name: `2`, `1`, `1/2` (or
/// `0.5`), which [`super::DpdSpec::kernel`] compiles to specialised weights, or any
/// other positive number (the general weight).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WeightKind {
    /// `s = 2` (the standard DPD weight).
    S2,
    /// `s = 1`.
    S1,
    /// `s = 1/2` (the paper's).
    SHalf,
    /// Any other exponent.
    General(f64),
}

impl WeightKind {
    /// The weight of exponent `s` (finite, `> 0`).
    pub fn from_exponent(s: f64) -> Result<Self> {
        crate::error::positive("s", s)?;
        Ok(if s == 2.0 {
            WeightKind::S2
        } else if s == 1.0 {
            WeightKind::S1
        } else if s == 0.5 {
            WeightKind::SHalf
        } else {
            WeightKind::General(s)
        })
    }

    /// The exponent `s`.
    pub fn exponent(&self) -> f64 {
        match *self {
            WeightKind::S2 => 2.0,
            WeightKind::S1 => 1.0,
            WeightKind::SHalf => 0.5,
            WeightKind::General(s) => s,
        }
    }
}

impl FromStr for WeightKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        if s == "1/2" {
            return Ok(WeightKind::SHalf);
        }
        match s.parse::<f64>() {
            Ok(x) => Self::from_exponent(x),
            Err(_) => Err(crate::DpdError::InvalidParameter {
                name: "s",
                value: format!("`{s}`"),
                reason: "the weight exponent must be a positive number (2, 1, 1/2, ...)",
            }),
        }
    }
}

impl Display for WeightKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WeightKind::SHalf => write!(f, "1/2"),
            w => write!(f, "{}", w.exponent()),
        }
    }
}

crate::serde_by_name!(WeightKind);
