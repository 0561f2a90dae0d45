//! The same state, seed and inputs give bitwise the same trajectory, bodies and measured stress
//! whatever the number of threads: 1, 2, 3 and 7 threads (more than the
//! machine has is fine), in 2D and 3D, periodic and under Lees-Edwards shear, for every
//! integrator, with spring and with frozen colloids.
//!
//! The systems are large enough that the loops do spread over threads (a colour of blocks
//! holds more than a few hundred particles, an element-wise loop more than two chunks).
//!
//! Under them, the primitives every parallel loop goes through (`dpd_core::parallel`): a sum
//! over chunks has the same bits on any thread count, and the chunks of an element-wise loop
//! cover every item once.

use crate::common::*;
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::encode;
use dpd_core::parallel::{CHUNK, Pool, Threads, for_chunks_mut, sum_chunks};
use dpd_core::prelude::*;

/// Everything a step leaves behind, as bytes: every particle array in storage order, the
/// bodies' full state, the box, and the stress measured on the last step.
fn fingerprint<D: Dim>(sim: &Simulation<D>) -> Vec<u8> {
    let mut bytes = encode(sim.particles()).expect("particles");
    bytes.extend(sim.bodies().save().expect("bodies"));
    bytes.extend(encode(sim.boundary()).expect("boundary"));
    let p = pressure_tensor(sim.particles(), sim.boundary(), sim.measured());
    for row in p {
        for x in row {
            bytes.extend_from_slice(&x.to_bits().to_le_bytes());
        }
    }
    bytes
}

/// Run `steps` steps (measuring every 10th) of the scene `make` builds on each thread count,
/// and require every fingerprint to equal the one-thread run's.
fn same_for_every_thread_count<D: Dim>(
    label: &str,
    steps: u64,
    make: impl Fn(usize) -> Simulation<D>,
) {
    let run = |threads: usize| {
        let mut sim = make(threads);
        assert_eq!(sim.threads().count(), threads);
        for s in 0..steps {
            if s % 10 == 9 {
                sim.step_measured().expect("step");
            } else {
                sim.step().expect("step");
            }
        }
        (fingerprint(&sim), sim.interactions().list().builds())
    };
    let (one, builds) = run(1);
    assert!(
        builds > 2,
        "{label}: the list should be rebuilt during the run"
    );
    for threads in [2, 3, 7] {
        let (many, _) = run(threads);
        assert!(one == many, "{label}: {threads} threads differ from one");
    }
}

/// The paper's 2D fluid in a box of side `l` (N = 4 l^2), started on the streaming profile
/// when sheared.
fn fluid_2d<B: Boundary<D2>>(boundary: B) -> Particles<D2> {
    let n = (4.0 * boundary.lengths().product()).round() as usize;
    let mut p = Particles::random_fluid(&boundary, n, 1.0, 1.0, 3).expect("fluid");
    p.add_streaming_velocity(&boundary);
    p
}

fn fluid_3d<B: Boundary<D3>>(boundary: B) -> Particles<D3> {
    let n = (3.0 * boundary.lengths().product()).round() as usize;
    let mut p = Particles::random_fluid(&boundary, n, 1.0, 1.0, 4).expect("fluid");
    p.add_streaming_velocity(&boundary);
    p
}

macro_rules! every_integrator {
    ($label:expr, $steps:expr, $make_builder:expr) => {{
        let label = $label;
        same_for_every_thread_count(&format!("{label}, velocity Verlet"), $steps, |t| {
            $make_builder()
                .threads(t)
                .parallel_from(0)
                .build()
                .expect("sim")
        });
        same_for_every_thread_count(&format!("{label}, Groot-Warren 0.65"), $steps, |t| {
            $make_builder()
                .integrator(GrootWarren::new(0.65).expect("lambda"))
                .threads(t)
                .parallel_from(0)
                .build()
                .expect("sim")
        });
        same_for_every_thread_count(&format!("{label}, DPD-VV"), $steps, |t| {
            $make_builder()
                .integrator(DpdVv::new())
                .threads(t)
                .parallel_from(0)
                .build()
                .expect("sim")
        });
        same_for_every_thread_count(&format!("{label}, Shardlow"), $steps, |t| {
            $make_builder()
                .integrator(Shardlow::new())
                .threads(t)
                .parallel_from(0)
                .build()
                .expect("sim")
        });
    }};
}

#[test]
fn fluid_2d_periodic_and_sheared() {
    let periodic = Periodic::<D2>::cube(40.0).expect("box");
    every_integrator!("2D periodic", 60, || SimulationBuilder::new(
        periodic,
        fluid_2d(periodic),
        paper_force(1.0)
    ));
    let sheared = LeesEdwards::<D2>::steady(40.0, 0.2).expect("box");
    every_integrator!("2D Lees-Edwards", 60, || SimulationBuilder::new(
        sheared,
        fluid_2d(sheared),
        paper_force(1.0)
    ));
}

#[test]
fn fluid_3d_periodic_and_sheared() {
    let periodic = Periodic::<D3>::cube(16.0).expect("box");
    every_integrator!("3D periodic", 40, || SimulationBuilder::new(
        periodic,
        fluid_3d(periodic),
        standard_force(25.0)
    )
    .dt(0.02));
    let sheared = LeesEdwards::<D3>::steady(16.0, 0.3).expect("box");
    every_integrator!("3D Lees-Edwards", 40, || SimulationBuilder::new(
        sheared,
        fluid_3d(sheared),
        standard_force(25.0)
    )
    .dt(0.02));
}

