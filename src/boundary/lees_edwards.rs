//! Lees-Edwards sliding periodic images: simple shear flow along x, gradient along y.

use super::periodic::{image_coordinate, wrap_coordinate};
use super::{Boundary, Extent};
use crate::error::invalid;
use crate::error::{Result, finite};
use crate::geometry::{Dim, Vect, Vector};

/// How the images above the box move: a closed set of protocols.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShearProtocol {
    /// Constant shear rate: strain `gamma(t) = rate t`.
    Steady {
        /// Shear rate `dv_x / dy`.
        shear_rate: f64,
    },
    /// Oscillatory shear: strain `gamma(t) = amplitude sin(omega t)`, rate
    /// `amplitude omega cos(omega t)`.
    Oscillatory {
        /// Strain amplitude.
        strain_amplitude: f64,
        /// Angular frequency `omega`.
        angular_frequency: f64,
    },
}

impl ShearProtocol {
    /// Shear rate at time `t`.
    pub fn shear_rate(&self, t: f64) -> f64 {
        match *self {
            Self::Steady { shear_rate } => shear_rate,
            Self::Oscillatory {
                strain_amplitude,
                angular_frequency,
            } => strain_amplitude * angular_frequency * (angular_frequency * t).cos(),
        }
    }

    /// Accumulated strain at time `t`.
    pub fn strain(&self, t: f64) -> f64 {
        match *self {
            Self::Steady { shear_rate } => shear_rate * t,
            Self::Oscillatory {
                strain_amplitude,
                angular_frequency,
            } => strain_amplitude * (angular_frequency * t).sin(),
        }
    }

    fn validate(&self) -> Result<()> {
        match *self {
            Self::Steady { shear_rate } => finite("shear_rate", shear_rate).map(|_| ()),
            Self::Oscillatory {
                strain_amplitude,
                angular_frequency,
            } => {
                finite("strain_amplitude", strain_amplitude)?;
                finite("angular_frequency", angular_frequency).map(|_| ())
            }
        }
    }
}

/// A box periodic along every axis whose images across the y faces slide along x
/// (Lees-Edwards). The image above is offset by `delta(t) = (gamma(t) L_y) mod L_x` and moves
/// at `U = shear_rate L_y`.
///
/// This type owns the whole rule: the push of a particle crossing a y face (position and
/// `v_x`), and the minimum image that returns the separation together with the shift of the
/// relative velocity. Forces, the virial and the neighbour list all use it; there is no second
/// copy.
///
/// ```
/// use dpd_core::prelude::*;
/// use glam::DVec2;
/// let mut b = LeesEdwards::<D2>::steady(10.0, 0.1)?;
/// // the streaming profile u_x = rate (y - L/2)
/// assert_eq!(b.streaming_velocity(DVec2::new(3.0, 10.0)).x, 0.5);
/// // a particle leaving through the top comes back through the bottom, offset by the image
/// // and slowed by U = rate L
/// b.advance(2.0); // offset 2 after 2 time units at U = 1
/// let mut r = DVec2::new(5.0, 10.25);
/// let dv = b.wrap(&mut r);
/// assert!((r - DVec2::new(3.0, 0.25)).length() < 1e-12 && dv.x == -1.0);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(
    bound = "",
    try_from = "LeesEdwardsData<D>",
    into = "LeesEdwardsData<D>"
)]
pub struct LeesEdwards<D: Dim> {
    extent: Extent<D>,
    protocol: ShearProtocol,
    time: f64,
    /// `delta` represented in `[-L_x/2, L_x/2)`, so that one correction of the x separation
    /// after the shift is enough.
    offset: f64,
    /// `U`, the x velocity of the image above relative to the box.
    image_velocity: f64,
}

/// What a checkpoint holds of a Lees-Edwards box: lengths, protocol and clock; the offset
/// and the image velocity are functions of the clock, so a box read back is the box saved,
/// bit for bit.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct LeesEdwardsData<D: Dim> {
    lengths: Vect<D>,
    protocol: ShearProtocol,
    time: f64,
}

impl<D: Dim> From<LeesEdwards<D>> for LeesEdwardsData<D> {
    fn from(b: LeesEdwards<D>) -> Self {
        Self {
            lengths: b.extent.lengths,
            protocol: b.protocol,
            time: b.time,
        }
    }
}

impl<D: Dim> TryFrom<LeesEdwardsData<D>> for LeesEdwards<D> {
    type Error = crate::DpdError;
    fn try_from(d: LeesEdwardsData<D>) -> Result<Self> {
        let mut b = LeesEdwards::new(d.lengths, d.protocol)?;
        b.set_time(d.time)?;
        Ok(b)
    }
}

impl<D: Dim> LeesEdwards<D> {
    /// A sheared box of sides `lengths` with protocol `protocol`, at time 0.
    pub fn new(lengths: Vect<D>, protocol: ShearProtocol) -> Result<Self> {
        protocol.validate()?;
        let mut b = Self {
            extent: Extent::new(lengths)?,
            protocol,
            time: 0.0,
            offset: 0.0,
            image_velocity: 0.0,
        };
        b.set_time(0.0)?;
        Ok(b)
    }

