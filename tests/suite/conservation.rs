//! Conservation laws of the integrated dynamics.

use crate::common::*;
use dpd_core::forces::IntoKernel;
use dpd_core::observe::{kinetic_energy, total_energy};
use dpd_core::prelude::*;

fn momentum_scale<D: Dim>(p: &Particles<D>) -> f64 {
    p.velocities()
        .iter()
        .zip(p.masses())
        .map(|(v, m)| m * v.length_squared().sqrt())
        .sum()
}

fn check_momentum<D: Dim, F: IntoKernel<D>>(force: F, l: f64, density: f64) {
    let (b, p) = fluid::<D>(l, density, 1.0, 4);
    let mut sim = SimulationBuilder::new(b, p, force)
        .dt(0.01)
        .seed(8)
        .build()
        .expect("sim");
    let p0 = total_momentum(sim.particles());
    let scale = momentum_scale(sim.particles());
    for step in 0..1000 {
        sim.step().expect("step");
        // every pair force enters twice with opposite signs: the total is round-off
        let f = sim.particles().forces();
        let total = f.iter().fold(D::Vector::ZERO, |s, &x| s + x);
        assert!(
            total.length_squared().sqrt() <= 1e-13 * abs_sum(f),
            "step {step}: total force {total}"
        );
    }
    let drift = (total_momentum(sim.particles()) - p0)
        .length_squared()
        .sqrt();
    assert!(
        drift <= 1e-12 * scale,
        "momentum drift {drift} against scale {scale}"
    );
}

#[test]
fn momentum_is_conserved_2d() {
    check_momentum::<D2, _>(paper_force(1.0), 10.0, 4.0);
}

#[test]
fn momentum_is_conserved_3d() {
    check_momentum::<D3, _>(standard_force(25.0), 6.0, 3.0);
}

/// Without thermostat velocity Verlet is symplectic: energy shows bounded O(dt^2) fluctuations
/// and no drift. 1e-4 over 10,000 steps at dt = 0.001 is the bound the issue set; a wrong force
/// or a missed pair (from a stale neighbour list) breaks it by orders of magnitude.
fn check_energy<D: Dim>(l: f64, density: f64, a: f64) {
    let (b, p) = fluid::<D>(l, density, 1.0, 6);
    let mut sim = SimulationBuilder::new(b, p, conservative_force(a))
        .dt(0.001)
        .build()
        .expect("sim");
    // relax the random start (its overlaps carry a lot of potential energy) before measuring
    for _ in 0..500 {
        sim.step().expect("step");
    }
    let pair = *sim.step_measured().expect("step");
    let e0 = total_energy(sim.particles(), &pair);
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        let pair = *sim.step_measured().expect("step");
        let e = total_energy(sim.particles(), &pair);
        worst = worst.max(((e - e0) / e0).abs());
    }
    eprintln!("worst relative energy deviation {worst:.3e}");
    assert!(worst < 1e-4, "relative energy deviation {worst}");
    assert!(kinetic_energy(sim.particles()) > 0.0);
}

#[test]
fn energy_is_conserved_without_thermostat_2d() {
    check_energy::<D2>(6.0, 4.0, 18.75);
}

#[test]
fn energy_is_conserved_without_thermostat_3d() {
    check_energy::<D3>(4.0, 3.0, 25.0);
}
