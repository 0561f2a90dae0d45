//! Site layouts: where a rigid body's reference sites sit in its own frame.

use super::rotation::RigidDim;
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{D2, D3, Dim, Vect, Vector};
use glam::{DVec2, DVec3};

/// Side of the paper's square of 4 sites (Section 3, Fig. 1), in units of `r_c`.
pub const PAPER_SQUARE_SIDE: f64 = 0.25;

/// Smallest distance [`SiteLayout::from_offsets`] allows between two sites, in the simulation's
/// length unit (`r_c = 1` in the paper); closer sites are treated as overlapping. Use
/// [`SiteLayout::with_min_separation`] for another bound.
pub const MIN_SITE_SEPARATION: f64 = 1e-3;

/// Most sites a layout may have. The overlap check is `O(n^2)` and every site becomes a
/// particle, so a bound keeps a mistyped radius or count (a ring of radius `1e8` would ask for
/// 2.4e9 sites, about 39 GB) an error instead of an allocation; a ring of this many sites at
/// [`RING_SPACING`] has radius about 170 `r_c`, far beyond any calibrated colloid.
pub const MAX_SITES: usize = 4096;

/// The error for a site count above [`MAX_SITES`].
fn too_many_sites(name: &'static str, value: String) -> DpdError {
    invalid(name, value, "asks for more sites than MAX_SITES (4096)")
}

/// The reference sites of a rigid body as offsets in the body frame, centred on their centroid
/// (the centre of mass when all constituents have equal mass).
///
/// A layout always has at least one site, finite offsets and no two sites closer than its
/// minimum separation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "", try_from = "LayoutData<D>", into = "LayoutData<D>")]
pub struct SiteLayout<D: Dim> {
    offsets: Vec<Vect<D>>,
}

/// A [`SiteLayout`]'s offsets as a checkpoint holds them, exactly (not re-centred), checked
/// when read back.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct LayoutData<D: Dim> {
    offsets: Vec<Vect<D>>,
}

impl<D: Dim> From<SiteLayout<D>> for LayoutData<D> {
    fn from(l: SiteLayout<D>) -> Self {
        Self { offsets: l.offsets }
    }
}

impl<D: Dim> TryFrom<LayoutData<D>> for SiteLayout<D> {
    type Error = DpdError;
    fn try_from(d: LayoutData<D>) -> Result<Self> {
        SiteLayout::from_raw_offsets(d.offsets)
    }
}

/// Principal moments of inertia of a layout with given masses, and where its principal frame is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalInertia<D: RigidDim> {
    /// Principal moments (2D: `sum m |b|^2`; 3D: ascending, non-negative; a moment below `1e-12`
    /// times the largest is exactly zero, so a linear body has one zero moment and a single site
    /// three).
    pub moments: D::Inertia,
    /// Rotation from the principal frame to the layout frame: the layout offset of a site is
    /// `rotate(axes, p)` with `p` its offset in the principal frame (identity in 2D).
    pub axes: D::Rotation,
    /// The mass-weighted centre of the sites in the layout frame, about which the moments are
    /// taken; zero when the masses are equal (the layout is centred on its centroid).
    pub centre: Vect<D>,
}

impl<D: Dim> SiteLayout<D> {
    /// A layout from body-frame offsets, re-centred on their centroid, with the default
    /// minimum separation [`MIN_SITE_SEPARATION`].
    ///
    /// Errors: no offsets or more than [`MAX_SITES`] (`InvalidParameter` named `"sites"`), a
    /// non-finite offset or one whose squared length overflows, before or after centring
    /// (`"site offset"`), two sites closer than the minimum ([`DpdError::OverlappingSites`]).
    pub fn from_offsets(offsets: Vec<Vect<D>>) -> Result<Self> {
        Self::with_min_separation(offsets, MIN_SITE_SEPARATION)
    }

