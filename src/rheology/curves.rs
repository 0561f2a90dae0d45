//! Reference curves of the relative viscosity `eta_r(phi)` of a suspension of rigid particles
//! at area (2D) or volume (3D) fraction `phi`.

use crate::error::Result;
use crate::error::invalid;

/// Intrinsic viscosity `[eta]` of rigid disks in 2D: 2 (Brady 1983, the 2D Einstein
/// coefficient).
pub const INTRINSIC_2D: f64 = 2.0;

/// Intrinsic viscosity `[eta]` of rigid spheres in 3D: 5/2 (Einstein 1906, 1911).
pub const INTRINSIC_3D: f64 = 2.5;

/// Maximum packings often used with the Krieger-Dougherty and Quemada curves for disks:
/// random close packing (0.82) and hexagonal packing (`pi / (2 sqrt 3)` = 0.9069).
pub const DISK_PACKINGS: [f64; 2] = [0.82, 0.9069];

/// The intrinsic viscosity of dimension `dim` (2 or 3): [`INTRINSIC_2D`] or [`INTRINSIC_3D`].
pub fn intrinsic_viscosity(dim: usize) -> Result<f64> {
    match dim {
        2 => Ok(INTRINSIC_2D),
        3 => Ok(INTRINSIC_3D),
        _ => Err(invalid("dim", dim.to_string(), "must be 2 or 3")),
    }
}

fn fraction(phi: f64) -> Result<f64> {
    if phi.is_finite() && (0.0..1.0).contains(&phi) {
        Ok(phi)
    } else {
        Err(invalid(
            "phi",
            format!("{phi}"),
            "a fraction must be finite and in [0, 1)",
        ))
    }
}

fn packing(phi: f64, phi_m: f64) -> Result<f64> {
    fraction(phi)?;
    if !(phi_m.is_finite() && phi_m > 0.0 && phi_m <= 1.0) {
        return Err(invalid(
            "phi_m",
            format!("{phi_m}"),
            "the maximum packing must be in (0, 1]",
        ));
    }
    if phi >= phi_m {
        return Err(invalid(
            "phi",
            format!("{phi}"),
            "must be below the maximum packing phi_m (the curve diverges there)",
        ));
    }
    Ok(phi_m)
}

/// Einstein's dilute limit `eta_r = 1 + [eta] phi`: `1 + 2 phi` for disks in 2D,
/// `1 + 2.5 phi` for spheres in 3D.
///
/// ```
/// use dpd_core::rheology::einstein;
/// assert_eq!(einstein(0.1, 2)?, 1.2);
/// assert_eq!(einstein(0.1, 3)?, 1.25);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn einstein(phi: f64, dim: usize) -> Result<f64> {
    Ok(1.0 + intrinsic_viscosity(dim)? * fraction(phi)?)
}

/// Batchelor's second-order result for spheres in 3D (Batchelor 1977, Brownian, pure
/// straining): `eta_r = 1 + 2.5 phi + 6.2 phi^2`.
///
/// ```
/// use dpd_core::rheology::batchelor;
/// assert!((batchelor(0.1)? - 1.312).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn batchelor(phi: f64) -> Result<f64> {
    let phi = fraction(phi)?;
    Ok(1.0 + 2.5 * phi + 6.2 * phi * phi)
}

/// de Kruif, van Iersel, Vrij and Russel (J. Chem. Phys. 83, 4717, 1985), the low-shear
/// viscosity of Brownian hard spheres measured to `phi` about 0.35:
/// `eta_0 = 1 + 2.5 phi + 4 phi^2 + 42 phi^3` (quoted errors: `4 +- 2`, `42 +- 10`).
///
/// ```
/// use dpd_core::rheology::de_kruif;
/// assert!((de_kruif(0.1)? - 1.332).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn de_kruif(phi: f64) -> Result<f64> {
    let phi = fraction(phi)?;
    Ok(1.0 + 2.5 * phi + 4.0 * phi * phi + 42.0 * phi * phi * phi)
}

