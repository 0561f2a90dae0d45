//! Viscosities from a sheared run: the Lees-Edwards estimator, relative viscosities with
//! propagated (and correlated) errors, and the hydrodynamic radius from the dilute slope.

use crate::error::Result;
use crate::error::invalid;
use crate::observe::Estimate;
use std::f64::consts::PI;

/// The shear viscosity of a steady Lees-Edwards run, `eta = -<P_xy> / rate` (flow along x,
/// gradient along y, `P` the pressure tensor with the kinetic part taken relative to the
/// streaming profile and every virial, pairs' and bodies', included), with the standard error
/// `se(P_xy) / |rate|` (`None` when `P_xy` has none).
///
/// ```
/// use dpd_core::observe::Estimate;
/// use dpd_core::rheology::shear_viscosity;
/// let pxy = Estimate { mean: -0.15, stderr: Some(0.01), blocks: 20 };
/// let eta = shear_viscosity(pxy, 0.05)?;
/// assert!((eta.mean - 3.0).abs() < 1e-12 && (eta.stderr.unwrap() - 0.2).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn shear_viscosity(pxy: Estimate, rate: f64) -> Result<Estimate> {
    if !(rate.is_finite() && rate != 0.0) {
        return Err(invalid(
            "shear_rate",
            format!("{rate}"),
            "a viscosity needs a finite, non-zero shear rate",
        ));
    }
    Ok(Estimate {
        mean: -pxy.mean / rate,
        stderr: pxy.stderr.map(|se| se / rate.abs()),
        blocks: pxy.blocks,
    })
}

/// The relative viscosity `eta_r = eta / eta_0` of a suspension against its fluid, with the
/// independent errors of both propagated to first order:
/// `se(eta_r) = |eta_r| sqrt((se / eta)^2 + (se_0 / eta_0)^2)` (`None` unless both have one).
///
/// ```
/// use dpd_core::observe::Estimate;
/// use dpd_core::rheology::relative_viscosity;
/// let eta = Estimate { mean: 4.0, stderr: Some(0.3), blocks: 20 };
/// let eta0 = Estimate { mean: 2.0, stderr: Some(0.2), blocks: 20 };
/// let r = relative_viscosity(eta, eta0)?;
/// // 2 sqrt(0.075^2 + 0.1^2) = 0.25
/// assert!((r.mean - 2.0).abs() < 1e-15 && (r.stderr.unwrap() - 0.25).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn relative_viscosity(eta: Estimate, eta0: Estimate) -> Result<Estimate> {
    if !(eta0.mean.is_finite() && eta0.mean != 0.0) {
        return Err(invalid(
            "eta0",
            format!("{}", eta0.mean),
            "the reference viscosity must be finite and non-zero",
        ));
    }
    let eta_r = eta.mean / eta0.mean;
    let stderr = eta.stderr.zip(eta0.stderr).map(|(se, se0)| {
        eta_r.abs() * ((se / eta.mean).powi(2) + (se0 / eta0.mean).powi(2)).sqrt()
    });
    Ok(Estimate {
        mean: eta_r,
        stderr,
        blocks: eta.blocks.min(eta0.blocks),
    })
}

/// Relative viscosities of several suspensions against one shared reference run, with their
/// covariance: the reference's error is common to all of them, so
/// `cov(eta_r,j, eta_r,k) = eta_r,j eta_r,k (se_0 / eta_0)^2` for `j != k`, and the diagonal is
/// the square of [`relative_viscosity`]'s error.
#[derive(Clone, Debug, PartialEq)]
pub struct SharedReference {
    /// `eta_r,k` with its (marginal) standard error, in the order given.
    pub relative: Vec<Estimate>,
    /// The covariance matrix of the `eta_r,k` (row-major, `n x n`).
    pub covariance: Vec<Vec<f64>>,
}

