//! The hard-sphere reference (`dpd_core::study::hard_spheres`): the Monte Carlo's contact value
//! `g(sigma+)` against Carnahan-Starling (3D, phi 0.2 and 0.3) and Henderson (2D, phi 0.3),
//! each within 4 of its own standard errors and the error bar below 1 % of the value; no pair
//! ever closer than `sigma` and no pair counted below it, at fractions near the top of the
//! fluid; the same seed giving the same bits and another seed others; bad specs refused naming
//! the parameter. The pieces under the run: the lattice start's side, the contact fit exact on
//! a straight line, the cells finding partners across the faces; and the update of the
//! Boltzmann inversion (`study::inversion`) that brings the bodies' `g(r)` to this reference.
//!
//! The contact fits take the six bins of 0.01 in `[sigma, sigma + 0.06]`. Runs like these
//! (8,000 sweeps, 16,000 in 2D) over 12 seeds each read 1.7628 +- 0.0022 (3D, phi 0.2;
//! Carnahan-Starling 1.7578), 2.4847 +- 0.0024 (3D, phi 0.3; 2.4781) and 1.7697 +- 0.0024 (2D,
//! phi 0.3; Henderson 1.7730): within 0.3 %, about half of one run's error bar here (the
//! error bars matched the scatter between the seeds). In 3D the runs sit above
//! Carnahan-Starling where Kolafa's correction of it, `Z = (1 + phi + phi^2 - 2 phi^3 (1 +
//! phi) / 3) / (1 - phi)^3`, puts the contact value (1.7617 and 2.4869). Wider fits are biased
//! low by the curvature of `g`: five bins of 0.02 (`[sigma, sigma + 0.1]`) read 2.465 at phi
//! 0.3 in 3D, 0.5 % under Carnahan-Starling and 0.8 % under the narrow fit.

use dpd_core::geometry::{D2, D3, Dim, Vector};
use dpd_core::observe::Estimate;
use dpd_core::prelude::{Boundary, DpdError};
use dpd_core::study::hard_spheres::{
    HardSphereRdf, HardSphereSpec, HardSpheres, carnahan_starling_contact, hard_sphere_rdf,
    henderson_contact,
};
use dpd_core::study::inversion::{InversionSpec, update};

/// Width of the contact fit: six bins of 0.01.
const WIDTH: f64 = 0.06;

/// `n` spheres or disks at `phi`: 500 sweeps of equilibration, `sweeps` sampled every 5 into
/// bins of 0.01 up to 1.5 in 20 blocks.
fn spec(n: usize, phi: f64, sweeps: u64, seed: u64) -> HardSphereSpec {
    HardSphereSpec {
        n,
        phi,
        sigma: 1.0,
        sweeps,
        equilibrate: 500,
        sample_every: 5,
        dq: 0.01,
        q_max: 1.5,
        blocks: 20,
        seed,
    }
}

/// The contact value of `rdf` within 4 of its standard errors of `exact`, that error below
/// 1 % of `exact`; the step tuned to an acceptance near 0.4.
fn contact_matches(label: &str, rdf: &HardSphereRdf, exact: f64) {
    let fit = rdf.contact(WIDTH).expect("contact fit");
    assert_eq!(fit.bins, 6, "{label}");
    let se = fit.value.stderr.expect("20 blocks give an error bar");
    let z = (fit.value.mean - exact) / se;
    eprintln!(
        "{label}: g(sigma+) = {} (uncorrelated {:.5}), exact {exact:.5}, z = {z:.2}, \
         acceptance {:.3}, step {:.4}",
        fit.value, fit.uncorrelated_stderr, rdf.acceptance, rdf.step
    );
    assert!(se > 0.0 && se < 0.01 * exact, "{label}: error bar {se}");
    assert!(z.abs() < 4.0, "{label}: {} against {exact}", fit.value);
    assert!(
        (rdf.acceptance - 0.4).abs() < 0.05,
        "{label}: acceptance {}",
        rdf.acceptance
    );
}

/// 500 spheres at phi 0.2, 6,000 sweeps: Carnahan-Starling's 1.7578.
#[test]
fn spheres_at_phi_0_2_touch_as_carnahan_starling_says() {
    let rdf = hard_sphere_rdf::<D3>(&spec(500, 0.2, 6000, 1)).expect("run");
    contact_matches("3D phi 0.2", &rdf, carnahan_starling_contact(0.2));
}

/// 500 spheres at phi 0.3, 6,000 sweeps: Carnahan-Starling's 2.4781.
#[test]
fn spheres_at_phi_0_3_touch_as_carnahan_starling_says() {
    let rdf = hard_sphere_rdf::<D3>(&spec(500, 0.3, 6000, 1)).expect("run");
    contact_matches("3D phi 0.3", &rdf, carnahan_starling_contact(0.3));
}

