//! Statistics of the counter-based pair noise.
//!
//! Bounds are five standard errors of the estimated quantity, so a correct generator fails
//! with probability below 1e-6 per assertion while a biased or correlated one (a stuck bit, a
//! missing key component) fails by far. Beside the statistics: the noise is symmetric in the
//! pair and bounded by `sqrt 3` (a uniform variable of unit variance).

use dpd_core::noise::PairNoise;

const N: usize = 1_000_000;

/// Draws over 1000 x 1000 id pairs at one step.
fn draws(step: u64, f: impl Fn(u32, u32) -> (u32, u32)) -> Vec<f64> {
    let s = PairNoise::new(2024).at_step(step);
    (0..N as u32)
        .map(|k| {
            let (i, j) = f(k / 1000, k % 1000 + 1000);
            s.theta(i, j)
        })
        .collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let cov: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    cov / (vx * vy).sqrt()
}

#[test]
fn mean_zero_variance_one() {
    let x = draws(0, |i, j| (i, j));
    let m = mean(&x);
    let var = x.iter().map(|t| t * t).sum::<f64>() / N as f64 - m * m;
    // uniform on [-sqrt 3, sqrt 3): var(theta) = 1, var(theta^2) = 9/5 - 1 = 0.8
    let se_mean = (1.0 / N as f64).sqrt();
    let se_var = (0.8 / N as f64).sqrt();
    assert!(m.abs() < 5.0 * se_mean, "mean {m}");
    assert!((var - 1.0).abs() < 5.0 * se_var, "variance {var}");
    // the distribution fills its support evenly: each tenth of it holds 10 %
    let mut hist = [0usize; 10];
    for t in &x {
        let b = ((t / 3f64.sqrt() + 1.0) * 5.0) as usize;
        hist[b.min(9)] += 1;
    }
    let p = 0.1;
    let se = (p * (1.0 - p) / N as f64).sqrt();
    for (b, &h) in hist.iter().enumerate() {
        assert!((h as f64 / N as f64 - p).abs() < 5.0 * se, "bin {b}: {h}");
    }
}

#[test]
fn symmetric_in_the_pair() {
    let a = draws(3, |i, j| (i, j));
    let b = draws(3, |i, j| (j, i));
    assert_eq!(a, b);
}

#[test]
fn no_correlation_between_steps_or_neighbouring_pairs() {
    let bound = 5.0 / (N as f64).sqrt();
    let base = draws(10, |i, j| (i, j));
    let next_step = draws(11, |i, j| (i, j));
    let next_j = draws(10, |i, j| (i, j + 1));
    let next_i = draws(10, |i, j| (i + 1, j));
    let other_seed: Vec<f64> = {
        let s = PairNoise::new(2025).at_step(10);
        (0..N as u32)
            .map(|k| s.theta(k / 1000, k % 1000 + 1000))
            .collect()
    };
    for (name, y) in [
        ("consecutive steps", &next_step),
        ("neighbouring j", &next_j),
        ("neighbouring i", &next_i),
        ("neighbouring seeds", &other_seed),
    ] {
        let c = correlation(&base, y);
        assert!(c.abs() < bound, "{name}: correlation {c}");
    }
    // squares too: a generator can be uncorrelated yet have dependent magnitudes
    let sq = |x: &[f64]| x.iter().map(|t| t * t).collect::<Vec<_>>();
    let c = correlation(&sq(&base), &sq(&next_step));
    assert!(c.abs() < bound, "squares over consecutive steps: {c}");
}

#[test]
fn symmetric_and_bounded() {
    let s = PairNoise::new(7).at_step(3);
    for i in 0..100u32 {
        for j in 0..100u32 {
            let t = s.theta(i, j);
            assert_eq!(t, s.theta(j, i));
            assert!(t.abs() <= 3f64.sqrt());
        }
    }
}
