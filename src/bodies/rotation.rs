//! Rigid-body rotations per dimension.
//!
//! [`RigidDim`] extends [`Dim`] with what a rigid body needs: an orientation, an angular
//! velocity (which is also the type of a torque and of an angular momentum: a scalar in 2D, a
//! pseudo-vector in 3D) and a diagonal inertia in the body's principal frame.
//!
//! | | 2D ([`D2`]) | 3D ([`D3`]) |
//! |---|---|---|
//! | `Rotation` | unit complex number `(cos a, sin a)` as a `DVec2` | unit `DQuat` |
//! | `AngularVelocity` | `f64` (about z) | `DVec3` |
//! | `Inertia` | `f64` | principal moments `DVec3` (body frame) |
//!
//! The trait lives here rather than in [`crate::geometry`] because only bodies rotate; the
//! geometry layer stays the vector algebra every particle needs.

use super::eigen::symmetric_eigen;
use super::fit::{best_rotation_2d, best_rotation_3d};
use crate::error::invalid;
use crate::error::{Result, positive};
use crate::geometry::{D2, D3, Dim, Vect};
use glam::{DMat3, DQuat, DVec2, DVec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The algebra an angular velocity, torque or angular momentum supports.
pub trait Angular:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + serde::Serialize
    + serde::de::DeserializeOwned
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
{
    /// Scalar product.
    fn dot(self, other: Self) -> f64;
    /// Squared magnitude.
    fn norm_squared(self) -> f64 {
        self.dot(self)
    }
    /// True when every component is finite.
    fn all_finite(self) -> bool;
}

impl Angular for f64 {
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        self * other
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.is_finite()
    }
}

impl Angular for DVec3 {
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec3::dot(self, other)
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.is_finite()
    }
}

/// A dimension in which rigid bodies rotate: the per-dimension rotation algebra.
///
/// Conventions: a rotation `q` maps body-frame vectors to the lab frame; `compose(a, b)` is
/// "first `b`, then `a`"; angular quantities passed to [`RigidDim::cross`], [`RigidDim::torque`]
/// and [`RigidDim::rotate_by`] are in the lab frame unless a method says otherwise.
pub trait RigidDim: Dim {
    /// Orientation of a body (body frame to lab frame).
    type Rotation: Copy
        + Debug
        + PartialEq
        + Send
        + Sync
        + 'static
        + serde::Serialize
        + serde::de::DeserializeOwned;
    /// Angular velocity; also the type of a torque and of an angular momentum.
    type AngularVelocity: Angular;
    /// Principal moments of inertia (body frame).
    type Inertia: Copy
        + Debug
        + PartialEq
        + Send
        + Sync
        + 'static
        + serde::Serialize
        + serde::de::DeserializeOwned;

    /// The rotation that changes nothing.
    const IDENTITY: Self::Rotation;

    /// Rotate a body-frame vector `b` to the lab frame: `q b`.
    fn rotate(q: Self::Rotation, b: Vect<Self>) -> Vect<Self>;
    /// Rotate a lab-frame vector `v` to the body frame: `q^-1 v`.
    fn unrotate(q: Self::Rotation, v: Vect<Self>) -> Vect<Self>;
    /// Rotate a body-frame angular quantity to the lab frame (identity in 2D).
    fn rotate_angular(q: Self::Rotation, a: Self::AngularVelocity) -> Self::AngularVelocity;
    /// Rotate a lab-frame angular quantity to the body frame (identity in 2D).
    fn unrotate_angular(q: Self::Rotation, a: Self::AngularVelocity) -> Self::AngularVelocity;
    /// Rigid-body velocity `w x r` of a point at `r` from the centre (2D: `w (-r_y, r_x)`).
    fn cross(w: Self::AngularVelocity, r: Vect<Self>) -> Vect<Self>;
    /// Torque `r x f` of a force `f` acting at `r` from the centre (2D: the scalar
    /// `r_x f_y - r_y f_x`).
    fn torque(r: Vect<Self>, f: Vect<Self>) -> Self::AngularVelocity;
    /// `compose(a, b)`: the rotation "first `b`, then `a`".
    fn compose(a: Self::Rotation, b: Self::Rotation) -> Self::Rotation;
    /// The inverse rotation.
    fn inverse(q: Self::Rotation) -> Self::Rotation;
    /// `q` followed by the rotation of angle `|phi|` about the lab-frame axis `phi` (for example
    /// `phi = w dt`): `exp(phi) q`.
    fn rotate_by(q: Self::Rotation, phi: Self::AngularVelocity) -> Self::Rotation;
    /// Restore unit length after round-off has accumulated.
    fn renormalise(q: Self::Rotation) -> Self::Rotation;
    /// True when `q` is finite and of unit length to within `1e-9`.
    fn is_unit(q: Self::Rotation) -> bool;
    /// Angle in `[0, pi]` of the rotation that takes `a` to `b`, accurate down to round-off
    /// (it uses `atan2`, not `acos`, so errors of 1e-15 rad remain visible).
    fn angle_between(a: Self::Rotation, b: Self::Rotation) -> f64;