impl SharedReference {
    /// The relative viscosities of `etas` against `eta0` (one run, shared by all).
    ///
    /// ```
    /// use dpd_core::observe::Estimate;
    /// use dpd_core::rheology::SharedReference;
    /// let e = |mean, se| Estimate { mean, stderr: Some(se), blocks: 20 };
    /// let s = SharedReference::new(&[e(3.0, 0.0), e(4.0, 0.0)], e(2.0, 0.1))?;
    /// // only the shared reference is uncertain: the two are fully correlated
    /// let c = &s.covariance;
    /// assert!((c[0][1] / (c[0][0] * c[1][1]).sqrt() - 1.0).abs() < 1e-12);
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn new(etas: &[Estimate], eta0: Estimate) -> Result<Self> {
        let relative = etas
            .iter()
            .map(|&e| relative_viscosity(e, eta0))
            .collect::<Result<Vec<_>>>()?;
        let se0 = eta0.error_bar("eta0")?;
        let diagonal = relative
            .iter()
            .map(|r| r.error_bar("etas"))
            .collect::<Result<Vec<_>>>()?;
        let shared = (se0 / eta0.mean).powi(2);
        let covariance = (0..relative.len())
            .map(|j| {
                (0..relative.len())
                    .map(|k| {
                        if j == k {
                            diagonal[j].powi(2)
                        } else {
                            relative[j].mean * relative[k].mean * shared
                        }
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            relative,
            covariance,
        })
    }

    /// The standard error of the difference `eta_r,j - eta_r,k`, covariance included (smaller
    /// than the independent sum when both share the reference).
    pub fn difference_stderr(&self, j: usize, k: usize) -> Result<f64> {
        let n = self.relative.len();
        for (name, i) in [("j", j), ("k", k)] {
            if i >= n {
                return Err(invalid(name, i.to_string(), "no such relative viscosity"));
            }
        }
        let c = &self.covariance;
        Ok((c[j][j] + c[k][k] - 2.0 * c[j][k]).max(0.0).sqrt())
    }
}

/// One suspension run for the dilute fit: its number of bodies and its viscosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DilutePoint {
    /// Bodies in the box.
    pub n_bodies: usize,
    /// Its viscosity `eta` (not relative).
    pub eta: Estimate,
}

/// The hydrodynamic radius from the dilute Einstein slope (see [`hydrodynamic_radius`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HydrodynamicFit {
    /// Slope of `eta_r - 1` against the number of bodies, through the origin.
    pub slope: f64,
    /// Its standard error (the points' errors and, correlated over all, the reference's);
    /// `None` when a point or the reference has no error bar.
    pub slope_stderr: Option<f64>,
    /// The hydrodynamic radius `r_h`.
    pub radius: f64,
    /// Its standard error, `None` with [`Self::slope_stderr`].
    pub radius_stderr: Option<f64>,
    /// Suspension points in the fit.
    pub points: usize,
}

