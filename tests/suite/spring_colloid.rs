//! Spring colloids in the step loop: conservation, the balanced base, faces, bad input.

use crate::common::*;
use dpd_core::bodies::{SiteLayout, SitePolicy, SpringColloid, SpringColloids};
use dpd_core::prelude::*;
use glam::DVec2;

/// The spring colloids of `sim`.
fn colloids<D: dpd_core::bodies::RigidDim>(sim: &Simulation<D>) -> &[SpringColloid<D>] {
    &sim.bodies_as::<SpringColloids<D>>()
        .expect("spring colloids")
        .bodies
}

/// The paper's scene: one square colloid of 4 (side 0.25, H = 3000) at `centre` in a fluid of
/// density 4, box `l`.
fn scene(
    l: f64,
    centre: DVec2,
    policy: SitePolicy,
    seed: u64,
) -> (Periodic<D2>, Particles<D2>, SpringColloids<D2>) {
    let b = Periodic::<D2>::cube(l).expect("box");
    let mut p = Particles::<D2>::new();
    let layout = SiteLayout::<D2>::square(0.25).expect("layout");
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout,
            centre,
            rotation: DVec2::X,
            stiffness: 3000.0,
            policy,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed,
        },
    )
    .expect("colloid");
    let n = (4.0 * l * l) as usize - 4;
    p.add_random_fluid(&b, n, 1.0, 1.0, 0, seed + 1)
        .expect("fluid");
    p.remove_drift();
    (b, p, SpringColloids::new(vec![body]))
}

/// Run `steps` steps and check that momentum is conserved to 1e-12 relative and that the
/// balanced base's springs cancel to round-off (paper Fig. 3, bottom) while working.
fn check_balanced<D: dpd_core::bodies::RigidDim>(mut sim: Simulation<D>, steps: u64) {
    let p0 = total_momentum(sim.particles());
    let scale: f64 = sim
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length_squared().sqrt())
        .sum();
    let (mut single, mut sum) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        sim.step().expect("step");
        let body = &colloids::<D>(&sim)[0];
        single = single.max(body.spring_forces()[0].length_squared().sqrt());
        sum = sum.max(body.spring_force_sum().length_squared().sqrt());
    }
    let drift = (total_momentum(sim.particles()) - p0)
        .length_squared()
        .sqrt();
    assert!(drift <= 1e-12 * scale, "momentum drift {drift}");
    assert!(single > 1.0, "the springs must be working");
    assert!(
        sum <= 1e-10 * single,
        "largest |sum| {sum} against largest single {single}"
    );
}

#[test]
fn balanced_base_conserves_momentum_and_balances_the_springs() {
    let (b, p, bodies) = scene(10.0, DVec2::splat(5.0), SitePolicy::Balanced, 3);
    let sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .build()
        .expect("sim");
    check_balanced(sim, 1000);
}

#[test]
fn balanced_base_conserves_angular_momentum_of_an_isolated_cluster() {
    // a colloid and a small droplet in the middle of a large box: nothing reaches a face in the
    // run, so minimum images never wrap and L = sum m r x v must be kept to round-off (the DPD
    // forces are central, and the balanced springs exert no net torque)
    let l = 60.0;
    let b = Periodic::<D2>::cube(l).expect("box");
    let mut p = Particles::<D2>::new();
    let layout = SiteLayout::<D2>::square(0.25).expect("layout");
    let c = DVec2::splat(30.0);
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout,
            centre: c,
            rotation: DVec2::X,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 9,
        },
    )
    .expect("colloid");
    let local = Periodic::<D2>::cube(3.0).expect("droplet box");
    let mut drop = Particles::<D2>::random_fluid(&local, 36, 1.0, 1.0, 10).expect("droplet");
    for k in 0..drop.len() {
        let r = drop.positions()[k] + c - DVec2::splat(1.5);
        p.push(r, drop.velocities_mut()[k], 1.0, 0).expect("push");
    }
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(SpringColloids::new(vec![body]))
        .build()
        .expect("sim");
    let l_of = |p: &Particles<D2>| -> (f64, f64) {
        let terms = p
            .positions()
            .iter()
            .zip(p.velocities())
            .zip(p.masses())
            .map(|((r, v), m)| m * r.perp_dot(*v));
        (terms.clone().sum(), terms.map(f64::abs).sum())
    };
    let (l0, scale) = l_of(sim.particles());
    for _ in 0..200 {
        sim.step().expect("step");
    }
    let (l1, _) = l_of(sim.particles());
    // every pair closer than L/2 - r_c: no minimum image ever wrapped
    assert!(
        sim.particles()
            .positions()
            .iter()
            .all(|r| (*r - c).length() < 0.5 * (0.5 * l - 1.0))
    );
    assert!(
        (l1 - l0).abs() <= 1e-12 * scale,
        "L {l0} -> {l1} (scale {scale})"
    );
}

