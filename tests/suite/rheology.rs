//! The rheology toolkit against analytic cases: a linear profile's slope and its exact
//! viscosity, relative viscosities whose propagated (and shared) errors are checked against
//! the spread of sampled ratios, the dilute fit on synthetic data, the reference curves'
//! limits, and the suspension scene's checks.

use dpd_core::bodies::{FrozenColloids, NoBodies, Placement, SitePolicy, SuspensionSpec};
use dpd_core::forces::{Interactions, PairKernel};
use dpd_core::observe::Estimate;
use dpd_core::prelude::*;
use dpd_core::rheology::*;
use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn est(mean: f64, stderr: f64) -> Estimate {
    Estimate {
        mean,
        stderr: Some(stderr),
        blocks: 20,
    }
}

/// A standard normal draw (Box-Muller).
fn normal(rng: &mut impl Rng) -> f64 {
    let u: f64 = rng.r#gen::<f64>().max(1e-300);
    let v: f64 = rng.r#gen();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[test]
fn a_linear_profile_gives_its_slope_and_the_viscosity_of_its_stress() {
    // particles on a grid moving exactly with the streaming profile u_x = rate (y - L/2) plus
    // a uniform drift; a known virial P_xy = -eta rate V sets the stress
    let (l, rate, eta) = (8.0, 0.3, 2.5);
    let boundary = LeesEdwards::<D2>::steady(l, rate).expect("box");
    let mut p = Particles::<D2>::new();
    for i in 0..16 {
        for j in 0..16 {
            let r = DVec2::new((i as f64 + 0.5) * 0.5, (j as f64 + 0.5) * 0.5);
            let v = boundary.streaming_velocity(r) + DVec2::new(0.7, 0.0);
            p.push(r, v, 1.0, 0).expect("push");
        }
    }
    let mut pair = VirialEnergy::default();
    pair.virial[0][1] = -eta * rate * l * l;
    pair.virial[1][0] = pair.virial[0][1];
    // what the snapshot shows of the force and its list (the sampler reads neither)
    let sim_box: SimBox<D2> = boundary.into();
    let kernel: Box<dyn PairKernel<D2>> = Box::new(PaperDpd::paper(1.0).expect("force"));
    let interactions = Interactions::new(kernel, &sim_box, 0.3).expect("interactions");
    let mut sampler = RheologySampler::<D2>::new(1)
        .expect("sampler")
        .with_profile(16, l)
        .expect("profile");
    for step in 1..=4 {
        let snapshot = Snapshot {
            step,
            time: step as f64,
            dt: 1.0,
            particles: &p,
            boundary: &sim_box,
            measured: &pair,
            bodies: &[],
            body_set: &NoBodies,
            interactions: &interactions,
            thermostat: None,
            threads: dpd_core::parallel::Threads::serial(),
            pool: None,
        };
        sampler.observe(&snapshot).expect("observe");
    }
    let fit = sampler.profile_fit(2).expect("fit");
    assert!((fit.slope - rate).abs() < 1e-12, "slope {}", fit.slope);
    assert!(fit.max_deviation < 1e-12);
    // the kinetic stress of particles on the profile is zero: P_xy is the virial's alone
    let e = sampler.shear_viscosity(rate, 2).expect("eta");
    assert!((e.mean - eta).abs() < 1e-12, "eta {}", e.mean);
    assert_eq!(e.stderr, Some(0.0));
    // and kBT of particles without peculiar motion is zero
    assert!(sampler.kbt.mean().abs() < 1e-24);
}

#[test]
fn shear_viscosity_rejects_a_zero_rate() {
    for rate in [0.0, f64::NAN, f64::INFINITY] {
        assert!(shear_viscosity(est(-1.0, 0.1), rate).is_err());
    }
    let e = shear_viscosity(est(-0.3, 0.02), -0.1).expect("eta");
    assert!((e.mean + 3.0).abs() < 1e-12 && (e.stderr.unwrap() - 0.2).abs() < 1e-12);
}

#[test]
fn the_propagated_error_of_a_ratio_matches_the_spread_of_sampled_ratios() {
    // eta ~ N(4, 0.04), eta0 ~ N(2, 0.03): first order holds at these relative errors
    let (eta, eta0) = (est(4.0, 0.04), est(2.0, 0.03));
    let r = relative_viscosity(eta, eta0).expect("ratio");
    assert_eq!(r.mean, 2.0);
    let exact = 2.0 * (0.01f64.powi(2) + 0.015f64.powi(2)).sqrt();
    assert!((r.stderr.unwrap() - exact).abs() < 1e-15);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let n = 200_000;
    let (mut s, mut s2) = (0.0, 0.0);
    for _ in 0..n {
        let x = (4.0 + 0.04 * normal(&mut rng)) / (2.0 + 0.03 * normal(&mut rng));
        s += x;
        s2 += x * x;
    }
    let mean = s / n as f64;
    let sd = (s2 / n as f64 - mean * mean).sqrt();
    // the sample sd of 2e5 draws is within 0.5 % of the truth (its own error is 0.16 %);
    // the second-order terms the formula drops are 0.02 %
    assert!(
        (sd / r.stderr.unwrap() - 1.0).abs() < 0.005,
        "sampled {sd}, propagated {}",
        r.stderr.unwrap()
    );
}

#[test]
fn relative_viscosities_that_share_a_reference_are_correlated_as_predicted() {
    let eta0 = est(2.0, 0.04);
    let etas = [est(2.4, 0.03), est(3.0, 0.05)];
    let shared = SharedReference::new(&etas, eta0).expect("shared");
    let c = &shared.covariance;
    let predicted = c[0][1] / (c[0][0] * c[1][1]).sqrt();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let n = 200_000;
    let mut xs = Vec::with_capacity(n);
    for _ in 0..n {
        let e0 = 2.0 + 0.04 * normal(&mut rng);
        let a = (2.4 + 0.03 * normal(&mut rng)) / e0;
        let b = (3.0 + 0.05 * normal(&mut rng)) / e0;
        xs.push((a, b));
    }
    let ma = xs.iter().map(|x| x.0).sum::<f64>() / n as f64;
    let mb = xs.iter().map(|x| x.1).sum::<f64>() / n as f64;
    let cov = xs.iter().map(|x| (x.0 - ma) * (x.1 - mb)).sum::<f64>() / n as f64;
    let va = xs.iter().map(|x| (x.0 - ma).powi(2)).sum::<f64>() / n as f64;
    let vb = xs.iter().map(|x| (x.1 - mb).powi(2)).sum::<f64>() / n as f64;
    let sampled = cov / (va * vb).sqrt();
    // the correlation's sampling error at n = 2e5 is about 0.002
    assert!(
        (sampled - predicted).abs() < 0.01,
        "sampled {sampled}, predicted {predicted}"
    );
    assert!(
        predicted > 0.5,
        "a shared reference correlates strongly here"
    );
    // the difference's error is smaller than the independent sum
    let d = shared.difference_stderr(0, 1).expect("difference");
    let independent = (c[0][0] + c[1][1]).sqrt();
    assert!(d < independent);
}

#[test]
fn the_dilute_fit_recovers_the_radius_of_synthetic_data() {
    let eta0 = est(3.0, 0.0);
    for (dim, volume, r_h) in [(2usize, 100.0, 0.3f64), (3, 512.0, 0.45)] {
        let intrinsic = intrinsic_viscosity(dim).expect("dim");
        let v = if dim == 2 {
            std::f64::consts::PI * r_h * r_h
        } else {
            4.0 / 3.0 * std::f64::consts::PI * r_h.powi(3)
        };
        let points: Vec<DilutePoint> = [5usize, 11, 22]
            .iter()
            .map(|&n| DilutePoint {
                n_bodies: n,
                eta: est(3.0 * (1.0 + intrinsic * n as f64 * v / volume), 0.0),
            })
            .collect();
        let fit = hydrodynamic_radius(dim, volume, &points, eta0).expect("fit");
        assert!((fit.radius - r_h).abs() < 1e-12, "{dim}D: {}", fit.radius);
        assert_eq!(fit.points, 3);
    }
}

#[test]
fn the_second_order_fit_recovers_the_radius_that_einstein_alone_overestimates() {
    // 3D, r_h = 0.69 in a box of 1000 at phi 0.05 and 0.1 (36 and 73 spheres), exactly on
    // Batchelor's 1 + 2.5 phi + 6.2 phi^2
    let (volume, r_h) = (1000.0, 0.69f64);
    let v = 4.0 / 3.0 * std::f64::consts::PI * r_h.powi(3);
    let points: Vec<DilutePoint> = [36usize, 73]
        .iter()
        .map(|&n| {
            let phi = n as f64 * v / volume;
            DilutePoint {
                n_bodies: n,
                eta: est(3.0 * (1.0 + 2.5 * phi + 6.2 * phi * phi), 0.03),
            }
        })
        .collect();
    let eta0 = est(3.0, 0.03);
    let second = hydrodynamic_radius_second_order(3, volume, &points, eta0, 6.2).expect("fit");
    assert!((second.radius - r_h).abs() < 1e-9, "{}", second.radius);
    let einstein = hydrodynamic_radius(3, volume, &points, eta0).expect("fit");
    // Einstein alone puts the second order into the radius: 5-6 % too large here
    let over = einstein.radius / r_h - 1.0;
    assert!(over > 0.04 && over < 0.08, "Einstein alone {over}");
    // the second order steepens eta_r(phi): the same errors give a smaller radius error
    assert!(second.radius_stderr.unwrap() < einstein.radius_stderr.unwrap());
    // c2 = 0 is the Einstein fit; a negative c2 is refused by name
    let zero = hydrodynamic_radius_second_order(3, volume, &points, eta0, 0.0).expect("fit");
    assert_eq!(zero, einstein);
    match hydrodynamic_radius_second_order(3, volume, &points, eta0, -1.0) {
        Err(DpdError::InvalidParameter { name, .. }) => assert_eq!(name, "c2"),
        other => panic!("negative c2 accepted: {other:?}"),
    }
}

#[test]
fn stokes_einstein_with_hasimoto_inverts_and_shrinks_with_the_box() {
    // the radius comes back from its diffusion coefficient at every box size
    for (r, l) in [(0.3, 6.0), (0.7, 10.0), (0.7, 15.0), (1.8, 10.0)] {
        let d = hasimoto_diffusion(1.0, 0.87, r, l).expect("D");
        let back = stokes_einstein_radius(1.0, 0.87, d, l).expect("r");
        assert!((back - r).abs() < 1e-9 * r, "{r} in {l}: {back}");
    }
    // the box terms: D_15 - D_10 = 2.837 kBT / (6 pi eta) (1/10 - 1/15), independent of r,
    // less the cubic term's difference
    let (d10, d15) = (
        hasimoto_diffusion(1.0, 0.87, 0.7, 10.0).unwrap(),
        hasimoto_diffusion(1.0, 0.87, 0.7, 15.0).unwrap(),
    );
    let d_inf = 1.0 / (6.0 * std::f64::consts::PI * 0.87 * 0.7);
    let first = 2.837 * d_inf * 0.7 * (1.0 / 10.0 - 1.0 / 15.0);
    let cubic = 4.19 * d_inf * 0.7f64.powi(3) * (1.0 / 1000.0 - 1.0 / 3375.0);
    assert!(d15 > d10);
    assert!((d15 - d10 - (first - cubic)).abs() < 1e-12);
    // in an infinite box, Stokes-Einstein itself
    let far = hasimoto_diffusion(1.0, 0.87, 0.7, 1e9).unwrap();
    assert!((far * 6.0 * std::f64::consts::PI * 0.87 * 0.7 - 1.0).abs() < 1e-8);
    // a coefficient no sphere below a quarter of the box reaches is refused by name
    match stokes_einstein_radius(1.0, 0.87, 1e-6, 10.0) {
        Err(DpdError::InvalidParameter { name, .. }) => assert_eq!(name, "d"),
        other => panic!("accepted: {other:?}"),
    }
}

#[test]
fn the_dilute_fit_error_matches_the_spread_of_fits_on_noisy_data() {
    // 2D, r_h = 0.3 in a box of 100: eta_r - 1 = 2 pi r^2 N / A, three points and a shared
    // reference, each with a 1 % error
    let (area, r_h, eta0) = (100.0, 0.3f64, 3.0);
    let counts = [11usize, 22, 33];
    let slope = 2.0 * std::f64::consts::PI * r_h * r_h / area;
    let truth: Vec<f64> = counts
        .iter()
        .map(|&n| eta0 * (1.0 + slope * n as f64))
        .collect();
    let se: Vec<f64> = truth.iter().map(|x| 0.01 * x).collect();
    let se0 = 0.01 * eta0;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    let trials = 20_000;
    let mut slopes = Vec::with_capacity(trials);
    let mut predicted = 0.0;
    for _ in 0..trials {
        let e0 = est(eta0 + se0 * normal(&mut rng), se0);
        let points: Vec<DilutePoint> = counts
            .iter()
            .zip(truth.iter().zip(&se))
            .map(|(&n, (&t, &s))| DilutePoint {
                n_bodies: n,
                eta: est(t + s * normal(&mut rng), s),
            })
            .collect();
        let fit = hydrodynamic_radius(2, area, &points, e0).expect("fit");
        slopes.push(fit.slope);
        predicted += fit.slope_stderr.unwrap() / trials as f64;
    }
    let m = slopes.iter().sum::<f64>() / trials as f64;
    let sd = (slopes.iter().map(|s| (s - m).powi(2)).sum::<f64>() / trials as f64).sqrt();
    // first-order propagation against the spread: within 3 % (sampling error of sd: 0.5 %)
    assert!(
        (sd / predicted - 1.0).abs() < 0.03,
        "spread {sd}, propagated {predicted}"
    );
    // the fit is unbiased to first order
    assert!((m - slope).abs() < 3.0 * sd / (trials as f64).sqrt() + 0.01 * slope);
}

#[test]
fn the_reference_curves_have_their_limits() {
    let h = 1e-6;
    for (phi_m, intrinsic) in [(0.82, 2.0), (0.64, 2.5)] {
        // Krieger-Dougherty's dilute slope is the intrinsic viscosity, Einstein's
        let slope = (krieger_dougherty(h, phi_m, intrinsic).expect("kd") - 1.0) / h;
        assert!((slope - intrinsic).abs() < 1e-4, "slope {slope}");
        // both diverge at phi_m, and refuse to go past it
        assert!(krieger_dougherty(phi_m, phi_m, intrinsic).is_err());
        assert!(quemada(phi_m + 0.01, phi_m).is_err());
    }
    // Quemada at half the packing is 4; its dilute slope is 2 / phi_m
    assert!((quemada(0.41, 0.82).expect("q") - 4.0).abs() < 1e-12);
    let q_slope = (quemada(h, 0.8).expect("q") - 1.0) / h;
    assert!((q_slope - 2.0 / 0.8).abs() < 1e-4);
    // Einstein: 2 phi in 2D, 2.5 phi in 3D; Batchelor adds 6.2 phi^2 to the 3D one
    assert!((einstein(0.1, 2).expect("e") - 1.2).abs() < 1e-15);
    assert!((einstein(0.1, 3).expect("e") - 1.25).abs() < 1e-15);
    for phi in [0.01, 0.1, 0.3] {
        let b = batchelor(phi).expect("b") - einstein(phi, 3).expect("e");
        assert!((b - 6.2 * phi * phi).abs() < 1e-14);
    }
    assert!(einstein(0.1, 4).is_err());
    assert!(einstein(-0.1, 2).is_err());
}

#[test]
fn fractions_and_counts_are_each_others_inverse_and_reject_bad_radii() {
    for dim in [2usize, 3] {
        let volume = if dim == 2 { 100.0 } else { 1000.0 };
        for n in [1usize, 7, 44, 200] {
            let phi = fraction_of(dim, n, 0.38, volume).expect("phi");
            assert_eq!(bodies_for_fraction(dim, phi, 0.38, volume).expect("n"), n);
        }
    }
    // the command-line failure of `--r-eff 0`: no colloid count from a zero radius
    for r in [0.0, -1.0, f64::NAN] {
        assert!(bodies_for_fraction(2, 0.1, r, 100.0).is_err());
    }
    // a tiny radius asks for more bodies than any box holds: refused, not attempted
    assert!(bodies_for_fraction(2, 0.1, 1e-9, 100.0).is_err());
}

#[test]
fn a_suspension_refuses_counts_it_cannot_place_and_gives_up_on_no_room() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    // the constituents of usize::MAX bodies exceed the particles: refused before any work
    let huge = SuspensionSpec {
        n_bodies: usize::MAX,
        ..SuspensionSpec::new(layout.clone())
    };
    assert!(matches!(
        huge.springs(&b),
        Err(DpdError::InvalidParameter {
            name: "n_bodies",
            ..
        })
    ));
    // 50 bodies at least 3 apart do not fit in a 10 x 10 box: the placement gives up
    let crowded = SuspensionSpec {
        n_bodies: 50,
        min_distance: 3.0,
        ..SuspensionSpec::new(layout.clone())
    };
    assert!(matches!(
        crowded.frozen(&b),
        Err(DpdError::InvalidParameter {
            name: "n_bodies",
            ..
        })
    ));
    // the centred placement holds one body, at the centre
    let one = SuspensionSpec {
        n_bodies: 1,
        placement: Placement::Centre,
        ..SuspensionSpec::new(layout.clone())
    };
    let (p, bodies) = one.springs(&b).expect("one");
    assert_eq!(p.len(), 400);
    assert_eq!(bodies.bodies[0].centre(), DVec2::splat(5.0));
    let two = SuspensionSpec { n_bodies: 2, ..one };
    assert!(two.springs(&b).is_err());
}

