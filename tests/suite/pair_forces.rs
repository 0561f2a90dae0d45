//! Forces from the Verlet list equal brute-force O(N^2) forces, in 2D and 3D, with particles on
//! every face and corner of the box; pair forces sum to zero; the result does not depend on
//! storage order.

use crate::common::*;
use dpd_core::forces::pair_loop::brute_force;
use dpd_core::forces::{Interactions, PairContext, PairForce};
use dpd_core::noise::PairNoise;
use dpd_core::prelude::*;
use glam::DVec2;

fn compare<D: Dim, F: PairForce<D>>(force: F, l: f64, density: f64, skin: f64) {
    let (b, mut p) = fluid::<D>(l, density, 1.0, 11);
    add_boundary_particles(&mut p, l);
    check_list_against_brute_force(force, &b, p, skin, &format!("box {l}, skin {skin}"));
}

#[test]
fn list_equals_brute_force_2d() {
    compare::<D2, _>(paper_force(1.0), 7.0, 4.0, 0.3);
    compare::<D2, _>(standard_force(25.0), 7.0, 4.0, 0.0);
}

#[test]
fn list_equals_brute_force_3d() {
    compare::<D3, _>(standard_force(25.0), 5.0, 3.0, 0.3);
    compare::<D3, _>(paper_force(0.5), 5.0, 3.0, 0.7);
}

#[test]
fn list_equals_brute_force_with_two_cells_per_axis() {
    // 2.7 / 1.3 = 2 cells per axis: the stencil must not count a neighbour cell twice
    compare::<D2, _>(standard_force(25.0), 2.7, 4.0, 0.3);
    compare::<D3, _>(standard_force(25.0), 2.7, 3.0, 0.3);
}

#[test]
fn forces_do_not_depend_on_storage_order() {
    let (b, p) = fluid::<D2>(6.0, 4.0, 1.0, 2);
    let force = paper_force(1.0);
    let ctx = PairContext {
        noise: PairNoise::new(9).at_step(17),
        inv_sqrt_dt: 10.0,
    };
    let (f1, _) = brute_force(&p, None, &b, &force, &ctx).expect("brute force");
    let mut q = p.clone();
    let sim_box = SimBox::from(b);
    let mut inter = Interactions::new(Box::new(force), &sim_box, 0.3).expect("interactions");
    inter.refresh(&mut q, &sim_box, 0).expect("list"); // reorders q by cell
    assert_ne!(
        q.ids(),
        p.ids(),
        "the build should have reordered the particles"
    );
    let (f2, _) = brute_force(&q, None, &b, &force, &ctx).expect("brute force");
    let (f1, f2) = (by_id(&p, &f1), by_id(&q, &f2));
    let scale = f1.iter().map(|f| f.length()).fold(0.0, f64::max);
    for (a, c) in f1.iter().zip(&f2) {
        assert!((*a - *c).length() <= 1e-12 * scale);
    }
}

#[test]
fn shardlow_pair_update_is_the_exact_friction_flow() {
    // two particles, friction only (kBT = 0, so sigma = 0): the velocity difference along the
    // pair decays by exp(-gamma w_D (1/m_i + 1/m_j) dt), the transverse part is untouched and
    // the momentum is conserved exactly
    let b = SimBox::from(Periodic::<D2>::cube(5.0).expect("box"));
    let mut p = Particles::<D2>::new();
    p.push(DVec2::new(1.0, 1.0), DVec2::new(0.7, -0.2), 1.0, 0)
        .expect("i");
    p.push(DVec2::new(1.6, 1.0), DVec2::new(-0.3, 0.5), 2.0, 0)
        .expect("j");
    let c = PairCoefficients::from_gamma_kbt(0.0, 4.5, 0.0).expect("coefficients");
    let force = Dpd::<WeightSHalf, OneSpecies, Off, Dissipative, RandomTerm>::new(
        WeightSHalf,
        OneSpecies(c),
        1.0,
    )
    .expect("force");
    let mut inter = Interactions::new(Box::new(force), &b, 0.3).expect("list");
    inter.refresh(&mut p, &b, 0).expect("refresh");
    let ctx = PairContext::new(PairNoise::new(1), 0, 0.01);
    let momentum = |p: &Particles<D2>| {
        p.velocities()
            .iter()
            .zip(p.masses())
            .fold(DVec2::ZERO, |s, (&v, &m)| s + v * m)
    };
    let p0 = momentum(&p);
    let dt = 0.05;
    inter.sweep(&mut p, &b, &ctx, dt, false).expect("sweep");
    let v = by_id(&p, p.velocities());
    let dv = v[0] - v[1];
    // along the pair (x): 0.7 - (-0.3) = 1 at the start; across (y): -0.2 - 0.5 = -0.7
    let w_d = (1.0f64 - 0.6).sqrt(); // w_D = (1 - r/r_c)^s (eq. 12), s = 1/2, r = 0.6
    let kappa = 4.5 * w_d * (1.0 / 1.0 + 1.0 / 2.0);
    assert!((dv.x - (-kappa * dt).exp()).abs() < 1e-14, "{dv}");
    assert!((dv.y - (-0.7)).abs() < 1e-15, "{dv}");
    assert!((momentum(&p) - p0).length() < 1e-15);
}