#[test]
fn a_body_on_the_periodic_faces_behaves_like_one_in_the_middle() {
    // the same scene translated by half the box puts the colloid on a corner of the box,
    // straddling both periodic faces; the physics is translation invariant and the noise keyed
    // by ids, so the spring forces must agree (to the round-off growth of a chaotic system)
    let l = 10.0;
    let (b, p, bodies) = scene(l, DVec2::splat(5.0), SitePolicy::Balanced, 4);
    let mut q = Particles::<D2>::new();
    for k in 0..p.len() {
        let mut r = p.positions()[k] + DVec2::splat(0.5 * l);
        b.wrap(&mut r);
        q.push(r, p.velocities()[k], 1.0, p.species()[k])
            .expect("push");
    }
    let moved = SpringColloid::new(
        &q,
        &b,
        SiteLayout::<D2>::square(0.25).expect("layout"),
        bodies.bodies[0].members().to_vec(),
        3000.0,
        SitePolicy::Balanced,
    )
    .expect("colloid");
    let mut a = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .build()
        .expect("a");
    let mut c = SimulationBuilder::new(b, q, paper_force(1.0))
        .bodies(SpringColloids::new(vec![moved]))
        .build()
        .expect("c");
    for step in 0..100 {
        a.step().expect("a");
        c.step().expect("c");
        let (fa, fc) = (
            colloids(&a)[0].spring_forces(),
            colloids(&c)[0].spring_forces(),
        );
        for (x, y) in fa.iter().zip(fc) {
            assert!(
                (*x - *y).length() <= 1e-8 * x.length().max(1.0),
                "step {step}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn a_body_on_a_lees_edwards_face_stays_whole() {
    // a colloid straddling the sliding y face under fast shear: its constituents are pushed
    // across with the image offset; the springs must still see the body whole (extensions of a
    // thermal size, not of the offset), for both site policies
    for policy in [SitePolicy::Balanced, SitePolicy::NewtonEuler] {
        let l = 10.0;
        let b = LeesEdwards::<D2>::steady(l, 0.5).expect("box");
        let mut p = Particles::<D2>::new();
        let layout = SiteLayout::<D2>::square(0.25).expect("layout");
        let body = SpringColloid::attach(
            &mut p,
            &b,
            dpd_core::bodies::SpringColloidSpec {
                layout,
                centre: DVec2::new(5.0, 0.0),
                rotation: DVec2::X,
                stiffness: 3000.0,
                policy,
                kbt: 1.0,
                mass: 1.0,
                species: 1,
                seed: 5,
            },
        )
        .expect("colloid");
        p.add_random_fluid(&b, 396, 1.0, 1.0, 0, 6).expect("fluid");
        p.add_streaming_velocity(&b);
        let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
            .bodies(SpringColloids::new(vec![body]))
            .build()
            .expect("sim");
        for _ in 0..2000 {
            sim.step().expect("step");
            let body = &colloids(&sim)[0];
            let largest = body
                .spring_forces()
                .iter()
                .map(|f| f.length())
                .fold(0.0, f64::max);
            // 0.25 is ten thermal extensions sqrt(kBT / H) even at the constituent temperature
            // of about 2 that the Newton-Euler base produces, and far below the image offset
            // (up to 5) that a body cut by the face would show
            assert!(
                largest / 3000.0 < 0.25,
                "{policy:?}: spring stretched by {}",
                largest / 3000.0
            );
        }
    }
}

#[test]
fn bad_bodies_are_rejected() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::<D2>::new();
    let attach = |p: &mut Particles<D2>, layout, h, m| {
        SpringColloid::attach(
            p,
            &b,
            dpd_core::bodies::SpringColloidSpec {
                layout,
                centre: DVec2::splat(5.0),
                rotation: DVec2::X,
                stiffness: h,
                policy: SitePolicy::Balanced,
                kbt: 1.0,
                mass: m,
                species: 1,
                seed: 0,
            },
        )
    };
    let sq = || SiteLayout::<D2>::square(0.25).expect("layout");
    assert!(matches!(
        attach(&mut p, sq(), 0.0, 1.0),
        Err(DpdError::InvalidParameter {
            name: "stiffness",
            ..
        })
    ));
    assert!(matches!(
        attach(&mut p, sq(), -5.0, 1.0),
        Err(DpdError::InvalidParameter {
            name: "stiffness",
            ..
        })
    ));
    assert!(matches!(
        attach(&mut p, sq(), 3000.0, 0.0),
        Err(DpdError::InvalidParameter { name: "mass", .. })
    ));
    let wide = SiteLayout::<D2>::polygon(6, 2.6).expect("layout");
    assert!(matches!(
        attach(&mut p, wide, 3000.0, 1.0),
        Err(DpdError::InvalidParameter {
            name: "body width",
            ..
        })
    ));
    assert!(SiteLayout::<D2>::from_offsets(vec![DVec2::ZERO, DVec2::new(1e-6, 0.0)]).is_err());
}

mod frozen {
    use super::*;
    use dpd_core::bodies::{FrozenColloid, FrozenColloids};
    use glam::{DQuat, DVec3};

    /// The frozen colloids of `sim`.
    fn frozen<D: dpd_core::bodies::RigidDim>(sim: &Simulation<D>) -> &[FrozenColloid<D>] {
        &sim.bodies_as::<FrozenColloids<D>>()
            .expect("frozen colloids")
            .bodies
    }

    #[test]
    fn a_frozen_body_stays_rigid_and_momentum_is_conserved_2d() {
        let l = 10.0;
        let b = Periodic::<D2>::cube(l).expect("box");
        let mut p = Particles::<D2>::new();
        let layout = SiteLayout::<D2>::polygon(5, 0.3).expect("layout");
        let body = FrozenColloid::attach(
            &mut p,
            &b,
            dpd_core::bodies::FrozenColloidSpec {
                layout,
                centre: DVec2::new(9.9, 0.1),
                rotation: DVec2::X,
                kbt: 1.0,
                mass: 1.0,
                species: 1,
                group: 0,
                seed: 3,
            },
        )
        .expect("frozen");
        p.add_random_fluid(&b, 395, 1.0, 1.0, 0, 4).expect("fluid");
        p.remove_drift();
        let ids = body.members().to_vec();
        let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
            .bodies(FrozenColloids::new(vec![body]))
            .build()
            .expect("sim");
        let distances = |p: &Particles<D2>| -> Vec<f64> {
            let r: Vec<DVec2> = ids
                .iter()
                .map(|&id| p.positions()[p.index_of(id).expect("id")])
                .collect();
            let mut d = Vec::new();
            for a in 0..r.len() {
                for c in a + 1..r.len() {
                    d.push(b.minimum_image(r[a] - r[c]).0.length());
                }
            }
            d
        };
        let d0 = distances(sim.particles());
        let p0 = total_momentum(sim.particles());
        let scale: f64 = sim
            .particles()
            .velocities()
            .iter()
            .map(|v| v.length())
            .sum();
        let mut turned = 0.0f64;
        let q0 = frozen(&sim)[0].rotation();
        for _ in 0..2000 {
            sim.step().expect("step");
            let d = distances(sim.particles());
            for (x, y) in d.iter().zip(&d0) {
                assert!((x - y).abs() <= 1e-12 * y, "site distance {x} vs {y}");
            }
            turned = turned.max(<D2 as dpd_core::bodies::RigidDim>::angle_between(
                q0,
                frozen(&sim)[0].rotation(),
            ));
        }
        assert!(
            turned > 0.1,
            "the body should tumble, turned at most {turned}"
        );
        let drift = (total_momentum(sim.particles()) - p0).length();
        assert!(drift <= 1e-12 * scale, "momentum drift {drift}");
    }

    #[test]
    fn a_frozen_body_stays_rigid_3d() {
        let l = 6.0;
        let b = LeesEdwards::<D3>::steady(l, 0.1).expect("box");
        let mut p = Particles::<D3>::new();
        let layout = SiteLayout::<D3>::octahedron(0.3).expect("layout");
        let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let body = FrozenColloid::attach(
            &mut p,
            &b,
            dpd_core::bodies::FrozenColloidSpec {
                layout,
                centre: DVec3::new(3.0, 5.9, 3.0),
                rotation: q,
                kbt: 1.0,
                mass: 1.0,
                species: 1,
                group: 0,
                seed: 3,
            },
        )
        .expect("frozen");
        p.add_random_fluid(&b, 642, 1.0, 1.0, 0, 4).expect("fluid");
        let ids = body.members().to_vec();
        let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
            .bodies(FrozenColloids::new(vec![body]))
            .build()
            .expect("sim");
        let far = |p: &Particles<D3>, b: &SimBox<D3>| -> f64 {
            let r: Vec<DVec3> = ids
                .iter()
                .map(|&id| p.positions()[p.index_of(id).expect("id")])
                .collect();
            b.minimum_image(r[0] - r[1]).0.length()
        };
        let d0 = far(sim.particles(), sim.boundary());
        for _ in 0..1000 {
            sim.step().expect("step");
            let d = far(sim.particles(), sim.boundary());
            assert!((d - d0).abs() <= 1e-12 * d0, "site distance {d} vs {d0}");
        }
    }
}

mod scenes {
    use super::*;

    #[test]
    fn constituents_replace_solvent_and_bodies_keep_their_distance() {
        let b = Periodic::<D2>::cube(10.0).expect("box");
        let layout = SiteLayout::<D2>::square(0.25).expect("layout");
        let (springs_p, bodies) = dpd_core::bodies::SuspensionSpec {
            density: 4.0,
            n_bodies: 40,
            layout: layout.clone(),
            min_distance: 0.8,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            seed: 7,
            placement: dpd_core::bodies::Placement::Random,
            solvent_clearance: 0.0,
            excluded_volume: None,
        }
        .springs(&b)
        .expect("suspension");
        let p = &springs_p;
        assert_eq!(p.len(), 400, "total density must stay n = 4");
        assert_eq!(p.species().iter().filter(|&&s| s == 1).count(), 160);
        assert!(total_momentum(p).length() < 1e-12);
        let centres: Vec<DVec2> = bodies.bodies.iter().map(|c| c.centre()).collect();
        for i in 0..centres.len() {
            for j in i + 1..centres.len() {
                let d = b.minimum_image(centres[i] - centres[j]).0.length();
                assert!(d >= 0.8 - 1e-9, "bodies {i} and {j} only {d} apart");
            }
        }
        let (p, frozen) = dpd_core::bodies::SuspensionSpec {
            density: 4.0,
            n_bodies: 40,
            layout: layout.clone(),
            min_distance: 0.8,
            stiffness: 3000.0,
            policy: dpd_core::bodies::SitePolicy::Balanced,
            kbt: 1.0,
            seed: 8,
            placement: dpd_core::bodies::Placement::Random,
            solvent_clearance: 0.0,
            excluded_volume: None,
        }
        .frozen(&b)
        .expect("frozen");
        assert_eq!(p.len(), 400);
        assert_eq!(frozen.bodies.len(), 40);
        // the box cannot hold 400 bodies 0.8 apart
        assert!(matches!(
            dpd_core::bodies::SuspensionSpec {
                density: 4.0,
                n_bodies: 400,
                layout: layout.clone(),
                min_distance: 0.8,
                stiffness: 3000.0,
                policy: SitePolicy::Balanced,
                kbt: 1.0,
                seed: 7,
                placement: dpd_core::bodies::Placement::Random,
                solvent_clearance: 0.0,
                excluded_volume: None,
            }
            .springs(&b),
            Err(DpdError::InvalidParameter {
                name: "n_bodies",
                ..
            })
        ));
        // both suspensions run at kBT = 1 (velocity Verlet, dt = 0.01)
        // each run equilibrates for 1,000 steps, then samples for 20,000
        let measure = |label: &str, sim: &mut Simulation<D2>| {
            sim.run(1000).expect("equilibrate");
            let sampler = sim.add(
                RheologySampler::<D2>::new(10)
                    .expect("sampler")
                    .with_group("solvent", &[0])
                    .with_group("constituents", &[1]),
            );
            sim.run(20_000).expect("run");
            let sampler = sim.operation(&sampler).expect("sampler");
            let est = |x: &BlockAverage| x.estimate(20);
            let out = [
                est(&sampler.group("solvent").expect("solvent").kbt),
                est(&sampler.group("constituents").expect("c").kbt),
                est(&sampler.body_kbt.0),
                est(&sampler.body_kbt.1),
            ];
            eprintln!(
                "{label}: solvent {}, constituents {}, bodies translation {}, rotation {}",
                out[0], out[1], out[2], out[3]
            );
            out
        };
        let mut spring = SimulationBuilder::new(b, springs_p.clone(), paper_force(1.0))
            .bodies(bodies)
            .build()
            .expect("sim");
        let sp = measure("spring", &mut spring);
        let mut frozen = SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .bodies(frozen)
            .build()
            .expect("sim");
        let fr = measure("frozen", &mut frozen);
        // within 5 standard errors, each error bar small enough to mean something
        let reads = |label: &str, e: Estimate, target: f64, max_se: f64| {
            let se = e.stderr.expect("20 blocks");
            assert!(se < max_se, "{label}: error bar of {e} too wide");
            assert!(
                (e.mean - target).abs() < 5.0 * se,
                "{label}: {e}, expected {target}"
            );
        };
        // a body's centre-of-mass velocity is Maxwellian with the total momentum fixed: its
        // translational temperature (no degree of freedom removed) reads kBT (1 - M_b / M)
        let translation = 1.0 - 4.0 / 400.0;
        reads("spring: solvent", sp[0], 1.0, 0.005);
        reads("spring: constituents", sp[1], 1.0, 0.005);
        reads("spring: bodies' translation", sp[2], translation, 0.01);
        // the frozen body's constituents carry only its rigid motion: per body d translational
        // degrees of freedom (each with the share 1 - M_b / M) and one rotational, shared out
        // over the constituents' d (N_S - M_S / M): 0.3734 instead of 1 (paper Fig. 5's deficit)
        let frozen_constituents =
            40.0 * (2.0 * translation + 1.0) / (2.0 * (160.0 - 160.0 / 400.0));
        reads("frozen: solvent", fr[0], 1.0, 0.005);
        reads("frozen: constituents", fr[1], frozen_constituents, 0.005);
        reads("frozen: bodies' translation", fr[2], translation, 0.01);
        reads("frozen: bodies' rotation", fr[3], 1.0, 0.01);
    }
}

#[test]
fn balanced_base_conserves_momentum_in_3d() {
    use glam::{DQuat, DVec3};
    let b = LeesEdwards::<D3>::steady(6.0, 0.0).expect("box");
    let mut p = Particles::<D3>::new();
    let layout = SiteLayout::<D3>::octahedron(0.177).expect("layout");
    let q = DQuat::from_axis_angle(DVec3::new(3.0, -1.0, 2.0).normalize(), 1.1);
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout,
            centre: DVec3::new(0.1, 5.95, 3.0),
            rotation: q,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 2,
        },
    )
    .expect("colloid");
    p.add_random_fluid(&b, 642, 1.0, 1.0, 0, 3).expect("fluid");
    let mut bodies = SpringColloids::new(vec![body]);
    bodies.remove_drift(&mut p);
    let sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .build()
        .expect("sim");
    check_balanced(sim, 500);
}

