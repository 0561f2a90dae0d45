//! Spherical spring colloids in 3D (issue: 3D suspensions): a sphere on the periodic corner and
//! on a sliding face stays whole and conserves momentum; balanced springs cancel on every
//! sphere layout; the constituents hold kBT; a shell that lets the solvent in is flagged.

use crate::common::*;
use dpd_core::bodies::{
    FrozenColloid, FrozenColloidSpec, FrozenColloids, SiteLayout, SitePolicy, SpringColloid,
    SpringColloidSpec, SpringColloids,
};
use dpd_core::observe::LeakCheck;
use dpd_core::prelude::*;
use dpd_core::rheology::RheologySampler;
use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Solvent at density 3 in a cube of side `l` around bodies already in `p`, none closer than
/// `clearance` to `centre` (a closed shell must not start with solvent inside).
fn fill<B: Boundary<D3>>(b: &B, p: &mut Particles<D3>, l: f64, centre: DVec3, clearance: f64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let total = (3.0 * l * l * l) as usize;
    while p.len() < total {
        let x = DVec3::new(rng.r#gen(), rng.r#gen(), rng.r#gen()) * l;
        if b.minimum_image(x - centre).0.length() < clearance {
            continue;
        }
        let v = DVec3::new(rng.r#gen(), rng.r#gen(), rng.r#gen()) - DVec3::splat(0.5);
        p.push(x, v * 3.0, 1.0, 0).expect("push");
    }
}

fn spring_sphere<B: Boundary<D3>>(
    b: &B,
    l: f64,
    layout: SiteLayout<D3>,
    centre: DVec3,
    policy: SitePolicy,
) -> (Particles<D3>, SpringColloids<D3>) {
    let mut p = Particles::<D3>::new();
    let r = layout.max_radius();
    let body = SpringColloid::attach(
        &mut p,
        b,
        SpringColloidSpec {
            layout,
            centre,
            rotation: DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 0.7),
            stiffness: 3000.0,
            policy,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 5,
        },
    )
    .expect("colloid");
    fill(b, &mut p, l, centre, r + dpd_core::bodies::SHELL_CLEARANCE);
    let mut bodies = SpringColloids::new(vec![body]);
    bodies.remove_drift(&mut p);
    (p, bodies)
}

/// The simulation's spring colloids.
fn springs(sim: &Simulation<D3>) -> &SpringColloids<D3> {
    sim.bodies_as::<SpringColloids<D3>>()
        .expect("spring colloids")
}

fn scale(p: &Particles<D3>) -> f64 {
    p.velocities().iter().map(|v| v.length()).sum()
}

/// The largest distance of a constituent (species 1) from `centre`, minimum image.
fn extent<B: Boundary<D3>>(b: &B, p: &Particles<D3>, centre: DVec3) -> f64 {
    p.positions()
        .iter()
        .zip(p.species())
        .filter(|(_, s)| **s == 1)
        .map(|(x, _)| b.minimum_image(*x - centre).0.length())
        .fold(0.0, f64::max)
}

/// Step a sphere of radius 1 on the corner of a periodic box (its sites in eight images) and
/// across the sliding face of a Lees-Edwards box: the constituents stay within the shell plus
/// a tether's stretch of the body's centre, and with the balanced base the momentum
/// components the boundary does not exchange are conserved to round-off.
#[test]
fn a_sphere_on_the_periodic_corner_and_on_a_sliding_face_stays_whole_and_conserves_momentum() {
    let l = 6.0;
    for policy in [SitePolicy::Balanced, SitePolicy::NewtonEuler] {
        let layout = SiteLayout::<D3>::sphere(1.0).expect("sphere");
        let corner = DVec3::new(0.02, 5.97, 0.05);
        let b = Periodic::<D3>::cube(l).expect("box");
        let (p, bodies) = spring_sphere(&b, l, layout.clone(), corner, policy);
        let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
            .bodies(bodies)
            .dt(0.01)
            .build()
            .expect("sim");
        let (p0, s) = (total_momentum(sim.particles()), scale(sim.particles()));
        for _ in 0..20 {
            sim.run(50).expect("run");
            let c = springs(&sim).bodies[0].centre();
            let e = extent(sim.boundary(), sim.particles(), c);
            assert!(
                e < 1.0 + 0.3,
                "{policy:?}: a constituent {e} from the centre"
            );
        }
        // the balanced base keeps the particles' momentum; a Newton-Euler base carries momentum
        // of its own (the paper's literal scheme), so only the balanced one is held to it
        let drift = (total_momentum(sim.particles()) - p0).length();
        if policy == SitePolicy::Balanced {
            assert!(drift <= 1e-12 * s, "{policy:?}: momentum drift {drift}");
        }

        // across the sliding face y = 0, sheared at rate 0.5
        let b = LeesEdwards::<D3>::steady(l, 0.5).expect("box");
        let face = DVec3::new(3.0, 0.03, 3.0);
        let (mut p, mut bodies) = spring_sphere(&b, l, layout, face, policy);
        bodies.start_on_flow(&mut p, &b);
        let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
            .bodies(bodies)
            .dt(0.01)
            .build()
            .expect("sim");
        let (p0, s) = (total_momentum(sim.particles()), scale(sim.particles()));
        for _ in 0..20 {
            sim.run(50).expect("run");
            let c = springs(&sim).bodies[0].centre();
            let e = extent(sim.boundary(), sim.particles(), c);
            assert!(
                e < 1.0 + 0.3,
                "{policy:?} sheared: a constituent {e} from the centre"
            );
        }
        let d = total_momentum(sim.particles()) - p0;
        // the Lees-Edwards images exchange x momentum; y and z are kept
        if policy == SitePolicy::Balanced {
            assert!(
                d.y.abs() <= 1e-12 * s && d.z.abs() <= 1e-12 * s,
                "{policy:?}: momentum drift {d}"
            );
        }
    }
}

#[test]
fn a_frozen_sphere_on_the_periodic_corner_stays_rigid_and_conserves_momentum() {
    let l = 6.0;
    let b = Periodic::<D3>::cube(l).expect("box");
    let layout = SiteLayout::<D3>::sphere(1.0).expect("sphere");
    let offsets: Vec<f64> = layout.offsets().iter().map(|o| o.length()).collect();
    let corner = DVec3::new(5.99, 0.01, 5.98);
    let mut p = Particles::<D3>::new();
    let body = FrozenColloid::attach(
        &mut p,
        &b,
        FrozenColloidSpec {
            layout,
            centre: corner,
            rotation: DQuat::IDENTITY,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            group: 0,
            seed: 3,
        },
    )
    .expect("frozen");
    fill(
        &b,
        &mut p,
        l,
        corner,
        1.0 + dpd_core::bodies::SHELL_CLEARANCE,
    );
    let mut bodies = FrozenColloids::new(vec![body]);
    bodies.remove_drift(&mut p);
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .bodies(bodies)
        .dt(0.01)
        .build()
        .expect("sim");
    let (p0, s) = (total_momentum(sim.particles()), scale(sim.particles()));
    sim.run(1000).expect("run");
    let c = sim
        .bodies_as::<FrozenColloids<D3>>()
        .expect("frozen colloids")
        .bodies[0]
        .centre();
    // every constituent still at its site's distance from the centre (rigid), to round-off
    let mut found: Vec<f64> = sim
        .particles()
        .positions()
        .iter()
        .zip(sim.particles().species())
        .filter(|(_, s)| **s == 1)
        .map(|(x, _)| sim.boundary().minimum_image(*x - c).0.length())
        .collect();
    found.sort_by(f64::total_cmp);
    let mut want = offsets;
    want.sort_by(f64::total_cmp);
    for (f, w) in found.iter().zip(&want) {
        assert!((f - w).abs() < 1e-9, "{f} against {w}");
    }
    let drift = (total_momentum(sim.particles()) - p0).length();
    assert!(drift <= 1e-12 * s, "momentum drift {drift}");
}

/// The balanced base puts every sphere layout's springs in equilibrium: their sum vanishes to
/// round-off at every step while each spring works.
#[test]
fn balanced_springs_cancel_on_every_sphere_layout() {
    let l = 6.0;
    let layouts = [
        SiteLayout::<D3>::geodesic(1, 0.8),
        SiteLayout::<D3>::geodesic(2, 1.0),
        SiteLayout::<D3>::geodesic(3, 1.4),
        SiteLayout::<D3>::sphere(0.6),
        SiteLayout::<D3>::sphere(1.0),
        SiteLayout::<D3>::filled_sphere(1.2),
    ];
    for layout in layouts {
        let layout = layout.expect("layout");
        let n = layout.len();
        let b = Periodic::<D3>::cube(l).expect("box");
        let (p, bodies) = spring_sphere(&b, l, layout, DVec3::splat(2.9), SitePolicy::Balanced);
        let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
            .bodies(bodies)
            .dt(0.01)
            .build()
            .expect("sim");
        let (mut single, mut sum) = (0.0f64, 0.0f64);
        for _ in 0..200 {
            sim.step().expect("step");
            let body = &springs(&sim).bodies[0];
            single = body
                .spring_forces()
                .iter()
                .map(|f| f.length())
                .fold(single, f64::max);
            sum = sum.max(body.spring_force_sum().length());
        }
        assert!(single > 1.0, "{n} sites: the springs must be working");
        assert!(
            sum <= 1e-10 * single,
            "{n} sites: |sum| {sum}, single {single}"
        );
    }
}

/// The constituents of a spherical spring colloid (42 sites) and the solvent around it hold
/// kBT = 1 within five standard errors (20 blocks), each error bar at most 0.4 % (solvent) and
/// 1 % (constituents) of kBT, so that the check fails on a 2 % and a 5 % error. The
/// constituents' error bar is set by the sphere's rigid motion (6 of their 126 degrees of
/// freedom, relaxing over about ten time units), not by the sampling interval: sampling every
/// 2 steps instead of 10 gives the same error bar (measured: 1.0007 +- 0.0081 and 0.9993 +-
/// 0.0077; solvent 1.0033 +- 0.0021).
#[test]
fn the_constituents_of_a_spherical_spring_colloid_hold_kbt() {
    let l = 6.0;
    let b = Periodic::<D3>::cube(l).expect("box");
    let layout = SiteLayout::<D3>::sphere(1.0).expect("sphere");
    let (p, bodies) = spring_sphere(&b, l, layout, DVec3::splat(3.0), SitePolicy::Balanced);
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .bodies(bodies)
        .dt(0.01)
        .build()
        .expect("sim");
    sim.run(2000).expect("equilibrate");
    let sampler = sim.add(
        RheologySampler::<D3>::new(10)
            .expect("sampler")
            .with_group("solvent", &[0])
            .with_group("constituents", &[1]),
    );
    sim.run(30_000).expect("run");
    let sampler = sim.operation(&sampler).expect("sampler");
    for (name, max_se) in [("solvent", 0.004), ("constituents", 0.01)] {
        let e = sampler.group(name).expect("group").kbt.estimate(20);
        let se = e.stderr.expect("error bar");
        eprintln!("{name}: kBT {e}");
        assert!(
            (e.mean - 1.0).abs() < 5.0 * se,
            "{name}: kBT {} ± {se}",
            e.mean
        );
        assert!(
            se < max_se,
            "{name}: error bar {se} too wide to test anything"
        );
    }
}

/// A shell of 12 sites 1.47 apart lets the solvent in (none starts inside); the geodesic
/// sphere of 42 sites at the same size keeps it out.
#[test]
fn a_leaky_shell_is_flagged_and_a_tight_one_is_not() {
    let l = 6.0;
    let cases = [
        (SiteLayout::<D3>::icosahedron(1.4).expect("sparse"), true),
        (SiteLayout::<D3>::sphere(1.0).expect("tight"), false),
    ];
    for (layout, leaky) in cases {
        let n = layout.len();
        let check = LeakCheck::for_layout(20, &layout).expect("check");
        let b = Periodic::<D3>::cube(l).expect("box");
        let (p, bodies) = spring_sphere(&b, l, layout, DVec3::splat(3.0), SitePolicy::Balanced);
        let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
            .bodies(bodies)
            .dt(0.01)
            .build()
            .expect("sim");
        let check = sim.add(check);
        sim.run(3000).expect("run");
        let check = sim.operation(&check).expect("check");
        assert_eq!(check.samples(), 150);
        assert_eq!(check.leaks(), leaky, "{n} sites: {check:?}");
        if leaky {
            assert!(check.mean_inside() > 0.5, "{check:?}");
        }
    }
}
