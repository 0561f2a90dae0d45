//! Spherical site layouts in 3D: geodesic shells (subdivided icosahedra) with as many sites as
//! it takes to keep the solvent out, optionally a filled core of inner shells.

use super::layout::{MAX_SITES, SiteLayout, weighted_line};
use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::D3;
use glam::DVec3;

/// Target distance between neighbouring sites of a [`SiteLayout::sphere`] shell (in `r_c`).
///
/// With the 3D standard fluid's `a = 25`, a solvent particle in the middle of a triangle of
/// sites this far apart sits `0.32 r_c` from three of them, about 17 kBT of repulsion. That
/// keeps a small shell closed, but a hollow shell of radius 1 or more has room inside where
/// nothing repels a particle that got through, and under shear solvent gets in
/// ([`crate::observe::LeakCheck`] found it in 45-100 % of the samples of sheared suspensions
/// of 42-site shells): [`SiteLayout::filled_sphere`], whose inner sites fill that room, is the
/// family calibrated in [`SPHERE_CALIBRATION`].
pub const SPHERE_SPACING: f64 = 0.55;

/// Largest geodesic frequency: `10 f^2 + 2` sites stay within [`MAX_SITES`].
pub const MAX_GEODESIC_FREQUENCY: usize = 20;

/// The twelve vertices of a regular icosahedron on the unit sphere (cyclic permutations of
/// `(0, +-1, +-phi)`, normalised).
fn icosahedron_vertices() -> Vec<DVec3> {
    let phi = 0.5 * (1.0 + 5.0_f64.sqrt());
    let mut v = Vec::with_capacity(12);
    for s1 in [-1.0, 1.0] {
        for s2 in [-phi, phi] {
            v.push(DVec3::new(0.0, s1, s2).normalize());
            v.push(DVec3::new(s1, s2, 0.0).normalize());
            v.push(DVec3::new(s2, 0.0, s1).normalize());
        }
    }
    v
}

/// The twenty faces of the icosahedron: the vertex triples whose three edges all have the
/// shortest length.
fn icosahedron_faces(v: &[DVec3]) -> Vec<[usize; 3]> {
    let edge2 = (v[0]
        - v[1..].iter().copied().fold(v[1], |best, w| {
            if (v[0] - w).length_squared() < (v[0] - best).length_squared() {
                w
            } else {
                best
            }
        }))
    .length_squared();
    let is_edge = |a: usize, b: usize| ((v[a] - v[b]).length_squared() - edge2).abs() < 1e-9;
    let mut faces = Vec::with_capacity(20);
    for i in 0..v.len() {
        for j in i + 1..v.len() {
            for k in j + 1..v.len() {
                if is_edge(i, j) && is_edge(j, k) && is_edge(i, k) {
                    faces.push([i, j, k]);
                }
            }
        }
    }
    faces
}

/// Unit directions of a geodesic shell of `frequency`: every face of the icosahedron cut into
/// `frequency^2` triangles, their corners projected onto the sphere, shared corners kept once
/// (`10 frequency^2 + 2` points, in a fixed order).
fn geodesic_directions(frequency: usize) -> Vec<DVec3> {
    let v = icosahedron_vertices();
    let f = frequency as f64;
    let mut out: Vec<DVec3> = Vec::with_capacity(10 * frequency * frequency + 2);
    for [a, b, c] in icosahedron_faces(&v) {
        for i in 0..=frequency {
            for j in 0..=frequency - i {
                let k = frequency - i - j;
                let p = ((i as f64 * v[a] + j as f64 * v[b] + k as f64 * v[c]) / f).normalize();
                // corners on an edge or a vertex are shared with neighbouring faces
                if !out.iter().any(|q| (*q - p).length_squared() < 1e-18) {
                    out.push(p);
                }
            }
        }
    }
    out
}

fn frequency_error(frequency: usize) -> DpdError {
    invalid(
        "frequency",
        frequency.to_string(),
        "a geodesic shell needs 1 <= frequency <= 20 (10 f^2 + 2 sites, MAX_SITES)",
    )
}

