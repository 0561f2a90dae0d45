//! Force-kernel benchmarks: the DPD pair kernel alone, a neighbour-list rebuild, and a full
//! step, for the paper's 2D fluid (N = 40,000) and the standard 3D fluid (N ~ 30,000); the full
//! step under Lees-Edwards shear (rate 0.05) against the periodic box; and the pair kernel with
//! terms removed on the same configuration, to show what skipping an absent term saves.
//!
//! Throughput is reported in particles per second: ns per particle-step = 1e3 / (Melem/s).

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::forces::{Interactions, PairContext, PairKernel, Pass};
use dpd_core::neighbours::VerletList;
use dpd_core::noise::PairNoise;
use dpd_core::parallel::Threads;
use dpd_core::prelude::*;

#[derive(Clone, Copy)]
struct Scene {
    name: &'static str,
    box_side: f64,
    density: f64,
    params: DpdParams,
    shear_rate: Option<f64>,
}

fn scenes() -> [Scene; 2] {
    [
        Scene {
            name: "2d_paper_n40000",
            box_side: 100.0,
            density: 4.0,
            params: DpdParams::paper(),
            shear_rate: None,
        },
        Scene {
            name: "3d_standard_n30000",
            box_side: (30_000.0f64 / 3.0).cbrt(),
            density: 3.0,
            params: DpdParams::groot_warren(),
            shear_rate: None,
        },
    ]
}

const EQUILIBRATE: u64 = 200;

struct Bench<'a, D: Dim> {
    c: &'a mut Criterion,
    label: String,
    scene: &'a Scene,
    kernels: bool,
    dim: std::marker::PhantomData<D>,
}

impl<D: Dim> Bench<'_, D> {
    fn go(self, force: Box<dyn PairKernel<D>>) {
        let s = self.scene;
        let boundary: SimBox<D> = match s.shear_rate {
            None => Periodic::<D>::cube(s.box_side).expect("box").into(),
            Some(rate) => LeesEdwards::<D>::steady(s.box_side, rate)
                .expect("box")
                .into(),
        };
        self.run(boundary, force)
    }

    fn run(self, boundary: SimBox<D>, force: Box<dyn PairKernel<D>>) {
        let s = self.scene;
        let n = (s.density * s.box_side.powi(D::D as i32)).round() as usize;
        let mut particles =
            Particles::random_fluid(&boundary, n, s.params.kbt, 1.0, 1).expect("fluid");
        // a sheared run starts on its streaming profile (as the examples do)
        particles.add_streaming_velocity(&boundary);
        let mut sim = SimulationBuilder::new(boundary, particles, force)
            .dt(0.01)
            .seed(2)
            .build()
            .expect("simulation");
        sim.run(EQUILIBRATE).expect("equilibrate");
        let mut g = self.c.benchmark_group(self.label.as_str());
        g.throughput(Throughput::Elements(n as u64));
        g.sample_size(20);
        if self.kernels {
            let mut p = sim.particles().clone();
            let b = *sim.boundary();
            kernel(
                &mut g,
                "pair_kernel",
                sim.interactions().kernel().clone_kernel(),
                &mut p,
                &b,
                false,
            );
            kernel(
                &mut g,
                "pair_kernel_with_virial",
                sim.interactions().kernel().clone_kernel(),
                &mut p,
                &b,
                true,
            );
            // the same configuration with terms removed: what skipping an absent term saves
            let c = s.params.coefficients().expect("coefficients");
            let no_a = PairCoefficients { a: 0.0, ..c };
            let cons = PairCoefficients {
                gamma: 0.0,
                sigma: 0.0,
                ..c
            };
            if s.params.s == 0.5 {
                let f = Dpd::<WeightSHalf, OneSpecies, Off, Dissipative, RandomTerm>::new(
                    WeightSHalf,
                    OneSpecies(no_a),
                    1.0,
                );
                kernel(
                    &mut g,
                    "pair_kernel_no_conservative",
                    Box::new(f.expect("force")),
                    &mut p,
                    &b,
                    false,
                );
            } else {
                let f = Dpd::<WeightS2, OneSpecies, Off, Dissipative, RandomTerm>::new(
                    WeightS2,
                    OneSpecies(no_a),
                    1.0,
                );
                kernel(
                    &mut g,
                    "pair_kernel_no_conservative",
                    Box::new(f.expect("force")),
                    &mut p,
                    &b,
                    false,
                );
            }
            let f = Dpd::<WeightS2, OneSpecies, Conservative, Off, Off>::new(
                WeightS2,
                OneSpecies(cons),
                1.0,
            );
            kernel(
                &mut g,
                "pair_kernel_zero_temperature",
                Box::new(f.expect("force")),
                &mut p,
                &b,
                false,
            );
            let mut list = VerletList::<D>::new(&b, 1.0, 0.3).expect("list");
            g.bench_function("neighbour_rebuild", |bench| {
                bench.iter(|| {
                    match &b {
                        SimBox::Periodic(b) => list.build(&mut p, b, 0, Threads::serial()),
                        SimBox::LeesEdwards(b) => list.build(&mut p, b, 0, Threads::serial()),
                    }
                    .expect("build")
                })
            });
        }
        // the full step on 1 and 2 threads, and the other integrators, from the same state
        let start = SimulationBuilder::new(
            *sim.boundary(),
            sim.particles().clone(),
            sim.interactions().kernel().clone_kernel(),
        )
        .dt(0.01)
        .seed(2);
        for (threads, name) in [(1, "full_step_1_thread"), (2, "full_step_2_threads")] {
            let mut on = start.clone().threads(threads).build().expect("sim");
            g.bench_function(name, |bench| bench.iter(|| on.step().expect("step")));
        }
        let start = start.threads(1);
        let mut dpd_vv = start.clone().integrator(DpdVv::new()).build().expect("sim");
        g.bench_function("full_step_dpd_vv", |bench| {
            bench.iter(|| dpd_vv.step().expect("step"))
        });
        let mut shardlow = start.integrator(Shardlow::new()).build().expect("sim");
        g.bench_function("full_step_shardlow", |bench| {
            bench.iter(|| shardlow.step().expect("step"))
        });
        g.finish();
    }
}

