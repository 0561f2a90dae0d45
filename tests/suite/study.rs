//! The studies of the paper's figures (`dpd_core::study`) as a program calls them, at reduced
//! lengths in the paper's 10 x 10 box: the Fig. 5 temperature study and the Fig. 6 viscosity
//! study return the rows asked for, with colloid counts and fractions from the radius, the
//! fluid run once and shared, the temperatures equipartition gives and the viscosity of the
//! long runs; `study::relative` on synthetic points recovers a known hydrodynamic radius and
//! propagates errors by the hand formula; bad settings are refused naming the parameter
//! before any run starts.

use dpd_core::bodies::{BodyModel, SitePolicy};
use dpd_core::io::encode;
use dpd_core::observe::Estimate;
use dpd_core::prelude::DpdError;
use dpd_core::scene::{ProgressFn, RunEvent};
use dpd_core::study::{self, EtaPoint, Suspensions};
use std::f64::consts::PI;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// The paper's suspensions (box 10, H = 3000, its square colloid) at `steps` production steps
/// after `equilibrate`, samples every 10 steps in 10 blocks, on `threads`, counting the steps
/// its progress callback is told in `steps_told`.
fn suspensions(
    steps: u64,
    equilibrate: u64,
    threads: usize,
    steps_told: &Arc<AtomicU64>,
) -> Suspensions {
    let told = steps_told.clone();
    let progress: ProgressFn = Arc::new(move |e: RunEvent<'_>| {
        if let RunEvent::Steps(n) = e {
            told.fetch_add(n, Ordering::SeqCst);
        }
    });
    Suspensions {
        equilibrate,
        every: 10,
        blocks: 10,
        threads: Some(threads),
        progress,
        ..Suspensions::paper(steps, 1)
    }
}

/// `mean` within 5 of its own standard errors of `target`, the error bar below `max_se`.
fn reads(label: &str, e: Estimate, target: f64, max_se: f64) {
    let se = e.stderr.expect("10 blocks give an error bar");
    assert!(se > 0.0 && se < max_se, "{label}: error bar of {e}");
    assert!(
        (e.mean - target).abs() < 5.0 * se,
        "{label}: {e}, expected {target}"
    );
}

/// The colloids of radius `r` that make fraction `phi` of the paper's box (area 100), rounded
/// to whole colloids: `round(phi A / (pi r^2))`.
fn count(phi: f64, r: f64) -> usize {
    (phi * 100.0 / (PI * r * r)).round() as usize
}