#[test]
fn spring_and_frozen_colloids_2d_sheared() {
    let b = LeesEdwards::<D2>::steady(40.0, 0.1).expect("box");
    let layout = SiteLayout::<D2>::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 400,
        layout: layout.clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 5,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    every_integrator!("2D spring colloids", 50, || SimulationBuilder::new(
        b,
        p.clone(),
        paper_force(1.0)
    )
    .bodies(bodies.clone()));
    same_for_every_thread_count("2D spring colloids, tether substeps", 50, |t| {
        SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .bodies(bodies.clone())
            .integrator(TetherSplit::new(Shardlow::new(), 9).expect("split"))
            .threads(t)
            .parallel_from(0)
            .build()
            .expect("sim")
    });
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 200,
        layout: layout.clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::NewtonEuler,
        kbt: 1.0,
        seed: 6,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    same_for_every_thread_count("2D Newton-Euler colloids", 50, |t| {
        SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .bodies(bodies.clone())
            .threads(t)
            .parallel_from(0)
            .build()
            .expect("sim")
    });
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 400,
        layout: layout.clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 7,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("frozen");
    every_integrator!("2D frozen colloids", 50, || SimulationBuilder::new(
        b,
        p.clone(),
        paper_force(1.0)
    )
    .bodies(bodies.clone()));
}

#[test]
fn spring_and_frozen_colloids_3d() {
    let b = LeesEdwards::<D3>::steady(16.0, 0.2).expect("box");
    let layout = SiteLayout::<D3>::octahedron(0.3).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 3.0,
        n_bodies: 120,
        layout: layout.clone(),
        min_distance: 1.2,
        stiffness: 1000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 8,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    same_for_every_thread_count("3D spring colloids, DPD-VV", 40, |t| {
        SimulationBuilder::new(b, p.clone(), standard_force(25.0))
            .bodies(bodies.clone())
            .integrator(DpdVv::new())
            .dt(0.005)
            .threads(t)
            .parallel_from(0)
            .build()
            .expect("sim")
    });
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 3.0,
        n_bodies: 120,
        layout: layout.clone(),
        min_distance: 1.2,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 9,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("frozen");
    same_for_every_thread_count("3D frozen colloids, Shardlow", 40, |t| {
        SimulationBuilder::new(b, p.clone(), standard_force(25.0))
            .bodies(bodies.clone())
            .integrator(Shardlow::new())
            .dt(0.005)
            .threads(t)
            .parallel_from(0)
            .build()
            .expect("sim")
    });
}

#[test]
fn the_rheology_sampler_reads_the_same_on_every_thread_count() {
    // every sum a sampler takes (temperatures of the domain and of groups, the pressure
    // tensor, the velocity profile, g(q) around the bodies and among the solvent) runs on
    // the simulation's threads: the samples must be the same bits
    let b = LeesEdwards::<D2>::steady(40.0, 0.1).expect("box");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 400,
        layout: SiteLayout::<D2>::square(0.25).expect("layout"),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 8,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let run = |threads: usize| {
        let mut sim = SimulationBuilder::new(b, p.clone(), paper_force(1.0))
            .bodies(bodies.clone())
            .threads(threads)
            .parallel_from(0)
            .build()
            .expect("sim");
        let sampler = dpd_core::rheology::RheologySampler::<D2>::new(5)
            .expect("sampler")
            .with_profile(20, 40.0)
            .expect("profile")
            .with_group("solvent", &[0])
            .with_group("constituents", &[1])
            .with_body_rdf(&b, &[0], 0.05, 2.0, 2)
            .expect("rdf");
        let sampler = sim.add(sampler);
        sim.run(40).expect("run");
        let sampler = sim.operation(&sampler).expect("sampler");
        assert_eq!(sampler.kbt.len(), 8);
        format!("{sampler:?}")
    };
    let one = run(1);
    for threads in [2, 3, 7] {
        assert!(run(threads) == one, "{threads} threads sample other bits");
    }
}

// ---------------------------------------------------------------- the parallel primitives

#[test]
fn sums_do_not_depend_on_the_thread_count() {
    let xs: Vec<f64> = (0..100_000)
        .map(|k| ((k * 7919) % 1000) as f64 * 1e-3 + 1e-9)
        .collect();
    let sum = |t: Threads| sum_chunks(t, xs.len(), |r| xs[r].iter().sum::<f64>());
    let one = sum(Threads::serial());
    for n in [2, 3, 7] {
        let pool = Pool::new(Threads::new(n).unwrap()).unwrap();
        let many = pool.install(|| sum(pool.threads()));
        assert_eq!(one.to_bits(), many.to_bits(), "{n} threads");
    }
    assert!(Threads::new(0).is_err());
}

#[test]
fn chunks_cover_every_item_once() {
    let pool = Pool::new(Threads::new(3).unwrap()).unwrap();
    let mut v = vec![0u32; 3 * CHUNK + 17];
    pool.install(|| {
        for_chunks_mut(pool.threads(), &mut v, |off, piece| {
            for (k, x) in piece.iter_mut().enumerate() {
                *x += (off + k) as u32;
            }
        })
    });
    assert!(v.iter().enumerate().all(|(k, &x)| x == k as u32));
}
