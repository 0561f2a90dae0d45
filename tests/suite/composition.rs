//! The builder composes only the terms a scene has.

use crate::common::*;
use dpd_core::forces::{PairKernel, PairTerm, WeightFunction};
use dpd_core::observe::total_energy;
use dpd_core::prelude::*;

/// What [`DpdParams::kernel`] composed for `params`: the kernel's `Debug` text, which names its
/// weight, its coefficient table and, through the `PhantomData` of its terms, the type of each
/// of the three terms; and whether it reads velocities.
fn composed(params: DpdParams) -> (String, bool) {
    let kernel: Box<dyn PairKernel<D2>> = params.kernel().expect("kernel");
    (format!("{kernel:?}"), kernel.uses_velocity())
}

/// The same text for the force of type `Dpd<W, OneSpecies, C, Di, R>` with weight `w` and the
/// coefficients and cutoff of `params`.
fn name<W, C, Di, R>(w: W, params: DpdParams) -> String
where
    Dpd<W, OneSpecies, C, Di, R>: PairForce<D2>,
    W: WeightFunction,
    C: PairTerm,
    Di: PairTerm,
    R: PairTerm,
{
    let c = params.coefficients().expect("coefficients");
    let force = Dpd::<W, OneSpecies, C, Di, R>::new(w, OneSpecies(c), params.rc).expect("force");
    format!("{force:?}")
}

#[test]
fn dispatch_drops_absent_terms_and_picks_the_weight() {
    let paper = DpdParams::paper();
    let full = composed(paper);
    assert_eq!(
        full.0,
        name::<WeightSHalf, Conservative, Dissipative, RandomTerm>(WeightSHalf, paper)
    );
    assert!(full.1);
    let no_a = DpdParams {
        a: 0.0,
        ..DpdParams::paper()
    };
    assert_eq!(
        composed(no_a).0,
        name::<WeightSHalf, Off, Dissipative, RandomTerm>(WeightSHalf, no_a)
    );
    let cold_params = DpdParams {
        sigma: 0.0,
        kbt: 0.0,
        ..DpdParams::paper()
    };
    let cold = composed(cold_params);
    assert_eq!(
        cold.0,
        name::<WeightS2, Conservative, Off, Off>(WeightS2, cold_params)
    );
    assert!(
        !cold.1,
        "a force without thermostat must not read velocities"
    );
    let gw = DpdParams::groot_warren();
    assert_eq!(
        composed(gw).0,
        name::<WeightS2, Conservative, Dissipative, RandomTerm>(WeightS2, gw)
    );
    let s1 = DpdParams {
        s: 1.0,
        ..DpdParams::paper()
    };
    assert_eq!(
        composed(s1).0,
        name::<WeightS1, Conservative, Dissipative, RandomTerm>(WeightS1, s1)
    );
}

#[test]
fn zero_temperature_dissipation_only_removes_energy() {
    // kBT = 0 with gamma > 0: no noise; the total energy can only go down (up to the O(dt^2)
    // error of velocity Verlet, far below the loss per step here)
    let c = PairCoefficients::from_gamma_kbt(18.75, 4.5, 0.0).expect("c");
    let force: Dpd<WeightSHalf, OneSpecies, Conservative, Dissipative, Off> =
        Dpd::new(WeightSHalf, OneSpecies(c), 1.0).expect("force");
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 3);
    let mut sim = SimulationBuilder::new(b, p, force)
        .dt(0.005)
        .build()
        .expect("sim");
    let pair = *sim.step_measured().expect("step");
    let mut e = total_energy(sim.particles(), &pair);
    let e_start = e;
    for _ in 0..400 {
        let pair = *sim.step_measured().expect("step");
        let next = total_energy(sim.particles(), &pair);
        assert!(next <= e + 1e-9 * e.abs(), "energy rose from {e} to {next}");
        e = next;
    }
    assert!(
        e < 0.9 * e_start,
        "dissipation removed too little: {e_start} -> {e}"
    );
    assert!(kinetic_temperature(sim.particles(), sim.boundary()) < 0.1);
}