#[test]
fn review_findings_stay_fixed() {
    use dpd_core::bodies::FrozenColloid;
    use dpd_core::system::NO_GROUP;
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let sq = || SiteLayout::<D2>::square(0.25).expect("layout");
    // a frozen body needs a group of its own
    let mut p = Particles::<D2>::new();
    FrozenColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::FrozenColloidSpec {
            layout: sq(),
            centre: DVec2::splat(2.0),
            rotation: DVec2::X,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            group: 0,
            seed: 1,
        },
    )
    .expect("first");
    for g in [0, NO_GROUP] {
        let r = FrozenColloid::attach(
            &mut p,
            &b,
            dpd_core::bodies::FrozenColloidSpec {
                layout: sq(),
                centre: DVec2::splat(7.0),
                rotation: DVec2::X,
                kbt: 1.0,
                mass: 1.0,
                species: 1,
                group: g,
                seed: 2,
            },
        );
        assert!(
            matches!(r, Err(DpdError::InvalidParameter { name: "group", .. })),
            "group {g}"
        );
    }
    // the suspension's total momentum is zero with the bodies' own velocities in step
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 10,
        layout: sq().clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 5,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("suspension");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .build()
        .expect("sim");
    let scale: f64 = sim
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .sum();
    sim.step().expect("step");
    assert!(total_momentum(sim.particles()).length() <= 1e-12 * scale);
    // a particle of an unknown species added after the build is an error, not a panic
    let table = SpeciesTable::new(
        2,
        PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c"),
    )
    .expect("table");
    let force: Dpd<WeightSHalf, SpeciesTable> = Dpd::new(WeightSHalf, table, 1.0).expect("force");
    let (b2, p2) = fluid::<D2>(5.0, 4.0, 1.0, 3);
    let mut sim = SimulationBuilder::new(b2, p2, force).build().expect("sim");
    sim.particles_mut()
        .push(DVec2::ONE, DVec2::ZERO, 1.0, 5)
        .expect("push");
    assert!(matches!(
        sim.step(),
        Err(DpdError::UnknownSpecies { species: 5, .. })
    ));
    // a step limit must be positive (infinite switches it off; wrapping handles any number
    // of face crossings)
    let (b3, p3) = fluid::<D2>(5.0, 4.0, 1.0, 3);
    let r = SimulationBuilder::new(b3, p3, paper_force(1.0))
        .max_step_displacement(0.0)
        .build();
    assert!(matches!(
        r,
        Err(DpdError::InvalidParameter {
            name: "max_step_displacement",
            ..
        })
    ));
}