    /// As [`SiteLayout::from_offsets`], with the minimum separation `min_separation`
    /// (finite, `> 0`).
    pub fn with_min_separation(offsets: Vec<Vect<D>>, min_separation: f64) -> Result<Self> {
        positive("min_separation", min_separation)?;
        if offsets.is_empty() {
            return Err(invalid("sites", "0", "a body needs at least one site"));
        }
        if offsets.len() > MAX_SITES {
            return Err(too_many_sites("sites", offsets.len().to_string()));
        }
        check_finite_offsets(&offsets)?;
        let centroid = offsets.iter().fold(Vect::<D>::ZERO, |s, &b| s + b) / offsets.len() as f64;
        let offsets: Vec<Vect<D>> = offsets.into_iter().map(|b| b - centroid).collect();
        // huge offsets can overflow the centroid's sum: check again after centring
        check_finite_offsets(&offsets)?;
        for (i, &a) in offsets.iter().enumerate() {
            for (j, &b) in offsets.iter().enumerate().skip(i + 1) {
                let distance = (a - b).length_squared().sqrt();
                if distance < min_separation {
                    return Err(DpdError::OverlappingSites {
                        first: i,
                        second: j,
                        distance,
                        minimum: min_separation,
                    });
                }
            }
        }
        Ok(Self { offsets })
    }

    /// The body-frame offsets, centred on their centroid.
    pub fn offsets(&self) -> &[Vect<D>] {
        &self.offsets
    }

    /// Number of sites (at least one).
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// Always false: a layout has at least one site.
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }

    /// Largest distance of a site from the centroid, so that a scene can reject a body wider
    /// than half the box.
    pub fn max_radius(&self) -> f64 {
        self.offsets
            .iter()
            .map(|b| b.length_squared())
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Smallest distance between two sites (`f64::INFINITY` for a single site).
    pub fn min_separation(&self) -> f64 {
        let mut best = f64::INFINITY;
        for (i, &a) in self.offsets.iter().enumerate() {
            for &b in &self.offsets[i + 1..] {
                best = best.min((a - b).length_squared());
            }
        }
        best.sqrt()
    }
}

impl<D: RigidDim> SiteLayout<D> {
    /// Principal moments of inertia of point masses `masses` (one per site, finite and `> 0`) at
    /// the sites, about their centre of mass: 2D `sum m |b|^2`; 3D the tensor
    /// `sum m (|b|^2 1 - b b^T)` diagonalised (Jacobi), with the principal axes as a rotation.
    ///
    /// Degenerate bodies do not fail: a single site has zero moments, a linear 3D body one zero
    /// moment (the first, about the line). Such a body cannot be a [`super::Rotor`], which
    /// rejects zero moments.
    ///
    /// Errors: `LengthMismatch` named `"masses"`, `InvalidParameter` named `"mass"`.
    pub fn inertia(&self, masses: &[f64]) -> Result<PrincipalInertia<D>> {
        if masses.len() != self.offsets.len() {
            return Err(DpdError::LengthMismatch {
                name: "masses",
                found: masses.len(),
                expected: self.offsets.len(),
            });
        }
        for &m in masses {
            positive("mass", m)?;
        }
        let total: f64 = masses.iter().sum();
        let centre = self
            .offsets
            .iter()
            .zip(masses)
            .fold(Vect::<D>::ZERO, |s, (&b, &m)| s + b * m)
            / total;
        let relative: Vec<Vect<D>> = self.offsets.iter().map(|&b| b - centre).collect();
        // finite masses can still overflow in their sum or in the moments; every moment is at
        // most the second moment sum m |b|^2, so that one being finite is enough
        let second: f64 = relative
            .iter()
            .zip(masses)
            .map(|(b, m)| m * b.length_squared())
            .sum();
        if !(total.is_finite() && centre.is_finite() && second.is_finite()) {
            return Err(invalid(
                "mass",
                format!("total {total}"),
                "the total mass, the centre of mass or the moments of inertia overflow",
            ));
        }
        let (moments, axes) = D::principal_inertia(&relative, masses);
        Ok(PrincipalInertia {
            moments,
            axes,
            centre,
        })
    }
}

impl SiteLayout<D2> {
    /// Four sites at the corners of a square of side `side` (finite, `> 0`), edges along the
    /// axes; `square(PAPER_SQUARE_SIDE)` is the paper's colloid.
    pub fn square(side: f64) -> Result<Self> {
        let h = 0.5 * positive("side", side)?;
        Self::from_offsets(vec![
            DVec2::new(-h, -h),
            DVec2::new(h, -h),
            DVec2::new(h, h),
            DVec2::new(-h, h),
        ])
    }