#[test]
fn bodies_start_on_the_streaming_profile_frozen_ones_included() {
    let rate = 0.2;
    let b = LeesEdwards::<D2>::steady(10.0, rate).expect("box");
    let spec = SuspensionSpec {
        n_bodies: 12,
        policy: SitePolicy::Balanced,
        seed: 3,
        ..SuspensionSpec::new(SiteLayout::square(0.25).expect("layout"))
    };
    let (mut p, mut frozen) = spec.frozen(&b).expect("frozen");
    let before: Vec<DVec2> = frozen.bodies.iter().map(|f| f.velocity()).collect();
    frozen.start_on_flow(&mut p, &b);
    for (f, v0) in frozen.bodies.iter().zip(&before) {
        let u = b.streaming_velocity(f.centre());
        assert!((f.velocity() - *v0 - u).length() < 1e-15);
    }
    // once the simulation puts the constituents on their bodies, they move with the flow too
    let sim = SimulationBuilder::new(b, p, PaperDpd::paper(1.0).expect("force"))
        .bodies(frozen)
        .build()
        .expect("sim");
    let states = sim.snapshot().bodies.to_vec();
    assert_eq!(states.len(), 12);
    let frozen = sim
        .bodies_as::<FrozenColloids<D2>>()
        .expect("frozen colloids");
    for (s, body) in states.iter().zip(&frozen.bodies) {
        assert_eq!(s.centre, body.centre());
        assert_eq!(s.velocity, body.velocity());
    }
    // each body's constituents move rigidly with it: their mean velocity is the body's
    // (the square's arms cancel), the flow's boost included
    let p = sim.particles();
    for body in &frozen.bodies {
        let mut mean = DVec2::ZERO;
        for &id in body.members() {
            let k = p.index_of(id).expect("member");
            let arm = b_min_image(sim.boundary(), p.positions()[k] - body.centre());
            mean += p.velocities()[k] + arm.1;
        }
        mean /= body.members().len() as f64;
        assert!(
            (mean - body.velocity()).length() < 1e-12,
            "{mean} against {}",
            body.velocity()
        );
    }
}