    /// Steady shear at `shear_rate` in a square or cubic box of side `l`.
    pub fn steady(l: f64, shear_rate: f64) -> Result<Self> {
        Self::new(Vect::<D>::splat(l), ShearProtocol::Steady { shear_rate })
    }

    /// The protocol.
    pub fn protocol(&self) -> ShearProtocol {
        self.protocol
    }

    /// Time of the boundary's clock.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Shear rate now.
    pub fn shear_rate(&self) -> f64 {
        self.protocol.shear_rate(self.time)
    }

    /// Set the clock (offset and image velocity follow from the protocol). Errors, leaving
    /// the boundary unchanged: `t` not finite (`InvalidParameter` named `"time"`), or a time
    /// at which the displacement `gamma(t) L_y` or the image velocity is not finite (a steady
    /// rate times a huge time; named `"time"` too), since the offset would be NaN.
    pub fn set_time(&mut self, t: f64) -> Result<()> {
        finite("time", t)?;
        let (offset, image_velocity) = self.offset_at(t);
        if !(offset.is_finite() && image_velocity.is_finite()) {
            return Err(invalid(
                "time",
                format!("{t}"),
                "the shear displacement or image velocity at this time is not finite",
            ));
        }
        self.time = t;
        self.offset = offset;
        self.image_velocity = image_velocity;
        Ok(())
    }

    /// The image offset in `[-L_x/2, L_x/2)` and the image velocity at time `t`.
    fn offset_at(&self, t: f64) -> (f64, f64) {
        let lx = self.extent.lengths.get(0);
        let ly = self.extent.lengths.get(1);
        // from the strain itself, not by accumulating increments: no drift of the offset
        let raw = (self.protocol.strain(t) * ly).rem_euclid(lx);
        let offset = if raw >= 0.5 * lx { raw - lx } else { raw };
        (offset, self.protocol.shear_rate(t) * ly)
    }
}

impl<D: Dim> Boundary<D> for LeesEdwards<D> {
    const SHEARED: bool = true;

    #[inline(always)]
    fn lengths(&self) -> Vect<D> {
        self.extent.lengths
    }

    fn volume(&self) -> f64 {
        self.extent.lengths.product()
    }

    #[inline(always)]
    fn wrap(&self, r: &mut Vect<D>) -> Vect<D> {
        let ly = self.extent.lengths.get(1);
        let mut shift = Vect::<D>::ZERO;
        let y = r.get(1);
        if y >= ly {
            *r.get_mut(1) = y - ly;
            *r.get_mut(0) -= self.offset;
            *shift.get_mut(0) = -self.image_velocity;
        } else if y < 0.0 {
            *r.get_mut(1) = y + ly;
            *r.get_mut(0) += self.offset;
            *shift.get_mut(0) = self.image_velocity;
        }
        let y = r.get(1);
        if !(0.0..ly).contains(&y) && y.is_finite() {
            // more than one image away (a run going unstable): n crossings at once
            let inside = y.rem_euclid(ly);
            let n = ((y - inside) / ly).round();
            *r.get_mut(1) = inside;
            *r.get_mut(0) -= n * self.offset;
            *shift.get_mut(0) -= n * self.image_velocity;
        }
        for axis in 0..D::D {
            wrap_coordinate(r.get_mut(axis), self.extent.lengths.get(axis));
        }
        shift
    }

    #[inline(always)]
    fn minimum_image(&self, d: Vect<D>) -> (Vect<D>, Vect<D>) {
        let Extent {
            lengths: l,
            half: h,
        } = self.extent;
        let dy = d.get(1);
        // k = +1 when j's image above is nearer, -1 for the image below (branch-free select)
        let k = if dy > h.get(1) { 1.0 } else { 0.0 } - if dy < -h.get(1) { 1.0 } else { 0.0 };
        let mut out = d;
        *out.get_mut(1) = dy - k * l.get(1);
        let dx = d.get(0) - k * self.offset;
        *out.get_mut(0) = image_coordinate(dx, l.get(0), h.get(0));
        for axis in 2..D::D {
            *out.get_mut(axis) = image_coordinate(d.get(axis), l.get(axis), h.get(axis));
        }
        let mut shift = Vect::<D>::ZERO;
        *shift.get_mut(0) = -k * self.image_velocity;
        (out, shift)
    }

    fn advance(&mut self, dt: f64) {
        // dt is checked finite and > 0 by the builder; a clock run so far that the offset
        // overflows gives NaN separations, which the step's guard reports as `Unstable`
        self.time += dt;
        (self.offset, self.image_velocity) = self.offset_at(self.time);
    }

    #[inline(always)]
    fn streaming_velocity(&self, r: Vect<D>) -> Vect<D> {
        let mut v = Vect::<D>::ZERO;
        *v.get_mut(0) = self.shear_rate() * (r.get(1) - self.extent.half.get(1));
        v
    }

    fn contains(&self, r: Vect<D>) -> bool {
        self.extent.contains(r)
    }

    fn check_range(&self, range: f64) -> Result<()> {
        self.extent.check_range(range)
    }

    fn image_offset(&self) -> f64 {
        self.offset
    }

    fn strain(&self) -> f64 {
        self.protocol.strain(self.time)
    }

    fn image_velocity(&self) -> f64 {
        self.image_velocity
    }
}
