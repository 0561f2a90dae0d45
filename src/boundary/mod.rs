//! Boundary conditions: how positions wrap and how a pair's separation is imaged.
//!
//! Every user of pair geometry (forces, the virial, tethers, neighbour lists) goes through one
//! [`Boundary`] value, so the imaging rule exists exactly once. A boundary whose images move
//! (Lees-Edwards) also returns the velocity shift that goes with an image, so the dissipative force
//! sees the right relative velocity; [`Periodic`] returns zero and says so through
//! [`Boundary::SHEARED`], which lets the compiler drop the shift entirely.

mod lees_edwards;
mod periodic;

pub use lees_edwards::{LeesEdwards, ShearProtocol};
pub use periodic::Periodic;

use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Dim, Vect, Vector};
use std::fmt::{self, Debug, Display};
use std::str::FromStr;

/// The side lengths of a rectangular box and the checks every box needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Extent<D: Dim> {
    pub(crate) lengths: Vect<D>,
    pub(crate) half: Vect<D>,
}

impl<D: Dim> Extent<D> {
    pub(crate) fn new(lengths: Vect<D>) -> Result<Self> {
        for axis in 0..D::D {
            positive("box length", lengths.get(axis))?;
        }
        Ok(Self {
            lengths,
            half: lengths * 0.5,
        })
    }

    pub(crate) fn contains(&self, r: Vect<D>) -> bool {
        (0..D::D).all(|a| {
            let x = r.get(a);
            x.is_finite() && x >= 0.0 && x < self.lengths.get(a)
        })
    }

    pub(crate) fn check_range(&self, range: f64) -> Result<()> {
        for axis in 0..D::D {
            let length = self.lengths.get(axis);
            if length < 2.0 * range {
                return Err(DpdError::BoxTooSmall {
                    axis,
                    length,
                    required: 2.0 * range,
                });
            }
        }
        Ok(())
    }
}

/// A simulation box with its imaging rule.
pub trait Boundary<D: Dim>: Clone + Debug + Send + Sync + 'static {
    /// `true` when images move relative to the box (a velocity shift accompanies wrapping and
    /// minimum imaging). `false` lets generic code skip the shift at compile time.
    const SHEARED: bool;

    /// Side lengths of the box.
    fn lengths(&self) -> Vect<D>;

    /// Area (2D) or volume (3D) of the box.
    fn volume(&self) -> f64;

    /// Bring `r` back into the primary box `[0, L)`. Returns the velocity shift the particle picks
    /// up by crossing a face (zero unless [`Self::SHEARED`]); the caller adds it to every velocity
    /// it keeps for that particle.
    fn wrap(&self, r: &mut Vect<D>) -> Vect<D>;

    /// Minimum image of `d = r_i - r_j` for two particles in the primary box. Returns the imaged
    /// separation and the shift to add to `v_i - v_j` (zero unless [`Self::SHEARED`]).
    fn minimum_image(&self, d: Vect<D>) -> (Vect<D>, Vect<D>);

    /// Advance the boundary's own clock by `dt` (moves Lees-Edwards images; no-op if periodic).
    fn advance(&mut self, dt: f64);

    /// Velocity of the imposed streaming profile at `r` (zero unless sheared); temperatures and
    /// the kinetic stress use velocities relative to it.
    fn streaming_velocity(&self, r: Vect<D>) -> Vect<D>;

    /// True when `r` is finite and inside `[0, L)` on every axis.
    fn contains(&self, r: Vect<D>) -> bool;

    /// Check that minimum imaging is unambiguous for interactions of range `range`
    /// (every side at least `2 range`).
    fn check_range(&self, range: f64) -> Result<()>;

    /// Offset along x of the periodic image across the upper y face (Lees-Edwards `delta`,
    /// represented in `[-L_x/2, L_x/2)`); zero for a periodic box. The neighbour grid shifts
    /// its stencil across the y faces by it.
    fn image_offset(&self) -> f64 {
        0.0
    }

    /// Velocity along x of the periodic image across the upper y face relative to the box
    /// (Lees-Edwards `U = shear rate L_y`); zero for a periodic box.
    fn image_velocity(&self) -> f64 {
        0.0
    }

    /// Accumulated shear strain `gamma(t)` (zero for a periodic box): the streaming flow has
    /// moved a particle at height `y` by `gamma (y - L_y / 2)` along x since time 0.
    fn strain(&self) -> f64 {
        0.0
    }

    /// Whether this box's images move ([`Self::SHEARED`] for a box type that knows it at
    /// compile time; [`SimBox`] says it of its value).
    fn sheared(&self) -> bool {
        Self::SHEARED
    }
}

