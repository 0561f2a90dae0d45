//! One colloid at the centre of a quiescent box (`study::colloid`, the paper's Figs. 3 and 4) at
//! reduced lengths: the spring-force series has one row per production step and its summary
//! is the series' own means and rms; the balanced springs cancel over the body, the
//! Newton-Euler base's do not, a frozen body has none; the tether's force obeys equipartition
//! and averages to zero; the solvent holds kBT; the radial distribution's exclusion radius is
//! the first bin to reach the threshold; the thread count does not change a bit.

use dpd_core::bodies::{BodyModel, SitePolicy};
use dpd_core::io::{Outputs, encode};
use dpd_core::observe::{BlockAverage, EXCLUSION_THRESHOLD, Estimate};
use dpd_core::prelude::DpdError;
use dpd_core::scene::ProgressFn;
use dpd_core::study::colloid::{Measured, OneColloid};
use dpd_core::study::{RDF_EQUILIBRATE, Suspensions};
use std::sync::Arc;

fn quiet() -> ProgressFn {
    Arc::new(|_| {})
}

/// The paper's one-colloid scene at kBT 1 with `steps` production steps after 300 of
/// equilibration (the random start's overlaps relax), on `threads`.
fn one(model: BodyModel, steps: u64, threads: usize, rdf: bool) -> OneColloid {
    OneColloid {
        equilibrate: 300,
        threads: Some(threads),
        ..OneColloid::paper(1.0, steps, 5, model, rdf)
    }
}

fn run(c: &OneColloid) -> Measured {
    c.run(&Outputs::default(), &quiet()).expect("run")
}

/// `mean` within 5 of its own standard errors of `target`, the error bar below `max_se`.
fn reads(label: &str, e: Estimate, target: f64, max_se: f64) {
    let se = e.stderr.expect("error bar");
    assert!(se > 0.0 && se < max_se, "{label}: error bar of {e}");
    assert!(
        (e.mean - target).abs() < 5.0 * se,
        "{label}: {e}, expected {target}"
    );
}

/// The balanced spring colloid, 3,000 steps: one spring row per production step and one
/// temperature sample per 10; `summary` is the series' means and rms computed here; the
/// springs sum to zero over the body to round-off (the balanced base is the constituents'
/// rigid fit); a constituent's spring force averages to zero within 5 standard errors (block
/// averages of the series) and its rms per component lies in the window .ci/run states for the
/// paper's tether: equipartition sqrt(H kBT (d p - d - 1) / (d p)) = 43.3 with velocity
/// Verlet's harmonic distortion, runs of 5,000 steps reading 46.9 to 48.6, window (42, 52); the
/// solvent, the constituents and the domain hold kBT within 5 standard errors.
#[test]
fn one_balanced_colloid_has_cancelling_springs_and_holds_kbt() {
    let c = one(BodyModel::default(), 3000, 2, false);
    let m = run(&c);
    assert_eq!(m.spring.len(), 3000);
    for k in &m.kbt {
        assert_eq!(k.len(), 300);
    }
    assert!(m.g_body.is_empty() && m.g_fluid.is_empty() && m.exclusion_radius.is_none());
    let s = m.summary(10);
    let n = m.spring.len() as f64;
    for axis in 0..2 {
        let col = || m.spring.iter().map(move |r| r[axis]);
        let mean = col().sum::<f64>() / n;
        let rms = (col().map(|f| f * f).sum::<f64>() / n).sqrt();
        let sum_rms = (m.spring.iter().map(|r| r[2 + axis].powi(2)).sum::<f64>() / n).sqrt();
        assert!((s.spring_mean[axis] - mean).abs() <= 1e-12 * rms);
        assert!((s.spring_rms[axis] - rms).abs() <= 1e-12 * rms);
        assert!((s.sum_rms[axis] - sum_rms).abs() <= 1e-12 * rms.max(1e-300));
        assert!(
            s.sum_rms[axis] < 1e-9,
            "the balanced springs cancel: {}",
            s.sum_rms[axis]
        );
        assert!(
            (42.0..52.0).contains(&rms),
            "axis {axis}: spring force rms {rms}, equipartition gives about 45"
        );
        // an error bar below a tenth of the rms, so that a mean force of that size would fail
        let f = BlockAverage::from_samples(col().collect()).estimate(10);
        eprintln!("axis {axis}: spring force mean {f}, rms {rms}");
        reads(
            &format!("axis {axis}: mean spring force"),
            f,
            0.0,
            0.1 * rms,
        );
    }
    eprintln!(
        "kBT: solvent {}, constituents {}, domain {}",
        s.kbt_solvent, s.kbt_constituents, s.kbt_domain
    );
    reads("solvent", s.kbt_solvent, 1.0, 0.02);
    reads("constituents", s.kbt_constituents, 1.0, 0.2);
    reads("domain", s.kbt_domain, 1.0, 0.02);
}

