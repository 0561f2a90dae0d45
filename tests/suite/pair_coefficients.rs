//! The pair force's coefficients and terms: the fluctuation-dissipation relation
//! `sigma^2 = 2 gamma kBT` (paper eq. 10) that `PairCoefficients` keeps, bad coefficients
//! refused (by value and by table), the species table symmetric; each term of the DPD force
//! against the paper's formulas, and a term that is off refusing a nonzero coefficient.

use dpd_core::DpdError;
use dpd_core::forces::{Coefficients, PairContext, PairIds};
use dpd_core::noise::PairNoise;
use dpd_core::prelude::*;
use glam::DVec2;

// ---------------------------------------------------------------- coefficients

#[test]
fn fluctuation_dissipation_relation() {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).unwrap();
    assert_eq!(c.gamma, 4.5);
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 0.5).unwrap();
    assert_eq!(c.gamma, 9.0);
    assert_eq!(c.kbt(), 0.5);
    assert!(PairCoefficients::checked(25.0, 4.5, 3.0, 1.0).is_ok());
    assert!(matches!(
        PairCoefficients::checked(25.0, 4.5, 3.0, 2.0),
        Err(DpdError::InconsistentThermostat { .. })
    ));
    assert!(PairCoefficients::from_sigma_kbt(25.0, 3.0, 0.0).is_err());
    assert!(PairCoefficients::from_sigma_kbt(25.0, -3.0, 1.0).is_err());
}

#[test]
fn bad_coefficients_are_rejected() {
    let ok = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).unwrap();
    assert!(
        PairCoefficients {
            gamma: f64::NAN,
            ..ok
        }
        .validate()
        .is_err()
    );
    assert!(PairCoefficients { gamma: -1.0, ..ok }.validate().is_err());
    assert!(
        PairCoefficients {
            a: f64::INFINITY,
            ..ok
        }
        .validate()
        .is_err()
    );
    assert!(matches!(
        PairCoefficients { gamma: 0.0, ..ok }.validate(),
        Err(DpdError::InconsistentThermostat { .. })
    ));
    let mut t = SpeciesTable::new(2, ok).unwrap();
    t.set(
        0,
        1,
        PairCoefficients::from_sigma_kbt(25.0, 3.0, 2.0).unwrap(),
    )
    .unwrap();
    assert!(matches!(
        t.validate(),
        Err(DpdError::InconsistentThermostat { .. })
    ));
    t.set(
        0,
        1,
        PairCoefficients::from_sigma_kbt(40.0, 6.0, 1.0).unwrap(),
    )
    .unwrap();
    assert!(t.validate().is_ok());
}

#[test]
fn table_is_symmetric() {
    let base = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).unwrap();
    let mut t = SpeciesTable::new(3, base).unwrap();
    t.set(0, 2, PairCoefficients { a: 40.0, ..base }).unwrap();
    assert_eq!(t.get(2, 0).a, 40.0);
    assert_eq!(t.get(0, 2).a, 40.0);
    assert_eq!(t.get(1, 1).a, 25.0);
    assert!(t.set(3, 0, base).is_err());
}

// ---------------------------------------------------------------- the terms of the force

#[test]
fn terms_follow_the_paper_formulas() {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).unwrap();
    let f: Dpd<WeightSHalf, OneSpecies> = Dpd::new(WeightSHalf, OneSpecies(c), 1.0).unwrap();
    let ctx = PairContext {
        noise: PairNoise::new(1).at_step(0),
        inv_sqrt_dt: 10.0,
    };
    let d = DVec2::new(0.3, 0.4); // r = 0.5
    let dv = DVec2::new(1.0, -2.0);
    let ids = PairIds {
        species_i: 0,
        species_j: 0,
        id_i: 3,
        id_j: 9,
    };
    let rad = PairForce::<D2>::radial(&f, 0.25);
    let p = PairForce::<D2>::evaluate(&f, rad, d, dv, ids, &ctx);
    let e = d / 0.5;
    let x: f64 = 0.5;
    let theta = ctx.noise.theta(3, 9);
    assert!((p.conservative * 0.5 - 18.75 * x).abs() < 1e-13);
    assert!((p.dissipative * 0.5 - (-4.5 * x.sqrt() * e.dot(dv))).abs() < 1e-13);
    assert!((p.random * 0.5 - 3.0 * x.powf(0.25) * theta * 10.0).abs() < 1e-12);
    assert!((p.energy - 0.5 * 18.75 * x * x).abs() < 1e-14);
}

#[test]
fn off_terms_reject_nonzero_coefficients() {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).unwrap();
    let r = Dpd::<_, _, Off, Dissipative, RandomTerm>::new(WeightS2, OneSpecies(c), 1.0);
    assert!(matches!(
        r,
        Err(DpdError::InvalidParameter { name: "a", .. })
    ));
    assert!(
        Dpd::<_, _, Conservative, Dissipative, RandomTerm>::new(WeightS2, OneSpecies(c), 0.0)
            .is_err()
    );
}
