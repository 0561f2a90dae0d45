//! Best rigid fit: the placement of a site layout closest to a set of particle positions.
//!
//! Given body-frame offsets `b_i`, lab positions `r_i` and weights `w_i > 0`, find the origin `R`
//! and rotation `Q` minimising `sum w_i |r_i - R - Q b_i|^2`. With `rb` and `bb` the weighted
//! means of the `r_i` and `b_i`, the optimum is `R = rb - Q bb` and `Q` maximises
//! `sum w_i (r_i - rb) . Q (b_i - bb)`:
//!
//! - 2D: `Q = (C, S) / |(C, S)|` with `C = sum w b'.r'` and `S = sum w b' x r'` (the angle
//!   `atan2(S, C)`, taken without trigonometry);
//! - 3D: Horn's quaternion method (J. Opt. Soc. Am. A 4, 629, 1987): `Q` is the eigenvector of the
//!   largest eigenvalue of a symmetric 4 x 4 matrix built from `sum w b' r'^T`, found here by
//!   cyclic Jacobi rotations on the full 4 x 4 matrix (robust for any spectrum; no shift to pick,
//!   unlike power iteration).
//!
//! At the optimum the residuals `d_i = r_i - R - Q b_i` satisfy `sum w_i d_i = 0` and
//! `sum w_i (Q b_i) x d_i = 0`: springs of stiffness proportional to `w_i` tying each particle to
//! its site exert no net force and no net torque on the placed base, which is what a massless
//! base in balance means. Use the masses as weights for the mass-weighted fit, or the spring
//! stiffnesses for the balanced base; with equal masses and stiffnesses they coincide.
//!
//! Degenerate data give a valid rotation, not a failure: with one site, or with all residual
//! information zero, `Q` is the identity; with collinear sites in 3D the turn about the line is
//! undetermined and one minimiser is returned.
//!
//! Positions must be unwrapped (imaged next to each other), not folded into a periodic box.

use super::eigen::symmetric_eigen;
use super::layout::SiteLayout;
use super::rotation::RigidDim;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Vect, Vector};
use glam::{DQuat, DVec2, DVec3};

/// A rigid placement of a layout: site `b` goes to `centre + Q b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidFit<D: RigidDim> {
    /// Lab position `R` of the layout's origin (the weighted centroid of the positions when the
    /// weighted centroid of the offsets is zero, as for a [`super::SiteLayout`] with equal
    /// weights).
    pub centre: Vect<D>,
    /// Orientation `Q` (body frame to lab frame).
    pub rotation: D::Rotation,
}

impl<D: RigidDim> RigidFit<D> {
    /// Lab position `R + Q b` of the site with body-frame offset `b`.
    pub fn place(&self, b: Vect<D>) -> Vect<D> {
        self.centre + D::rotate(self.rotation, b)
    }
}

/// The placement `(R, Q)` minimising `sum w_i |r_i - R - Q b_i|^2` (module docs).
///
/// Errors: `LengthMismatch` (`"positions"`, `"weights"`), no sites (`InvalidParameter`
/// `"sites"`), a non-finite offset or position (`"site offset"`, `"position"`), a weight that is
/// not finite and `> 0` (`"weight"`).
pub fn best_rigid_fit<D: RigidDim>(
    offsets: &[Vect<D>],
    positions: &[Vect<D>],
    weights: &[f64],
) -> Result<RigidFit<D>> {
    let n = offsets.len();
    for (name, len) in [("positions", positions.len()), ("weights", weights.len())] {
        if len != n {
            return Err(DpdError::LengthMismatch {
                name,
                found: len,
                expected: n,
            });
        }
    }
    if n == 0 {
        return Err(invalid("sites", "0", "a fit needs at least one site"));
    }
    for (name, set) in [("site offset", offsets), ("position", positions)] {
        if let Some((i, v)) = set.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(name, format!("{v} (site {i})"), "must be finite"));
        }
    }
    let mut total = 0.0;
    for &w in weights {
        total += positive("weight", w)?;
    }
    let mean = |set: &[Vect<D>]| {
        set.iter()
            .zip(weights)
            .fold(Vect::<D>::ZERO, |s, (&v, &w)| s + v * w)
            / total
    };
    let (bb, rb) = (mean(offsets), mean(positions));
    let b: Vec<Vect<D>> = offsets.iter().map(|&v| v - bb).collect();
    let r: Vec<Vect<D>> = positions.iter().map(|&v| v - rb).collect();
    // finite inputs can still overflow in the means or in the covariance sums; these bound
    // every entry of the covariance, so the rotation comes from finite numbers
    let spread: f64 = b
        .iter()
        .zip(&r)
        .zip(weights)
        .map(|((b, r), w)| w * (b.length_squared() + r.length_squared()))
        .sum();
    if !(total.is_finite() && spread.is_finite()) {
        return Err(invalid(
            "position",
            format!("weighted spread {spread}, total weight {total}"),
            "positions, offsets or weights so large that the fit overflows",
        ));
    }
    let rotation = D::best_rotation(&b, &r, weights);
    Ok(RigidFit {
        centre: rb - D::rotate(rotation, bb),
        rotation,
    })
}