/// The Newton-Euler base's springs do not cancel over its body (its sites move on their own,
/// eq. 24: .ci/run requires a sum rms above 1), and a frozen body has no springs: its series is
/// empty (the spring recorder acts on spring colloids alone) while its temperatures are
/// sampled as usual.
#[test]
fn the_newton_euler_springs_do_not_cancel_and_a_frozen_body_has_none() {
    let m = run(&one(
        BodyModel::Spring(SitePolicy::NewtonEuler),
        500,
        1,
        false,
    ));
    assert_eq!(m.spring.len(), 500);
    let s = m.summary(5);
    assert!(s.sum_rms[0] > 1.0 && s.sum_rms[1] > 1.0, "{:?}", s.sum_rms);
    let m = run(&one(BodyModel::Frozen, 500, 1, false));
    assert!(m.spring.is_empty());
    assert_eq!(m.kbt[2].len(), 50);
    let s = m.summary(5);
    assert_eq!((s.spring_rms, s.sum_rms), ([0.0; 2], [0.0; 2]));
}

/// The same run on 1 and on 3 threads gives the same measurements bit for bit (series,
/// temperatures and radial distributions).
#[test]
fn one_colloid_gives_the_same_bits_on_any_number_of_threads() {
    let bytes = |threads| encode(&run(&one(BodyModel::default(), 300, threads, true))).unwrap();
    let single = bytes(1);
    assert!(single == bytes(3), "3 threads differ from one");
}

/// The 3D run (a box of 6 at density 3 around an octahedron of 6 sites, 200 steps): the domain
/// holds kBT within 5 standard errors and the balanced springs cancel; a dimension other than
/// 2 or 3 is refused by name.
#[test]
fn one_colloid_in_3d_holds_kbt_and_other_dimensions_are_refused() {
    let c = OneColloid {
        dim: 3,
        box_length: 6.0,
        density: 3.0,
        equilibrate: 50,
        ..one(BodyModel::default(), 200, 2, false)
    };
    let s = run(&c).summary(5);
    reads("3D domain", s.kbt_domain, 1.0, 0.05);
    assert!(
        s.sum_rms[0] < 1e-9 && s.sum_rms[1] < 1e-9,
        "{:?}",
        s.sum_rms
    );
    let bad = OneColloid { dim: 4, ..c };
    match bad.run(&Outputs::default(), &quiet()) {
        Err(DpdError::InvalidParameter { name: "dim", .. }) => {}
        other => panic!("dim 4: {other:?}"),
    }
}

/// The exclusion radius of a study (the paper's eq. 25, Fig. 4) is the one-colloid RDF run's
/// after `RDF_EQUILIBRATE` steps, the same number; it is the lower edge of the first bin of
/// the solvent's g(q) around the body to reach the threshold 0.01 (every bin below reads
/// less); and it lies in .ci/run's window for 1,000-step runs, [0.3, 0.6] (long runs read
/// 0.38 at kBT 1).
#[test]
fn the_exclusion_radius_is_the_first_bin_of_g_to_reach_the_threshold() {
    let s = Suspensions {
        threads: Some(2),
        ..Suspensions::paper(1000, 3)
    };
    let r = s.exclusion_radius(1.0, 1000, 0).expect("exclusion radius");
    let direct = run(&OneColloid {
        equilibrate: RDF_EQUILIBRATE,
        threads: Some(2),
        ..OneColloid::paper(1.0, 1000, 3, BodyModel::default(), true)
    });
    assert_eq!(direct.exclusion_radius, Some(r));
    eprintln!("exclusion radius {r}");
    assert!((0.3..=0.6).contains(&r), "exclusion radius {r}");
    let dq = 0.01;
    let first = direct
        .g_body
        .iter()
        .position(|&(_, g)| g >= EXCLUSION_THRESHOLD)
        .expect("g reaches the threshold");
    assert!((r - first as f64 * dq).abs() < 1e-12);
    assert!(
        (direct.g_body[first].0 - (r + 0.5 * dq)).abs() < 1e-12,
        "bin centres"
    );
}