    /// Check that every principal moment is finite and strictly positive; the name in the error
    /// is `"inertia"`.
    fn check_inertia(inertia: Self::Inertia) -> Result<Self::Inertia>;
    /// `I w` with `I` diagonal (body frame).
    fn inertia_mul(inertia: Self::Inertia, w: Self::AngularVelocity) -> Self::AngularVelocity;
    /// `I^-1 l` with `I` diagonal (body frame); a zero principal moment (a linear body's axis)
    /// gives a zero component, the pseudo-inverse, since no rotation about it is defined.
    fn inertia_solve(inertia: Self::Inertia, l: Self::AngularVelocity) -> Self::AngularVelocity;
    /// The gyroscopic term `w x (I w)` of Euler's equations in the body frame (zero in 2D).
    fn gyroscopic(inertia: Self::Inertia, w: Self::AngularVelocity) -> Self::AngularVelocity;
    /// Advance orientation `q` and body-frame angular momentum `l_body` by `dt` under free
    /// (torque-free) rotation, `dL/dt = L x w` in the body frame. 2D: exact. 3D: the symmetric
    /// splitting into exact rotations about the principal axes (see
    /// [`crate::bodies::Rotor`]).
    fn free_rotation(
        inertia: Self::Inertia,
        q: Self::Rotation,
        l_body: Self::AngularVelocity,
        dt: f64,
    ) -> (Self::Rotation, Self::AngularVelocity);
    /// Principal moments of the point masses `masses` at `points` (taken about the origin, which
    /// the caller puts at their centre of mass) and the rotation from the principal axes to the
    /// frame of `points`. Moments are non-negative and, in 3D, ascending; moments below `1e-12`
    /// times the largest are set to exactly zero (a linear body has one zero moment, a single
    /// site three); the axes of a degenerate moment are any orthonormal right-handed choice.
    /// 2D: `sum m |b|^2` and the identity.
    fn principal_inertia(points: &[Vect<Self>], masses: &[f64]) -> (Self::Inertia, Self::Rotation);
    /// The rotation `Q` maximising `sum w_i r_i . Q b_i` for offsets `b` and positions `r` that
    /// are both centred on their `w`-weighted means (the rotational part of
    /// [`crate::bodies::best_rigid_fit`], which validates the input). Slices have equal length.
    fn best_rotation(b: &[Vect<Self>], r: &[Vect<Self>], w: &[f64]) -> Self::Rotation;
}

/// Relative size below which a principal moment is reported as exactly zero.
const ZERO_MOMENT: f64 = 1e-12;

impl RigidDim for D2 {
    type Rotation = DVec2;
    type AngularVelocity = f64;
    type Inertia = f64;

    const IDENTITY: DVec2 = DVec2::X;

