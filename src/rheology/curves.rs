//! Reference curves of the relative viscosity `eta_r(phi)` of a suspension of rigid particles
//! at area (2D) or volume (3D) fraction `phi`.

use crate::error::{DpdError, Result};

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
        _ => Err(DpdError::InvalidParameter {
            name: "dim",
            value: dim.to_string(),
            reason: "must be 2 or 3",
        }),
    }
}

fn fraction(phi: f64) -> Result<f64> {
    if phi.is_finite() && (0.0..1.0).contains(&phi) {
        Ok(phi)
    } else {
        Err(DpdError::InvalidParameter {
            name: "phi",
            value: format!("{phi}"),
            reason: "a fraction must be finite and in [0, 1)",
        })
    }
}

fn packing(phi: f64, phi_m: f64) -> Result<f64> {
    fraction(phi)?;
    if !(phi_m.is_finite() && phi_m > 0.0 && phi_m <= 1.0) {
        return Err(DpdError::InvalidParameter {
            name: "phi_m",
            value: format!("{phi_m}"),
            reason: "the maximum packing must be in (0, 1]",
        });
    }
    if phi >= phi_m {
        return Err(DpdError::InvalidParameter {
            name: "phi",
            value: format!("{phi}"),
            reason: "must be below the maximum packing phi_m (the curve diverges there)",
        });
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
