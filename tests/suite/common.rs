//! Scenes shared by the tests.
#![allow(dead_code)]

use dpd_core::forces::pair_loop::brute_force;
use dpd_core::forces::{Interactions, PairContext, PairKernel, Pass};
use dpd_core::noise::PairNoise;
use dpd_core::prelude::*;

/// The paper's full DPD force (s = 1/2) at kBT = `kbt`.
pub type PaperForce = Dpd<WeightSHalf, OneSpecies, Conservative, Dissipative, RandomTerm>;
/// The standard s = 2 force.
pub type StandardForce = Dpd<WeightS2, OneSpecies, Conservative, Dissipative, RandomTerm>;
/// Conservative only.
pub type ConservativeForce = Dpd<WeightS2, OneSpecies, Conservative, Off, Off>;

pub fn paper_force(kbt: f64) -> PaperForce {
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, kbt).expect("coefficients");
    Dpd::new(WeightSHalf, OneSpecies(c), 1.0).expect("force")
}

pub fn standard_force(a: f64) -> StandardForce {
    let c = PairCoefficients::from_sigma_kbt(a, 3.0, 1.0).expect("coefficients");
    Dpd::new(WeightS2, OneSpecies(c), 1.0).expect("force")
}

pub fn conservative_force(a: f64) -> ConservativeForce {
    let c = PairCoefficients {
        a,
        gamma: 0.0,
        sigma: 0.0,
    };
    Dpd::new(WeightS2, OneSpecies(c), 1.0).expect("force")
}

/// A fluid of density `density` in a cube of side `l`.
pub fn fluid<D: Dim>(l: f64, density: f64, kbt: f64, seed: u64) -> (Periodic<D>, Particles<D>) {
    let b = Periodic::<D>::cube(l).expect("box");
    let n = (density * l.powi(D::D as i32)).round() as usize;
    let p = Particles::random_fluid(&b, n, kbt, 1.0, seed).expect("particles");
    (b, p)
}

/// Positions by particle id (storage order changes at every neighbour-list build).
pub fn by_id<D: Dim>(p: &Particles<D>, values: &[D::Vector]) -> Vec<D::Vector> {
    let mut out = vec![D::Vector::ZERO; p.len()];
    for (k, &id) in p.ids().iter().enumerate() {
        out[id as usize] = values[k];
    }
    out
}

/// `sum_i |x_i|`, the scale against which round-off in a sum of `x_i` is judged.
pub fn abs_sum<V: Vector>(xs: &[V]) -> f64 {
    xs.iter().map(|x| x.length_squared().sqrt()).sum()
}

/// Add particles just inside every face, edge and corner of the box: coordinates chosen from
/// {eps, L/2, L - eps} on every axis (not all L/2), so every kind of boundary crossing occurs.
pub fn add_boundary_particles<D: Dim>(p: &mut Particles<D>, l: f64) {
    let eps = 1e-9;
    let choices = [eps, 0.5 * l, l - eps, 0.37, l - 0.41];
    let n = choices.len().pow(D::D as u32);
    for k in 0..n {
        let mut rest = k;
        let r = D::Vector::from_fn(|_| {
            let c = choices[rest % choices.len()];
            rest /= choices.len();
            c
        });
        let v = D::Vector::from_fn(|a| ((k * 7 + a * 3) % 5) as f64 - 2.0);
        p.push(r, v, 1.0, 0).expect("push");
    }
}

/// Forces, virial and energy from the Verlet list of `skin` equal the brute-force O(N^2) ones to
/// 1e-12 relative, and the pair forces cancel to round-off, for particles `p` in box `b`.
pub fn check_list_against_brute_force<D: Dim, B: Boundary<D> + Into<SimBox<D>>, F: PairForce<D>>(
    force: F,
    b: &B,
    mut p: Particles<D>,
    skin: f64,
    label: &str,
) {
    let sim_box: SimBox<D> = b.clone().into();
    let kernel: Box<dyn PairKernel<D>> = Box::new(force.clone());
    let mut inter = Interactions::new(kernel, &sim_box, skin).expect("interactions");
    inter.refresh(&mut p, &sim_box, 0).expect("list");
    let ctx = PairContext::new(PairNoise::new(5), 3, 0.01);
    inter
        .compute(&mut p, None, &sim_box, &ctx, Pass::All, true)
        .expect("compute");
    let (reference, measure) = brute_force(&p, None, b, &force, &ctx).expect("brute force");
    let scale = reference
        .iter()
        .map(|f| f.length_squared().sqrt())
        .fold(0.0, f64::max);
    assert!(scale > 1.0, "{label}: forces should not vanish");
    for (k, (f, g)) in p.forces().iter().zip(&reference).enumerate() {
        let err = (*f - *g).length_squared().sqrt();
        assert!(
            err <= 1e-12 * scale,
            "{label}, particle {k}: list {f} vs brute {g}"
        );
    }
    for a in 0..D::D {
        for c in 0..D::D {
            let (x, y) = (inter.measure().virial[a][c], measure.virial[a][c]);
            let tol = 1e-12 * measure.virial[a][a].abs().max(1.0);
            assert!((x - y).abs() <= tol, "{label}: virial {a}{c} {x} vs {y}");
        }
    }
    assert!((inter.measure().energy - measure.energy).abs() <= 1e-12 * measure.energy.abs());
    // Newton's third law: the pair forces cancel to round-off
    let total = p.forces().iter().fold(D::Vector::ZERO, |s, &f| s + f);
    assert!(
        total.length_squared().sqrt() <= 1e-13 * abs_sum(p.forces()),
        "{label}"
    );
}

/// Samples the kinetic temperature every 10 steps.
#[derive(Debug, Default)]
pub struct Thermometer(pub BlockAverage);

impl<D: Dim> Operation<D> for Thermometer {
    fn trigger(&self) -> Trigger {
        Trigger::every(10)
    }
    fn needs_virial(&self) -> bool {
        false
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> dpd_core::Result<dpd_core::simulation::Flow> {
        self.0.push(kinetic_temperature(s.particles, s.boundary));
        Ok(dpd_core::simulation::Flow::Continue)
    }
}
