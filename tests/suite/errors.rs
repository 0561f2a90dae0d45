//! Every bad input a fluid can meet is rejected with an error that names
//! the parameter and the value; a run that blows up stops with `Unstable`.

use crate::common::*;
use dpd_core::prelude::*;
use glam::DVec2;

fn invalid(r: dpd_core::Result<impl std::fmt::Debug>, name: &str, value: &str) {
    match r {
        Err(e @ DpdError::InvalidParameter { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(name) && msg.contains(value), "message `{msg}`");
        }
        other => panic!("expected InvalidParameter({name}), got {other:?}"),
    }
}

fn sim_with(dt: f64, skin: f64) -> dpd_core::Result<Simulation<D2>> {
    let (b, p) = fluid::<D2>(5.0, 4.0, 1.0, 1);
    SimulationBuilder::new(b, p, paper_force(1.0))
        .dt(dt)
        .skin(skin)
        .build()
}

#[test]
fn time_step_and_skin() {
    invalid(sim_with(0.0, 0.3), "dt", "0");
    invalid(sim_with(-0.01, 0.3), "dt", "-0.01");
    invalid(sim_with(f64::NAN, 0.3), "dt", "NaN");
    invalid(sim_with(0.01, -0.1), "skin", "-0.1");
    invalid(GrootWarren::new(f64::INFINITY), "lambda", "inf");
}

#[test]
fn cutoff_box_and_mass() {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
    invalid(
        Dpd::<WeightS2, OneSpecies>::new(WeightS2, OneSpecies(c), 0.0),
        "r_c",
        "0",
    );
    invalid(
        Dpd::<WeightS2, OneSpecies>::new(WeightS2, OneSpecies(c), f64::NAN),
        "r_c",
        "NaN",
    );
    invalid(
        Periodic::<D2>::new(DVec2::new(10.0, -1.0)),
        "box length",
        "-1",
    );
    invalid(Periodic::<D3>::cube(f64::INFINITY), "box length", "inf");
    let mut p = Particles::<D2>::new();
    invalid(p.push(DVec2::ONE, DVec2::ZERO, 0.0, 0), "mass", "0");
    invalid(p.push(DVec2::ONE, DVec2::ZERO, -2.0, 0), "mass", "-2");
    invalid(
        p.push(DVec2::ONE, DVec2::new(f64::NAN, 0.0), 1.0, 0),
        "velocity",
        "NaN",
    );
    invalid(WeightGeneral::new(-1.0), "s", "-1");
}

#[test]
fn box_smaller_than_the_interaction_range() {
    let (b, p) = fluid::<D2>(2.5, 4.0, 1.0, 1);
    let r = SimulationBuilder::new(b, p, paper_force(1.0)).build();
    assert!(
        matches!(r, Err(DpdError::BoxTooSmall { axis: 0, length, required })
        if length == 2.5 && (required - 2.6).abs() < 1e-12)
    );
}

#[test]
fn particles_outside_the_box_or_nan() {
    for bad in [
        DVec2::new(5.0, 1.0),
        DVec2::new(-0.1, 1.0),
        DVec2::new(f64::NAN, 1.0),
    ] {
        let (b, mut p) = fluid::<D2>(5.0, 4.0, 1.0, 1);
        let id = p.push(bad, DVec2::ZERO, 1.0, 0).expect("push");
        let r = SimulationBuilder::new(b, p, paper_force(1.0)).build();
        assert!(
            matches!(&r, Err(DpdError::ParticleOutsideBox { index, .. }) if *index == id as usize),
            "{bad}: {:?}",
            r.err()
        );
    }
}

#[test]
fn thermostat_parameters_that_contradict_each_other() {
    assert!(matches!(
        PairCoefficients::checked(25.0, 4.5, 3.0, 2.0),
        Err(DpdError::InconsistentThermostat { kbt, sigma, gamma }) if kbt == 2.0 && sigma == 3.0 && gamma == 4.5
    ));
    assert!(matches!(
        PairCoefficients::from_sigma_kbt(25.0, 3.0, 0.0),
        Err(DpdError::InconsistentThermostat { .. })
    ));
    invalid(
        PairCoefficients::from_sigma_kbt(25.0, 3.0, -1.0),
        "kbt",
        "-1",
    );
    invalid(
        PairCoefficients::from_gamma_kbt(25.0, -4.5, 1.0),
        "gamma",
        "-4.5",
    );
    let p = DpdParams {
        kbt: f64::NAN,
        ..DpdParams::paper()
    };
    invalid(p.kernel::<D2>(), "kbt", "NaN");
}

#[test]
fn unknown_species() {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("c");
    let table = SpeciesTable::new(2, c).expect("table");
    let force: Dpd<WeightSHalf, SpeciesTable> = Dpd::new(WeightSHalf, table, 1.0).expect("force");
    let (b, mut p) = fluid::<D2>(5.0, 4.0, 1.0, 1);
    p.push(DVec2::ONE, DVec2::ZERO, 1.0, 2).expect("push");
    let r = SimulationBuilder::new(b, p, force).build();
    assert!(matches!(
        r,
        Err(DpdError::UnknownSpecies {
            species: 2,
            n_species: 2,
            ..
        })
    ));
}

#[test]
fn a_blow_up_stops_with_unstable() {
    // a = 3000 with dt = 0.2: particles are flung across the box within a few steps
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 1);
    let mut sim = SimulationBuilder::new(b, p, conservative_force(3000.0))
        .dt(0.2)
        .build()
        .expect("sim");
    let mut seen_finite = true;
    let err = loop {
        match sim.step() {
            Ok(()) => {
                seen_finite &= sim.particles().positions().iter().all(|r| r.is_finite());
                assert!(sim.step_count() < 100, "no instability detected");
            }
            Err(e) => break e,
        }
    };
    assert!(seen_finite, "a non-finite position was accepted");
    match err {
        DpdError::Unstable {
            step,
            particle,
            what,
        } => {
            assert!(step >= 1 && (particle as usize) < sim.particles().len());
            assert!(what.contains("moved"), "{what}");
        }
        e => panic!("expected Unstable, got {e:?}"),
    }
}