/// 500 disks at phi 0.3, 12,000 sweeps: Henderson's 1.7730.
#[test]
fn disks_at_phi_0_3_touch_as_henderson_says() {
    let rdf = hard_sphere_rdf::<D2>(&spec(500, 0.3, 12000, 1)).expect("run");
    contact_matches("2D phi 0.3", &rdf, henderson_contact(0.3));
}

/// The smallest minimum-image distance of `mc`'s configuration, by the test's own loop.
fn closest<D: Dim>(mc: &HardSpheres<D>) -> f64 {
    let p = mc.positions();
    let mut d2 = f64::INFINITY;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (d, _) = mc.boundary().minimum_image(p[i] - p[j]);
            d2 = d2.min(d.length_squared());
        }
    }
    d2.sqrt()
}

/// Near the top of the fluid (3D phi 0.5 with 512 = 8^3 spheres, 2D phi 0.65 with 400 = 20^2
/// disks, the lattice start just open) moves are accepted and none makes an overlap: after
/// every sweep of a chain, and in the final configuration of `hard_sphere_rdf`, whose
/// histogram holds nothing below `sigma` and something right above it.
fn never_overlaps<D: Dim>(n: usize, phi: f64) {
    let s = HardSphereSpec {
        equilibrate: 200,
        ..spec(n, phi, 300, 7)
    };
    let mut mc = HardSpheres::<D>::new(&s).expect("start");
    let mut accepted = 0;
    for sweep in 0..100 {
        accepted += mc.sweep();
        let c = closest(&mc);
        assert!(c >= 1.0, "{}D phi {phi}: sweep {sweep}: pair at {c}", D::D);
        assert!(mc.positions().iter().all(|&r| mc.boundary().contains(r)));
    }
    assert!(accepted > 0, "{}D phi {phi}: no move accepted", D::D);
    let rdf = hard_sphere_rdf::<D>(&s).expect("run");
    assert!(rdf.closest >= 1.0, "{}D phi {phi}: {}", D::D, rdf.closest);
    assert!(
        rdf.acceptance > 0.3,
        "{}D: acceptance {}",
        D::D,
        rdf.acceptance
    );
    for (k, (&r, g)) in rdf.r.iter().zip(&rdf.g).enumerate() {
        if (k + 1) as f64 * rdf.dq <= 1.0 + 1e-9 {
            assert_eq!(g.mean, 0.0, "{}D phi {phi}: g({r}) = {g}", D::D);
            assert_eq!(g.stderr, Some(0.0));
        }
    }
    let first = rdf
        .r
        .iter()
        .position(|&r| r > 1.0)
        .expect("a bin above sigma");
    assert!(
        rdf.g[first].mean > 1.0,
        "{}D: g at contact {}",
        D::D,
        rdf.g[first]
    );
}

#[test]
fn no_pair_is_ever_closer_than_sigma() {
    never_overlaps::<D3>(512, 0.5);
    never_overlaps::<D2>(400, 0.65);
}

/// The same seed gives the same bits (the result and its JSON); another seed other numbers.
#[test]
fn a_seed_gives_the_same_bits_and_another_seed_others() {
    let s = HardSphereSpec {
        equilibrate: 50,
        ..spec(108, 0.3, 100, 3)
    };
    let a = hard_sphere_rdf::<D3>(&s).expect("run");
    let b = hard_sphere_rdf::<D3>(&s).expect("run");
    let bits = |r: &HardSphereRdf| -> Vec<u64> {
        let g = r.g.iter().map(|e| e.mean.to_bits());
        let blocks = r.block_g.iter().flatten().map(|x| x.to_bits());
        g.chain(blocks)
            .chain([
                r.acceptance.to_bits(),
                r.step.to_bits(),
                r.closest.to_bits(),
            ])
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    let json = |r: &HardSphereRdf| serde_json::to_string(r).expect("json");
    assert_eq!(json(&a), json(&b));
    let c = hard_sphere_rdf::<D3>(&HardSphereSpec { seed: 4, ..s }).expect("run");
    assert_ne!(bits(&a), bits(&c));
    assert_ne!(a.acceptance, c.acceptance);
}

/// The name of the parameter an invalid-parameter error names; it appears in the message too.
fn refused<T>(r: dpd_core::Result<T>) -> &'static str {
    match r {
        Err(e @ DpdError::InvalidParameter { name, .. }) => {
            assert!(e.to_string().contains(&format!("`{name}`")), "{e}");
            name
        }
        Err(e) => panic!("expected an invalid parameter, got {e:?}"),
        Ok(_) => panic!("expected an invalid parameter, got a result"),
    }
}

