//! Site layouts (`bodies::SiteLayout`) and their names (`bodies::LayoutKind`): the rings of the
//! 2D calibration family and the inversion of its fitted line, the paper's square, polygons,
//! the Platonic solids, geodesic shells and filled spheres of the 3D family and theirs, the
//! inertia of each (moments and principal axes, degenerate bodies included), and bad layouts
//! refused with named errors.

use dpd_core::DpdError;
use dpd_core::Result;
use dpd_core::bodies::{
    LayoutKind, MIN_SITE_SEPARATION, PAPER_SQUARE_SIDE, RING_CALIBRATION, RingCalibration,
    SPHERE_CALIBRATION, SPHERE_SPACING, SiteLayout, sphere_calibration_line, weighted_line,
};
use dpd_core::geometry::{D2, D3};
use glam::{DQuat, DVec2, DVec3};

/// The weighted straight line `r_h = c0 + c1 R` through a ring calibration table, the line
/// [`SiteLayout::with_hydrodynamic_radius`] inverts (weights `1 / stderr^2`).
fn calibration_line(table: &[RingCalibration]) -> (f64, f64) {
    weighted_line(
        table
            .iter()
            .map(|c| (c.ring_radius, c.hydrodynamic_radius, c.hydrodynamic_stderr)),
    )
}

// ---------------------------------------------------------------- rings and 2D layouts

#[test]
fn rings_follow_the_calibration_family() {
    for c in &RING_CALIBRATION {
        assert_eq!(SiteLayout::ring_sites(c.ring_radius), c.sites);
        let ring = SiteLayout::ring(c.ring_radius).unwrap();
        assert_eq!(ring.len(), c.sites);
        assert!((ring.max_radius() - c.ring_radius).abs() < 1e-12);
    }
    // the paper's square is the first ring, turned by 45 degrees
    let square = SiteLayout::square(PAPER_SQUARE_SIDE).unwrap();
    let ring = SiteLayout::ring(RING_CALIBRATION[0].ring_radius).unwrap();
    assert!((square.max_radius() - ring.max_radius()).abs() < 1e-12);
    assert!((square.min_separation() - ring.min_separation()).abs() < 1e-12);
}

#[test]
fn hydrodynamic_radius_inverts_the_fitted_line() {
    let (c0, c1) = calibration_line(&RING_CALIBRATION);
    assert!(c1 > 0.0);
    for r in [0.2, 0.3, 0.45] {
        let (layout, radius) = SiteLayout::<D2>::with_hydrodynamic_radius(c0 + c1 * r).unwrap();
        assert!((radius - r).abs() < 1e-9);
        assert_eq!(layout.len(), SiteLayout::ring_sites(r));
    }
    let lo = c0 + c1 * RING_CALIBRATION[0].ring_radius;
    let hi = c0 + c1 * RING_CALIBRATION[3].ring_radius;
    for bad in [lo - 0.01, hi + 0.01, f64::NAN, -1.0] {
        assert!(
            SiteLayout::<D2>::with_hydrodynamic_radius(bad).is_err(),
            "{bad}"
        );
    }
    // a line through exact points is recovered
    let exact: Vec<RingCalibration> = [0.1, 0.2, 0.4]
        .iter()
        .map(|&r| RingCalibration {
            ring_radius: r,
            sites: 4,
            exclusion_radius: 0.0,
            hydrodynamic_radius: 0.1 + 0.8 * r,
            hydrodynamic_stderr: 0.01 + r,
        })
        .collect();
    let (a, b) = calibration_line(&exact);
    assert!((a - 0.1).abs() < 1e-12 && (b - 0.8).abs() < 1e-12);
}

fn tensor(points: &[DVec3], masses: &[f64]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for (b, m) in points.iter().zip(masses) {
        for (a, row) in t.iter_mut().enumerate() {
            for (c, cell) in row.iter_mut().enumerate() {
                let d = if a == c { b.length_squared() } else { 0.0 };
                *cell += m * (d - b[a] * b[c]);
            }
        }
    }
    t
}