/// Fig. 5 at 2,000 steps after 1,000: one row per model and fraction in that order; 40 colloids of radius
/// 0.40 at phi 0.2 and the fraction of that whole count; the fluid (phi = 0) run once and
/// reported alike for every model, its solvent the domain itself; the runs numbered and the
/// steps told as `temperature_runs` and `temperature_steps` say. Physics, each within 5 of its
/// own standard errors: the solvent holds kBT under every model; the balanced spring
/// suspension holds it in the domain and its constituents; the frozen suspension's domain reads
/// the equipartition value of its rigid bodies (tests/suite/spring_colloid.rs,
/// docs/tests.md: d translational degrees of freedom per body with the share 1 - M_b / M and
/// one rotational, over the domain's d (N - 1)), -25.06 % at 40 colloids (.ci/run checks the
/// same); the Newton-Euler base heats its constituents by more than 15 %.
#[test]
fn the_temperature_study_reports_each_model_and_fraction_with_equipartition() {
    let told = Arc::new(AtomicU64::new(0));
    // 1,000 steps relax the random start of 40 colloids (after 300 the balanced suspension's
    // domain still read 1 % hot, 4 standard errors)
    let s = suspensions(2000, 1000, 2, &told);
    let (r_eff, phis) = (0.40, [0.0, 0.2]);
    let models = BodyModel::ALL;
    let rows = study::temperature_study(&s, 1.0, r_eff, &models, &phis).expect("study");
    assert_eq!(rows.len(), models.len() * phis.len());
    let runs = study::temperature_runs(&models, &phis);
    assert_eq!(runs, 4, "the fluid once, then one run per model");
    assert_eq!(s.runs.load(Ordering::SeqCst) as u64, runs);
    assert_eq!(
        told.load(Ordering::SeqCst),
        s.temperature_steps(&models, &phis)
    );
    assert_eq!(s.temperature_steps(&models, &phis), runs * 3000);
    let n = count(0.2, r_eff);
    assert_eq!(n, 40);
    for (k, row) in rows.iter().enumerate() {
        eprintln!(
            "{} phi {}: domain {}, solvent {}, constituents {}",
            row.model.name(),
            row.phi,
            row.domain,
            row.solvent,
            row.constituents
        );
        let (model, phi) = (models[k / phis.len()], phis[k % phis.len()]);
        let label = format!("{} at phi {phi}", model.name());
        assert_eq!((row.model, row.kbt_target), (model, 1.0), "{label}");
        assert_eq!(row.n_colloids, count(phi, r_eff), "{label}");
        let exact = row.n_colloids as f64 * PI * r_eff * r_eff / 100.0;
        assert!((row.phi - exact).abs() <= 1e-15, "{label}: phi {}", row.phi);
        assert!(
            (row.phi - phi).abs() <= 0.5 * PI * r_eff * r_eff / 100.0,
            "{label}: phi {} is not the nearest whole count's",
            row.phi
        );
        reads(&format!("{label}: solvent"), row.solvent, 1.0, 0.01);
        if phi == 0.0 {
            // the first model's fluid run, the same numbers in every model's row
            assert_eq!(row.domain, rows[0].domain, "{label}");
            assert_eq!(row.solvent, rows[0].solvent, "{label}");
            assert_eq!(
                row.solvent, row.domain,
                "{label}: the solvent is the domain"
            );
            reads(&format!("{label}: domain"), row.domain, 1.0, 0.01);
        }
    }
    let at = |model: BodyModel| rows[models.iter().position(|&m| m == model).unwrap() * 2 + 1];
    let balanced = at(BodyModel::Spring(SitePolicy::Balanced));
    reads("balanced: domain", balanced.domain, 1.0, 0.01);
    reads("balanced: constituents", balanced.constituents, 1.0, 0.03);
    let newton_euler = at(BodyModel::Spring(SitePolicy::NewtonEuler));
    assert!(
        newton_euler.constituents.mean > 1.15,
        "the Newton-Euler base should heat its constituents: {}",
        newton_euler.constituents
    );
    let frozen = at(BodyModel::Frozen);
    let (n, n_s, total) = (40.0, 160.0, 400.0f64);
    let translation = 1.0 - 4.0 / total;
    let rigid = n * (2.0 * translation + 1.0);
    let expected = (2.0 * ((total - n_s) - (total - n_s) / total) + rigid) / (2.0 * (total - 1.0));
    assert!(
        (100.0 * (expected - 1.0) - -25.06).abs() < 0.005,
        "{expected}"
    );
    reads("frozen: domain", frozen.domain, expected, 0.01);
    let (percent, percent_se) = study::percent_error(frozen.domain, 1.0);
    assert_eq!(percent, 100.0 * (frozen.domain.mean - 1.0));
    assert_eq!(percent_se, frozen.domain.stderr.map(|se| 100.0 * se));
}

/// Fig. 6 at 2,000 steps and rate 1: the fluid reference (phi = 0) is added in front when not
/// asked for, the counts are those of the radius (11 and 22 frozen colloids of 0.38 at phi
/// 0.05 and 0.1), the fluid's viscosity is the long run's 3.116 +- 0.015 at rate 1 (300,000
/// steps, .ci/run) within 5 standard errors; `relative` makes the fluid exactly 1 with error 0
/// and every other point `eta / eta_0` with both errors propagated; the fit of the
/// hydrodynamic radius uses the points at phi_ex <= dilute_max.
#[test]
fn the_viscosity_study_measures_the_fluid_and_its_relative_viscosities() {
    let told = Arc::new(AtomicU64::new(0));
    let s = suspensions(2000, 200, 2, &told);
    let (kbts, rates, phis, r_eff) = ([1.0], [1.0], [0.05, 0.1], [0.38]);
    let points =
        study::viscosity_study(&s, BodyModel::Frozen, &kbts, &rates, &phis, &r_eff).expect("study");
    assert_eq!(
        points.len() as u64,
        study::viscosity_runs(&kbts, &rates, &phis)
    );
    assert_eq!(points.len(), 3);
    assert_eq!(s.runs.load(Ordering::SeqCst), 3);
    assert_eq!(
        told.load(Ordering::SeqCst),
        s.viscosity_steps(&kbts, &rates, &phis)
    );
    let counts: Vec<usize> = points.iter().map(|p| p.n_colloids).collect();
    assert_eq!(counts, vec![0, count(0.05, 0.38), count(0.1, 0.38)]);
    assert_eq!(counts, vec![0, 11, 22]);
    for p in &points {
        assert_eq!(
            (p.kbt, p.rate, p.model, p.r_eff),
            (1.0, 1.0, BodyModel::Frozen, 0.38)
        );
        eprintln!(
            "{} colloids: eta {}, rate {:?}",
            p.n_colloids, p.eta, p.rate_measured
        );
        assert!(p.rate_measured.is_some(), "a sheared run fits its profile");
    }
    // the fluid's profile has the imposed slope (the colloids' runs need not: they bend it)
    let (rate, se) = points[0].rate_measured.unwrap();
    let se = se.expect("error bar");
    assert!(
        (rate - 1.0).abs() < 5.0 * se && se < 0.01,
        "fluid: rate {rate} +- {se}"
    );
    reads("fluid: eta at rate 1", points[0].eta, 3.116, 0.3);
    let (rel, radii) = study::relative(&points, s.area(), 0.06).expect("relative");
    assert_eq!(rel.len(), 3);
    assert!(rel[0].is_reference() && !rel[1].is_reference());
    assert_eq!((rel[0].eta_r, rel[0].eta_r_stderr), (1.0, Some(0.0)));
    let eta0 = points[0].eta;
    for (r, p) in rel.iter().zip(&points).skip(1) {
        assert_eq!(r.eta_r, p.eta.mean / eta0.mean);
        let (se, se0) = (p.eta.stderr.unwrap(), eta0.stderr.unwrap());
        let hand = r.eta_r * ((se / p.eta.mean).powi(2) + (se0 / eta0.mean).powi(2)).sqrt();
        assert!((r.eta_r_stderr.unwrap() - hand).abs() <= 1e-14 * hand);
        assert!((r.phi_ex - p.n_colloids as f64 * PI * 0.38 * 0.38 / 100.0).abs() < 1e-15);
    }
    assert_eq!(radii.len(), 1);
    assert_eq!(radii[0].points, 1, "only phi 0.05 is dilute below 0.06");
    assert_eq!(radii[0].phi_ex_max, rel[1].phi_ex);
}