#[test]
fn bad_specs_are_refused_by_name() {
    let ok = spec(125, 0.3, 100, 1);
    let run3 = |s: HardSphereSpec| refused(hard_sphere_rdf::<D3>(&s));
    let run2 = |s: HardSphereSpec| refused(hard_sphere_rdf::<D2>(&s));
    assert_eq!(run3(HardSphereSpec { n: 1, ..ok }), "n");
    for phi in [0.0, -0.1, 0.55, 0.6, f64::NAN] {
        assert_eq!(run3(HardSphereSpec { phi, ..ok }), "phi", "phi {phi}");
    }
    assert_eq!(run2(HardSphereSpec { phi: 0.7, ..ok }), "phi");
    // below 0.55, but 125 = 5^3 simple-cubic sites overlap above pi / 6 = 0.5236
    assert_eq!(run3(HardSphereSpec { phi: 0.53, ..ok }), "phi");
    // 2D allows what 3D refuses
    assert!(
        HardSphereSpec {
            phi: 0.6,
            q_max: 1.5,
            ..ok
        }
        .validate::<D2>()
        .is_ok()
    );
    assert_eq!(run3(HardSphereSpec { sigma: 0.0, ..ok }), "sigma");
    assert_eq!(run3(HardSphereSpec { sweeps: 0, ..ok }), "sweeps");
    assert_eq!(
        run3(HardSphereSpec {
            sample_every: 0,
            ..ok
        }),
        "sample_every"
    );
    assert_eq!(
        run3(HardSphereSpec {
            sample_every: 101,
            ..ok
        }),
        "sample_every"
    );
    assert_eq!(run3(HardSphereSpec { blocks: 1, ..ok }), "blocks");
    // 100 / 5 = 20 samples: no 21 blocks
    assert_eq!(run3(HardSphereSpec { blocks: 21, ..ok }), "blocks");
    assert_eq!(run3(HardSphereSpec { dq: 0.0, ..ok }), "dq");
    assert_eq!(
        run3(HardSphereSpec {
            q_max: f64::INFINITY,
            ..ok
        }),
        "q_max"
    );
    // the box of 125 spheres at 0.3 is 6.02 wide: q_max 3.1 is beyond half of it
    assert_eq!(run3(HardSphereSpec { q_max: 3.1, ..ok }), "q_max");
    assert_eq!(run3(HardSphereSpec { q_max: 1.0, ..ok }), "q_max");
    let rdf = hard_sphere_rdf::<D3>(&HardSphereSpec {
        equilibrate: 10,
        ..ok
    })
    .expect("run");
    for width in [0.0, -1.0, f64::NAN, 0.015] {
        assert_eq!(refused(rdf.contact(width)), "width", "width {width}");
    }
    assert_eq!(rdf.contact(0.02).map(|f| f.bins), Ok(2));
    // a result read back with a bin missing is refused, not indexed out of bounds
    let mut short = rdf.clone();
    short.g.pop();
    assert!(matches!(
        short.contact(0.06),
        Err(DpdError::LengthMismatch { name: "g", .. })
    ));
}

/// Long (about 30 s): 1,000 spheres at phi 0.3 for 30,000 sweeps, the error bar below 0.2 %.
/// Carnahan-Starling itself is 0.35 % under the contact value of the accurate equations of
/// state at this fraction, so the check allows 0.5 % besides 4 standard errors.
#[test]
#[ignore = "long: cargo test --release --test suite hard_spheres -- --ignored"]
fn long_run_of_spheres_at_phi_0_3_touches_as_carnahan_starling_says() {
    let s = HardSphereSpec {
        equilibrate: 1000,
        ..spec(1000, 0.3, 30_000, 5)
    };
    let rdf = hard_sphere_rdf::<D3>(&s).expect("run");
    let fit = rdf.contact(WIDTH).expect("contact fit");
    let exact = carnahan_starling_contact(0.3);
    let se = fit.value.stderr.expect("20 blocks give an error bar");
    eprintln!(
        "3D phi 0.3, long: g(sigma+) = {}, exact {exact:.5}",
        fit.value
    );
    assert!(se < 0.002 * exact, "error bar {se}");
    assert!(
        (fit.value.mean - exact).abs() < 4.0 * se + 0.005 * exact,
        "{} against {exact}",
        fit.value
    );
}

// ---------------------------------------------------------------- the lattice start, the contact fit, the cells

/// Sites per side of the lattice start of `n` particles in dimension `D`: the distinct x
/// coordinates of the start (x runs fastest along the lattice, so any `n >= k` shows all `k`),
/// at a fraction low enough for any `n` here.
fn lattice_side<D: Dim>(n: usize) -> usize {
    let s = HardSphereSpec {
        n,
        phi: 0.01,
        q_max: 1.5,
        ..HardSphereSpec::default()
    };
    let mc = HardSpheres::<D>::new(&s).expect("start");
    let mut xs: Vec<u64> = mc.positions().iter().map(|r| r.get(0).to_bits()).collect();
    xs.sort_unstable();
    xs.dedup();
    xs.len()
}

