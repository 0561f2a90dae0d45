//! The mathematics under the rigid bodies: the best rigid fit leaves a base in balance and
//! recovers a rigid placement exactly; the rotor conserves what free rotation conserves, is
//! second order and time-reversible, solves Euler's equations with the correct sign (the
//! intermediate-axis instability shows, the largest axis is stable), and handles torques; the
//! rotor's constructor takes lab-frame input and names bad values; the rotations of each
//! dimension (2D as the z parts of 3D, inverses, the lab-frame convention of `rotate_by`, tiny
//! angles, the exact sub-flow about one principal axis); the Jacobi eigen-solver of the inertia
//! tensors and of Horn's fitting matrix.

use dpd_core::DpdError;
use dpd_core::bodies::{
    RigidDim, Rotor, SiteLayout, SymmetricEigen, best_rigid_fit, symmetric_eigen,
};
use dpd_core::geometry::{D2, D3};
use glam::{DQuat, DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn v3(rng: &mut Xoshiro256PlusPlus, scale: f64) -> DVec3 {
    DVec3::new(
        rng.gen_range(-scale..scale),
        rng.gen_range(-scale..scale),
        rng.gen_range(-scale..scale),
    )
}

/// A uniformly random rotation (Shoemake).
fn random_quat(rng: &mut Xoshiro256PlusPlus) -> DQuat {
    let (u1, u2, u3): (f64, f64, f64) = (rng.r#gen(), rng.r#gen(), rng.r#gen());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let tau = std::f64::consts::TAU;
    DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
}

// ---------------------------------------------------------------- best rigid fit

/// Net spring force and torque about `R` on the fitted base, springs `F_i = -H (r_i - R - Q b_i)`
/// with stiffness `H w_i`.
fn residual_force_torque<D: RigidDim>(
    offsets: &[dpd_core::geometry::Vect<D>],
    positions: &[dpd_core::geometry::Vect<D>],
    weights: &[f64],
    h: f64,
) -> (dpd_core::geometry::Vect<D>, D::AngularVelocity) {
    let fit = best_rigid_fit::<D>(offsets, positions, weights).unwrap();
    let mut force = dpd_core::geometry::Vect::<D>::default();
    let mut torque = D::AngularVelocity::default();
    for ((&b, &r), &w) in offsets.iter().zip(positions).zip(weights) {
        let f = (r - fit.place(b)) * (-h * w);
        force += f;
        torque += D::torque(r - fit.centre, f);
    }
    (force, torque)
}

#[test]
fn fit_2d_leaves_residual_springs_without_net_force_or_torque() {
    let mut rng = rng(20);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for trial in 0..200 {
        let layout = if trial % 2 == 0 {
            SiteLayout::<D2>::square(0.25).unwrap()
        } else {
            let n = rng.gen_range(2..8);
            let offs = (0..n)
                .map(|_| DVec2::new(rng.gen_range(-0.5..0.5), rng.gen_range(-0.5..0.5)))
                .collect();
            SiteLayout::<D2>::from_offsets(offs).unwrap()
        };
        let q = DVec2::from_angle(rng.gen_range(-4.0..4.0));
        let centre = DVec2::new(rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0));
        let positions: Vec<DVec2> = layout
            .offsets()
            .iter()
            .map(|&b| {
                centre
                    + q.rotate(b)
                    + DVec2::new(rng.gen_range(-0.05..0.05), rng.gen_range(-0.05..0.05))
            })
            .collect();
        let w = vec![1.0; layout.len()];
        let (f, t) = residual_force_torque::<D2>(layout.offsets(), &positions, &w, 1.0);
        worst = (worst.0.max(f.length()), worst.1.max(t.abs()));
    }
    eprintln!(
        "2D fit: max |sum F| = {:.2e}, max |sum T| = {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
}

#[test]
fn fit_3d_leaves_residual_springs_without_net_force_or_torque() {
    let mut rng = rng(21);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for trial in 0..200 {
        let layout = match trial % 4 {
            0 => SiteLayout::<D3>::tetrahedron(0.3).unwrap(),
            1 => SiteLayout::<D3>::icosahedron(0.4).unwrap(),
            _ => {
                let n = rng.gen_range(2..9);
                SiteLayout::<D3>::from_offsets((0..n).map(|_| v3(&mut rng, 0.5)).collect()).unwrap()
            }
        };
        let q = random_quat(&mut rng);
        let centre = v3(&mut rng, 5.0) + DVec3::splat(5.0);
        let positions: Vec<DVec3> = layout
            .offsets()
            .iter()
            .map(|&b| centre + q * b + v3(&mut rng, 0.05))
            .collect();
        let w = vec![1.0; layout.len()];
        let (f, t) = residual_force_torque::<D3>(layout.offsets(), &positions, &w, 1.0);
        worst = (worst.0.max(f.length()), worst.1.max(t.length()));
    }
    eprintln!(
        "3D fit: max |sum F| = {:.2e}, max |sum T| = {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
}

#[test]
fn weighted_fit_balances_springs_of_stiffness_proportional_to_the_weights() {
    // unequal weights: sum w d = 0 and sum w (r - R) x d = 0; equal-H springs would not balance
    let mut rng = rng(22);
    for _ in 0..50 {
        let offs: Vec<DVec3> = (0..5).map(|_| v3(&mut rng, 0.5)).collect();
        let w: Vec<f64> = (0..5).map(|_| rng.gen_range(0.5..3.0)).collect();
        let q = random_quat(&mut rng);
        let pos: Vec<DVec3> = offs
            .iter()
            .map(|&b| DVec3::new(2.0, 3.0, 4.0) + q * b + v3(&mut rng, 0.1))
            .collect();
        let (f, t) = residual_force_torque::<D3>(&offs, &pos, &w, 1.0);
        assert!(f.length() < 1e-12 && t.length() < 1e-12, "{f} {t}");
        let offs2: Vec<DVec2> = offs.iter().map(|b| b.truncate()).collect();
        let pos2: Vec<DVec2> = pos.iter().map(|r| r.truncate()).collect();
        let (f, t) = residual_force_torque::<D2>(&offs2, &pos2, &w, 1.0);
        assert!(f.length() < 1e-12 && t.abs() < 1e-12, "{f} {t}");
    }
}

#[test]
fn fit_is_the_global_minimum_not_just_a_stationary_point() {
    // the fitted placement is never worse than the true one it was perturbed from, nor than
    // small rotations of itself (a wrong eigenvector of Horn's matrix is a saddle or maximum)
    let mut rng = rng(23);
    let cost = |offs: &[DVec3], pos: &[DVec3], c: DVec3, q: DQuat| -> f64 {
        offs.iter()
            .zip(pos)
            .map(|(&b, &r)| (r - c - q * b).length_squared())
            .sum()
    };
    for _ in 0..100 {
        let offs: Vec<DVec3> = (0..6).map(|_| v3(&mut rng, 0.5)).collect();
        let (q, c) = (random_quat(&mut rng), v3(&mut rng, 3.0));
        let pos: Vec<DVec3> = offs
            .iter()
            .map(|&b| c + q * b + v3(&mut rng, 0.2))
            .collect();
        let fit = best_rigid_fit::<D3>(&offs, &pos, &[1.0; 6]).unwrap();
        let best = cost(&offs, &pos, fit.centre, fit.rotation);
        assert!(best <= cost(&offs, &pos, c, q) + 1e-14);
        for _ in 0..10 {
            let dq = DQuat::from_scaled_axis(v3(&mut rng, 0.05));
            assert!(best <= cost(&offs, &pos, fit.centre, dq * fit.rotation) + 1e-14);
        }
    }
}

#[test]
fn rigid_configurations_are_recovered_exactly() {
    let mut rng = rng(24);
    let mut worst: (f64, f64) = (0.0, 0.0);
    let layouts3 = [
        SiteLayout::<D3>::tetrahedron(0.3).unwrap(),
        SiteLayout::<D3>::octahedron(0.3).unwrap(),
        SiteLayout::<D3>::from_offsets((0..7).map(|_| v3(&mut rng, 0.5)).collect()).unwrap(),
    ];
    for layout in &layouts3 {
        for k in 0..300 {
            // include turns near pi, where Horn's quaternion has a small scalar part
            let q = if k % 3 == 0 {
                DQuat::from_axis_angle(
                    v3(&mut rng, 1.0).normalize(),
                    std::f64::consts::PI - 1e-9 * k as f64,
                )
            } else {
                random_quat(&mut rng)
            };
            let c = v3(&mut rng, 10.0);
            let pos: Vec<DVec3> = layout.offsets().iter().map(|&b| c + q * b).collect();
            let fit =
                best_rigid_fit::<D3>(layout.offsets(), &pos, &vec![1.0; layout.len()]).unwrap();
            worst.0 = worst.0.max(D3::angle_between(fit.rotation, q));
            worst.1 = worst.1.max((fit.centre - c).length());
        }
    }
    let square = SiteLayout::<D2>::square(0.25).unwrap();
    for _ in 0..300 {
        let q = DVec2::from_angle(rng.gen_range(-3.2..3.2));
        let c = DVec2::new(rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0));
        let pos: Vec<DVec2> = square.offsets().iter().map(|&b| c + q.rotate(b)).collect();
        let fit = best_rigid_fit::<D2>(square.offsets(), &pos, &[1.0; 4]).unwrap();
        worst.0 = worst.0.max(D2::angle_between(fit.rotation, q));
        worst.1 = worst.1.max((fit.centre - c).length());
    }
    eprintln!(
        "rigid recovery: rotation error {:.2e} rad, centre error {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
}

#[test]
fn degenerate_fits_return_a_minimiser_without_failing() {
    // one site: identity rotation, centre on the particle
    let fit = best_rigid_fit::<D3>(&[DVec3::ZERO], &[DVec3::new(1.0, 2.0, 3.0)], &[1.0]).unwrap();
    assert_eq!(fit.rotation, DQuat::IDENTITY);
    assert_eq!(fit.centre, DVec3::new(1.0, 2.0, 3.0));
    let fit = best_rigid_fit::<D2>(&[DVec2::ZERO], &[DVec2::new(1.0, 2.0)], &[1.0]).unwrap();
    assert_eq!(fit.rotation, DVec2::X);
    // collinear sites: the turn about the line is free, but the sites are placed exactly
    let offs = [
        DVec3::new(-0.2, 0.0, 0.0),
        DVec3::ZERO,
        DVec3::new(0.2, 0.0, 0.0),
    ];
    let q = DQuat::from_scaled_axis(DVec3::new(0.3, 1.2, -0.5));
    let pos: Vec<DVec3> = offs.iter().map(|&b| DVec3::ONE + q * b).collect();
    let fit = best_rigid_fit::<D3>(&offs, &pos, &[1.0; 3]).unwrap();
    for (&b, &r) in offs.iter().zip(&pos) {
        assert!((fit.place(b) - r).length() < 1e-14);
    }
}

#[test]
fn fit_rejects_bad_input_by_name() {
    let b = [DVec2::ZERO, DVec2::X];
    let r = [DVec2::ZERO, DVec2::Y];
    assert!(matches!(
        best_rigid_fit::<D2>(&b, &r[..1], &[1.0, 1.0]),
        Err(DpdError::LengthMismatch {
            name: "positions",
            ..
        })
    ));
    assert!(matches!(
        best_rigid_fit::<D2>(&b, &r, &[1.0]),
        Err(DpdError::LengthMismatch {
            name: "weights",
            ..
        })
    ));
    assert!(matches!(
        best_rigid_fit::<D2>(&[], &[], &[]),
        Err(DpdError::InvalidParameter { name: "sites", .. })
    ));
    assert!(matches!(
        best_rigid_fit::<D2>(&b, &[DVec2::ZERO, DVec2::NAN], &[1.0, 1.0]),
        Err(DpdError::InvalidParameter {
            name: "position",
            ..
        })
    ));
    assert!(matches!(
        best_rigid_fit::<D2>(&b, &r, &[1.0, -2.0]),
        Err(DpdError::InvalidParameter { name: "weight", .. })
    ));
}

// ---------------------------------------------------------------- rotor

const MOMENTS: DVec3 = DVec3::new(1.0, 2.0, 3.0);

/// Largest relative deviation of lab-frame angular momentum and kinetic energy over `n` free
/// steps of `dt`.
fn free_drift(w0: DVec3, q0: DQuat, dt: f64, n: usize) -> (f64, f64) {
    let mut r = Rotor::<D3>::new(MOMENTS, q0, w0).unwrap();
    let (l0, e0) = (r.angular_momentum(), r.kinetic_energy());
    let (mut dl, mut de): (f64, f64) = (0.0, 0.0);
    for _ in 0..n {
        r.step(dt, DVec3::ZERO);
        dl = dl.max((r.angular_momentum() - l0).length() / l0.length());
        de = de.max(((r.kinetic_energy() - e0) / e0).abs());
    }
    (dl, de)
}

#[test]
fn torque_free_asymmetric_body_conserves_angular_momentum_and_energy() {
    // moments 1, 2, 3, spun about a non-principal axis: 10^5 steps of dt = 1e-3 (t = 100,
    // about 16 turns of the fastest component)
    let q0 = DQuat::from_scaled_axis(DVec3::new(0.4, -0.3, 0.9));
    let w0 = DVec3::new(0.6, -0.5, 0.8);
    let (dl, de) = free_drift(w0, q0, 1e-3, 100_000);
    eprintln!("free asymmetric rotor, 1e5 steps: |dL|/|L| = {dl:.2e}, |dE|/E = {de:.2e}");
    assert!(dl < 1e-6, "angular momentum drift {dl}");
    assert!(de < 1e-6, "energy drift {de}");
}

/// Body-frame angular velocity and orientation by classical RK4 on Euler's equations written
/// out independently, `I dw/dt = sign * w x (I w)` (sign = -1 is physics, +1 the paper's typo),
/// `dq/dt = q (0, w) / 2`.
fn rk4_reference(w0: DVec3, q0: DQuat, sign: f64, t: f64, n: usize) -> (DVec3, DQuat) {
    let f = |w: DVec3, q: DQuat| -> (DVec3, DQuat) {
        let dw = sign * w.cross(MOMENTS * w) / MOMENTS;
        let dq = q * DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * 0.5;
        (dw, dq)
    };
    let h = t / n as f64;
    let (mut w, mut q) = (w0, q0);
    for _ in 0..n {
        let (k1w, k1q) = f(w, q);
        let (k2w, k2q) = f(w + k1w * (h / 2.0), q + k1q * (h / 2.0));
        let (k3w, k3q) = f(w + k2w * (h / 2.0), q + k2q * (h / 2.0));
        let (k4w, k4q) = f(w + k3w * h, q + k3q * h);
        w += (k1w + k2w * 2.0 + k3w * 2.0 + k4w) * (h / 6.0);
        q = q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
        q = q.normalize();
    }
    (w, q)
}

#[test]
fn rotor_solves_eulers_equations_with_the_correct_sign() {
    let q0 = DQuat::from_scaled_axis(DVec3::new(0.1, 0.7, -0.2));
    let wb0 = DVec3::new(0.6, -0.5, 0.8);
    let t = 5.0;
    let (w_ref, q_ref) = rk4_reference(wb0, q0, -1.0, t, 50_000);
    let (w_typo, _) = rk4_reference(wb0, q0, 1.0, t, 50_000);
    let mut r = Rotor::<D3>::new(MOMENTS, q0, q0 * wb0).unwrap();
    for _ in 0..5000 {
        r.step(1e-3, DVec3::ZERO);
    }
    let (w, q) = (r.body_angular_velocity(), r.orientation());
    let err_w = (w - w_ref).length();
    let err_q = D3::angle_between(q, q_ref);
    eprintln!("against RK4 at t = 5: |dw| = {err_w:.2e}, orientation {err_q:.2e} rad");
    assert!(err_w < 1e-6 && err_q < 1e-6, "{err_w} {err_q}");
    // the reference discriminates: the printed (+) sign gives a different motion
    assert!((w_typo - w_ref).length() > 0.1, "{w_typo} vs {w_ref}");
}

#[test]
fn rotor_is_second_order() {
    let q0 = DQuat::from_scaled_axis(DVec3::new(0.1, 0.7, -0.2));
    let wb0 = DVec3::new(0.6, -0.5, 0.8);
    let (w_ref, _) = rk4_reference(wb0, q0, -1.0, 2.0, 20_000);
    let err = |dt: f64| {
        let mut r = Rotor::<D3>::new(MOMENTS, q0, q0 * wb0).unwrap();
        for _ in 0..(2.0 / dt).round() as usize {
            r.step(dt, DVec3::ZERO);
        }
        (r.body_angular_velocity() - w_ref).length()
    };
    let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
    eprintln!("errors at dt = 0.02, 0.01, 0.005: {e1:.2e} {e2:.2e} {e3:.2e}");
    for ratio in [e1 / e2, e2 / e3] {
        assert!(
            (3.5..4.5).contains(&ratio),
            "ratio {ratio}: not second order"
        );
    }
}

#[test]
fn rotor_is_time_reversible() {
    let q0 = DQuat::from_scaled_axis(DVec3::new(-0.5, 0.2, 1.3));
    let mut r = Rotor::<D3>::new(MOMENTS, q0, DVec3::new(1.0, 2.0, -0.5)).unwrap();
    let start = r;
    for _ in 0..1000 {
        r.step(0.01, DVec3::ZERO);
    }
    assert!(D3::angle_between(r.orientation(), q0) > 0.1);
    for _ in 0..1000 {
        r.step(-0.01, DVec3::ZERO);
    }
    let dq = D3::angle_between(r.orientation(), start.orientation());
    let dl = (r.body_angular_momentum() - start.body_angular_momentum()).length();
    assert!(dq < 1e-12 && dl < 1e-12, "{dq} {dl}");
}

/// Smallest value of the body-frame momentum component `axis` over `|L|`, after `n` steps.
fn min_alignment(axis: usize, w0: DVec3, dt: f64, n: usize) -> f64 {
    let mut r = Rotor::<D3>::new(MOMENTS, DQuat::IDENTITY, w0).unwrap();
    let mut lowest = f64::INFINITY;
    for _ in 0..n {
        r.step(dt, DVec3::ZERO);
        let l = r.body_angular_momentum();
        lowest = lowest.min(l[axis] / l.length());
    }
    lowest
}

#[test]
fn intermediate_axis_flips_largest_and_smallest_axes_are_stable() {
    // Dzhanibekov effect: spin about the intermediate axis (I = 2) with a 1e-3 perturbation
    // grows at rate sqrt((I2 - I1)(I3 - I2) / (I1 I3)) w = 0.58 and flips L_2 within t = 100
    let eps = 1e-3;
    let (dt, n) = (1e-3, 100_000);
    let intermediate = min_alignment(1, DVec3::new(eps, 1.0, eps), dt, n);
    let largest = min_alignment(2, DVec3::new(eps, eps, 1.0), dt, n);
    let smallest = min_alignment(0, DVec3::new(1.0, eps, eps), dt, n);
    eprintln!(
        "min alignment: intermediate {intermediate:.3}, largest {largest:.6}, smallest {smallest:.6}"
    );
    assert!(
        intermediate < -0.99,
        "intermediate axis did not flip: {intermediate}"
    );
    assert!(largest > 0.9999, "largest axis not stable: {largest}");
    assert!(smallest > 0.9999, "smallest axis not stable: {smallest}");
}

#[test]
fn constant_torque_adds_momentum_exactly() {
    // L_lab(t) = L_lab(0) + T t whatever the body does: kicks add T dt/2 in the lab frame and
    // free rotations keep L_lab
    let q0 = DQuat::from_scaled_axis(DVec3::new(0.2, 0.3, 0.4));
    let mut r = Rotor::<D3>::new(MOMENTS, q0, DVec3::new(0.1, 0.2, 0.3)).unwrap();
    let (l0, torque) = (r.angular_momentum(), DVec3::new(0.5, -0.2, 0.1));
    let (dt, n) = (0.01, 2000);
    for _ in 0..n {
        r.step(dt, torque);
    }
    let want = l0 + torque * (dt * n as f64);
    assert!((r.angular_momentum() - want).length() < 1e-12 * want.length());
}

#[test]
fn two_d_rotor_under_constant_torque_follows_the_parabola() {
    // I dw/dt = T: theta = theta0 + w0 t + T t^2 / 2I, exact for velocity Verlet
    let (inertia, w0, torque, theta0) = (0.125, 0.7, -0.03, 0.4);
    let mut r = Rotor::<D2>::new(inertia, DVec2::from_angle(theta0), w0).unwrap();
    let (dt, n) = (0.01, 1000);
    for _ in 0..n {
        r.step(dt, torque);
    }
    let t = dt * n as f64;
    let theta = theta0 + w0 * t + torque * t * t / (2.0 * inertia);
    let err = D2::angle_between(r.orientation(), DVec2::from_angle(theta));
    assert!(err < 1e-11, "angle error {err}");
    assert!((r.angular_velocity() - (w0 + torque * t / inertia)).abs() < 1e-12);
    let e = 0.5 * inertia * r.angular_velocity().powi(2);
    assert!((r.kinetic_energy() - e).abs() < 1e-14);
}

// ---------------------------------------------------------------- rotor construction

#[test]
fn constructor_converts_lab_velocity_to_body_momentum() {
    let q = DQuat::from_scaled_axis(DVec3::new(0.2, 0.9, -0.4));
    let w = DVec3::new(0.5, -1.0, 2.0);
    let r = Rotor::<D3>::new(DVec3::new(1.0, 2.0, 3.0), q, w).unwrap();
    assert!((r.angular_velocity() - w).length() < 1e-14);
    let wb = q.conjugate() * w;
    assert!((r.body_angular_momentum() - DVec3::new(1.0, 2.0, 3.0) * wb).length() < 1e-14);
    let e = 0.5 * (wb.x * wb.x + 2.0 * wb.y * wb.y + 3.0 * wb.z * wb.z);
    assert!((r.kinetic_energy() - e).abs() < 1e-14);
}

#[test]
fn constructor_rejects_bad_input_by_name() {
    let name = |e: DpdError| match e {
        DpdError::InvalidParameter { name, .. } => name,
        other => panic!("{other:?}"),
    };
    let q = DQuat::IDENTITY;
    let e = Rotor::<D3>::new(DVec3::new(0.0, 1.0, 1.0), q, DVec3::X).unwrap_err();
    assert_eq!(name(e), "inertia");
    let e = Rotor::<D3>::new(DVec3::ONE, q * 2.0, DVec3::X).unwrap_err();
    assert_eq!(name(e), "orientation");
    let e = Rotor::<D3>::new(DVec3::ONE, q, DVec3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
    assert_eq!(name(e), "angular velocity");
    let e = Rotor::<D2>::new(1.0, DVec2::new(0.6, 0.8), f64::INFINITY).unwrap_err();
    assert_eq!(name(e), "angular velocity");
    assert_eq!(
        name(Rotor::<D2>::new(-1.0, DVec2::X, 0.0).unwrap_err()),
        "inertia"
    );
}

#[test]
fn symmetric_top_precesses_at_the_analytic_rate() {
    // I1 = I2 = 1, I3 = 2: the body-frame momentum turns about axis 3 at
    // Omega = L3 (1/I1 - 1/I3); the splitting's exact sub-flows make this nearly exact
    let inertia = DVec3::new(1.0, 1.0, 2.0);
    let w0 = DVec3::new(0.3, 0.0, 1.0);
    let mut r = Rotor::<D3>::new(inertia, DQuat::IDENTITY, w0).unwrap();
    let l0 = r.body_angular_momentum();
    let (dt, n) = (1e-3, 2000);
    for _ in 0..n {
        r.drift(dt);
    }
    let omega = l0.z * (1.0 / inertia.x - 1.0 / inertia.z);
    let t = dt * n as f64;
    // dL/dt = L x w = L3 (1/I3 - 1/I1) L x e3: L_perp turns by +Omega t about z
    let want = DQuat::from_rotation_z(omega * t) * l0;
    let got = r.body_angular_momentum();
    assert!(
        (got - want).length() < 1e-6 * l0.length(),
        "{got} vs {want}"
    );
    // L3 is a constant of the exact motion; the splitting keeps it to O(dt^2), not exactly
    assert!(
        (got.z - l0.z).abs() < 1e-9 * l0.length(),
        "{} vs {}",
        got.z,
        l0.z
    );
}

// ---------------------------------------------------------------- rotations per dimension

#[test]
fn two_d_cross_and_torque_are_the_z_parts_of_the_3d_ones() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for _ in 0..100 {
        let (r, f) = (v3(&mut rng, 1.0).truncate(), v3(&mut rng, 1.0).truncate());
        let w: f64 = rng.gen_range(-2.0..2.0);
        let v3d = D3::cross(DVec3::Z * w, r.extend(0.0));
        let v2d = D2::cross(w, r);
        assert!((v3d.truncate() - v2d).length() < 1e-15 && v3d.z == 0.0);
        let t3d = D3::torque(r.extend(0.0), f.extend(0.0));
        assert!((t3d.z - D2::torque(r, f)).abs() < 1e-15);
        assert_eq!(t3d.truncate(), DVec2::ZERO);
    }
}

#[test]
fn rotation_and_its_inverse_round_trip_and_preserve_length() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    for _ in 0..100 {
        let q = D3::rotate_by(D3::IDENTITY, v3(&mut rng, 1.0) * 3.0);
        let b = v3(&mut rng, 1.0);
        let v = D3::rotate(q, b);
        assert!((v.length() - b.length()).abs() < 1e-14);
        assert!((D3::unrotate(q, v) - b).length() < 1e-14);
        assert!((D3::rotate(D3::compose(D3::inverse(q), q), b) - b).length() < 1e-14);
        let a = rng.gen_range(-4.0..4.0);
        let q2 = D2::rotate_by(D2::IDENTITY, a);
        let b2 = b.truncate();
        assert!((D2::unrotate(q2, D2::rotate(q2, b2)) - b2).length() < 1e-14);
        assert!(
            (D2::angle_between(D2::IDENTITY, q2) - a.abs().min(2.0 * PI - a.abs())).abs() < 1e-12
        );
    }
}

#[test]
fn small_rotation_moves_points_with_w_cross_r() {
    // (q(t + h) b - q(t) b) / h -> w x (q b): the lab-frame convention of rotate_by
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let h = 1e-7;
    for _ in 0..20 {
        let q = D3::rotate_by(D3::IDENTITY, v3(&mut rng, 1.0) * 2.0);
        let (w, b) = (v3(&mut rng, 1.0), v3(&mut rng, 1.0));
        let r = D3::rotate(q, b);
        let dr = (D3::rotate(D3::rotate_by(q, w * h), b) - r) / h;
        assert!(
            (dr - D3::cross(w, r)).length() < 1e-6,
            "{dr} vs {}",
            D3::cross(w, r)
        );
        let q2 = D2::rotate_by(D2::IDENTITY, w.x);
        let r2 = D2::rotate(q2, b.truncate());
        let dr2 = (D2::rotate(D2::rotate_by(q2, w.y * h), b.truncate()) - r2) / h;
        assert!((dr2 - D2::cross(w.y, r2)).length() < 1e-6);
    }
}

#[test]
fn angle_between_resolves_tiny_angles() {
    let q = D3::rotate_by(D3::IDENTITY, DVec3::new(0.3, -1.0, 0.5));
    let p = D3::rotate_by(q, DVec3::new(0.0, 3e-13, 0.0));
    let a = D3::angle_between(q, p);
    assert!((a - 3e-13).abs() < 1e-15, "{a}");
    // q and -q are the same rotation
    assert!(D3::angle_between(q, -q) < 1e-15);
    let a2 = D2::angle_between(D2::IDENTITY, D2::rotate_by(D2::IDENTITY, -2e-13));
    assert!((a2 - 2e-13).abs() < 1e-16);
}

/// The exact rotation about one principal axis, the sub-flow of the 3D splitting: a body
/// whose other two moments are 1e300 turns about them by angles of 1e-300, which leave every
/// component unchanged in floating point, so its free rotation is the rotation about `axis`
/// alone (in two halves of `dt / 2` for axes 0 and 1, the outer steps of the splitting).
#[test]
fn principal_axis_rotation_keeps_lab_momentum() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let inertia = DVec3::new(1.0, 2.0, 3.0);
    for axis in 0..3 {
        let q = D3::rotate_by(D3::IDENTITY, v3(&mut rng, 1.0));
        let l = v3(&mut rng, 1.0);
        let mut only_axis = DVec3::splat(1e300);
        only_axis[axis] = inertia[axis];
        let (q2, l2) = D3::free_rotation(only_axis, q, l, 0.7);
        assert!((q2 * l2 - q * l).length() < 1e-14);
        assert_eq!(l2[axis], l[axis]);
    }
}

#[test]
fn inertia_checks_name_the_parameter() {
    for bad in [DVec3::new(0.0, 1.0, 1.0), DVec3::new(1.0, f64::NAN, 1.0)] {
        let e = D3::check_inertia(bad).unwrap_err();
        assert!(e.to_string().contains("inertia"), "{e}");
    }
    assert!(D2::check_inertia(-1.0).is_err());
    assert_eq!(D3::check_inertia(DVec3::ONE).unwrap(), DVec3::ONE);
}

// ---------------------------------------------------------------- symmetric eigen-solver

/// A random symmetric matrix, entries uniform in `[-3, 3)`.
// index loops read as the matrix algebra (rows p and q filled together)
#[allow(clippy::needless_range_loop)]
fn random_symmetric<const N: usize>(rng: &mut Xoshiro256PlusPlus) -> [[f64; N]; N] {
    let mut a = [[0.0; N]; N];
    for p in 0..N {
        for q in p..N {
            a[p][q] = rng.gen_range(-3.0..3.0);
            a[q][p] = a[p][q];
        }
    }
    a
}

/// max |A V - V diag(values)| and max |V^T V - 1|
#[allow(clippy::needless_range_loop)]
fn residuals<const N: usize>(a: &[[f64; N]; N], e: &SymmetricEigen<N>) -> (f64, f64) {
    let mut eig: f64 = 0.0;
    let mut orth: f64 = 0.0;
    for k in 0..N {
        for row in 0..N {
            let av: f64 = (0..N).map(|j| a[row][j] * e.vectors[j][k]).sum();
            eig = eig.max((av - e.values[k] * e.vectors[row][k]).abs());
        }
        for l in 0..N {
            let d: f64 = (0..N).map(|j| e.vectors[j][k] * e.vectors[j][l]).sum();
            orth = orth.max((d - if k == l { 1.0 } else { 0.0 }).abs());
        }
    }
    (eig, orth)
}

fn check_random<const N: usize>(seed: u64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..500 {
        let a = random_symmetric::<N>(&mut rng);
        let e = symmetric_eigen(a);
        let (eig, orth) = residuals(&a, &e);
        assert!(eig < 1e-13, "eigen residual {eig} for {a:?}");
        assert!(orth < 1e-14, "orthogonality {orth}");
        assert!(e.values.windows(2).all(|w| w[0] <= w[1]), "{:?}", e.values);
        // the trace is invariant
        let trace: f64 = (0..N).map(|i| a[i][i]).sum();
        assert!((e.values.iter().sum::<f64>() - trace).abs() < 1e-13);
    }
}

#[test]
fn jacobi_diagonalises_random_3x3_and_4x4() {
    check_random::<3>(10);
    check_random::<4>(11);
}

#[test]
fn jacobi_known_spectrum_and_degenerate_cases() {
    // [[2,1,0],[1,2,0],[0,0,5]]: eigenvalues 1, 3, 5
    let e = symmetric_eigen([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
    for (got, want) in e.values.iter().zip([1.0, 3.0, 5.0]) {
        assert!((got - want).abs() < 1e-15, "{:?}", e.values);
    }
    let v1 = e.vector(0);
    assert!((v1[0] + v1[1]).abs() < 1e-15 && v1[2] == 0.0);
    // zero matrix: identity eigenvectors, in diagonal order
    let z = symmetric_eigen([[0.0; 4]; 4]);
    assert_eq!(z.values, [0.0; 4]);
    assert_eq!(z.vector(0), [1.0, 0.0, 0.0, 0.0]);
    // a triple eigenvalue with a rank-one perturbation (a linear body's inertia shape)
    let a = [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
    let e = symmetric_eigen(a);
    assert!(e.values[0].abs() < 1e-15 && e.values[1].abs() < 1e-15);
    assert!((e.values[2] - 3.0).abs() < 1e-15);
    let (eig, orth) = residuals(&a, &e);
    assert!(eig < 1e-15 && orth < 1e-15);
    // nearly equal eigenvalues still give orthonormal vectors
    let a = [
        [1.0, 1e-9, 0.0],
        [1e-9, 1.0 + 1e-12, 1e-10],
        [0.0, 1e-10, 1.0],
    ];
    let (eig, orth) = residuals(&a, &symmetric_eigen(a));
    assert!(eig < 1e-15 && orth < 1e-15, "{eig} {orth}");
}

#[test]
fn jacobi_does_not_hang_on_nan() {
    let e = symmetric_eigen([[f64::NAN, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
    assert!(e.values.iter().any(|v| v.is_nan()) || e.vectors.iter().flatten().any(|v| v.is_nan()));
}