#[test]
fn paper_square_geometry_and_inertia() {
    let s = SiteLayout::square(PAPER_SQUARE_SIDE).unwrap();
    assert_eq!(s.len(), 4);
    assert!((s.min_separation() - 0.25).abs() < 1e-15);
    assert!((s.max_radius() - 0.125 * 2.0_f64.sqrt()).abs() < 1e-15);
    // I = 4 m (s^2 / 2) = 2 m s^2
    let i = s.inertia(&[1.0; 4]).unwrap();
    assert!((i.moments - 0.125).abs() < 1e-15);
    assert_eq!(i.centre, DVec2::ZERO);
}

#[test]
fn polygon_sites_lie_on_the_circle_and_are_centred() {
    for n in 1..9 {
        let p = SiteLayout::polygon(n, 0.3).unwrap();
        let c = p.offsets().iter().fold(DVec2::ZERO, |s, &b| s + b);
        assert!(c.length() < 1e-15, "n = {n}: centroid {c}");
        let r = if n == 1 { 0.0 } else { 0.3 };
        for b in p.offsets() {
            assert!((b.length() - r).abs() < 1e-15);
        }
        let i = p.inertia(&vec![2.0; n]).unwrap();
        assert!((i.moments - 2.0 * n as f64 * r * r).abs() < 1e-14);
    }
    let hex = SiteLayout::polygon(6, 0.3).unwrap();
    assert!((hex.min_separation() - 0.3).abs() < 1e-15);
}

#[test]
fn offsets_are_recentred_on_their_centroid() {
    let l =
        SiteLayout::<D2>::from_offsets(vec![DVec2::new(5.0, 1.0), DVec2::new(7.0, 1.0)]).unwrap();
    assert_eq!(l.offsets(), &[DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0)]);
    // unequal masses: inertia about the centre of mass, which is reported
    let i = l.inertia(&[1.0, 3.0]).unwrap();
    assert!((i.centre - DVec2::new(0.5, 0.0)).length() < 1e-15);
    // 1 * 1.5^2 + 3 * 0.5^2 = 3
    assert!((i.moments - 3.0).abs() < 1e-15);
}

#[test]
fn platonic_layouts_are_isotropic_with_known_moments() {
    // sum b b^T = (n r^2 / 3) 1, so every moment is (2/3) n m r^2
    let r = 0.4;
    for (layout, n) in [
        (SiteLayout::tetrahedron(r).unwrap(), 4),
        (SiteLayout::octahedron(r).unwrap(), 6),
        (SiteLayout::icosahedron(r).unwrap(), 12),
    ] {
        assert_eq!(layout.len(), n);
        assert!((layout.max_radius() - r).abs() < 1e-15);
        for b in layout.offsets() {
            assert!((b.length() - r).abs() < 1e-15);
        }
        let m = 1.5;
        let i = layout.inertia(&vec![m; n]).unwrap();
        let want = 2.0 / 3.0 * n as f64 * m * r * r;
        assert!(
            (i.moments - DVec3::splat(want)).abs().max_element() < 1e-14,
            "{i:?}"
        );
    }
    // edges of the regular solids: r sqrt(8/3), r sqrt(2), r 4 / sqrt(10 + 2 sqrt 5)
    let t = SiteLayout::tetrahedron(1.0).unwrap().min_separation();
    assert!((t - (8.0_f64 / 3.0).sqrt()).abs() < 1e-14);
    let o = SiteLayout::octahedron(1.0).unwrap().min_separation();
    assert!((o - 2.0_f64.sqrt()).abs() < 1e-14);
    let ico = SiteLayout::icosahedron(1.0).unwrap().min_separation();
    assert!((ico - 4.0 / (10.0 + 2.0 * 5.0_f64.sqrt()).sqrt()).abs() < 1e-14);
}

