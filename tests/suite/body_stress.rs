//! The bodies' internal forces in the stress: the virial theorem for an isolated body.
//!
//! An isolated bound body (no fluid) exerts no stress on its surroundings: its kinetic stress
//! and the virial of its internal forces cancel (exactly, at every step, for the trace of a
//! rigid rotating body; on average for a vibrating one). Leaving the tether or constraint virial
//! out of the pressure tensor breaks this by the whole kinetic part.

use crate::common::*;
use dpd_core::bodies::{
    Body, FrozenColloid, FrozenColloids, SiteLayout, SitePolicy, SpringColloid, SpringColloids,
};
use dpd_core::observe::pressure_tensor;
use dpd_core::prelude::*;
use glam::DVec2;

#[test]
fn a_rotating_frozen_body_exerts_no_pressure() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::<D2>::new();
    let layout = SiteLayout::<D2>::polygon(5, 0.3).expect("layout");
    // kBT = 4 gives it a brisk spin; no fluid, and its own pairs are excluded
    let body = FrozenColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::FrozenColloidSpec {
            layout,
            centre: DVec2::splat(5.0),
            rotation: DVec2::X,
            kbt: 4.0,
            mass: 1.0,
            species: 1,
            group: 0,
            seed: 11,
        },
    )
    .expect("frozen");
    let w0 = body.angular_velocity();
    assert!(w0.abs() > 0.1, "the body should rotate, w = {w0}");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(FrozenColloids::new(vec![body]))
        .build()
        .expect("sim");
    for step in 0..500 {
        let pair = *sim.step_measured().expect("step");
        let t = pressure_tensor(sim.particles(), sim.boundary(), &pair);
        let kinetic = sim
            .bodies_as::<FrozenColloids<D2>>()
            .expect("frozen colloids")
            .bodies[0]
            .twice_kinetic_energies(sim.boundary())
            .1
            / 100.0;
        // centripetal constraint forces balance the rotational kinetic stress exactly
        assert!(
            (t[0][0] + t[1][1]).abs() <= 1e-12 * kinetic,
            "step {step}: trace {} against kinetic {kinetic}",
            t[0][0] + t[1][1]
        );
    }
}

#[test]
fn a_vibrating_spring_colloid_exerts_no_pressure_on_average() {
    // four constituents on balanced springs, a conservative repulsion among them, no fluid, no
    // thermostat: bounded motion, so <kinetic stress> + <tether and pair virial> = 0
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::<D2>::new();
    let layout = SiteLayout::<D2>::square(0.25).expect("layout");
    let body = SpringColloid::attach(
        &mut p,
        &b,
        dpd_core::bodies::SpringColloidSpec {
            layout,
            centre: DVec2::splat(5.0),
            rotation: DVec2::X,
            stiffness: 3000.0,
            policy: SitePolicy::Balanced,
            kbt: 1.0,
            mass: 1.0,
            species: 1,
            seed: 12,
        },
    )
    .expect("colloid");
    let mut sim = SimulationBuilder::new(b, p, conservative_force(18.75))
        .bodies(SpringColloids::new(vec![body]))
        .dt(0.001)
        .build()
        .expect("sim");
    let (mut total, mut kinetic) = (BlockAverage::new(), BlockAverage::new());
    for _ in 0..40_000 {
        let pair = *sim.step_measured().expect("step");
        let t = pressure_tensor(sim.particles(), sim.boundary(), &pair);
        let k = pressure_tensor(sim.particles(), sim.boundary(), &Default::default());
        total.push(t[0][0] + t[1][1]);
        kinetic.push(k[0][0] + k[1][1]);
    }
    let (t, k) = (total.estimate(20), kinetic.estimate(20));
    let (t_se, k_se) = (t.stderr.expect("20 blocks"), k.stderr.expect("20 blocks"));
    assert!(
        k.mean > 20.0 * k_se,
        "the kinetic part must be clearly non-zero: {k}"
    );
    assert!(
        t.mean.abs() < 5.0 * t_se.max(1e-3 * k.mean),
        "trace of P {t} against kinetic {k}"
    );
}
