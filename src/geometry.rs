//! Dimension-generic vectors over glam's f64 types.
//!
//! The same simulation code serves 2D and 3D: every generic item is parameterised by a [`Dim`]
//! marker ([`D2`] or [`D3`]) whose [`Dim::Vector`] is `glam::DVec2` or `glam::DVec3`. The choice is
//! made at compile time, so the 2D code carries no third component.

use glam::{DVec2, DVec3};
use std::fmt::{Debug, Display};
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A symmetric or general rank-2 tensor; in 2D only the upper-left 2 x 2 block is used.
pub type Tensor = [[f64; 3]; 3];

/// The operations on a position, velocity or force vector that the crate needs.
pub trait Vector:
    Copy
    + Debug
    + Display
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + serde::Serialize
    + serde::de::DeserializeOwned
{
    /// Number of components.
    const DIM: usize;
    /// The zero vector.
    const ZERO: Self;
    /// Scalar product.
    fn dot(self, other: Self) -> f64;
    /// Squared Euclidean length.
    fn length_squared(self) -> f64 {
        self.dot(self)
    }
    /// Component `axis` (0 = x, 1 = y, 2 = z). Panics if `axis >= DIM` (internal use only).
    fn get(self, axis: usize) -> f64;
    /// Mutable component `axis`.
    fn get_mut(&mut self, axis: usize) -> &mut f64;
    /// Vector with components `f(0), f(1), ...`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Vector with all components equal to `v`.
    fn splat(v: f64) -> Self {
        Self::from_fn(|_| v)
    }
    /// True when every component is finite.
    fn is_finite(self) -> bool;
    /// Smallest component.
    fn min_element(self) -> f64;
    /// Product of the components (area or volume of a box with these sides).
    fn product(self) -> f64;
    /// Write the indices `j` in `lo..hi` (increasing) of the points with `|c - p_j|^2 < r2`
    /// into `out` and return how many (vectorised where the processor allows; see
    /// [`crate::simd`]). Needs `out.len() >= hi - lo + crate::simd::SELECT_SLACK`.
    fn select_within(
        c: Self,
        points: &[Self],
        lo: usize,
        hi: usize,
        r2: f64,
        out: &mut [u32],
    ) -> usize;
    /// Add the outer product `a (x) b` to `t` (only the `DIM x DIM` block).
    fn add_outer(t: &mut Tensor, a: Self, b: Self) {
        for (al, row) in t.iter_mut().enumerate().take(Self::DIM) {
            let aa = a.get(al);
            for (be, cell) in row.iter_mut().enumerate().take(Self::DIM) {
                *cell += aa * b.get(be);
            }
        }
    }
}

impl Vector for DVec2 {
    const DIM: usize = 2;
    const ZERO: Self = DVec2::ZERO;
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec2::dot(self, other)
    }
    #[inline(always)]
    fn get(self, axis: usize) -> f64 {
        self[axis]
    }
    #[inline(always)]
    fn get_mut(&mut self, axis: usize) -> &mut f64 {
        &mut self[axis]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        DVec2::new(f(0), f(1))
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        DVec2::is_finite(self)
    }
    #[inline(always)]
    fn min_element(self) -> f64 {
        DVec2::min_element(self)
    }
    #[inline(always)]
    fn product(self) -> f64 {
        self.x * self.y
    }
    #[inline]
    fn select_within(
        c: Self,
        points: &[Self],
        lo: usize,
        hi: usize,
        r2: f64,
        out: &mut [u32],
    ) -> usize {
        // SAFETY: DVec2 is two f64 in C layout (checked at compile time below)
        let pts =
            unsafe { std::slice::from_raw_parts(points.as_ptr().cast::<[f64; 2]>(), points.len()) };
        crate::simd::select_within_2d(c.to_array(), pts, lo, hi, r2, out)
    }
}

const _: () = assert!(
    std::mem::size_of::<DVec2>() == 16
        && std::mem::align_of::<DVec2>() == 8
        && std::mem::size_of::<DVec3>() == 24
        && std::mem::align_of::<DVec3>() == 8
);

impl Vector for DVec3 {
    const DIM: usize = 3;
    const ZERO: Self = DVec3::ZERO;
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec3::dot(self, other)
    }
    #[inline(always)]
    fn get(self, axis: usize) -> f64 {
        self[axis]
    }
    #[inline(always)]
    fn get_mut(&mut self, axis: usize) -> &mut f64 {
        &mut self[axis]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        DVec3::new(f(0), f(1), f(2))
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        DVec3::is_finite(self)
    }
    #[inline(always)]
    fn min_element(self) -> f64 {
        DVec3::min_element(self)
    }
    #[inline(always)]
    fn product(self) -> f64 {
        self.x * self.y * self.z
    }
    #[inline]
    fn select_within(
        c: Self,
        points: &[Self],
        lo: usize,
        hi: usize,
        r2: f64,
        out: &mut [u32],
    ) -> usize {
        // SAFETY: DVec3 is three f64 in C layout without padding (checked at compile time)
        let pts =
            unsafe { std::slice::from_raw_parts(points.as_ptr().cast::<[f64; 3]>(), points.len()) };
        crate::simd::select_within_3d(c.to_array(), pts, lo, hi, r2, out)
    }
}

/// A spatial dimension, chosen at compile time.
pub trait Dim: Copy + Debug + Default + Send + Sync + 'static {
    /// Number of spatial dimensions `d`.
    const D: usize;
    /// The vector type: `DVec2` in 2D, `DVec3` in 3D.
    type Vector: Vector;
    /// Human-readable name, `"2D"` or `"3D"`.
    const NAME: &'static str;
}

/// Two dimensions (`glam::DVec2`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct D2;

/// Three dimensions (`glam::DVec3`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct D3;

impl Dim for D2 {
    const D: usize = 2;
    type Vector = DVec2;
    const NAME: &'static str = "2D";
}

impl Dim for D3 {
    const D: usize = 3;
    type Vector = DVec3;
    const NAME: &'static str = "3D";
}

/// Shorthand for the vector type of dimension `D`.
pub type Vect<D> = <D as Dim>::Vector;