/// The hydrodynamic radius `r_h` of a body from the dilute limit of the relative viscosity:
/// Einstein's `eta_r - 1 = [eta] phi_h` with `phi_h = N v(r_h) / V` (`v = pi r^2` in 2D,
/// `4 pi r^3 / 3` in 3D, `[eta]` = 2 or 2.5) is a line through the origin in the number of
/// bodies `N`. Its slope `s` is fitted by least squares on `points`, the suspensions, against
/// their fluid `eta0` (one run shared by all points); then `r_h = (s V / ([eta] c_d))^(1/d)`.
/// The slope's error carries each point's error (`d s / d eta_k = N_k / (eta_0 S_xx)`) and the
/// reference's, which is common to every point (`d s / d eta_0 = -sum N_k eta_k /
/// (eta_0^2 S_xx)`); `se(r_h) = r_h se(s) / (d s)`. A slope that is not positive (viscosities
/// at or below the fluid's, within noise) has no radius: that is an error saying so.
///
/// ```
/// use dpd_core::observe::Estimate;
/// use dpd_core::rheology::{hydrodynamic_radius, DilutePoint};
/// // synthetic: 2D box of area 100, r_h = 0.3, exactly on Einstein's line
/// let (area, r_h) = (100.0, 0.3f64);
/// let eta0 = Estimate { mean: 3.0, stderr: Some(0.0), blocks: 20 };
/// let point = |n: usize| {
///     let eta_r = 1.0 + 2.0 * n as f64 * std::f64::consts::PI * r_h * r_h / area;
///     DilutePoint { n_bodies: n, eta: Estimate { mean: 3.0 * eta_r, stderr: Some(0.0), blocks: 20 } }
/// };
/// let fit = hydrodynamic_radius(2, area, &[point(10), point(20)], eta0)?;
/// assert!((fit.radius - r_h).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn hydrodynamic_radius(
    dim: usize,
    volume: f64,
    points: &[DilutePoint],
    eta0: Estimate,
) -> Result<HydrodynamicFit> {
    let intrinsic = super::intrinsic_viscosity(dim)?;
    crate::error::positive("volume", volume)?;
    if !(eta0.mean.is_finite() && eta0.mean != 0.0) {
        return Err(invalid(
            "eta0",
            format!("{}", eta0.mean),
            "the reference viscosity must be finite and non-zero",
        ));
    }
    let pts: Vec<&DilutePoint> = points.iter().filter(|p| p.n_bodies > 0).collect();
    if pts.is_empty() {
        return Err(invalid(
            "points",
            "no suspension",
            "the fit needs at least one run with bodies",
        ));
    }
    let eta0_mean = eta0.mean;
    let sxx: f64 = pts.iter().map(|p| (p.n_bodies as f64).powi(2)).sum();
    let sxy: f64 = pts
        .iter()
        .map(|p| p.n_bodies as f64 * (p.eta.mean / eta0_mean - 1.0))
        .sum();
    let slope = sxy / sxx;
    if slope.is_nan() || slope <= 0.0 {
        return Err(invalid(
            "points",
            format!("dilute slope {slope:.4}"),
            "the viscosity does not rise above the fluid's: no hydrodynamic radius",
        ));
    }
    let var_k: Option<f64> = pts
        .iter()
        .map(|p| {
            p.eta
                .stderr
                .map(|se| (p.n_bodies as f64 * se / (eta0_mean * sxx)).powi(2))
        })
        .sum();
    let d0: f64 = pts
        .iter()
        .map(|p| p.n_bodies as f64 * p.eta.mean)
        .sum::<f64>()
        / (eta0_mean * eta0_mean * sxx);
    let slope_stderr = var_k
        .zip(eta0.stderr)
        .map(|(v, se0)| (v + (d0 * se0).powi(2)).sqrt());
    let radius = if dim == 2 {
        (slope * volume / (intrinsic * PI)).sqrt()
    } else {
        (slope * volume / (intrinsic * 4.0 / 3.0 * PI)).cbrt()
    };
    let radius_stderr = slope_stderr.map(|se| radius * se / (dim as f64 * slope));
    Ok(HydrodynamicFit {
        slope,
        slope_stderr,
        radius,
        radius_stderr,
        points: pts.len(),
    })
}