#[test]
fn asymmetric_3d_inertia_recovers_moments_and_axes() {
    // a box of 8 sites (+-a, +-b, +-c): I = 8 m diag(b^2 + c^2, a^2 + c^2, a^2 + b^2),
    // turned by a known rotation
    let (a, b, c) = (0.3, 0.2, 0.1);
    let turn = DQuat::from_scaled_axis(DVec3::new(0.4, -1.1, 0.7));
    let mut pts = Vec::new();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                pts.push(turn * DVec3::new(sx * a, sy * b, sz * c));
            }
        }
    }
    let layout = SiteLayout::<D3>::from_offsets(pts).unwrap();
    let i = layout.inertia(&[1.0; 8]).unwrap();
    let want = DVec3::new(b * b + c * c, a * a + c * c, a * a + b * b) * 8.0; // ascending
    assert!(
        (i.moments - want).abs().max_element() < 1e-14,
        "{:?}",
        i.moments
    );
    // the smallest moment is about the box's long (x) edge: principal axis 1 is turn * x
    let axis = i.axes * DVec3::X;
    assert!((axis.dot(turn * DVec3::X).abs() - 1.0).abs() < 1e-14);
    // axes^T I axes is diagonal with the moments
    let t = tensor(layout.offsets(), &[1.0; 8]);
    for k in 0..3 {
        for l in 0..3 {
            let ek = i.axes * DVec3::AXES[k];
            let el = i.axes * DVec3::AXES[l];
            let tel = DVec3::new(
                t[0][0] * el.x + t[0][1] * el.y + t[0][2] * el.z,
                t[1][0] * el.x + t[1][1] * el.y + t[1][2] * el.z,
                t[2][0] * el.x + t[2][1] * el.y + t[2][2] * el.z,
            );
            let want = if k == l { i.moments[k] } else { 0.0 };
            assert!((ek.dot(tel) - want).abs() < 1e-14);
        }
    }
    assert!((i.axes.length() - 1.0).abs() < 1e-15);
}

#[test]
fn degenerate_bodies_give_zero_moments_without_panicking() {
    let one = SiteLayout::<D3>::from_offsets(vec![DVec3::new(1.0, 2.0, 3.0)]).unwrap();
    assert_eq!(one.offsets(), &[DVec3::ZERO]);
    assert_eq!(one.max_radius(), 0.0);
    assert_eq!(one.min_separation(), f64::INFINITY);
    let i = one.inertia(&[1.0]).unwrap();
    assert_eq!(i.moments, DVec3::ZERO);
    assert_eq!(i.axes, DQuat::IDENTITY);
    let i2 = SiteLayout::polygon(1, 1.0)
        .unwrap()
        .inertia(&[1.0])
        .unwrap();
    assert_eq!(i2.moments, 0.0);
    // three collinear sites along (1, 1, 1)/sqrt 3, spacing 0.2: moments 0, I, I with
    // I = 2 * 0.2^2, and the zero moment about the line
    let u = DVec3::ONE.normalize();
    let line = SiteLayout::<D3>::from_offsets(vec![u * -0.2, DVec3::ZERO, u * 0.2]).unwrap();
    let i = line.inertia(&[1.0; 3]).unwrap();
    assert_eq!(i.moments.x, 0.0);
    assert!((i.moments.y - 0.08).abs() < 1e-15 && (i.moments.z - 0.08).abs() < 1e-15);
    assert!(((i.axes * DVec3::X).dot(u).abs() - 1.0).abs() < 1e-14);
}