    /// `n` sites at the vertices of a regular polygon of circumradius `radius` (finite, `> 0`),
    /// the first on the `+x` axis. `n = 1` is a single site at the origin, `n = 2` a dumbbell.
    /// `n` is at most [`MAX_SITES`] (checked before anything is allocated).
    pub fn polygon(n: usize, radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        if n == 0 {
            return Err(invalid("sites", "0", "a polygon needs at least one site"));
        }
        if n > MAX_SITES {
            return Err(too_many_sites("sites", n.to_string()));
        }
        let step = std::f64::consts::TAU / n as f64;
        Self::from_offsets(
            (0..n)
                .map(|k| DVec2::from_angle(step * k as f64) * radius)
                .collect(),
        )
    }
}

/// Target distance between neighbouring sites of a [`SiteLayout::ring`] (in `r_c`): about the
/// paper's square side, so that the constituents stay as close as in the paper's colloid.
pub const RING_SPACING: f64 = 0.26;

/// One measured point of the hydrodynamic calibration of [`SiteLayout::ring`], see
/// [`RING_CALIBRATION`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingCalibration {
    /// Radius of the ring of sites.
    pub ring_radius: f64,
    /// Number of sites, `SiteLayout::ring_sites(ring_radius)`.
    pub sites: usize,
    /// Exclusion radius: smallest q with `g(q) >= 0.01` around one colloid (paper eq. 25).
    pub exclusion_radius: f64,
    /// Hydrodynamic radius from the dilute Einstein slope `eta_r = 1 + 2 phi_h`.
    pub hydrodynamic_radius: f64,
    /// Standard error of `hydrodynamic_radius` (block averages, both viscosities).
    pub hydrodynamic_stderr: f64,
}

/// Measured hydrodynamic radii of spring-colloid rings in the paper's 2D fluid (`a = 18.75`,
/// `sigma = 3`, `s = 1/2`, `n = 4`, `kBT = 1`, `dt = 0.01`, `H = 3000`, balanced base), from the
/// `suspension_viscosity` example: box 10 x 10, Lees-Edwards shear rate 0.2 (at kBT = 1 the
/// relative viscosity of the paper's colloid at phi = 0.2 is the same at rates 0.05, 0.1 and 0.2
/// within its error), `eta = -<P_xy> / rate` with the tether virial, fluid and suspensions at
/// area fractions (from the exclusion radius) of about 0.05 and 0.1, `r_h` from the slope of
/// `eta_r - 1 = 2 pi r_h^2 N_c / A` fitted through the origin. The first entry is the paper's
/// square of side 0.25.
///
/// Each hydrodynamic radius is from 1,000,000 steps (10,000 time units) for the fluid and for
/// each suspension; exclusion radii from single-colloid RDF runs of 300,000 steps (the square)
/// and 50,000 steps (the rings). Measured:
///
/// | ring radius R | sites | exclusion radius | hydrodynamic radius r_h |
/// |---|---|---|---|
/// | 0.177 (paper square) | 4 | 0.38 | 0.273 +- 0.025 |
/// | 0.25 | 6 | 0.50 | 0.293 +- 0.039 |
/// | 0.35 | 8 | 0.59 | 0.395 +- 0.043 |
/// | 0.50 | 12 | 0.74 | 0.567 +- 0.047 |
///
/// Checks, same protocol: twelve sites at R = 0.35 (denser) give an exclusion radius of 0.71
/// but r_h = 0.372 +- 0.049, no larger than eight sites (more sites widen the exclusion zone, not
/// the hydrodynamic size); the ring of 12 at R = 0.5 at rate 0.1 gives 0.457 +- 0.079, within 1.2
/// standard errors of its rate-0.2 value.
///
/// The hydrodynamic radius is 0.55 to 0.77 of the exclusion radius; it grows with the ring
/// (`r_h = 0.10 + 0.88 R` by the weighted fit, so r_h from 0.26 to 0.55 can be asked for)
/// while the exclusion radius is about `R + 0.2` to `R + 0.25`. Rings wider than 0.5 are not calibrated: inside a ring of radius above `r_c / 2`
/// the soft repulsion no longer pushes a solvent particle out.
pub const RING_CALIBRATION: [RingCalibration; 4] = [
    RingCalibration {
        ring_radius: PAPER_SQUARE_SIDE * std::f64::consts::FRAC_1_SQRT_2,
        sites: 4,
        exclusion_radius: 0.38,
        hydrodynamic_radius: 0.273,
        hydrodynamic_stderr: 0.025,
    },
    RingCalibration {
        ring_radius: 0.25,
        sites: 6,
        exclusion_radius: 0.50,
        hydrodynamic_radius: 0.293,
        hydrodynamic_stderr: 0.039,
    },
    RingCalibration {
        ring_radius: 0.35,
        sites: 8,
        exclusion_radius: 0.59,
        hydrodynamic_radius: 0.395,
        hydrodynamic_stderr: 0.043,
    },
    RingCalibration {
        ring_radius: 0.5,
        sites: 12,
        exclusion_radius: 0.74,
        hydrodynamic_radius: 0.567,
        hydrodynamic_stderr: 0.047,
    },
];