    #[inline(always)]
    fn rotate(q: DVec2, b: DVec2) -> DVec2 {
        q.rotate(b)
    }
    #[inline(always)]
    fn unrotate(q: DVec2, v: DVec2) -> DVec2 {
        DVec2::new(q.x, -q.y).rotate(v)
    }
    #[inline(always)]
    fn rotate_angular(_q: DVec2, a: f64) -> f64 {
        a
    }
    #[inline(always)]
    fn unrotate_angular(_q: DVec2, a: f64) -> f64 {
        a
    }
    #[inline(always)]
    fn cross(w: f64, r: DVec2) -> DVec2 {
        DVec2::new(-r.y, r.x) * w
    }
    #[inline(always)]
    fn torque(r: DVec2, f: DVec2) -> f64 {
        r.perp_dot(f)
    }
    #[inline(always)]
    fn compose(a: DVec2, b: DVec2) -> DVec2 {
        a.rotate(b)
    }
    #[inline(always)]
    fn inverse(q: DVec2) -> DVec2 {
        DVec2::new(q.x, -q.y)
    }
    #[inline(always)]
    fn rotate_by(q: DVec2, phi: f64) -> DVec2 {
        DVec2::from_angle(phi).rotate(q)
    }
    #[inline(always)]
    fn renormalise(q: DVec2) -> DVec2 {
        q / q.length()
    }
    fn is_unit(q: DVec2) -> bool {
        q.is_finite() && (q.length() - 1.0).abs() <= 1e-9
    }
    fn angle_between(a: DVec2, b: DVec2) -> f64 {
        a.perp_dot(b).atan2(a.dot(b)).abs()
    }
    fn check_inertia(inertia: f64) -> Result<f64> {
        positive("inertia", inertia)
    }
    #[inline(always)]
    fn inertia_mul(inertia: f64, w: f64) -> f64 {
        inertia * w
    }
    #[inline(always)]
    fn inertia_solve(inertia: f64, l: f64) -> f64 {
        if inertia > 0.0 { l / inertia } else { 0.0 }
    }
    #[inline(always)]
    fn gyroscopic(_inertia: f64, _w: f64) -> f64 {
        0.0
    }
    fn free_rotation(inertia: f64, q: DVec2, l_body: f64, dt: f64) -> (DVec2, f64) {
        (
            Self::renormalise(Self::rotate_by(q, l_body / inertia * dt)),
            l_body,
        )
    }
    fn best_rotation(b: &[DVec2], r: &[DVec2], w: &[f64]) -> DVec2 {
        best_rotation_2d(b, r, w)
    }
    fn principal_inertia(points: &[DVec2], masses: &[f64]) -> (f64, DVec2) {
        let i: f64 = points
            .iter()
            .zip(masses)
            .map(|(b, m)| m * b.length_squared())
            .sum();
        (i, DVec2::X)
    }
}

/// Exact free rotation about body axis `axis` for time `dt`: the body turns by
/// `phi = L_k / I_k dt` (orientation `q R_k(phi)`), the body-frame momentum by `-phi`
/// (`R_k(-phi) L`), so the lab-frame momentum `q L` is unchanged.
#[inline(always)]
fn principal_rotation(axis: usize, inertia: DVec3, q: DQuat, l: DVec3, dt: f64) -> (DQuat, DVec3) {
    let phi = l[axis] / inertia[axis] * dt;
    let (s, c) = phi.sin_cos();
    let (sh, ch) = (0.5 * phi).sin_cos();
    match axis {
        0 => (
            q * DQuat::from_xyzw(sh, 0.0, 0.0, ch),
            DVec3::new(l.x, c * l.y + s * l.z, -s * l.y + c * l.z),
        ),
        1 => (
            q * DQuat::from_xyzw(0.0, sh, 0.0, ch),
            DVec3::new(c * l.x - s * l.z, l.y, s * l.x + c * l.z),
        ),
        _ => (
            q * DQuat::from_xyzw(0.0, 0.0, sh, ch),
            DVec3::new(c * l.x + s * l.y, -s * l.x + c * l.y, l.z),
        ),
    }
}

impl RigidDim for D3 {
    type Rotation = DQuat;
    type AngularVelocity = DVec3;
    type Inertia = DVec3;

    const IDENTITY: DQuat = DQuat::IDENTITY;