#[test]
fn bad_layouts_are_rejected_with_named_errors() {
    let name = |r: Result<SiteLayout<D2>>| match r {
        Err(DpdError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    assert_eq!(name(SiteLayout::from_offsets(vec![])), "sites");
    assert_eq!(name(SiteLayout::polygon(0, 1.0)), "sites");
    assert_eq!(name(SiteLayout::polygon(3, -1.0)), "radius");
    assert_eq!(name(SiteLayout::square(0.0)), "side");
    assert_eq!(name(SiteLayout::square(f64::NAN)), "side");
    let e = SiteLayout::<D2>::from_offsets(vec![DVec2::ZERO, DVec2::new(f64::INFINITY, 0.0)]);
    assert_eq!(name(e), "site offset");
    assert_eq!(
        name(SiteLayout::with_min_separation(vec![DVec2::ZERO], 0.0)),
        "min_separation"
    );
    assert!(matches!(
        SiteLayout::<D3>::tetrahedron(-0.1),
        Err(DpdError::InvalidParameter { name: "radius", .. })
    ));
    // two sites 1e-4 apart: overlapping, and the message names both and the distance
    let e = SiteLayout::<D2>::from_offsets(vec![
        DVec2::ZERO,
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 1e-4),
    ])
    .unwrap_err();
    match e {
        DpdError::OverlappingSites {
            first,
            second,
            distance,
            minimum,
        } => {
            assert_eq!((first, second), (1, 2));
            assert!((distance - 1e-4).abs() < 1e-15);
            assert_eq!(minimum, MIN_SITE_SEPARATION);
        }
        other => panic!("expected OverlappingSites, got {other:?}"),
    }
    // a 1000-gon of radius 0.1 has edges 6.3e-4 < 1e-3
    assert!(matches!(
        SiteLayout::polygon(1000, 0.1),
        Err(DpdError::OverlappingSites { .. })
    ));
    // mass checks
    let sq = SiteLayout::square(0.25).unwrap();
    assert!(matches!(
        sq.inertia(&[1.0; 3]),
        Err(DpdError::LengthMismatch {
            name: "masses",
            found: 3,
            expected: 4
        })
    ));
    assert!(matches!(
        sq.inertia(&[1.0, 1.0, 0.0, 1.0]),
        Err(DpdError::InvalidParameter { name: "mass", .. })
    ));
}

// ---------------------------------------------------------------- spheres and shells

#[test]
fn geodesic_shells_have_the_icosahedral_counts_and_even_spacing() {
    for f in 1..=6 {
        let s = SiteLayout::geodesic(f, 1.0).unwrap();
        assert_eq!(s.len(), 10 * f * f + 2, "frequency {f}");
        // every site on the sphere, centred, no two closer than 0.8 of the nominal edge
        for o in s.offsets() {
            assert!((o.length() - 1.0).abs() < 1e-12);
        }
        let centroid: DVec3 = s.offsets().iter().sum();
        assert!(centroid.length() < 1e-12);
        let edge = 1.0515 / f as f64;
        assert!(
            s.min_separation() > 0.75 * edge,
            "f {f}: {}",
            s.min_separation()
        );
    }
    assert_eq!(
        SiteLayout::geodesic(1, 0.7).unwrap().offsets().len(),
        SiteLayout::icosahedron(0.7).unwrap().len()
    );
    for bad in [0, 21] {
        assert!(SiteLayout::geodesic(bad, 1.0).is_err());
    }
}

#[test]
fn spheres_keep_their_sites_about_the_spacing_apart() {
    for r in [0.4, 0.6, 1.0, 1.4, 2.0, 3.0] {
        let s = SiteLayout::sphere(r).unwrap();
        let f = SiteLayout::sphere_frequency(r);
        assert_eq!(s.len(), 10 * f * f + 2);
        // nearest-neighbour distance of every site within 40 % of the spacing (r >= 0.6)
        if r >= 0.6 {
            for (i, a) in s.offsets().iter().enumerate() {
                let nearest = s
                    .offsets()
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| (*a - *b).length())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    (nearest - SPHERE_SPACING).abs() < 0.4 * SPHERE_SPACING,
                    "r {r}: {nearest}"
                );
            }
        }
    }
    assert!(SiteLayout::sphere(1e6).is_err());
    assert!(SiteLayout::sphere(f64::NAN).is_err());
    assert!(SiteLayout::filled_sphere(50.0).is_err());
}