/// The offsets of a layout about their unweighted centroid, and the centroid: what
/// [`fit_centred`] takes.
pub(crate) fn centred_offsets<D: RigidDim>(layout: &SiteLayout<D>) -> (Vec<Vect<D>>, Vect<D>) {
    let offsets = layout.offsets();
    let centroid =
        offsets.iter().fold(Vect::<D>::ZERO, |s, &v| s + v) / offsets.len().max(1) as f64;
    (offsets.iter().map(|&v| v - centroid).collect(), centroid)
}

/// [`best_rigid_fit`] with unit weights for a checked layout given as [`centred_offsets`], and
/// positions trusted to be finite (a body's own, every step): the same arithmetic without the
/// checks or the allocations (`scratch` holds the centred positions).
pub(crate) fn fit_centred<D: RigidDim>(
    centred: &[Vect<D>],
    centroid: Vect<D>,
    positions: &[Vect<D>],
    unit_weights: &[f64],
    scratch: &mut Vec<Vect<D>>,
) -> RigidFit<D> {
    let rb = positions.iter().fold(Vect::<D>::ZERO, |s, &v| s + v) / positions.len().max(1) as f64;
    scratch.clear();
    scratch.extend(positions.iter().map(|&v| v - rb));
    let rotation = D::best_rotation(centred, scratch, unit_weights);
    RigidFit {
        centre: rb - D::rotate(rotation, centroid),
        rotation,
    }
}

/// 2D: the unit complex number `(C, S) / |(C, S)|` for centred data (module docs).
pub(crate) fn best_rotation_2d(b: &[DVec2], r: &[DVec2], w: &[f64]) -> DVec2 {
    let (mut c, mut s) = (0.0, 0.0);
    for ((b, r), w) in b.iter().zip(r).zip(w) {
        c += w * b.dot(*r);
        s += w * b.perp_dot(*r);
    }
    // not `hypot`: its overflow guard costs more than the whole sum, and C and S are sums of
    // products of distances of a few units
    let norm = (c * c + s * s).sqrt();
    if norm > 0.0 {
        DVec2::new(c / norm, s / norm)
    } else {
        DVec2::X
    }
}

/// 3D: Horn's quaternion for centred data (module docs).
pub(crate) fn best_rotation_3d(b: &[DVec3], r: &[DVec3], w: &[f64]) -> DQuat {
    // m[a][c] = sum w b_a r_c
    let mut m = [[0.0; 3]; 3];
    for ((b, r), w) in b.iter().zip(r).zip(w) {
        for (a, row) in m.iter_mut().enumerate() {
            for (c, cell) in row.iter_mut().enumerate() {
                *cell += w * b[a] * r[c];
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = m;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let e = symmetric_eigen(n);
    // the first of the largest eigenvalues: the zero matrix (one site) gives the identity
    let top = e.values[3];
    let k = (0..4).find(|&k| e.values[k] == top).unwrap_or(3);
    let [q0, qx, qy, qz] = e.vector(k);
    DQuat::from_xyzw(qx, qy, qz, q0).normalize()
}