impl SiteLayout<D3> {
    /// A geodesic shell: the icosahedron of circumradius `radius` with each face cut into
    /// `frequency^2` triangles and their corners pushed out onto the sphere, `10 f^2 + 2`
    /// sites (12, 42, 92, 162, ...; frequency 1 is [`SiteLayout::icosahedron`]). Neighbouring
    /// sites are about `1.05 radius / frequency` apart.
    ///
    /// Errors: `radius` not finite and `> 0` (`"radius"`), `frequency` outside `1..=20`
    /// (`"frequency"`).
    pub fn geodesic(frequency: usize, radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        if !(1..=MAX_GEODESIC_FREQUENCY).contains(&frequency) {
            return Err(frequency_error(frequency));
        }
        Self::from_offsets(
            geodesic_directions(frequency)
                .into_iter()
                .map(|d| d * radius)
                .collect(),
        )
    }

    /// The geodesic frequency [`SiteLayout::sphere`] uses at `radius`: neighbouring sites
    /// about [`SPHERE_SPACING`] apart, `max(1, round(1.0515 radius / SPHERE_SPACING))` (the
    /// icosahedron's edge is `1.0515` times its circumradius). Saturates for a huge or NaN
    /// radius (then [`SiteLayout::sphere`] refuses it).
    pub fn sphere_frequency(radius: f64) -> usize {
        let edge = radius / (0.2 * std::f64::consts::TAU).sin();
        ((edge / SPHERE_SPACING).round() as usize).max(1)
    }

    /// The shell of sites on a sphere of `radius` at [`SPHERE_SPACING`]: the geodesic shell
    /// of [`SiteLayout::sphere_frequency`] (12 sites up to `radius` 0.78, 42 up to 1.31, 92
    /// up to 1.83, ...): the outer shell of [`SiteLayout::filled_sphere`]. Hollow, it lets
    /// solvent in under shear from radius 1 on (see [`SPHERE_SPACING`]).
    ///
    /// Errors: `radius` not finite and `> 0`, or so large that the shell would have more than
    /// [`MAX_SITES`] sites (both named `"radius"`).
    pub fn sphere(radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        let f = Self::sphere_frequency(radius);
        if f > MAX_GEODESIC_FREQUENCY {
            return Err(invalid(
                "radius",
                format!("{radius} (geodesic frequency {f})"),
                "asks for more sites than MAX_SITES (4096)",
            ));
        }
        Self::geodesic(f, radius)
    }

    /// A filled sphere: the shell [`SiteLayout::sphere`] at `radius` and inner shells at
    /// `radius - k SPHERE_SPACING` down to half the spacing, then one site at the centre;
    /// a body with mass throughout (a core). At `radius <= SPHERE_SPACING` it is the
    /// outer shell and the centre site.
    ///
    /// Errors as [`SiteLayout::sphere`], and a total above [`MAX_SITES`] (`"radius"`).
    pub fn filled_sphere(radius: f64) -> Result<Self> {
        positive("radius", radius)?;
        let mut offsets = Self::sphere(radius)?.offsets().to_vec();
        let mut r = radius - SPHERE_SPACING;
        while r > 0.5 * SPHERE_SPACING {
            offsets.extend_from_slice(Self::sphere(r)?.offsets());
            if offsets.len() > MAX_SITES {
                return Err(invalid(
                    "radius",
                    format!("{radius} ({} sites or more)", offsets.len()),
                    "asks for more sites than MAX_SITES (4096)",
                ));
            }
            r -= SPHERE_SPACING;
        }
        offsets.push(DVec3::ZERO);
        Self::from_offsets(offsets)
    }
}

/// One measured point of the hydrodynamic calibration of [`SiteLayout::filled_sphere`], see
/// [`SPHERE_CALIBRATION`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereCalibration {
    /// Radius of the outer shell of sites.
    pub shell_radius: f64,
    /// Number of sites, `SiteLayout::filled_sphere(shell_radius).len()`.
    pub sites: usize,
    /// Exclusion radius: smallest q with `g(q) >= 0.01` around one sphere (paper eq. 25).
    pub exclusion_radius: f64,
    /// Hydrodynamic radius from the dilute Einstein slope `eta_r = 1 + 2.5 phi_h`.
    pub hydrodynamic_radius: f64,
    /// Standard error of `hydrodynamic_radius` (block averages, both viscosities).
    pub hydrodynamic_stderr: f64,
}

