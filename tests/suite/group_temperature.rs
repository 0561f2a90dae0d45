//! Group temperatures without the `1/N` bias (`kinetic_temperature_of`, `_where`): with the
//! total momentum fixed a particle carries `kBT (1 - m_i / M)` per component, so a group's
//! temperature divides by its share `d (N_S - M_S / M)` of the degrees of freedom, not `d N_S`.
//!
//! Two kinds of check, 50 block means each, 3 standard errors, every compared quantity's
//! standard error asserted to be at most 0.05 % of kBT so that the bias of the old divisor
//! (`-1/N = -0.25 %` at `N = 400`) is at least 5 of them:
//!
//! - the exact canonical ensemble with the momentum constraint (independent Maxwell-Boltzmann
//!   velocities; the estimator removes the centre-of-mass velocity): every group reads kBT,
//!   with equal or unequal masses, and the old divisor reads `kBT (1 - 1/N)`;
//! - the paper's fluid under velocity Verlet at dt = 0.01: every group reads the domain's
//!   temperature (the paired difference of the same states), and the old divisor reads below
//!   it. The comparison is with the domain, not with kBT, because the integrator itself runs
//!   warm at this dt (the domain reads 1.0012 +- 0.0004 here, 3 standard errors high; 1.0006 +-
//!   0.0002 at dt = 0.005; `tests/suite/temperature.rs` bounds it), and in a fluid of identical
//!   particles every group shares that bias.

use crate::common::*;
use dpd_core::observe::kinetic_temperature_of;
use dpd_core::prelude::*;
use dpd_core::simulation::Flow;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const N: usize = 400;
const BLOCKS: usize = 50;
/// Largest standard error (relative to kBT = 1) for which the checks have teeth.
const MAX_STDERR: f64 = 0.0005;

/// A fixed random half of the ids `0..n`, as a membership table by id.
fn random_half(n: usize, seed: u64) -> Vec<bool> {
    let mut ids: Vec<usize> = (0..n).collect();
    ids.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
    let mut half = vec![false; n];
    for &i in &ids[..n / 2] {
        half[i] = true;
    }
    half
}

/// The domain temperature computed here from the velocities, independently of the library:
/// `sum_i m_i |u_i|^2 / (d (N - 1))` with the same peculiar velocities as [`old_estimator`].
fn domain_by_hand<D: Dim, B: Boundary<D>>(p: &Particles<D>, b: &B) -> f64 {
    let n = p.len() as f64;
    old_estimator(p, b, |_| true) * n / (n - 1.0)
}

/// The old estimator, `sum_{i in S} m_i |u_i|^2 / (d N_S)`, with the same peculiar velocities
/// (streaming profile and whole-system centre-of-mass velocity removed), computed here from the
/// velocities.
fn old_estimator<D: Dim, B: Boundary<D>>(
    p: &Particles<D>,
    b: &B,
    in_group: impl Fn(usize) -> bool,
) -> f64 {
    let rel = |k: usize| p.velocities()[k] - b.streaming_velocity(p.positions()[k]);
    let m_total: f64 = p.masses().iter().sum();
    let mut mean = D::Vector::ZERO;
    for k in 0..p.len() {
        mean += rel(k) * p.masses()[k];
    }
    mean = mean / m_total;
    let (mut twice_ke, mut n) = (0.0, 0usize);
    for k in (0..p.len()).filter(|&k| in_group(k)) {
        twice_ke += p.masses()[k] * (rel(k) - mean).length_squared();
        n += 1;
    }
    twice_ke / (D::D as f64 * n as f64)
}