/// A synthetic point of `n` colloids of exclusion radius 0.38 at kBT 1 and `rate`.
fn point(n: usize, rate: f64, eta: f64, stderr: Option<f64>) -> EtaPoint {
    let e = |mean: f64| Estimate {
        mean,
        stderr,
        blocks: 20,
    };
    EtaPoint {
        kbt: 1.0,
        rate,
        model: BodyModel::Frozen,
        n_colloids: n,
        r_eff: 0.38,
        eta: e(eta),
        kbt_domain: e(1.0),
        rate_measured: None,
    }
}

/// `relative` on points exactly on Einstein's 2D line `eta_r = 1 + 2 phi_h` (intrinsic
/// viscosity 2 of disks, Brady 1983) with `r_h = 0.5` recovers that radius, fills
/// `phi_h = N pi r_h^2 / A` for every point of its kBT and rate, and leaves alone the points of
/// another rate, whose fluid was not run (no relative viscosity without a reference).
#[test]
fn relative_recovers_the_hydrodynamic_radius_of_points_on_einsteins_line() {
    let (area, r_h, eta0) = (100.0, 0.5f64, 3.0);
    let on_line = |n: usize| eta0 * (1.0 + 2.0 * n as f64 * PI * r_h * r_h / area);
    let points = [
        point(0, 0.5, eta0, Some(0.01)),
        point(5, 0.5, on_line(5), Some(0.01)),
        point(10, 0.5, on_line(10), Some(0.01)),
        point(40, 0.5, on_line(40) * 1.3, Some(0.01)),
        point(10, 0.7, 9.0, Some(0.01)),
    ];
    let (rel, radii) = study::relative(&points, area, 0.05).expect("relative");
    assert_eq!(rel.len(), 4, "the rate-0.7 point has no reference");
    assert_eq!(radii.len(), 1);
    let h = &radii[0];
    assert_eq!((h.points, h.unused.as_deref()), (2, None));
    let (radius, se) = h.fit.clone().expect("a fit");
    assert!((radius - r_h).abs() < 1e-12, "r_h {radius}");
    assert!(se.expect("error bar") > 0.0);
    assert_eq!(h.used_radius(), Some(radius));
    assert_eq!(h.phi_ex_max, 10.0 * PI * 0.38 * 0.38 / area);
    for r in &rel {
        let phi_h = r.p.n_colloids as f64 * PI * radius * radius / area;
        assert!((r.phi_h.expect("phi_h") - phi_h).abs() < 1e-15);
        if r.p.n_colloids > 0 && r.p.n_colloids < 40 {
            assert!((r.eta_r - (1.0 + 2.0 * phi_h)).abs() < 1e-12, "{r:?}");
        }
    }
}