    #[inline(always)]
    fn rotate(q: DQuat, b: DVec3) -> DVec3 {
        q * b
    }
    #[inline(always)]
    fn unrotate(q: DQuat, v: DVec3) -> DVec3 {
        q.conjugate() * v
    }
    #[inline(always)]
    fn rotate_angular(q: DQuat, a: DVec3) -> DVec3 {
        q * a
    }
    #[inline(always)]
    fn unrotate_angular(q: DQuat, a: DVec3) -> DVec3 {
        q.conjugate() * a
    }
    #[inline(always)]
    fn cross(w: DVec3, r: DVec3) -> DVec3 {
        w.cross(r)
    }
    #[inline(always)]
    fn torque(r: DVec3, f: DVec3) -> DVec3 {
        r.cross(f)
    }
    #[inline(always)]
    fn compose(a: DQuat, b: DQuat) -> DQuat {
        a * b
    }
    #[inline(always)]
    fn inverse(q: DQuat) -> DQuat {
        q.conjugate()
    }
    #[inline(always)]
    fn rotate_by(q: DQuat, phi: DVec3) -> DQuat {
        DQuat::from_scaled_axis(phi) * q
    }
    #[inline(always)]
    fn renormalise(q: DQuat) -> DQuat {
        q.normalize()
    }
    fn is_unit(q: DQuat) -> bool {
        q.is_finite() && (q.length() - 1.0).abs() <= 1e-9
    }
    fn angle_between(a: DQuat, b: DQuat) -> f64 {
        let d = a.conjugate() * b;
        2.0 * d.xyz().length().atan2(d.w.abs())
    }
    fn check_inertia(inertia: DVec3) -> Result<DVec3> {
        if inertia.is_finite() && inertia.min_element() > 0.0 {
            Ok(inertia)
        } else {
            Err(invalid(
                "inertia",
                format!("{inertia}"),
                "every principal moment must be finite and > 0 (a linear or single-site body cannot be integrated as a 3D rotor)",
            ))
        }
    }
    #[inline(always)]
    fn inertia_mul(inertia: DVec3, w: DVec3) -> DVec3 {
        inertia * w
    }
    #[inline(always)]
    fn inertia_solve(inertia: DVec3, l: DVec3) -> DVec3 {
        DVec3::select(inertia.cmpgt(DVec3::ZERO), l / inertia, DVec3::ZERO)
    }
    #[inline(always)]
    fn gyroscopic(inertia: DVec3, w: DVec3) -> DVec3 {
        w.cross(inertia * w)
    }
    fn free_rotation(inertia: DVec3, q: DQuat, l: DVec3, dt: f64) -> (DQuat, DVec3) {
        let h = 0.5 * dt;
        let (q, l) = principal_rotation(0, inertia, q, l, h);
        let (q, l) = principal_rotation(1, inertia, q, l, h);
        let (q, l) = principal_rotation(2, inertia, q, l, dt);
        let (q, l) = principal_rotation(1, inertia, q, l, h);
        let (q, l) = principal_rotation(0, inertia, q, l, h);
        (q.normalize(), l)
    }
    fn best_rotation(b: &[DVec3], r: &[DVec3], w: &[f64]) -> DQuat {
        best_rotation_3d(b, r, w)
    }
    fn principal_inertia(points: &[DVec3], masses: &[f64]) -> (DVec3, DQuat) {
        let mut t = [[0.0; 3]; 3];
        for (b, &m) in points.iter().zip(masses) {
            let b2 = b.length_squared();
            for (a, row) in t.iter_mut().enumerate() {
                for (c, cell) in row.iter_mut().enumerate() {
                    let delta = if a == c { b2 } else { 0.0 };
                    *cell += m * (delta - b[a] * b[c]);
                }
            }
        }
        let e = symmetric_eigen(t);
        let col = |k: usize| DVec3::from_array(e.vector(k));
        let (x, y, mut z) = (col(0), col(1), col(2));
        if x.cross(y).dot(z) < 0.0 {
            z = -z;
        }
        let axes = DQuat::from_mat3(&DMat3::from_cols(x, y, z)).normalize();
        let largest = e.values[2].max(0.0);
        let moments = DVec3::from_array(
            e.values
                .map(|v| if v <= ZERO_MOMENT * largest { 0.0 } else { v }),
        );
        (moments, axes)
    }
}
