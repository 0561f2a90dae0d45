//! The estimators of `observe` against cases whose answer is known exactly: block averages
//! (the error bar of independent samples, and none, said in words, from fewer than two
//! blocks); the diffusion coefficient of the body centres (Brownian walkers of a known `D`,
//! a ballistic walker); the stress autocorrelation of the Green-Kubo viscosity (a constant
//! stress, a traceless stress, an uncorrelated one) and the oscillatory-shear fit of `G'` and
//! `G''`; bad settings refused by name.

use dpd_core::DpdError;
use dpd_core::Result;
use dpd_core::geometry::{D2, D3};
use dpd_core::observe::{
    BlockAverage, CentreDiffusion, MAX_LAGS, OscillatoryShear, StressAutocorrelation,
    StressComponents,
};
use dpd_core::prelude::Periodic;
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A standard normal variable by Box-Muller, the crate's own initialisation draw.
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

// ---------------------------------------------------------------- block averages

#[test]
fn independent_samples_give_sigma_over_sqrt_n() {
    // deterministic +-1 alternating series: block means are exactly 0
    let mut b = BlockAverage::new();
    for k in 0..1000 {
        b.push(if k % 2 == 0 { 1.0 } else { -1.0 });
    }
    let e = b.estimate(10);
    assert_eq!(e.mean, 0.0);
    assert_eq!(e.stderr, Some(0.0));
    assert_eq!(e.blocks, 10);
    let mut c = BlockAverage::new();
    for k in 0..10 {
        c.push(k as f64);
    }
    let e = c.estimate(2); // block means 2 and 7
    assert!((e.stderr.unwrap() - 2.5).abs() < 1e-12);
}

#[test]
fn fewer_than_two_blocks_have_no_error_bar_and_say_so() {
    let mut b = BlockAverage::new();
    let none = b.estimate(20);
    assert_eq!((none.stderr, none.blocks), (None, 0));
    assert_eq!(none.to_string(), "no estimate (no samples)");
    b.push(1.5);
    b.push(2.5);
    for n_blocks in [0, 1] {
        let e = b.estimate(n_blocks);
        assert_eq!(e.stderr, None);
        assert_eq!(e.mean, 2.0);
        let text = e.to_string();
        assert!(
            text.contains("no estimate") && !text.contains("NaN"),
            "{text}"
        );
        assert!(e.error_bar("kbt").is_err());
    }
    // one sample cannot make two blocks however many are asked for
    let mut one = BlockAverage::new();
    one.push(3.0);
    assert_eq!(one.estimate(20).stderr, None);
    // two samples in two blocks: an error bar, |a - b| / 2
    let e = b.estimate(2);
    assert_eq!(e.stderr, Some(0.5));
    assert_eq!(e.error_bar("kbt"), Ok(0.5));
    assert_eq!(e.to_string(), "2.00000 ± 0.50000");
}

// ---------------------------------------------------------------- centre diffusion

/// Brownian walkers with a known D, wrapped into a small box: the estimate finds D within
/// five standard errors, and a ballistic walker gives `3 v^2 tau / (4 n)` exactly.
#[test]
fn brownian_walkers_give_their_diffusion_coefficient() {
    let boundary = Periodic::<D3>::cube(5.0).unwrap();
    let (d_true, dt): (f64, f64) = (0.04, 0.1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut x = [DVec3::splat(2.5); 8];
    let mut all = CentreDiffusion::<D3>::all_axes(1, 40).unwrap();
    let mut across = CentreDiffusion::<D3>::across_flow(1, 40).unwrap();
    for step in 0..40_001u64 {
        for c in x.iter_mut() {
            let jump = DVec3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng));
            *c = (*c + jump * (2.0 * d_true * dt).sqrt()).rem_euclid(DVec3::splat(5.0));
        }
        all.record(step as f64 * dt, &x, &boundary);
        across.record(step as f64 * dt, &x, &boundary);
    }
    assert_eq!(all.samples().len(), 1000);
    for est in [all.diffusion(20), across.diffusion(20)] {
        let se = est.stderr.unwrap();
        assert!((est.mean - d_true).abs() < 5.0 * se, "{est:?}");
        assert!(se < 0.1 * d_true, "{est:?}");
    }
    // ballistic: x = v t along y, window 4 samples of dt
    let mut ballistic = CentreDiffusion::<D3>::new(1, 4, &[1]).unwrap();
    let v = 0.3;
    for step in 0..5u64 {
        let t = step as f64 * dt;
        ballistic.record(t, &[DVec3::new(1.0, 1.0 + v * t, 1.0)], &boundary);
    }
    let tau = 4.0 * dt;
    let expected = 3.0 * v * v * tau / 4.0;
    assert!((ballistic.samples()[0] - expected).abs() < 1e-12 * expected);
}