/// The box of a [`crate::simulation::Simulation`], chosen at run time: periodic or
/// Lees-Edwards. Everything but the pair loop and the neighbour list takes it as it is (a
/// `match` per call); those two take the box inside, so that their per-pair code is compiled
/// for each box type and a periodic run never pays for the sliding images.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", rename_all = "kebab-case")]
pub enum SimBox<D: Dim> {
    /// A periodic box.
    Periodic(Periodic<D>),
    /// A Lees-Edwards box (steady or oscillatory shear along x, gradient along y).
    LeesEdwards(LeesEdwards<D>),
}

impl<D: Dim> From<Periodic<D>> for SimBox<D> {
    fn from(b: Periodic<D>) -> Self {
        SimBox::Periodic(b)
    }
}

impl<D: Dim> From<LeesEdwards<D>> for SimBox<D> {
    fn from(b: LeesEdwards<D>) -> Self {
        SimBox::LeesEdwards(b)
    }
}

impl<D: Dim> SimBox<D> {
    /// The Lees-Edwards box, if it is one.
    pub fn lees_edwards(&self) -> Option<&LeesEdwards<D>> {
        match self {
            SimBox::LeesEdwards(b) => Some(b),
            SimBox::Periodic(_) => None,
        }
    }

    /// The shear rate now (0 for a periodic box).
    pub fn shear_rate(&self) -> f64 {
        self.lees_edwards().map_or(0.0, LeesEdwards::shear_rate)
    }

    /// `"periodic"` or `"lees-edwards"`.
    pub fn kind(&self) -> &'static str {
        match self {
            SimBox::Periodic(_) => "periodic",
            SimBox::LeesEdwards(_) => "lees-edwards",
        }
    }
}

/// `$e` with `$b` bound to the box inside a [`SimBox`].
macro_rules! on_box {
    ($s:expr, $b:ident => $e:expr) => {
        match $s {
            SimBox::Periodic($b) => $e,
            SimBox::LeesEdwards($b) => $e,
        }
    };
}
pub(crate) use on_box;

impl<D: Dim> Boundary<D> for SimBox<D> {
    // not known at compile time: generic code that asks the constant takes the general path,
    // which gives the same bits for a periodic box (its shifts are zero); [`Self::sheared`]
    // tells the value
    const SHEARED: bool = true;

    #[inline]
    fn lengths(&self) -> Vect<D> {
        on_box!(self, b => b.lengths())
    }
    fn volume(&self) -> f64 {
        on_box!(self, b => b.volume())
    }
    #[inline]
    fn wrap(&self, r: &mut Vect<D>) -> Vect<D> {
        on_box!(self, b => b.wrap(r))
    }
    #[inline]
    fn minimum_image(&self, d: Vect<D>) -> (Vect<D>, Vect<D>) {
        on_box!(self, b => b.minimum_image(d))
    }
    fn advance(&mut self, dt: f64) {
        on_box!(self, b => b.advance(dt))
    }
    #[inline]
    fn streaming_velocity(&self, r: Vect<D>) -> Vect<D> {
        on_box!(self, b => b.streaming_velocity(r))
    }
    fn contains(&self, r: Vect<D>) -> bool {
        on_box!(self, b => b.contains(r))
    }
    fn check_range(&self, range: f64) -> Result<()> {
        on_box!(self, b => b.check_range(range))
    }
    fn image_offset(&self) -> f64 {
        on_box!(self, b => b.image_offset())
    }
    fn image_velocity(&self) -> f64 {
        on_box!(self, b => b.image_velocity())
    }
    fn strain(&self) -> f64 {
        on_box!(self, b => b.strain())
    }
    fn sheared(&self) -> bool {
        matches!(self, SimBox::LeesEdwards(_))
    }
}

/// The boundary by name: `periodic` or `lees-edwards` (steady shear, flow along x, gradient
/// along y).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BoundaryKind {
    /// [`Periodic`].
    #[default]
    Periodic,
    /// [`LeesEdwards`].
    LeesEdwards,
}

impl FromStr for BoundaryKind {
    type Err = DpdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "periodic" => Ok(BoundaryKind::Periodic),
            "lees-edwards" => Ok(BoundaryKind::LeesEdwards),
            _ => Err(invalid(
                "boundary",
                format!("`{s}`"),
                "unknown boundary (periodic | lees-edwards)",
            )),
        }
    }
}

impl Display for BoundaryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BoundaryKind::Periodic => "periodic",
            BoundaryKind::LeesEdwards => "lees-edwards",
        })
    }
}

crate::serde_by_name!(BoundaryKind);