/// [`hydrodynamic_radius`] with a second-order term: `eta_r - 1 = [eta] phi_h + c2 phi_h^2`,
/// Batchelor's `c2 = 6.2` for Brownian hard spheres at low shear (5.2 at high shear; J.
/// Fluid Mech. 83, 97, 1977), solved by fixed point: the Einstein fit of the points with
/// `eta_0 c2 phi_k(r)^2` taken off each, `r` from the previous fit, until `r` changes by
/// less than `1e-12` (the term is small in the dilute range, so the map contracts; at most
/// 200 rounds). Fitted at phi up to 0.1 with Einstein alone, `r_h` absorbs the second order
/// and comes out too large (by 5-6 % for the spheres of docs/hard_spheres.md). The error is
/// the Einstein fit's scaled by `[eta] / ([eta] + 2 c2 phi_w)` (the slope of the model in
/// `phi`, with `phi_w` the fit's mean fraction weighted by `N^2`); `c2 = 0` is
/// [`hydrodynamic_radius`] itself.
pub fn hydrodynamic_radius_second_order(
    dim: usize,
    volume: f64,
    points: &[DilutePoint],
    eta0: Estimate,
    c2: f64,
) -> Result<HydrodynamicFit> {
    crate::error::non_negative("c2", c2)?;
    let intrinsic = super::intrinsic_viscosity(dim)?;
    let mut fit = hydrodynamic_radius(dim, volume, points, eta0)?;
    if c2 == 0.0 {
        return Ok(fit);
    }
    let phi = |n: usize, r: f64| -> Result<f64> { Ok(n as f64 * body_volume(dim, r)? / volume) };
    for _ in 0..200 {
        let corrected: Vec<DilutePoint> = points
            .iter()
            .map(|p| {
                let f = phi(p.n_bodies, fit.radius)?;
                Ok(DilutePoint {
                    n_bodies: p.n_bodies,
                    eta: Estimate {
                        mean: p.eta.mean - eta0.mean * c2 * f * f,
                        ..p.eta
                    },
                })
            })
            .collect::<Result<_>>()?;
        let next = hydrodynamic_radius(dim, volume, &corrected, eta0)?;
        let done = (next.radius - fit.radius).abs() < 1e-12;
        fit = next;
        if done {
            let (mut num, mut den) = (0.0, 0.0);
            for p in points.iter().filter(|p| p.n_bodies > 0) {
                let w = (p.n_bodies as f64).powi(2);
                num += w * phi(p.n_bodies, fit.radius)?;
                den += w;
            }
            let scale = intrinsic / (intrinsic + 2.0 * c2 * num / den);
            fit.radius_stderr = fit.radius_stderr.map(|se| se * scale);
            fit.slope_stderr = fit.slope_stderr.map(|se| se * scale);
            return Ok(fit);
        }
    }
    Err(invalid(
        "c2",
        c2,
        "the second-order fit does not converge: the points are not dilute",
    ))
}

/// Volume of one body of radius `r`: `pi r^2` in 2D, `4 pi r^3 / 3` in 3D.
fn body_volume(dim: usize, r: f64) -> Result<f64> {
    match dim {
        2 => Ok(PI * r * r),
        3 => Ok(4.0 / 3.0 * PI * r * r * r),
        _ => Err(invalid("dim", dim.to_string(), "must be 2 or 3")),
    }
}

/// The area (2D) or volume (3D) fraction of `n` bodies of radius `radius` in a box of
/// `volume`: `phi = n pi r^2 / A` or `n 4 pi r^3 / (3 V)`.
///
/// ```
/// use dpd_core::rheology::fraction_of;
/// let phi = fraction_of(2, 22, 0.38, 100.0)?;
/// assert!((phi - 0.0998).abs() < 1e-4);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn fraction_of(dim: usize, n: usize, radius: f64, volume: f64) -> Result<f64> {
    crate::error::positive("radius", radius)?;
    crate::error::positive("volume", volume)?;
    if dim == 2 {
        // the operation order of the 2D formula is kept from the examples (same bits)
        Ok(n as f64 * PI * radius * radius / volume)
    } else {
        Ok(n as f64 * body_volume(dim, radius)? / volume)
    }
}

/// The number of bodies of radius `radius` that make fraction `phi` of a box of `volume`,
/// rounded to the nearest whole body. Rejects a radius that is not finite and positive, a
/// fraction outside `[0, 1)`, and counts beyond 10^9 (a tiny radius).
///
/// ```
/// use dpd_core::rheology::bodies_for_fraction;
/// assert_eq!(bodies_for_fraction(2, 0.2, 0.38, 100.0)?, 44);
/// assert!(bodies_for_fraction(2, 0.2, 0.0, 100.0).is_err());
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn bodies_for_fraction(dim: usize, phi: f64, radius: f64, volume: f64) -> Result<usize> {
    crate::error::positive("radius", radius)?;
    crate::error::positive("volume", volume)?;
    if !(phi.is_finite() && (0.0..1.0).contains(&phi)) {
        return Err(invalid(
            "phi",
            format!("{phi}"),
            "a fraction must be finite and in [0, 1)",
        ));
    }
    let n = if dim == 2 {
        phi * volume / (PI * radius * radius)
    } else {
        phi * volume / body_volume(dim, radius)?
    };
    let n = n.round();
    if n.is_nan() || n > 1e9 {
        return Err(invalid(
            "radius",
            format!("{radius}"),
            "gives more than 10^9 bodies at this fraction",
        ));
    }
    Ok(n as usize)
}