/// Bench one pair-force evaluation of `force` on the configuration `p`.
fn kernel<D: Dim>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    force: Box<dyn PairKernel<D>>,
    p: &mut Particles<D>,
    b: &SimBox<D>,
    measure: bool,
) {
    let mut interactions = Interactions::new(force, b, 0.3).expect("interactions");
    interactions.refresh(p, b, 0).expect("list");
    let noise = PairNoise::new(3);
    let mut step = 0;
    g.bench_function(name, |bench| {
        bench.iter(|| {
            step += 1;
            let ctx = PairContext::new(noise, step, 0.01);
            interactions
                .compute(p, None, b, &ctx, Pass::All, measure)
                .expect("compute");
        })
    });
}

fn kernels(c: &mut Criterion) {
    for s in &scenes() {
        // the periodic box with every kernel, and the full step under Lees-Edwards shear
        let variants = [("", None, true), ("_lees_edwards", Some(0.05), true)];
        for (suffix, shear_rate, kernels) in variants {
            let label = format!("{}{}", s.name, suffix);
            let scene = Scene { shear_rate, ..*s };
            let params = s.params;
            if s.name.starts_with("2d") {
                let b = Bench::<D2> {
                    c,
                    label,
                    scene: &scene,
                    kernels,
                    dim: Default::default(),
                };
                b.go(params.kernel::<D2>().expect("force"));
            } else {
                let b = Bench::<D3> {
                    c,
                    label,
                    scene: &scene,
                    kernels,
                    dim: Default::default(),
                };
                b.go(params.kernel::<D3>().expect("force"));
            }
        }
    }
}

/// The extra cost of 40 colloids (160 of the 400 particles) in the paper's 10 x 10 box.
fn colloids(c: &mut Criterion) {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let force = || {
        let k = DpdParams::paper().coefficients().expect("coefficients");
        Dpd::<WeightSHalf, OneSpecies>::new(WeightSHalf, OneSpecies(k), 1.0).expect("force")
    };
    let layout = SiteLayout::<D2>::square(0.25).expect("layout");
    let mut g = c.benchmark_group("2d_paper_box10");
    g.throughput(Throughput::Elements(400));
    g.sample_size(30);
    let p = Particles::random_fluid(&b, 400, 1.0, 1.0, 1).expect("fluid");
    let mut sim = SimulationBuilder::new(b, p, force()).build().expect("sim");
    sim.run(EQUILIBRATE).expect("equilibrate");
    g.bench_function("full_step_fluid", |bench| {
        bench.iter(|| sim.step().expect("step"))
    });
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 40,
        layout: layout.clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 3,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let mut sim = SimulationBuilder::new(b, p, force())
        .bodies(bodies)
        .build()
        .expect("sim");
    sim.run(EQUILIBRATE).expect("equilibrate");
    g.bench_function("full_step_40_spring_colloids", |bench| {
        bench.iter(|| sim.step().expect("step"))
    });
    let substeps = TetherSplit::<()>::substeps_for(3000.0, 1.0, 0.01, 1e-3).expect("substeps");
    let mut split = SimulationBuilder::new(b, sim.particles().clone(), force())
        .bodies_boxed(sim.bodies().clone_bodies())
        .integrator(TetherSplit::new(VelocityVerlet, substeps).expect("split"))
        .build()
        .expect("sim");
    g.bench_function("full_step_40_spring_colloids_tether_substeps", |bench| {
        bench.iter(|| split.step().expect("step"))
    });
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 40,
        layout: layout.clone(),
        min_distance: 0.8,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 3,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("suspension");
    let mut sim = SimulationBuilder::new(b, p, force())
        .bodies(bodies)
        .build()
        .expect("sim");
    sim.run(EQUILIBRATE).expect("equilibrate");
    g.bench_function("full_step_40_frozen_colloids", |bench| {
        bench.iter(|| sim.step().expect("step"))
    });
    g.finish();
}

criterion_group!(benches, kernels, colloids);
criterion_main!(benches);