/// Minimum image and the velocity shift of that image.
fn b_min_image(b: &SimBox<D2>, d: DVec2) -> (DVec2, DVec2) {
    b.minimum_image(d)
}

/// `rheology::exclusion_radius` (paper eq. 25) is the lower edge of the first bin where the
/// solvent's g(q) around the centres reaches `EXCLUSION_THRESHOLD`: 0.50 for solvent 0.505 and
/// 0.735 away from a centre (across the periodic face too) in bins of 0.01, 0.73 once the nearer
/// solvent is gone; a histogram without samples, or whose g never reaches the threshold (all
/// solvent beyond its range), is refused naming `rdf`.
#[test]
fn the_exclusion_radius_is_the_lower_edge_of_the_first_bin_to_reach_the_threshold() {
    let boundary = Periodic::<D2>::cube(10.0).expect("box");
    let centre = [DVec2::new(0.2, 5.0)];
    let mut rdf = RadialDistribution::new(&boundary, 0.01, 2.0).expect("rdf");
    let refused = |rdf: &RadialDistribution<D2>| match exclusion_radius(rdf) {
        Err(DpdError::InvalidParameter { name: "rdf", .. }) => {}
        other => panic!("expected a refusal naming rdf, got {other:?}"),
    };
    refused(&rdf);
    let near = DVec2::new(9.695, 5.0); // 0.505 away through the face x = 0
    let far = DVec2::new(0.2, 5.735); // 0.735 away, in the bin [0.73, 0.74)
    rdf.sample(&boundary, &centre, [near, far]).expect("sample");
    let r = exclusion_radius(&rdf).expect("radius");
    assert_eq!(
        r,
        rdf.exclusion_radius(EXCLUSION_THRESHOLD).expect("radius")
    );
    assert!((r - 0.5).abs() < 1e-12, "{r}");
    let mut later = RadialDistribution::new(&boundary, 0.01, 2.0).expect("rdf");
    later.sample(&boundary, &centre, [far]).expect("sample");
    assert!((exclusion_radius(&later).expect("radius") - 0.73).abs() < 1e-12);
    let mut empty = RadialDistribution::new(&boundary, 0.01, 2.0).expect("rdf");
    empty
        .sample(&boundary, &centre, [DVec2::new(5.2, 5.0)])
        .expect("sample");
    refused(&empty);
}