/// Krieger and Dougherty (1959): `eta_r = (1 - phi / phi_m)^(-[eta] phi_m)`, with intrinsic
/// viscosity `intrinsic` (2 for disks, 2.5 for spheres) and maximum packing `phi_m`. Its slope
/// at `phi = 0` is `[eta]`, Einstein's.
///
/// ```
/// use dpd_core::rheology::krieger_dougherty;
/// let kd = krieger_dougherty(0.2, 0.82, 2.0)?;
/// assert!((kd - (1.0f64 - 0.2 / 0.82).powf(-1.64)).abs() < 1e-15);
/// assert!(krieger_dougherty(0.9, 0.82, 2.0).is_err()); // beyond the maximum packing
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn krieger_dougherty(phi: f64, phi_m: f64, intrinsic: f64) -> Result<f64> {
    let phi_m = packing(phi, phi_m)?;
    crate::error::positive("intrinsic", intrinsic)?;
    Ok((1.0 - phi / phi_m).powf(-intrinsic * phi_m))
}

/// Quemada (1977): `eta_r = (1 - phi / phi_m)^-2` with maximum packing `phi_m`.
///
/// ```
/// use dpd_core::rheology::quemada;
/// assert!((quemada(0.41, 0.82)? - 4.0).abs() < 1e-12);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn quemada(phi: f64, phi_m: f64) -> Result<f64> {
    let phi_m = packing(phi, phi_m)?;
    Ok((1.0 - phi / phi_m).powi(-2))
}

/// The self-diffusion coefficient of a sphere of radius `r` in a periodic cube of side `l`:
/// Stokes-Einstein `kBT / (6 pi eta r)` (stick) with Hasimoto's correction for the periodic
/// images, `D_L = D (1 - 2.837 r / l + 4.19 (r / l)^3)` (H. Hasimoto, J. Fluid Mech. 5, 317,
/// 1959; the 1/L term as Duenweg and Kremer, J. Chem. Phys. 99, 6983, 1993, found it for the
/// self-diffusion of a periodic fluid).
///
/// ```
/// use dpd_core::rheology::{hasimoto_diffusion, stokes_einstein_radius};
/// let d = hasimoto_diffusion(1.0, 0.87, 0.7, 10.0)?;
/// assert!((stokes_einstein_radius(1.0, 0.87, d, 10.0)? - 0.7).abs() < 1e-10);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn hasimoto_diffusion(kbt: f64, eta: f64, r: f64, l: f64) -> Result<f64> {
    for (name, v) in [("kbt", kbt), ("eta", eta), ("r", r), ("l", l)] {
        crate::error::positive(name, v)?;
    }
    let x = r / l;
    Ok(kbt / (6.0 * std::f64::consts::PI * eta * r) * (1.0 - 2.837 * x + 4.19 * x.powi(3)))
}

