//! The weight functions of the dissipative and random forces (`forces::weight`, paper eqs. 9,
//! 11, 12): `w_R = (1 - r/r_c)^(s/2)` and `w_D = w_R^2` (Español and Warren 1995's
//! fluctuation-dissipation condition) for the specialised exponents 2, 1, 1/2 and the general
//! one, their limits at `r = 0` and `r = r_c`; the exponent by name (`WeightKind`), its text
//! and serde round trips and refusals; and the weights as the pair force uses them: the
//! dissipative force of two particles is `-gamma w_D (e . v) e`, the random force scales with
//! `w_R`, the conservative force is `a (1 - r/r_c) e` whatever `s`. The specialised weights
//! agree with the general formula to round-off, and the general one refuses a bad exponent.

use approx::assert_relative_eq;
use dpd_core::forces::PairContext;
use dpd_core::forces::pair_loop::brute_force;
use dpd_core::forces::weight::{WeightFunction, WeightKind};
use dpd_core::noise::PairNoise;
use dpd_core::prelude::*;
use glam::DVec2;

/// `x = 1 - r/r_c` on a grid of (0, 1], and a few values near 0 (r just inside the cutoff).
fn xs() -> Vec<f64> {
    let mut x: Vec<f64> = (1..=200).map(|k| k as f64 / 200.0).collect();
    x.extend([1e-3, 1e-6, 1e-9, 1e-12]);
    x
}

/// `w_R(x) = x^(s/2)` (eq. 12 with eq. 9) to 1e-15 relative, `w_D = w_R^2` to 1e-15 relative,
/// `w_R = w_D = 1` exactly at `r = 0` (`x = 1`) and 0 at `r = r_c` (`x = 0`), both rising with
/// `x`.
fn check_weight<W: WeightFunction>(w: W, s: f64) {
    assert_eq!(w.s(), s);
    for x in xs() {
        let expected = x.powf(0.5 * s);
        assert!(
            (w.w_r(x) - expected).abs() <= 1e-15 * expected,
            "s {s}: w_R({x}) = {} instead of {expected}",
            w.w_r(x)
        );
        let square = w.w_r(x) * w.w_r(x);
        assert!(
            (w.w_d(x) - square).abs() <= 2e-15 * square,
            "s {s}: w_D({x}) = {} is not w_R^2 = {square}",
            w.w_d(x)
        );
        assert!(
            w.w_d(x) > 0.0,
            "s {s}: w_D({x}) must be positive inside the cutoff"
        );
    }
    assert_eq!((w.w_r(1.0), w.w_d(1.0)), (1.0, 1.0), "s {s} at r = 0");
    assert_eq!((w.w_r(0.0), w.w_d(0.0)), (0.0, 0.0), "s {s} at r = r_c");
    let grid = xs();
    for pair in grid[..200].windows(2) {
        assert!(
            w.w_r(pair[1]) > w.w_r(pair[0]),
            "s {s}: w_R must rise with x"
        );
        assert!(
            w.w_d(pair[1]) > w.w_d(pair[0]),
            "s {s}: w_D must rise with x"
        );
    }
}

/// Each specialised weight and the general weight at several exponents obey eqs. 9 and 12 and
/// their limits; the general weight refuses an exponent that is not finite and positive.
#[test]
fn every_weight_is_x_to_the_half_s_and_its_square() {
    check_weight(WeightS2, 2.0);
    check_weight(WeightS1, 1.0);
    check_weight(WeightSHalf, 0.5);
    for s in [0.25, 0.5, 1.0, 1.5, 2.0, 3.0] {
        check_weight(WeightGeneral::new(s).expect("weight"), s);
    }
    for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match WeightGeneral::new(s) {
            Err(DpdError::InvalidParameter { name: "s", .. }) => {}
            other => panic!("s = {s}: {other:?}"),
        }
    }
}

/// `WeightKind` maps 2, 1 and 1/2 to the specialised weights and any other positive exponent
/// to the general one; the exponent comes back; text (`"1/2"`, `"0.5"`, `"2"`, `"1.5"`) parses
/// and prints back; serde writes the name; zero, negative, non-finite and non-numeric
/// exponents are refused naming `s`.
#[test]
fn the_weight_exponent_by_name() {
    let cases = [
        (2.0, WeightKind::S2, "2"),
        (1.0, WeightKind::S1, "1"),
        (0.5, WeightKind::SHalf, "1/2"),
        (1.5, WeightKind::General(1.5), "1.5"),
        (0.25, WeightKind::General(0.25), "0.25"),
    ];
    for (s, kind, text) in cases {
        assert_eq!(WeightKind::from_exponent(s).expect("exponent"), kind);
        assert_eq!(kind.exponent(), s);
        assert_eq!(kind.to_string(), text);
        assert_eq!(text.parse::<WeightKind>().expect("parse"), kind);
        let json = serde_json::to_string(&kind).expect("serialise");
        assert_eq!(json, format!("\"{text}\""));
        assert_eq!(
            serde_json::from_str::<WeightKind>(&json).expect("read"),
            kind
        );
    }
    assert_eq!("0.5".parse::<WeightKind>().expect("0.5"), WeightKind::SHalf);
    for bad in ["0", "-2", "inf", "NaN", "", "half", "1/3"] {
        match bad.parse::<WeightKind>() {
            Err(DpdError::InvalidParameter { name: "s", .. }) => {}
            other => panic!("{bad:?}: {other:?}"),
        }
    }
    for bad in [0.0, -0.5, f64::NAN, f64::NEG_INFINITY] {
        assert!(WeightKind::from_exponent(bad).is_err(), "{bad}");
    }
    assert!(serde_json::from_str::<WeightKind>("\"0\"").is_err());
}