#[test]
fn a_linear_balanced_colloid_in_3d_carries_its_angular_momentum_by_the_pseudo_inverse() {
    // The inertia of three sites on a line is singular about the line: a turn about it has no
    // moment, so its angular velocity is undefined. The colloid reports w = I^+ L: no
    // component along the line, and I w equal to the part of the constituents' angular
    // momentum L (about the centre, from their velocities) across the line, with
    // I = 2 m (0.2)^2 about both axes across it.
    let (b, mut p) = fluid::<D3>(5.0, 3.0, 1.0, 61);
    let layout = SiteLayout::<D3>::from_offsets(vec![
        glam::DVec3::new(-0.2, 0.0, 0.0),
        glam::DVec3::new(0.0, 0.0, 0.0),
        glam::DVec3::new(0.2, 0.0, 0.0),
    ])
    .expect("layout");
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout,
            centre: glam::DVec3::splat(2.5),
            rotation: glam::DQuat::IDENTITY,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 62,
        },
    )
    .expect("colloid");
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .bodies(SpringColloids::new(vec![body]))
        .build()
        .expect("sim");
    let across = 2.0 * 1.0 * 0.2 * 0.2;
    let mut largest_along = 0.0f64;
    for _ in 0..50 {
        sim.step().expect("step");
        let colloid = &colloids(&sim)[0];
        let w = colloid.angular_velocity();
        assert!(w.is_finite(), "angular velocity {w}");
        // the constituents' angular momentum about the centre, from scratch
        let (ps, centre) = (sim.particles(), colloid.centre());
        let members: Vec<usize> = colloid
            .members()
            .iter()
            .map(|&id| ps.index_of(id).expect("member"))
            .collect();
        let v_cm = members
            .iter()
            .fold(glam::DVec3::ZERO, |s, &i| s + ps.velocities()[i])
            / members.len() as f64;
        let l = members.iter().fold(glam::DVec3::ZERO, |s, &i| {
            let arm = sim.boundary().minimum_image(ps.positions()[i] - centre).0;
            s + arm.cross(ps.velocities()[i] - v_cm)
        });
        let axis = colloid.rotation() * glam::DVec3::X;
        let l_across = l - axis * l.dot(axis);
        largest_along = largest_along.max(l.dot(axis).abs() / l.length());
        assert!(
            w.dot(axis).abs() <= 1e-12 * w.length(),
            "w {w} has a component along the line {axis}"
        );
        assert!(
            (w * across - l_across).length() <= 1e-10 * l_across.length(),
            "I w = {} but L across the line is {l_across} (L = {l})",
            w * across
        );
    }
    // the constituents leave the line, so L has a part along it, which w leaves out
    assert!(
        largest_along > 1e-6,
        "L never had a part along the line: {largest_along}"
    );
}