impl SiteLayout<D2> {
    /// Number of sites [`SiteLayout::ring`] puts on a ring of `radius`:
    /// `max(4, round(2 pi radius / RING_SPACING))` (4 for the paper's colloid, whose corners
    /// are at radius `0.25 / sqrt 2`); saturates at `usize::MAX` for a huge radius, 4 for a
    /// non-positive or NaN one.
    pub fn ring_sites(radius: f64) -> usize {
        ((std::f64::consts::TAU * radius / RING_SPACING).round() as usize).max(4)
    }

    /// A ring of [`SiteLayout::ring_sites`] sites at `radius` (finite, `> 0`): the family of
    /// colloids calibrated in [`RING_CALIBRATION`]. `ring(PAPER_SQUARE_SIDE / sqrt 2)` is the
    /// paper's square turned by 45 degrees. Errors: `radius` not finite and `> 0`, or so large
    /// that the ring would have more than [`MAX_SITES`] sites (both named `"radius"`).
    pub fn ring(radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        let n = Self::ring_sites(radius);
        if n > MAX_SITES {
            return Err(too_many_sites("radius", format!("{radius} ({n} sites)")));
        }
        Self::polygon(n, radius)
    }

    /// The ring ([`SiteLayout::ring`]) whose hydrodynamic radius in the paper's fluid at
    /// `kBT = 1` is `r_h`, from a weighted straight-line fit `r_h = c_0 + c_1 R` to the measured
    /// [`RING_CALIBRATION`], inverted for the ring radius `R`. Returns the layout and the ring
    /// radius.
    ///
    /// The measured hydrodynamic radius of these colloids is much smaller than their
    /// exclusion radius (the paper's square: 0.273 against 0.38), so ask for the size you need
    /// in the flow, not in `g(q)`. The calibration holds at `kBT = 1` only: at `kBT = 0.5` the
    /// paper's square measured `r_h = 0.375 +- 0.030` (rate 0.1; exclusion radius 0.48).
    ///
    /// Errors: `r_h` not finite or outside the calibrated range (between the fitted values at
    /// the smallest and the largest calibrated ring), named `"hydrodynamic_radius"`.
    pub fn with_hydrodynamic_radius(r_h: f64) -> Result<(Self, f64)> {
        positive("hydrodynamic_radius", r_h)?;
        let (c0, c1) = calibration_line(&RING_CALIBRATION);
        let lo = RING_CALIBRATION
            .iter()
            .map(|c| c.ring_radius)
            .fold(f64::INFINITY, f64::min);
        let hi = RING_CALIBRATION
            .iter()
            .map(|c| c.ring_radius)
            .fold(0.0, f64::max);
        let radius = (r_h - c0) / c1;
        if !(c1 > 0.0 && radius >= lo - 1e-12 && radius <= hi + 1e-12) {
            return Err(invalid(
                "hydrodynamic_radius",
                r_h.to_string(),
                "outside the measured calibration of rings (RING_CALIBRATION)",
            ));
        }
        Ok((Self::ring(radius.clamp(lo, hi))?, radius.clamp(lo, hi)))
    }
}