#[test]
fn lattice_side_is_the_smallest_that_holds_n() {
    assert_eq!(lattice_side::<D3>(2), 2);
    assert_eq!(lattice_side::<D3>(8), 2);
    assert_eq!(lattice_side::<D3>(9), 3);
    assert_eq!(lattice_side::<D3>(1000), 10);
    assert_eq!(lattice_side::<D3>(1001), 11);
    assert_eq!(lattice_side::<D2>(500), 23);
    assert_eq!(lattice_side::<D2>(529), 23);
}

/// `HardSphereRdf::contact` on a `g` that is a straight line `2.5 - 4 (r - sigma)` over its
/// four bins of 0.02 next to contact (centres 0.01, 0.03, 0.05 and 0.07 from it), weighted
/// 1, 2, 0.5 and 3 by their error bars: the weighted intercept is the line's, exactly.
#[test]
fn the_intercept_of_a_straight_line_is_exact() {
    let x = [0.01, 0.03, 0.05, 0.07];
    let w: [f64; 4] = [1.0, 2.0, 0.5, 3.0];
    let dq = 0.02;
    let r: Vec<f64> = (0..60).map(|k| (k as f64 + 0.5) * dq).collect();
    let line = |r: f64| 2.5 - 4.0 * (r - 1.0);
    let g: Vec<Estimate> = r
        .iter()
        .map(|&r| {
            let near = x.iter().position(|&x| (r - 1.0 - x).abs() < 1e-9);
            Estimate {
                mean: line(r),
                stderr: Some(near.map_or(1.0, |k| 1.0 / w[k].sqrt())),
                blocks: 2,
            }
        })
        .collect();
    let rdf = HardSphereRdf {
        dim: 3,
        spec: HardSphereSpec {
            dq,
            q_max: 1.2,
            ..HardSphereSpec::default()
        },
        box_length: 10.0,
        dq,
        block_g: vec![g.iter().map(|e| e.mean).collect(); 2],
        r,
        g,
        samples: 2,
        acceptance: 0.4,
        step: 0.1,
        closest: 1.0,
    };
    let fit = rdf.contact(0.08).expect("fit");
    assert_eq!(fit.bins, 4);
    let a = fit.value.mean;
    assert!((a - 2.5).abs() < 1e-12);
}

/// The cells of the moves find every partner across the faces: 64 spheres at phi 0.45 in a
/// cube of four cells a side (56 of them on a face), the simple-cubic start at a spacing of
/// 1.052 sigma, so that a move of a sphere on a face towards its neighbour through the face by
/// more than 0.052 sigma (a quarter of the moves along each axis, at the first step of 0.1
/// sigma) overlaps it. Twenty sweeps accept moves and make no overlap.
#[test]
fn cells_find_every_partner_across_the_faces() {
    let s = HardSphereSpec {
        n: 64,
        phi: 0.45,
        q_max: 1.5,
        ..HardSphereSpec::default()
    };
    let mut mc = HardSpheres::<D3>::new(&s).expect("start");
    assert!((mc.boundary().lengths().x / 4.0 - 1.052).abs() < 1e-3);
    assert_eq!(mc.step(), 0.1);
    let mut accepted = 0;
    for sweep in 0..20 {
        accepted += mc.sweep();
        let c = mc.closest_distance();
        assert!(c >= 1.0, "sweep {sweep}: pair at {c}");
    }
    assert!(accepted > 0, "no move accepted");
}

// ---------------------------------------------------------------- the Boltzmann inversion

#[test]
fn the_update_follows_the_ratio_and_ends_at_zero() {
    let spec = InversionSpec::default();
    let n = 37;
    let bins =
        |g: f64| -> Vec<(f64, f64)> { (0..300).map(|k| (0.01 + 0.02 * k as f64, g)).collect() };
    // g twice the target everywhere: every value rises by alpha ln 2 (clipped at 2), ramped
    let (next, ratio) = update(
        &vec![0.0; n],
        &bins(2.0),
        &bins(1.0),
        1.38,
        0.02,
        1.0,
        &spec,
    );
    assert!(ratio.iter().all(|&q| (q - 2.0).abs() < 1e-12));
    assert!((next[0] - (2f64.ln() * 1e4).round() / 1e4).abs() < 1e-12);
    assert_eq!(next[n - 1], 0.0);
    assert!(
        next[n - 3] < next[0] && next[n - 3] > 0.0,
        "ramped: {next:?}"
    );
    // at the target nothing changes
    let start: Vec<f64> = (0..n).map(|k| if k + 1 == n { 0.0 } else { 0.5 }).collect();
    let (same, _) = update(&start, &bins(1.3), &bins(1.3), 1.38, 0.02, 1.0, &spec);
    assert_eq!(&same[..20], &start[..20]);
}