/// The force of particle j on particle i, at distance `r` along the direction of angle 0.6,
/// with the velocity difference (1.0, -0.4) when `moving` (else both at rest), for `force`
/// (`r_c` = 1), by the brute-force pair sum; and the unit vector `e = (r_i - r_j) / r`.
fn pair_force<F: PairForce<D2>>(force: &F, r: f64, moving: bool) -> (DVec2, DVec2) {
    let b = Periodic::<D2>::cube(5.0).expect("box");
    let e = -DVec2::new(0.6f64.cos(), 0.6f64.sin());
    let mut p = Particles::<D2>::new();
    let ri = DVec2::new(2.0, 2.0);
    let (vi, vj) = if moving {
        (DVec2::new(0.7, -0.1), DVec2::new(-0.3, 0.3))
    } else {
        (DVec2::ZERO, DVec2::ZERO)
    };
    p.push(ri, vi, 1.0, 0).expect("i");
    p.push(ri - e * r, vj, 1.0, 0).expect("j");
    let ctx = PairContext::new(PairNoise::new(11), 5, 0.01);
    let (f, _) = brute_force(&p, None, &b, force, &ctx).expect("forces");
    // storage order is the order of pushing here
    (f[0], e)
}

/// The weights as the pair force applies them, for each weight type at distances from 0.05 to
/// just inside `r_c`: the dissipative force is `-gamma w_D(r) (e . v_ij) e` (to 1e-13); the
/// random force of the thermostat on particles at rest (no friction), for one and the same
/// noise draw, is `w_R(r)` times the `s = 2` force over `(1 - r)` (the random force is
/// `sigma w_R theta / sqrt(dt) e`; a random force without its friction is refused, eq. 10); the conservative force is
/// `a (1 - r) e` whatever the weight; every force is exactly zero beyond `r_c`.
#[test]
fn the_pair_force_applies_w_d_to_friction_w_r_to_noise_and_w_c_to_repulsion() {
    fn check<W: WeightFunction>(w: W) {
        let (a, gamma, sigma) = (18.75, 4.5, 3.0);
        let coeff = |a, gamma, sigma| OneSpecies(PairCoefficients { a, gamma, sigma });
        let friction =
            Dpd::<W, OneSpecies, Off, Dissipative, Off>::new(w, coeff(0.0, gamma, 0.0), 1.0)
                .expect("force");
        let noise = Dpd::<W, OneSpecies, Off, Dissipative, RandomTerm>::new(
            w,
            coeff(0.0, gamma, sigma),
            1.0,
        )
        .expect("force");
        let noise_s2 = Dpd::<WeightS2, OneSpecies, Off, Dissipative, RandomTerm>::new(
            WeightS2,
            coeff(0.0, gamma, sigma),
            1.0,
        )
        .expect("force");
        let repulsion =
            Dpd::<W, OneSpecies, Conservative, Off, Off>::new(w, coeff(a, 0.0, 0.0), 1.0)
                .expect("force");
        let v = DVec2::new(1.0, -0.4);
        for r in [0.05, 0.3, 0.62, 0.97, 0.999999] {
            let x = 1.0 - r;
            let label = format!("s {}, r {r}", w.s());
            let (f, e) = pair_force(&friction, r, true);
            let expected = e * (-gamma * w.w_d(x) * e.dot(v));
            assert!(
                (f - expected).length() <= 1e-13 * expected.length(),
                "{label}: {f} vs {expected}"
            );
            let (f, _) = pair_force(&noise, r, false);
            let (f2, _) = pair_force(&noise_s2, r, false);
            let expected = f2 * (w.w_r(x) / x);
            assert!(
                (f - expected).length() <= 1e-12 * expected.length(),
                "{label}: {f} vs {expected}"
            );
            assert!(
                f.length() > 0.0,
                "{label}: the noise draw should not vanish"
            );
            let (f, e) = pair_force(&repulsion, r, true);
            let expected = e * (a * x);
            assert!(
                (f - expected).length() <= 1e-13 * expected.length(),
                "{label}: {f} vs {expected}"
            );
        }
        for r in [1.0001, 1.2] {
            for f in [
                pair_force(&friction, r, true).0,
                pair_force(&noise, r, false).0,
                pair_force(&repulsion, r, true).0,
            ] {
                assert_eq!(f, DVec2::ZERO, "s {}, r {r}: beyond the cutoff", w.s());
            }
        }
    }
    check(WeightS2);
    check(WeightS1);
    check(WeightSHalf);
    check(WeightGeneral::new(0.75).expect("weight"));
}

fn check<W: WeightFunction>(w: W) {
    let g = WeightGeneral::new(w.s()).unwrap();
    for k in 1..=100 {
        let x = k as f64 / 100.0;
        assert_relative_eq!(w.w_r(x), g.w_r(x), max_relative = 1e-14);
        assert_relative_eq!(w.w_d(x), w.w_r(x).powi(2), max_relative = 1e-14);
    }
    assert_eq!(w.w_r(1.0), 1.0);
}

#[test]
fn specialised_weights_match_the_general_formula() {
    check(WeightS2);
    check(WeightS1);
    check(WeightSHalf);
    assert!(WeightGeneral::new(0.0).is_err());
    assert!(WeightGeneral::new(f64::NAN).is_err());
}