/// Reject a non-finite offset, or one too large to square (its distances would overflow).
fn check_finite_offsets<V: Vector>(offsets: &[V]) -> Result<()> {
    match offsets
        .iter()
        .enumerate()
        .find(|(_, b)| !b.length_squared().is_finite())
    {
        Some((i, b)) => Err(invalid(
            "site offset",
            format!("{b} (site {i})"),
            "must be finite, with a finite squared length",
        )),
        None => Ok(()),
    }
}

/// Weighted least-squares line `r_h = c0 + c1 R` through the calibration (weights
/// `1 / stderr^2`); `(NaN, NaN)` with fewer than two distinct radii.
fn calibration_line(table: &[RingCalibration]) -> (f64, f64) {
    weighted_line(
        table
            .iter()
            .map(|c| (c.ring_radius, c.hydrodynamic_radius, c.hydrodynamic_stderr)),
    )
}

/// Weighted least-squares line `y = c0 + c1 x` through `(x, y, stderr of y)` points (weights
/// `1 / stderr^2`); `(NaN, NaN)` with fewer than two distinct `x`.
pub fn weighted_line(points: impl Iterator<Item = (f64, f64, f64)>) -> (f64, f64) {
    let (mut n, mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y, se) in points {
        let w = 1.0 / (se * se);
        n += 1;
        sw += w;
        sx += w * x;
        sy += w * y;
        sxx += w * x * x;
        sxy += w * x * y;
    }
    let det = sw * sxx - sx * sx;
    if n < 2 || det.abs() < 1e-300 {
        return (f64::NAN, f64::NAN);
    }
    ((sxx * sy - sx * sxy) / det, (sw * sxy - sx * sy) / det)
}

impl SiteLayout<D3> {
    fn on_sphere(vertices: &[DVec3], radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        Self::from_offsets(vertices.iter().map(|v| v.normalize() * radius).collect())
    }

    /// Four sites at the vertices of a regular tetrahedron inscribed in a sphere of radius
    /// `radius` (finite, `> 0`); vertices along `(1, 1, 1)` and its images.
    pub fn tetrahedron(radius: f64) -> Result<Self> {
        Self::on_sphere(
            &[
                DVec3::new(1.0, 1.0, 1.0),
                DVec3::new(1.0, -1.0, -1.0),
                DVec3::new(-1.0, 1.0, -1.0),
                DVec3::new(-1.0, -1.0, 1.0),
            ],
            radius,
        )
    }

    /// Six sites at `+-radius` along each axis (a regular octahedron).
    pub fn octahedron(radius: f64) -> Result<Self> {
        Self::on_sphere(
            &[
                DVec3::X,
                DVec3::NEG_X,
                DVec3::Y,
                DVec3::NEG_Y,
                DVec3::Z,
                DVec3::NEG_Z,
            ],
            radius,
        )
    }

    /// Twelve sites at the vertices of a regular icosahedron inscribed in a sphere of radius
    /// `radius`: the cyclic permutations of `(0, +-1, +-phi)`, `phi` the golden ratio.
    pub fn icosahedron(radius: f64) -> Result<Self> {
        let phi = 0.5 * (1.0 + 5.0_f64.sqrt());
        let mut v = Vec::with_capacity(12);
        for s1 in [-1.0, 1.0] {
            for s2 in [-phi, phi] {
                v.push(DVec3::new(0.0, s1, s2));
                v.push(DVec3::new(s1, s2, 0.0));
                v.push(DVec3::new(s2, 0.0, s1));
            }
        }
        Self::on_sphere(&v, radius)
    }
}

impl<D: Dim> SiteLayout<D> {
    /// A layout with exactly these offsets, not re-centred (what a checkpoint restores: a
    /// restored layout must be bit for bit the saved one). Rejects no offsets
    /// and a non-finite offset.
    pub(crate) fn from_raw_offsets(offsets: Vec<Vect<D>>) -> Result<Self> {
        if offsets.is_empty() {
            return Err(invalid("sites", "0", "a body needs at least one site"));
        }
        if let Some((i, b)) = offsets.iter().enumerate().find(|(_, b)| !b.is_finite()) {
            return Err(invalid(
                "site offset",
                format!("{b} (site {i})"),
                "must be finite",
            ));
        }
        Ok(Self { offsets })
    }
}