/// Measured hydrodynamic radii of [`SiteLayout::filled_sphere`] spring colloids (balanced
/// base, `H = 3000`, constituent mass 1) in the 3D standard fluid (density 3, `a = 25`,
/// `sigma = 3`, `kBT = 1`, `s = 2`, `dt = 0.01`, velocity Verlet), from the scene files of
/// `examples/scenes/spheres/` (the `spheres` example):
///
/// - exclusion radius: one sphere at the centre of a periodic box 8, 100,000 steps, the
///   solvent's g(q) around it (g >= 0.01);
/// - hydrodynamic radius: Lees-Edwards at rate 0.05, the fluid and suspensions at phi_ex about
///   0.05 and 0.1 (box 10; box 12 for the largest), the solvent filling the volume the spheres
///   leave it at density 3 ([`crate::bodies::SuspensionSpec::excluded_volume`], the excess
///   volume of one sphere: 3.19, 12.23 and 21.35), `r_h` from the dilute slope
///   `eta_r - 1 = 2.5 N v(r_h) / V` ([`crate::rheology::hydrodynamic_radius`]); 100,000 steps
///   per run for R = 0.6 (its eta_r sweep), 300,000 for the others.
///
/// | outer radius R | sites | r_ex | r_h |
/// |---|---|---|---|
/// | 0.6 | 13 | 0.78 | 0.663 +- 0.135 (rate 0.2: 0.688 +- 0.028) |
/// | 1.0 | 55 | 1.28 | 1.221 +- 0.122 |
/// | 1.4 | 147 | 1.74 | 1.841 +- 0.095 |
///
/// The weighted line is `r_h = -0.238 + 1.481 R`: `r_h / r_ex` grows from 0.85 to 1.06 with
/// the size (the hollow shells' was 0.82 to 0.95; in 2D the rings' 0.55 to 0.77). No solvent
/// was found inside these spheres ([`crate::observe::LeakCheck`]) in any sample of these runs
/// or of the spring sweeps of R = 0.6, and in 2 of 10,000 samples of its frozen sweeps (one
/// particle each); the hollow shells of the same outer sites let it in (see
/// [`SPHERE_SPACING`]).
pub const SPHERE_CALIBRATION: [SphereCalibration; 3] = [
    SphereCalibration {
        shell_radius: 0.6,
        sites: 13,
        exclusion_radius: 0.78,
        hydrodynamic_radius: 0.663,
        hydrodynamic_stderr: 0.135,
    },
    SphereCalibration {
        shell_radius: 1.0,
        sites: 55,
        exclusion_radius: 1.28,
        hydrodynamic_radius: 1.221,
        hydrodynamic_stderr: 0.122,
    },
    SphereCalibration {
        shell_radius: 1.4,
        sites: 147,
        exclusion_radius: 1.74,
        hydrodynamic_radius: 1.841,
        hydrodynamic_stderr: 0.095,
    },
];

/// The straight line `r_h = c0 + c1 R` fitted (weights `1 / stderr^2`) to
/// [`SPHERE_CALIBRATION`].
pub fn sphere_calibration_line() -> (f64, f64) {
    weighted_line(
        SPHERE_CALIBRATION
            .iter()
            .map(|c| (c.shell_radius, c.hydrodynamic_radius, c.hydrodynamic_stderr)),
    )
}

impl SiteLayout<D3> {
    /// The filled sphere ([`SiteLayout::filled_sphere`]) whose hydrodynamic radius in the 3D standard fluid
    /// is `r_h`, from the weighted straight line through [`SPHERE_CALIBRATION`]
    /// ([`sphere_calibration_line`]), inverted for the shell radius. Returns the layout and
    /// the radius of its outer shell.
    ///
    /// Errors: `r_h` not finite, or outside the calibrated range (between the line's values at
    /// the smallest and the largest calibrated shell), named `"hydrodynamic_radius"`.
    pub fn sphere_with_hydrodynamic_radius(r_h: f64) -> Result<(Self, f64)> {
        positive("hydrodynamic_radius", r_h)?;
        let (c0, c1) = sphere_calibration_line();
        let radii = SPHERE_CALIBRATION.iter().map(|c| c.shell_radius);
        let lo = radii.clone().fold(f64::INFINITY, f64::min);
        let hi = radii.fold(0.0, f64::max);
        let radius = (r_h - c0) / c1;
        if !(c1 > 0.0 && radius >= lo - 1e-12 && radius <= hi + 1e-12) {
            return Err(invalid(
                "hydrodynamic_radius",
                r_h.to_string(),
                "outside the measured calibration of spheres (SPHERE_CALIBRATION)",
            ));
        }
        let radius = radius.clamp(lo, hi);
        Ok((Self::filled_sphere(radius)?, radius))
    }
}
