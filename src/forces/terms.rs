//! The three DPD pair terms as separate types (paper eqs. 4-6), and [`Off`] for a term a scene
//! does not have.
//!
//! Each term turns the pair geometry into a scalar magnitude along `e_ij`. A term is switched off
//! by its type, not by a runtime flag: [`PairTerm::ACTIVE`] is a constant, so with `Off` the
//! compiler removes the term and everything only it needs (the noise hash for `RandomTerm`, the
//! velocity projection for `Dissipative`).

use super::coefficients::PairCoefficients;
use std::fmt::Debug;

/// What a pair term may use, computed once per pair by the force.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairGeometry {
    /// `x = 1 - r/r_c`, which is also `w_C` (eq. 11).
    pub x: f64,
    /// `w_R(r)` (eq. 12); `w_D = w_R^2`.
    pub w_r: f64,
    /// `e_ij . v_ij`.
    pub ev: f64,
    /// `theta_ij` (eqs. 7-8), unit variance.
    pub theta: f64,
    /// `1 / sqrt(dt)`, which turns the white noise into a force.
    pub inv_sqrt_dt: f64,
}

/// One term of the pair force: a magnitude along `e_ij`.
pub trait PairTerm: Copy + Debug + Default + Send + Sync + 'static {
    /// `false` for [`Off`]: the term is never evaluated.
    const ACTIVE: bool;
    /// Magnitude of the term along `e_ij`.
    fn magnitude(&self, c: &PairCoefficients, g: &PairGeometry) -> f64;
}

/// Conservative repulsion `F_C = a_ij w_C e_ij` (eq. 4), `w_C = 1 - r/r_c` (eq. 11).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Conservative;

/// Dissipation `F_D = -gamma w_D (e_ij . v_ij) e_ij` (eq. 5), `w_D = w_R^2` (eq. 9).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dissipative;

/// Noise `F_R = sigma w_R theta_ij e_ij / sqrt(dt)` (eq. 6 in discrete time).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RandomTerm;

/// A term the scene lacks; costs nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Off;

impl PairTerm for Conservative {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn magnitude(&self, c: &PairCoefficients, g: &PairGeometry) -> f64 {
        c.a * g.x
    }
}

impl PairTerm for Dissipative {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn magnitude(&self, c: &PairCoefficients, g: &PairGeometry) -> f64 {
        -c.gamma * g.w_r * g.w_r * g.ev
    }
}

impl PairTerm for RandomTerm {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn magnitude(&self, c: &PairCoefficients, g: &PairGeometry) -> f64 {
        c.sigma * g.w_r * g.theta * g.inv_sqrt_dt
    }
}

impl PairTerm for Off {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn magnitude(&self, _c: &PairCoefficients, _g: &PairGeometry) -> f64 {
        0.0
    }
}
