//! The same seed gives a bit-identical trajectory; another seed gives another.

use crate::common::*;
use dpd_core::prelude::*;

fn trajectory(seed: u64, steps: u64) -> (Vec<glam::DVec2>, Vec<glam::DVec2>) {
    let (b, p) = fluid::<D2>(8.0, 4.0, 1.0, 77);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .integrator(GrootWarren::new(0.65).expect("lambda"))
        .seed(seed)
        .build()
        .expect("sim");
    sim.run(steps).expect("run");
    let p = sim.particles();
    (by_id(p, p.positions()), by_id(p, p.velocities()))
}

#[test]
fn same_seed_same_trajectory_bit_for_bit() {
    let a = trajectory(5, 300);
    let b = trajectory(5, 300);
    assert!(
        a.0.iter()
            .zip(&b.0)
            .all(|(x, y)| x.x.to_bits() == y.x.to_bits() && x.y.to_bits() == y.y.to_bits())
    );
    assert!(
        a.1.iter()
            .zip(&b.1)
            .all(|(x, y)| x.x.to_bits() == y.x.to_bits() && x.y.to_bits() == y.y.to_bits())
    );
}

#[test]
fn other_seed_other_trajectory() {
    let a = trajectory(5, 300);
    let c = trajectory(6, 300);
    let moved =
        a.0.iter()
            .zip(&c.0)
            .filter(|(x, y)| (**x - **y).length() > 1e-3)
            .count();
    // after 3 time units every particle has felt different noise
    assert!(
        moved > a.0.len() * 9 / 10,
        "only {moved} of {} differ",
        a.0.len()
    );
}