fn gaussian(rng: &mut Xoshiro256PlusPlus) -> f64 {
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `|mean - target| < 3 SE`, with the standard error small enough to mean something.
fn reads(label: &str, e: Estimate, target: f64, max_stderr: f64) {
    let se = e.stderr.expect("blocks");
    let z = (e.mean - target) / se;
    eprintln!("{label}: {e} (z = {z:+.2} against {target})");
    assert!(se <= max_stderr, "{label}: standard error of {e} too large");
    assert!(z.abs() < 3.0, "{label}: {e}, expected {target}");
}

/// `mean < target - 3 SE`: the old estimator is measurably biased low.
fn reads_low(label: &str, e: Estimate, target: f64, max_stderr: f64) {
    let se = e.stderr.expect("blocks");
    let z = (e.mean - target) / se;
    eprintln!("{label}: {e} (z = {z:+.2} against {target})");
    assert!(se <= max_stderr, "{label}: standard error of {e} too large");
    assert!(
        z < -3.0,
        "{label}: {e} should lie more than 3 SE below {target}"
    );
}

/// Exact canonical velocities with the momentum fixed, N = 400 of mass 1 (species 0 "solvent"
/// 300, species 1 100, the labels at random positions): the domain, a random half by id, the
/// solvent and the other species read kBT; the old divisor on the half reads `kBT (1 - 1/N)`.
#[test]
fn exact_ensemble_any_group_reads_kbt() {
    let kbt = 1.5;
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::new();
    p.add_random_fluid(&b, 300, kbt, 1.0, 0, 1)
        .expect("solvent");
    p.add_random_fluid(&b, 100, kbt, 1.0, 1, 2)
        .expect("species 1");
    let half = random_half(N, 3);
    let in_half = |p: &Particles<D2>, k: usize| half[p.ids()[k] as usize];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut r: [BlockAverage; 5] = Default::default();
    for _ in 0..40_000 {
        // no drift removed here: the estimators subtract the centre-of-mass velocity, and
        // `v_i - V` is distributed as the velocities conditioned on zero total momentum
        for v in p.velocities_mut() {
            *v = glam::DVec2::new(gaussian(&mut rng), gaussian(&mut rng)) * kbt.sqrt();
        }
        let domain = kinetic_temperature(&p, &b);
        let by_hand = domain_by_hand(&p, &b);
        assert!(
            (domain / by_hand - 1.0).abs() < 1e-12,
            "{domain} vs {by_hand}"
        );
        r[0].push(domain);
        r[1].push(kinetic_temperature_of(&p, &b, |k| in_half(&p, k)));
        r[2].push(kinetic_temperature_where(&p, &b, |sp| sp == 0));
        r[3].push(kinetic_temperature_where(&p, &b, |sp| sp == 1));
        r[4].push(old_estimator(&p, &b, |k| in_half(&p, k)));
    }
    let e = r.map(|x| x.estimate(BLOCKS));
    reads("domain", e[0], kbt, MAX_STDERR * kbt);
    reads("random half", e[1], kbt, MAX_STDERR * kbt);
    reads("solvent (300)", e[2], kbt, MAX_STDERR * kbt);
    // 100 particles: a wider error bar, still a check of the share 100 (1 - 1/N)
    reads("species 1 (100)", e[3], kbt, 2.0 * MAX_STDERR * kbt);
    reads_low("random half, divisor d N_S", e[4], kbt, MAX_STDERR * kbt);
    let expected_old = kbt * (1.0 - 1.0 / N as f64);
    reads(
        "random half, divisor d N_S",
        e[4],
        expected_old,
        MAX_STDERR * kbt,
    );
}

/// Unequal masses: 36 particles of mass 1 and 4 of mass 25 (a heavy group holding 100 / 136
/// of the mass). Each group reads kBT with the mass-weighted share `N_S - M_S / M`; the
/// equal-mass rule `N_S - N_S / N` would read the heavy group 16 % low.
#[test]
fn exact_ensemble_mass_weighted_shares() {
    let kbt = 1.0;
    let b = Periodic::<D2>::cube(4.0).expect("box");
    let mut p = Particles::new();
    p.add_random_fluid(&b, 36, kbt, 1.0, 0, 5).expect("light");
    p.add_random_fluid(&b, 4, kbt, 25.0, 1, 6).expect("heavy");
    let n = p.len() as f64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut r: [BlockAverage; 4] = Default::default();
    for _ in 0..40_000 {
        let masses = p.masses().to_vec();
        for (v, m) in p.velocities_mut().iter_mut().zip(masses) {
            *v = glam::DVec2::new(gaussian(&mut rng), gaussian(&mut rng)) * (kbt / m).sqrt();
        }
        r[0].push(kinetic_temperature(&p, &b));
        r[1].push(kinetic_temperature_where(&p, &b, |sp| sp == 0));
        let heavy = kinetic_temperature_where(&p, &b, |sp| sp == 1);
        r[2].push(heavy);
        // the same sums over the equal-mass share `4 (1 - 1/N)` instead of `4 - 100 / 136`
        r[3].push(heavy * (4.0 - 100.0 / 136.0) / (4.0 * (1.0 - 1.0 / n)));
    }
    let e = r.map(|x| x.estimate(BLOCKS));
    reads("domain", e[0], kbt, MAX_STDERR * 2.0);
    reads("light (36 of mass 1)", e[1], kbt, 0.002);
    reads("heavy (4 of mass 25)", e[2], kbt, 0.005);
    reads_low("heavy, equal-mass share", e[3], kbt, 0.005);
}

/// Samples the paper fluid's readings every 10 steps: the domain, a random half by id, the
/// solvent (species 0) and the old divisor on the half, each also as a difference from the
/// domain's reading of the same state.
struct Readings {
    half: Vec<bool>,
    series: [BlockAverage; 4],
    minus_domain: [BlockAverage; 3],
}

impl Operation<D2> for Readings {
    fn trigger(&self) -> Trigger {
        Trigger::every(10)
    }
    fn needs_virial(&self) -> bool {
        false
    }
    fn act(&mut self, s: &Snapshot<'_, D2>) -> dpd_core::Result<Flow> {
        let (p, b) = (s.particles, s.boundary);
        let in_half = |k: usize| self.half[p.ids()[k] as usize];
        let domain = kinetic_temperature(p, b);
        let by_hand = domain_by_hand(p, b);
        assert!(
            (domain / by_hand - 1.0).abs() < 1e-12,
            "{domain} vs {by_hand}"
        );
        let x = [
            domain,
            kinetic_temperature_of(p, b, in_half),
            kinetic_temperature_where(p, b, |sp| sp == 0),
            old_estimator(p, b, in_half),
        ];
        for (k, &t) in x.iter().enumerate() {
            self.series[k].push(t);
            if k > 0 {
                self.minus_domain[k - 1].push(t - domain);
            }
        }
        Ok(Flow::Continue)
    }
}

/// The paper's 2D fluid (box 10 x 10, N = 400, a = 18.75, sigma = 3, kBT = 1, s = 1/2),
/// velocity Verlet at dt = 0.01, 3,000 time units; 100 of the particles carry species 1 (the
/// force does not tell species apart), so the "solvent" is 300 of them.
#[test]
fn paper_fluid_groups_read_the_domain_temperature() {
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let mut p = Particles::new();
    p.add_random_fluid(&b, 300, 1.0, 1.0, 0, 31)
        .expect("solvent");
    p.add_random_fluid(&b, 100, 1.0, 1.0, 1, 32)
        .expect("species 1");
    p.remove_drift();
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .integrator(GrootWarren::new(0.5).expect("lambda"))
        .dt(0.01)
        .seed(34)
        .build()
        .expect("sim");
    sim.run(1000).expect("equilibrate");
    let readings = sim.add(Readings {
        half: random_half(N, 33),
        series: Default::default(),
        minus_domain: Default::default(),
    });
    sim.run(300_000).expect("run");
    let r = sim.operation(&readings).expect("readings");
    let e = r.series.each_ref().map(|x| x.estimate(BLOCKS));
    let d = r.minus_domain.each_ref().map(|x| x.estimate(BLOCKS));
    // the readings themselves, for the record (the integrator's bias is in all of them)
    for (label, x) in [
        "domain",
        "random half",
        "solvent",
        "random half, divisor d N_S",
    ]
    .iter()
    .zip(e)
    {
        eprintln!("{label}: {x}");
    }
    reads("random half - domain", d[0], 0.0, MAX_STDERR);
    reads("solvent - domain", d[1], 0.0, MAX_STDERR);
    reads_low("random half, divisor d N_S - domain", d[2], 0.0, MAX_STDERR);
}