#[test]
fn bad_settings_are_named() {
    for (i, w, a) in [
        (0, 4, vec![0]),
        (1, 3, vec![0]),
        (1, 0, vec![0]),
        (1, 4, vec![3]),
    ] {
        assert!(CentreDiffusion::<D3>::new(i, w, &a).is_err());
    }
    assert!(CentreDiffusion::<D3>::new(1, 4, &[1, 1]).is_err());
    assert!(CentreDiffusion::<D3>::new(1, 4, &[]).is_err());
}

// ---------------------------------------------------------------- stress autocorrelation and oscillatory shear

#[test]
fn a_constant_stress_gives_its_exact_integral() {
    // a constant stress s gives C = s^2 at every lag, so eta(t_cut) = V / kBT s^2 t_cut
    let b = Periodic::<D2>::cube(5.0).unwrap();
    let mut acf =
        StressAutocorrelation::new(&b, 0.01, 50, 200, StressComponents::OffDiagonal).unwrap();
    let s = 0.3;
    let p = [[1.0, s, 0.0], [s, 1.0, 0.0], [0.0, 0.0, 0.0]];
    for _ in 0..1000 {
        acf.push(&p).unwrap();
    }
    assert_eq!(acf.n_blocks(), 5);
    let eta = acf.viscosity(2.0, 0.5).unwrap();
    let want = 25.0 / 2.0 * s * s * 0.5;
    assert!((eta.mean - want).abs() < 1e-12 * want, "{eta}");
    assert!(eta.stderr.unwrap() < 1e-12);
    for (t, c) in acf.autocorrelation() {
        assert!((c - s * s).abs() < 1e-15, "C({t}) = {c}");
    }
}

#[test]
fn traceless_contractions_are_normalised_by_d_minus_1_times_d_plus_2() {
    // a normal stress difference (P_xx - P_yy) / 2 = s in 2D: traceless part diag(s, -s),
    // contraction 2 s^2 over (d - 1)(d + 2) = 4
    let b = Periodic::<D2>::cube(5.0).unwrap();
    let mut acf = StressAutocorrelation::new(&b, 0.1, 3, 10, StressComponents::Traceless).unwrap();
    let s = 0.7;
    let p = [[2.0 + s, 0.0, 0.0], [0.0, 2.0 - s, 0.0], [0.0, 0.0, 0.0]];
    for _ in 0..20 {
        acf.push(&p).unwrap();
    }
    for (_, c) in acf.autocorrelation() {
        assert!((c - 0.5 * s * s).abs() < 1e-14, "{c}");
    }
    // in 3D, a pure xy stress s: contraction 2 s^2 over (d - 1)(d + 2) = 10
    let b3 = Periodic::<D3>::cube(5.0).unwrap();
    let mut acf3 =
        StressAutocorrelation::new(&b3, 0.1, 3, 10, StressComponents::Traceless).unwrap();
    let p3 = [[0.0, s, 0.0], [s, 0.0, 0.0], [0.0, 0.0, 0.0]];
    for _ in 0..10 {
        acf3.push(&p3).unwrap();
    }
    assert!((acf3.autocorrelation()[0].1 - 0.2 * s * s).abs() < 1e-14);
}

