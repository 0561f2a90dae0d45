//! Fluctuation-dissipation: the thermostat holds the temperature it is given (eq. 10).
//!
//! Bound: |<kBT> - kBT| < 5 standard errors of the block-averaged mean (20 blocks, each far
//! longer than the velocity correlation time), and the standard error itself must be small
//! enough (< 0.6 % of kBT) for the check to have teeth. The time-step bias of the schemes used
//! here is below that bound: measured with the `fluid` example over long runs,
//! velocity Verlet on the 2D paper fluid at dt = 0.01 gives kBT = 1.0014 +- 0.0004, and
//! Groot-Warren (lambda = 0.65) on the 3D standard fluid gives 1.0010 +- 0.0014 (plain velocity
//! Verlet there is 0.5 % hot, which is why the 3D check uses the scheme Groot and Warren
//! designed for that fluid).

use crate::common::*;
use dpd_core::forces::IntoKernel;
use dpd_core::prelude::*;

fn measure<D: Dim, F: IntoKernel<D>>(
    force: F,
    l: f64,
    density: f64,
    kbt: f64,
    lambda: f64,
    steps: u64,
) -> Estimate {
    let (b, p) = fluid::<D>(l, density, kbt, 31);
    let mut sim = SimulationBuilder::new(b, p, force)
        .integrator(GrootWarren::new(lambda).expect("lambda"))
        .dt(0.01)
        .seed(32)
        .build()
        .expect("sim");
    sim.run(1000).expect("equilibrate");
    let t = sim.add(Thermometer(BlockAverage::new()));
    sim.run(steps).expect("run");
    sim.operation(&t).expect("thermometer").0.estimate(20)
}

fn check(e: Estimate, kbt: f64) {
    eprintln!("kBT = {e} (target {kbt})");
    let se = e.stderr.expect("20 blocks");
    assert!(
        se < 0.006 * kbt,
        "standard error {e} too large to test anything"
    );
    assert!((e.mean - kbt).abs() < 5.0 * se, "kBT = {e}, target {kbt}");
}

#[test]
fn paper_fluid_2d_holds_kbt_1() {
    check(
        measure::<D2, _>(paper_force(1.0), 10.0, 4.0, 1.0, 0.5, 20_000),
        1.0,
    );
}

#[test]
fn paper_fluid_2d_holds_kbt_half() {
    check(
        measure::<D2, _>(paper_force(0.5), 10.0, 4.0, 0.5, 0.5, 20_000),
        0.5,
    );
}

#[test]
fn standard_fluid_3d_holds_kbt() {
    check(
        measure::<D3, _>(standard_force(25.0), 6.0, 3.0, 1.0, 0.65, 20_000),
        1.0,
    );
}
