//! Fully periodic rectangular box.

use super::{Boundary, Extent};
use crate::error::Result;
use crate::geometry::{Dim, Vect, Vector};

/// A rectangular box periodic along every axis, `[0, L_x) x [0, L_y) (x [0, L_z))`.
///
/// ```
/// use dpd_core::prelude::*;
/// use glam::DVec3;
/// let b = Periodic::<D3>::cube(5.0)?;
/// let mut r = DVec3::new(5.5, -0.5, 2.0);
/// b.wrap(&mut r);
/// assert!((r - DVec3::new(0.5, 4.5, 2.0)).length() < 1e-12);
/// // the nearest image of a separation across a face
/// let (d, shift) = b.minimum_image(DVec3::new(4.0, 0.0, 0.0));
/// assert_eq!((d.x, shift.length()), (-1.0, 0.0));
/// assert!(Periodic::<D3>::cube(-1.0).is_err());
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", try_from = "PeriodicData<D>", into = "PeriodicData<D>")]
pub struct Periodic<D: Dim> {
    extent: Extent<D>,
}

/// What a checkpoint holds of a periodic box: its lengths (checked when read back).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct PeriodicData<D: Dim> {
    lengths: Vect<D>,
}

impl<D: Dim> From<Periodic<D>> for PeriodicData<D> {
    fn from(b: Periodic<D>) -> Self {
        Self {
            lengths: b.extent.lengths,
        }
    }
}

impl<D: Dim> TryFrom<PeriodicData<D>> for Periodic<D> {
    type Error = crate::DpdError;
    fn try_from(d: PeriodicData<D>) -> Result<Self> {
        Periodic::new(d.lengths)
    }
}

impl<D: Dim> Periodic<D> {
    /// A box with the given side lengths; each must be finite and positive.
    pub fn new(lengths: Vect<D>) -> Result<Self> {
        Ok(Self {
            extent: Extent::new(lengths)?,
        })
    }

    /// A square (2D) or cubic (3D) box of side `l`.
    pub fn cube(l: f64) -> Result<Self> {
        Self::new(Vect::<D>::splat(l))
    }
}

/// Wrap one coordinate into `[0, l)`. Particles move little per step, so one correction almost
/// always suffices; the `floor` path handles anything farther.
#[inline(always)]
pub(crate) fn wrap_coordinate(x: &mut f64, l: f64) {
    if *x >= l {
        *x -= l;
        if *x >= l {
            // several images away: `%` is exact, so even a huge coordinate lands in the box
            *x = x.rem_euclid(l);
        }
    } else if *x < 0.0 {
        *x += l;
        if *x < 0.0 {
            *x = x.rem_euclid(l);
        }
    }
    // -1e-17 + l rounds to l: keep the half-open interval.
    if *x >= l {
        *x = 0.0;
    }
}

/// Minimum image of one component of a separation between two points in the box.
/// Written as selects of `0` or `l` so that it compiles without branches (the pair loop is
/// dominated by mispredicted branches otherwise).
#[inline(always)]
pub(crate) fn image_coordinate(d: f64, l: f64, half: f64) -> f64 {
    let up = if d > half { l } else { 0.0 };
    let down = if d < -half { l } else { 0.0 };
    d - up + down
}

impl<D: Dim> Boundary<D> for Periodic<D> {
    const SHEARED: bool = false;

    #[inline(always)]
    fn lengths(&self) -> Vect<D> {
        self.extent.lengths
    }

    fn volume(&self) -> f64 {
        self.extent.lengths.product()
    }

    #[inline(always)]
    fn wrap(&self, r: &mut Vect<D>) -> Vect<D> {
        for axis in 0..D::D {
            wrap_coordinate(r.get_mut(axis), self.extent.lengths.get(axis));
        }
        Vect::<D>::ZERO
    }

    #[inline(always)]
    fn minimum_image(&self, d: Vect<D>) -> (Vect<D>, Vect<D>) {
        let Extent {
            lengths: l,
            half: h,
        } = self.extent;
        (
            Vect::<D>::from_fn(|a| image_coordinate(d.get(a), l.get(a), h.get(a))),
            Vect::<D>::ZERO,
        )
    }

    fn advance(&mut self, _dt: f64) {}

    #[inline(always)]
    fn streaming_velocity(&self, _r: Vect<D>) -> Vect<D> {
        Vect::<D>::ZERO
    }

    fn contains(&self, r: Vect<D>) -> bool {
        self.extent.contains(r)
    }

    fn check_range(&self, range: f64) -> Result<()> {
        self.extent.check_range(range)
    }
}