#[test]
fn the_sphere_calibration_is_of_this_family_and_inverts() {
    for c in &SPHERE_CALIBRATION {
        assert_eq!(
            SiteLayout::filled_sphere(c.shell_radius).unwrap().len(),
            c.sites
        );
    }
    let (c0, c1) = sphere_calibration_line();
    assert!(c1 > 0.0);
    let lo = SPHERE_CALIBRATION[0].shell_radius;
    let hi = SPHERE_CALIBRATION[SPHERE_CALIBRATION.len() - 1].shell_radius;
    for r in [lo, 0.5 * (lo + hi), hi] {
        let (layout, radius) =
            SiteLayout::<D3>::sphere_with_hydrodynamic_radius(c0 + c1 * r).unwrap();
        assert!((radius - r).abs() < 1e-9);
        assert_eq!(layout.len(), SiteLayout::filled_sphere(r).unwrap().len());
    }
    for bad in [c0 + c1 * lo - 0.05, c0 + c1 * hi + 0.05, f64::NAN, -1.0] {
        assert!(
            SiteLayout::<D3>::sphere_with_hydrodynamic_radius(bad).is_err(),
            "{bad}"
        );
    }
}

#[test]
fn filled_spheres_hold_a_centre_site_and_inner_shells() {
    // shells at 1.4, 0.85 and 0.30 (the next, -0.25, is inside half the spacing), a centre
    let s = SiteLayout::filled_sphere(1.4).unwrap();
    let shells: usize = [1.4, 1.4 - SPHERE_SPACING, 1.4 - 2.0 * SPHERE_SPACING]
        .iter()
        .map(|&r| SiteLayout::sphere(r).unwrap().len())
        .sum();
    assert_eq!(s.len(), shells + 1);
    assert_eq!(s.len(), 92 + 42 + 12 + 1);
    assert!(s.offsets().iter().any(|o| o.length() < 1e-12));
    assert!((s.max_radius() - 1.4).abs() < 1e-12);
    assert_eq!(
        SiteLayout::filled_sphere(0.5).unwrap().len(),
        SiteLayout::sphere(0.5).unwrap().len() + 1
    );
}

// ---------------------------------------------------------------- layout names

#[test]
fn layout_names_round_trip_and_build_in_their_dimension() {
    for (name, dim, sites) in [
        ("paper", 2, 4),
        ("square:0.3", 2, 4),
        ("ring:6:0.25", 2, 6),
        ("paper", 3, 6),
        ("icosahedron:0.5", 3, 12),
        ("sphere:1", 3, 42),
        ("geodesic:3:1.4", 3, 92),
        ("filled-sphere:1", 3, 42 + 12 + 1),
    ] {
        let kind: LayoutKind = name.parse().unwrap();
        assert_eq!(kind.to_string(), name);
        assert!(kind.fits(dim), "{name} in {dim}D");
        let n = if dim == 2 {
            kind.layout::<D2>().unwrap().len()
        } else {
            kind.layout::<D3>().unwrap().len()
        };
        assert_eq!(n, sites, "{name}");
    }
    // a layout of the other dimension: parsed, but `fits` says no and `layout` refuses it
    // in that dimension (while building in its own)
    let sphere: LayoutKind = "sphere:1".parse().unwrap();
    assert!(!sphere.fits(2) && sphere.layout::<D2>().is_err());
    assert!(sphere.layout::<D3>().is_ok());
    let ring: LayoutKind = "ring:6:0.25".parse().unwrap();
    assert!(!ring.fits(3) && ring.layout::<D3>().is_err());
    assert!(ring.layout::<D2>().is_ok());
    // a geodesic sphere of frequency 0 does not exist: refused by the parser or the builder
    let geodesic = "geodesic:0:1".parse::<LayoutKind>();
    assert!(!geodesic.is_ok_and(|k| k.layout::<D3>().is_ok()));
    assert!("sphere".parse::<LayoutKind>().is_err());
    assert!("geodesic:2".parse::<LayoutKind>().is_err());
    // the calibrated sizes exist in both dimensions
    let rh: LayoutKind = "rh:0.3".parse().unwrap();
    assert!(rh.fits(2) && rh.fits(3));
}
