//! The shear viscosity of the paper's 2D fluid three independent ways on a CI budget: the
//! Lees-Edwards value `-<P_xy> / rate`, the Green-Kubo integral of the equilibrium stress
//! autocorrelation (`observe::StressAutocorrelation`) and the loss modulus of oscillatory shear
//! (`observe::OscillatoryShear`, `G'' / omega = eta`, `G' = 0` for a Newtonian fluid) agree
//! within three combined standard errors, each error small enough for that to mean something.
//! The long runs are the `viscosity_two_ways` example's.

use crate::common::*;
use dpd_core::observe::{
    BlockAverage, Estimate, OscillatoryShear, StressAutocorrelation, StressComponents,
    pressure_tensor,
};
use dpd_core::prelude::*;
use glam::DVec2;

/// The smallest box the interaction range allows (2 (r_c + skin) = 2.6), doubled: the
/// Green-Kubo error does not shrink with the volume at a given run length, so a small box
/// buys the longest run.
const SIDE: f64 = 5.0;
const DT: f64 = 0.01;
const STEPS: u64 = 100_000;
const EQUILIBRATE: u64 = 2_000;
const BLOCKS: usize = 20;
const RATE: f64 = 0.3;

fn particles<B: Boundary<D2>>(b: &B, seed: u64) -> Particles<D2> {
    let mut p = Particles::random_fluid(b, (4.0 * SIDE * SIDE) as usize, 1.0, 1.0, seed)
        .expect("particles");
    p.add_streaming_velocity(b);
    p
}

fn green_kubo() -> (Estimate, Vec<(f64, Estimate)>) {
    let b = Periodic::<D2>::cube(SIDE).expect("box");
    let p = particles(&b, 11);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .seed(12)
        .threads(1)
        .build()
        .expect("sim");
    for _ in 0..EQUILIBRATE {
        sim.step().expect("step");
    }
    let max_lag = 300; // 3 time units: the correlation has decayed to its noise by 1.5
    let mut acf = StressAutocorrelation::new(
        sim.boundary(),
        DT,
        max_lag,
        STEPS as usize / BLOCKS,
        StressComponents::Traceless,
    )
    .expect("acf");
    for _ in 0..STEPS {
        let m = *sim.step_measured().expect("step");
        acf.push(&pressure_tensor(sim.particles(), sim.boundary(), &m))
            .expect("finite stress");
    }
    assert_eq!(acf.n_blocks(), BLOCKS);
    (
        acf.viscosity(1.0, 1.5).expect("eta"),
        acf.running_integral(1.0).expect("running"),
    )
}

fn lees_edwards() -> Estimate {
    let b = LeesEdwards::<D2>::steady(SIDE, RATE).expect("box");
    let p = particles(&b, 21);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .seed(22)
        .threads(1)
        .build()
        .expect("sim");
    for _ in 0..EQUILIBRATE {
        sim.step().expect("step");
    }
    let mut eta = BlockAverage::new();
    for _ in 0..STEPS {
        let m = *sim.step_measured().expect("step");
        eta.push(-pressure_tensor(sim.particles(), sim.boundary(), &m)[0][1] / RATE);
    }
    eta.estimate(BLOCKS)
}

fn oscillatory(omega: f64) -> (Estimate, Estimate) {
    let strain_amplitude = RATE / omega;
    let b = LeesEdwards::<D2>::new(
        DVec2::splat(SIDE),
        ShearProtocol::Oscillatory {
            strain_amplitude,
            angular_frequency: omega,
        },
    )
    .expect("box");
    let p = particles(&b, 31);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .seed(32)
        .threads(1)
        .build()
        .expect("sim");
    for _ in 0..EQUILIBRATE {
        sim.step().expect("step");
    }
    let periods = STEPS as f64 * DT * omega / std::f64::consts::TAU;
    let per_block = (periods / BLOCKS as f64).floor() as u32;
    let mut fit = OscillatoryShear::new(strain_amplitude, omega, per_block).expect("fit");
    for _ in 0..STEPS {
        let m = *sim.step_measured().expect("step");
        let p = pressure_tensor(sim.particles(), sim.boundary(), &m);
        let clock = sim.boundary().lees_edwards().expect("sheared").time();
        fit.push(clock, p[0][1]).expect("finite");
    }
    assert!(fit.n_blocks() >= BLOCKS - 1, "{} blocks", fit.n_blocks());
    (fit.dynamic_viscosity(), fit.storage_modulus())
}

fn se(e: &Estimate) -> f64 {
    e.stderr.expect("20 blocks")
}

#[test]
fn lees_edwards_green_kubo_and_oscillatory_viscosities_agree() {
    let (gk, running) = green_kubo();
    let le = lees_edwards();
    let omega = 2.0 * std::f64::consts::PI / 20.0; // 50 periods in 1,000 time units
    let (dynamic, storage) = oscillatory(omega);
    eprintln!("Lees-Edwards (rate {RATE}): eta = {le}");
    eprintln!("Green-Kubo (t_cut 1.5):      eta = {gk}");
    eprintln!("oscillatory (omega {omega:.4}): G''/omega = {dynamic}, G' = {storage}");
    for (t, e) in running.iter().step_by(50) {
        eprintln!("  running Green-Kubo integral at t = {t:.1}: {e}");
    }
    // error bars small enough for agreement to mean something: a wrong volume, temperature
    // or time factor in the Green-Kubo integral, or a fit that mixed G' and G'', would
    // miss by far more than these
    for (what, e, most) in [
        ("Lees-Edwards", &le, 0.06),
        ("Green-Kubo", &gk, 0.10),
        ("G''/omega", &dynamic, 0.08),
    ] {
        assert!(
            se(e) < most * e.mean,
            "{what}: {e} has too wide an error bar"
        );
    }
    let z = |a: &Estimate, b: &Estimate| (a.mean - b.mean) / se(a).hypot(se(b));
    assert!(
        z(&gk, &le).abs() < 3.0,
        "Green-Kubo {gk} against Lees-Edwards {le}: {:+.2} standard errors",
        z(&gk, &le)
    );
    assert!(
        z(&dynamic, &le).abs() < 3.0,
        "G''/omega {dynamic} against Lees-Edwards {le}: {:+.2} standard errors",
        z(&dynamic, &le)
    );
    // a Newtonian fluid at low frequency stores no energy: G' vanishes within its error, and
    // is small against G''
    let g_loss = dynamic.mean * omega;
    assert!(
        storage.mean.abs() < 3.0 * se(&storage) && storage.mean.abs() < 0.1 * g_loss,
        "G' = {storage} against G'' = {g_loss:.4}"
    );
    // the running integral has reached its plateau by t_cut: it moves by less than its error
    // from 1.5 to 3 time units
    let at = |t: f64| &running[(t / DT).round() as usize].1;
    let drift = at(3.0).mean - at(1.5).mean;
    assert!(
        drift.abs() < 2.0 * se(at(3.0)),
        "the Green-Kubo integral still moves by {drift:.3} after t_cut"
    );
}