/// The paper's base taken literally (`SitePolicy::NewtonEuler`: eqs. 20-24, the base driven by
/// the DPD forces on its constituents only) heats its constituents: the springs pull them out of
/// balance and pump energy into their thermal motion, a property of the model, not of the time
/// step (`SitePolicy`'s table: 1.85 +- 0.05 at kBT = 1, dt = 0.01, 1,000 time units, 1.95 +-
/// 0.07 at dt = 0.0025; five runs of 1,000 time units of this scene with seeds 1-4 of the
/// `single_colloid` example and this test's seed read 1.94, 2.02, 1.98, 1.94 and 2.07, each
/// +- 0.05). Asserted as a range, 1.7 to 2.3 kBT, with the solvent at kBT; the balanced base in
/// the same scene holds kBT in its constituents.
#[test]
fn the_newton_euler_base_heats_its_constituents() {
    let mut out = Vec::new();
    for (policy, steps) in [
        (SitePolicy::NewtonEuler, 60_000),
        (SitePolicy::Balanced, 30_000),
    ] {
        let (b, p, bodies) = scene(10.0, DVec2::new(5.0, 5.0), policy, 61);
        let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
            .bodies(bodies)
            .dt(0.01)
            .seed(62)
            .build()
            .expect("sim");
        sim.run(2000).expect("equilibrate");
        let sampler = sim.add(
            RheologySampler::<D2>::new(10)
                .expect("sampler")
                .with_group("solvent", &[0])
                .with_group("constituents", &[1]),
        );
        sim.run(steps).expect("run");
        let sampler = sim.operation(&sampler).expect("sampler");
        let e = |name: &str| sampler.group(name).expect("group").kbt.estimate(20);
        let (solvent, constituents) = (e("solvent"), e("constituents"));
        eprintln!("{policy:?}: solvent {solvent}, constituents {constituents}");
        out.push((solvent, constituents));
    }
    let se = |e: Estimate| e.stderr.expect("20 blocks");
    for (solvent, _) in &out {
        assert!(se(*solvent) < 0.003, "solvent {solvent}");
        assert!(
            (solvent.mean - 1.0).abs() < 5.0 * se(*solvent),
            "solvent {solvent}"
        );
    }
    let (ne, balanced) = (out[0].1, out[1].1);
    assert!(
        se(ne) < 0.1,
        "Newton-Euler constituents: error bar of {ne} too wide"
    );
    assert!(
        ne.mean > 1.7 && ne.mean < 2.3,
        "Newton-Euler constituents read {ne}, expected 1.7 to 2.3"
    );
    assert!(se(balanced) < 0.02, "balanced constituents {balanced}");
    assert!(
        (balanced.mean - 1.0).abs() < 5.0 * se(balanced),
        "balanced constituents {balanced}"
    );
}