#[test]
fn the_best_packing_is_recovered_with_an_error_that_shrinks_with_the_noise() {
    for curve in [PackingCurve::KriegerDougherty, PackingCurve::Quemada] {
        let model = |phi: f64| match curve {
            PackingCurve::KriegerDougherty => krieger_dougherty(phi, 0.64, 2.5).unwrap(),
            PackingCurve::Quemada => quemada(phi, 0.64).unwrap(),
        };
        let mut widths = Vec::new();
        for se in [0.04, 0.01] {
            let pts: Vec<(f64, f64, f64)> = [0.1, 0.2, 0.3, 0.4]
                .iter()
                .map(|&phi| (phi, model(phi), se))
                .collect();
            let fit = fit_max_packing(3, &pts, curve).unwrap();
            assert!((fit.phi_m - 0.64).abs() < 1e-6, "{curve:?}: {fit:?}");
            assert!(fit.chi2 < 1e-9);
            widths.push(fit.stderr.unwrap());
        }
        // the error scales with the noise (linear in se near the minimum)
        assert!((widths[0] / widths[1] - 4.0).abs() < 0.2, "{widths:?}");
    }
    // no curvature in the data: phi_m is not bounded above
    let flat = [(0.05, 1.0, 0.1), (0.1, 1.0, 0.1)];
    let fit = fit_max_packing(3, &flat, PackingCurve::Quemada).unwrap();
    assert!(fit.stderr.is_none());
    assert!(fit_max_packing(3, &[], PackingCurve::Quemada).is_err());
    assert!(fit_max_packing(3, &[(0.1, 1.2, 0.0)], PackingCurve::Quemada).is_err());
    assert!(fit_max_packing(4, &[(0.1, 1.2, 0.1)], PackingCurve::Quemada).is_err());
}