/// Why `relative` gives no `phi_h`, case by case: no dilute point; points without error bars
/// (fewer than 2 blocks); a radius known to worse than 50 %; viscosities at the fluid's (no
/// positive slope). The relative viscosities are returned in every case.
#[test]
fn relative_says_why_it_has_no_hydrodynamic_radius() {
    let eta0 = 3.0;
    let case = |pts: &[EtaPoint], dilute_max: f64| {
        let (rel, radii) = study::relative(pts, 100.0, dilute_max).expect("relative");
        assert_eq!(rel.len(), pts.len());
        assert!(rel.iter().all(|r| r.phi_h.is_none()));
        assert_eq!(radii.len(), 1);
        assert_eq!(radii[0].used_radius(), None);
        radii.into_iter().next().unwrap()
    };
    let h = case(
        &[
            point(0, 1.0, eta0, Some(0.01)),
            point(40, 1.0, 4.0, Some(0.01)),
        ],
        0.01,
    );
    assert!(h.fit.unwrap_err().contains("not enough dilute points"));
    assert_eq!((h.points, h.unused.as_deref()), (0, Some("no r_h")));
    let h = case(&[point(0, 1.0, eta0, None), point(5, 1.0, 3.3, None)], 0.1);
    assert_eq!(h.fit.clone().unwrap().1, None);
    assert!(h.unused.unwrap().contains("fewer than 2 blocks"));
    let h = case(
        &[
            point(0, 1.0, eta0, Some(2.0)),
            point(5, 1.0, 3.3, Some(2.0)),
        ],
        0.1,
    );
    assert!(h.unused.unwrap().contains("worse than 50 %"));
    let h = case(
        &[
            point(0, 1.0, eta0, Some(0.01)),
            point(5, 1.0, 2.9, Some(0.01)),
        ],
        0.1,
    );
    assert!(h.fit.unwrap_err().contains("does not rise above the fluid"));
}

/// Bad settings are refused naming the parameter, before any run starts (no run numbered, no
/// step told): a fraction whose colloids' constituents exceed the box's particles, a fraction
/// outside [0, 1), a radius that is not positive, no exclusion radius for a viscosity study;
/// settings the scenes refuse (zero steps, fewer samples than blocks) name the scene key.
#[test]
fn bad_study_settings_are_refused_by_name() {
    let told = Arc::new(AtomicU64::new(0));
    let s = suspensions(100, 0, 1, &told);
    let name = |r: dpd_core::Result<_>| match r {
        Err(DpdError::InvalidParameter { name, .. }) => name,
        Err(other) => panic!("unexpected error {other}"),
        Ok(()) => panic!("accepted"),
    };
    let fig5 = |s: &Suspensions, phi: f64, r: f64| {
        study::temperature_study(s, 1.0, r, &BodyModel::ALL, &[0.0, phi]).map(|_| ())
    };
    // 0.9 of the box at radius 0.4 is 179 colloids, 716 constituents among 400 particles
    assert_eq!(name(s.colloids(0.9, 0.4).map(|_| ())), "phi");
    assert_eq!(name(fig5(&s, 0.9, 0.4)), "phi");
    assert_eq!(name(fig5(&s, 1.0, 0.4)), "phi");
    assert_eq!(name(fig5(&s, 0.1, 0.0)), "radius");
    assert_eq!(name(fig5(&s, 0.1, f64::NAN)), "radius");
    let fig6 = |s: &Suspensions, r: &[f64]| {
        study::viscosity_study(s, BodyModel::Frozen, &[1.0], &[0.1], &[0.1], r).map(|_| ())
    };
    assert_eq!(name(fig6(&s, &[])), "r_eff");
    assert_eq!(name(fig6(&s, &[-0.3])), "radius");
    assert_eq!(s.runs.load(Ordering::SeqCst), 0, "no run may start");
    assert_eq!(told.load(Ordering::SeqCst), 0);
    // the scene's own checks: zero production steps, fewer samples than blocks
    let none = Suspensions {
        steps: 0,
        ..s.clone()
    };
    assert_eq!(name(fig5(&none, 0.1, 0.4)), "run.steps");
    let few = Suspensions {
        steps: 50,
        ..s.clone()
    };
    assert_eq!(name(fig6(&few, &[0.38])), "run.steps");
    assert_eq!(told.load(Ordering::SeqCst), 0, "refused before stepping");
    // and the colloid count is the rounded fraction, refused past the particles
    assert_eq!(s.colloids(0.2, 0.4).expect("fits"), 40);
    assert_eq!(s.colloids(0.0, 0.4).expect("fluid"), 0);
}

/// A study's numbers do not depend on the threads: the same tiny Fig. 6 study (three runs of
/// 400 steps) on 1 thread and on 3 (the runs side by side, each run's own loops split) gives
/// the same points bit for bit.
#[test]
fn a_study_gives_the_same_bits_on_any_number_of_threads() {
    let run = |threads: usize| {
        let told = Arc::new(AtomicU64::new(0));
        let s = Suspensions {
            blocks: 2,
            ..suspensions(200, 200, threads, &told)
        };
        let points =
            study::viscosity_study(&s, BodyModel::default(), &[1.0], &[0.5], &[0.1], &[0.38])
                .expect("study");
        encode(&points).expect("bytes")
    };
    let one = run(1);
    assert!(one == run(3), "3 threads differ from one");
}