/// The radius whose [`hasimoto_diffusion`] is `d` in a periodic cube of side `l`: the
/// Stokes-Einstein radius of a measured self-diffusion coefficient, found by bisection for
/// `r` below `l / 4` (where the correction still falls with `r`).
pub fn stokes_einstein_radius(kbt: f64, eta: f64, d: f64, l: f64) -> Result<f64> {
    crate::error::positive("d", d)?;
    let (mut lo, mut hi) = (1e-9 * l, 0.25 * l);
    if hasimoto_diffusion(kbt, eta, hi, l)? > d {
        return Err(invalid(
            "d",
            d,
            "below the Stokes-Einstein diffusion of any sphere up to a quarter of the box",
        ));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hasimoto_diffusion(kbt, eta, mid, l)? > d {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Random close packing of monodisperse spheres, the usual `phi_m` of the Krieger-Dougherty
/// and Quemada curves in 3D (about 0.64).
pub const SPHERE_RANDOM_CLOSE_PACKING: f64 = 0.64;

/// Which curve [`fit_max_packing`] fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PackingCurve {
    /// [`krieger_dougherty`] with the dimension's intrinsic viscosity.
    KriegerDougherty,
    /// [`quemada`].
    Quemada,
}

/// The maximum packing `phi_m` that fits measured relative viscosities best, with its error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingFit {
    /// The best `phi_m`.
    pub phi_m: f64,
    /// Half the width of the interval where `chi^2` stays within 1 of its minimum (one
    /// standard error for one fitted parameter); `None` when that interval reaches the end of
    /// the search range (`phi_m` not bounded by the data).
    pub stderr: Option<f64>,
    /// `chi^2` at the best `phi_m`, and the number of points.
    pub chi2: f64,
    /// Points in the fit.
    pub points: usize,
}

/// Fit `phi_m` of `curve` (dimension `dim`: its intrinsic viscosity for Krieger-Dougherty) to
/// points `(phi, eta_r, stderr of eta_r)` by weighted least squares: `chi^2(phi_m) =
/// sum ((eta_r - curve(phi; phi_m)) / stderr)^2`, minimised over `phi_m` in
/// `(max phi, 1]` on a fine grid refined by golden sections. The error is from `chi^2 <=
/// chi^2_min + 1`.
///
/// Errors: fewer than one point, a point with a non-finite value, `phi` outside `[0, 1)` or a
/// standard error that is not finite and `> 0` (named `"points"`); `dim` not 2 or 3.
///
/// ```
/// use dpd_core::rheology::{fit_max_packing, krieger_dougherty, PackingCurve};
/// let points: Vec<(f64, f64, f64)> = [0.1, 0.2, 0.3, 0.4]
///     .iter()
///     .map(|&phi| (phi, krieger_dougherty(phi, 0.6, 2.5).unwrap(), 0.01))
///     .collect();
/// let fit = fit_max_packing(3, &points, PackingCurve::KriegerDougherty)?;
/// assert!((fit.phi_m - 0.6).abs() < 1e-6);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub fn fit_max_packing(
    dim: usize,
    points: &[(f64, f64, f64)],
    curve: PackingCurve,
) -> Result<PackingFit> {
    let intrinsic = intrinsic_viscosity(dim)?;
    let bad = |reason: &'static str| invalid("points", format!("{points:?}"), reason);
    if points.is_empty() {
        return Err(bad("a fit needs at least one point"));
    }
    for &(phi, eta, se) in points {
        if !(phi.is_finite() && (0.0..1.0).contains(&phi) && eta.is_finite()) {
            return Err(bad("every phi must be in [0, 1) and every eta_r finite"));
        }
        if !(se.is_finite() && se > 0.0) {
            return Err(bad("every standard error must be finite and > 0"));
        }
    }
    let largest = points.iter().map(|p| p.0).fold(0.0, f64::max);
    let lo = largest + 1e-6;
    let hi = 1.0;
    let chi2 = |phi_m: f64| -> f64 {
        points
            .iter()
            .map(|&(phi, eta, se)| {
                let model = match curve {
                    PackingCurve::KriegerDougherty => krieger_dougherty(phi, phi_m, intrinsic),
                    PackingCurve::Quemada => quemada(phi, phi_m),
                };
                model.map_or(f64::INFINITY, |m| ((eta - m) / se).powi(2))
            })
            .sum()
    };
    // a grid first (chi^2 need not be unimodal near the pole), then golden sections
    let n = 2000;
    let grid: Vec<f64> = (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect();
    let values: Vec<f64> = grid.iter().map(|&x| chi2(x)).collect();
    let k = values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(k, _)| k);
    let (mut a, mut b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(n)]);
    let g = 0.5 * (5.0_f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if chi2(c) < chi2(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let phi_m = 0.5 * (a + b);
    let best = chi2(phi_m);
    // where chi^2 crosses best + 1 on each side, by bisection from the best point
    let crossing = |end: f64| -> Option<f64> {
        if chi2(end) <= best + 1.0 {
            return None;
        }
        let (mut inside, mut outside) = (phi_m, end);
        for _ in 0..100 {
            let m = 0.5 * (inside + outside);
            if chi2(m) <= best + 1.0 {
                inside = m;
            } else {
                outside = m;
            }
        }
        Some(0.5 * (inside + outside))
    };
    let stderr = match (crossing(lo), crossing(hi)) {
        (Some(l), Some(h)) => Some(0.5 * (h - l)),
        _ => None,
    };
    Ok(PackingFit {
        phi_m,
        stderr,
        chi2: best,
        points: points.len(),
    })
}