#[test]
fn an_uncorrelated_signal_integrates_to_its_first_half_bin() {
    // alternating +-s: C(0) = s^2, C(k) = (-1)^k s^2; the trapezoid over two lags is
    // (s^2 - s^2) / 2 = 0 and over one lag 0 too; over zero lags 0
    let b = Periodic::<D2>::cube(4.0).unwrap();
    let mut acf =
        StressAutocorrelation::new(&b, 1.0, 4, 40, StressComponents::OffDiagonal).unwrap();
    let s = 2.0;
    for i in 0..400 {
        let x = if i % 2 == 0 { s } else { -s };
        acf.push(&[[0.0, x, 0.0], [x, 0.0, 0.0], [0.0; 3]]).unwrap();
    }
    let curve = acf.running_integral(1.0).unwrap();
    // V / kBT * interval * trapezoid: 0, 16 (s^2 - s^2)/2 = 0, ...
    for (t, e) in &curve {
        assert!(e.mean.abs() < 1e-9, "eta({t}) = {e}");
    }
    assert_eq!(curve.len(), 5);
}

#[test]
fn bad_parameters_are_named() {
    let b = Periodic::<D2>::cube(5.0).unwrap();
    let name = |r: Result<StressAutocorrelation<D2>>| match r {
        Err(DpdError::InvalidParameter { name, .. }) => name,
        other => panic!("{other:?}"),
    };
    let c = StressComponents::Traceless;
    assert_eq!(
        name(StressAutocorrelation::new(&b, 0.0, 10, 100, c)),
        "interval"
    );
    assert_eq!(
        name(StressAutocorrelation::new(&b, 0.1, 0, 100, c)),
        "max_lag"
    );
    assert_eq!(
        name(StressAutocorrelation::new(
            &b,
            0.1,
            MAX_LAGS + 1,
            usize::MAX,
            c
        )),
        "max_lag"
    );
    assert_eq!(
        name(StressAutocorrelation::new(&b, 0.1, 10, 10, c)),
        "block_samples"
    );
    let mut a = StressAutocorrelation::new(&b, 0.1, 10, 11, c).unwrap();
    assert!(a.push(&[[f64::NAN; 3]; 3]).is_err());
    assert!(a.is_empty());
    assert!(a.viscosity(1.0, 1.5).is_err());
    assert!(a.viscosity(0.0, 0.5).is_err());
    // no finished block: an estimate without samples, which says so
    assert_eq!(a.viscosity(1.0, 0.5).unwrap().stderr, None);
    assert!(OscillatoryShear::new(0.0, 1.0, 1).is_err());
    assert!(OscillatoryShear::new(0.1, -1.0, 1).is_err());
    assert!(OscillatoryShear::new(0.1, 1.0, 0).is_err());
    let mut o = OscillatoryShear::new(0.1, 1.0, 1).unwrap();
    assert!(o.push(f64::NAN, 1.0).is_err());
    o.push(5.0, 1.0).unwrap();
    assert!(o.push(4.0, 1.0).is_err());
}

#[test]
fn the_oscillatory_fit_recovers_known_moduli() {
    // sigma = c + gamma_0 (G' sin + G'' cos), sampled every 0.05 over 10 periods
    let (g0, w, gs, gl, c) = (0.4, 0.7, 1.3, 2.1, -0.8);
    let mut o = OscillatoryShear::new(g0, w, 2).unwrap();
    let dt = 0.05;
    let period = std::f64::consts::TAU / w;
    let n = (10.0 * period / dt) as usize + 2;
    for i in 0..n {
        let t = 3.0 + i as f64 * dt;
        let sigma = c + g0 * (gs * (w * t).sin() + gl * (w * t).cos());
        o.push(t, -sigma).unwrap();
    }
    assert_eq!(o.n_blocks(), 5);
    let (s, l) = (o.storage_modulus(), o.loss_modulus());
    assert!(
        (s.mean - gs).abs() < 1e-9 && s.stderr.unwrap() < 1e-9,
        "{s}"
    );
    assert!(
        (l.mean - gl).abs() < 1e-9 && l.stderr.unwrap() < 1e-9,
        "{l}"
    );
    assert!((o.dynamic_viscosity().mean - gl / w).abs() < 1e-9);
}
