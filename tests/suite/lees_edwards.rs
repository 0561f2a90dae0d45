//! Lees-Edwards: forces, the push, momentum bookkeeping, the zero-shear limit, the profile.

use crate::common::*;
use dpd_core::forces::PairContext;
use dpd_core::forces::pair_loop::brute_force;
use dpd_core::noise::PairNoise;
use dpd_core::observe::VelocityProfile;
use dpd_core::prelude::*;
use glam::{DVec2, DVec3};

/// A steadily sheared box whose image offset is `offset` now.
fn sheared<D: Dim>(l: f64, rate: f64, offset: f64) -> LeesEdwards<D> {
    let mut b = LeesEdwards::<D>::steady(l, rate).expect("box");
    b.set_time(offset / (rate * l)).expect("clock");
    b
}

fn compare<D: Dim, F: PairForce<D>>(force: F, l: f64, density: f64, offset: f64) {
    let b = sheared::<D>(l, 0.3, offset);
    let (_, mut p) = fluid::<D>(l, density, 1.0, 21);
    add_boundary_particles(&mut p, l);
    check_list_against_brute_force(force, &b, p, 0.3, &format!("offset {offset}"));
}

fn offsets(l: f64) -> [f64; 8] {
    [
        0.0,
        1e-13,
        0.37,
        0.5 * l - 1e-9,
        0.5 * l,
        0.5 * l + 1e-9,
        l - 0.2,
        l - 1e-9,
    ]
}

#[test]
fn list_equals_brute_force_at_many_offsets_2d() {
    // 7 / 1.3 = 5 cells along x: the shifted stencil is narrower than the row
    for offset in offsets(7.0) {
        compare::<D2, _>(paper_force(1.0), 7.0, 4.0, offset);
    }
}

#[test]
fn list_equals_brute_force_at_many_offsets_3d() {
    // 8 / 1.3 = 6 cells along x: the shifted stencil is narrower than the row
    for offset in offsets(8.0) {
        compare::<D3, _>(standard_force(25.0), 8.0, 3.0, offset);
    }
}

#[test]
fn push_and_minimum_image_agree() {
    let l = 10.0;
    let b = sheared::<D2>(l, 0.05, 3.3);
    let u = 0.05 * l;
    let (ri, vi) = (DVec2::new(2.0, l - 0.05), DVec2::new(0.3, 1.0));
    let (rj, vj) = (DVec2::new(5.1, 0.2), DVec2::new(-0.2, 0.4));
    // seen from either side: opposite separation and opposite velocity shift
    let (d_ij, s_ij) = b.minimum_image(ri - rj);
    let (d_ji, s_ji) = b.minimum_image(rj - ri);
    assert!((d_ij + d_ji).length() < 1e-14 && (s_ij + s_ji).length() < 1e-14);
    assert!(
        (s_ij.x + u).abs() < 1e-14,
        "j's image above moves at +U: v_ij shifts by -U"
    );
    let dv_before = vi - vj + s_ij;
    // i moves up by 0.1 and crosses the top face: it is pushed
    let step = DVec2::new(0.0, 0.1);
    let mut ri2 = ri + step;
    let shift = b.wrap(&mut ri2);
    let vi2 = vi + shift;
    assert!(ri2.y < 0.1 && (shift.x + u).abs() < 1e-14);
    let (d_after, s_after) = b.minimum_image(ri2 - rj);
    assert!(
        (d_after - (d_ij + step)).length() < 1e-12,
        "{d_after} vs {}",
        d_ij + step
    );
    assert!(
        (vi2 - vj + s_after - dv_before).length() < 1e-12,
        "relative velocity must not jump"
    );
}

#[test]
fn several_crossings_at_once_equal_one_at_a_time() {
    // a run going unstable can move a particle several box heights in one step
    let l = 10.0;
    let b = sheared::<D2>(l, 0.05, 3.3);
    for y in [3.5 * l + 0.2, -2.0 * l - 0.7, 7.0 * l] {
        let mut many = DVec2::new(4.0, y);
        let shift_many = b.wrap(&mut many);
        // the same point brought in one face crossing at a time
        let mut one = DVec2::new(4.0, y);
        let mut shift_one = DVec2::ZERO;
        while !(0.0..l).contains(&one.y) {
            let dy = if one.y >= l { -l } else { l };
            let mut r = DVec2::new(one.x, if dy < 0.0 { l + 0.5 } else { -0.5 });
            let s = b.wrap(&mut r);
            shift_one += s;
            one = DVec2::new(r.x, one.y + dy);
        }
        let dx = (many.x - one.x).rem_euclid(l);
        assert!(
            dx.min(l - dx) < 1e-9 && (many.y - one.y).abs() < 1e-9,
            "{y}: {many} vs {one}"
        );
        assert!((shift_many - shift_one).length() < 1e-12, "{y}");
        assert!(b.contains(many));
    }
}

fn run_both(steps: u64) -> (Vec<DVec2>, Vec<DVec2>, Vec<DVec2>, Vec<DVec2>) {
    let (bp, p) = fluid::<D2>(8.0, 4.0, 1.0, 12);
    let le = LeesEdwards::<D2>::steady(8.0, 0.0).expect("box");
    let mk = |sim: &Particles<D2>| (by_id(sim, sim.positions()), by_id(sim, sim.velocities()));
    let mut a = SimulationBuilder::new(bp, p.clone(), paper_force(1.0))
        .integrator(GrootWarren::new(0.65).expect("l"))
        .seed(3)
        .build()
        .expect("sim");
    let mut b = SimulationBuilder::new(le, p, paper_force(1.0))
        .integrator(GrootWarren::new(0.65).expect("l"))
        .seed(3)
        .build()
        .expect("sim");
    a.run(steps).expect("run");
    b.run(steps).expect("run");
    let (ra, va) = mk(a.particles());
    let (rb, vb) = mk(b.particles());
    (ra, va, rb, vb)
}

#[test]
fn zero_shear_rate_is_bit_identical_to_periodic() {
    let (ra, va, rb, vb) = run_both(300);
    let bits = |v: &[DVec2]| {
        v.iter()
            .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&ra), bits(&rb));
    assert_eq!(bits(&va), bits(&vb));
}

/// The x momentum the pushes of one step give (unit masses) and the number of face crossings,
/// from the positions (by id) before and after: through the top `v_x -= U`, the bottom `+= U`.
fn pushes(before: &[DVec3], after: &[DVec3], l: f64, u: f64) -> (f64, usize) {
    let mut dp = 0.0;
    let mut n = 0;
    for (a, b) in before.iter().zip(after) {
        if b.y - a.y < -0.5 * l {
            dp -= u;
            n += 1;
        } else if b.y - a.y > 0.5 * l {
            dp += u;
            n += 1;
        }
    }
    (dp, n)
}

#[test]
fn momentum_changes_only_by_the_pushes() {
    let l = 8.0;
    let rate = 0.2;
    let u = rate * l;
    let b = LeesEdwards::<D3>::steady(l, rate).expect("box");
    let (_, mut p) = fluid::<D3>(l, 3.0, 1.0, 5);
    let starts: Vec<_> = p
        .positions()
        .iter()
        .map(|&r| b.streaming_velocity(r))
        .collect();
    for (v, s) in p.velocities_mut().iter_mut().zip(starts) {
        *v += s;
    }
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .seed(4)
        .build()
        .expect("sim");
    let mut expected = total_momentum(sim.particles());
    let scale: f64 = sim
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .sum();
    let mut crossings = 0;
    for _ in 0..600 {
        let y0 = by_id(sim.particles(), sim.particles().positions());
        sim.step().expect("step");
        let y1 = by_id(sim.particles(), sim.particles().positions());
        let (dp, n) = pushes(&y0, &y1, l, u);
        expected.x += dp;
        crossings += n;
        let p = total_momentum(sim.particles());
        assert!(
            (p - expected).length() <= 1e-12 * scale,
            "momentum {p}, expected {expected}"
        );
    }
    assert!(
        crossings > 20,
        "the test needs face crossings, saw {crossings}"
    );
}

#[test]
fn conservative_fluid_keeps_a_linear_profile() {
    // no thermostat: the profile set up at the start is only kept by the sliding images; it
    // must stay linear on average (each slab within 5 of its standard errors of the fit)
    let l = 10.0;
    let rate = 0.1;
    let b = LeesEdwards::<D2>::steady(l, rate).expect("box");
    let (_, mut p) = fluid::<D2>(l, 4.0, 1.0, 8);
    let starts: Vec<_> = p
        .positions()
        .iter()
        .map(|&r| b.streaming_velocity(r))
        .collect();
    for (v, s) in p.velocities_mut().iter_mut().zip(starts) {
        *v += s;
    }
    let mut sim = SimulationBuilder::new(b, p, conservative_force(18.75))
        .dt(0.005)
        .build()
        .expect("sim");
    let mut profile = VelocityProfile::new(8, l).expect("profile");
    for k in 0..8000 {
        sim.step().expect("step");
        if k % 10 == 0 {
            profile.sample(sim.particles());
        }
    }
    let fit = profile.fit(10);
    let strays = fit.max_deviation_in_stderr.expect("10 blocks");
    assert!(
        strays < 5.0,
        "profile strays {strays} standard errors from linear"
    );
    let slope_se = fit.slope_stderr.expect("10 blocks");
    assert!(
        (fit.slope - rate).abs() < 5.0 * slope_se && slope_se < 0.2 * rate,
        "slope {} +- {slope_se} vs imposed {rate}",
        fit.slope
    );
}

#[test]
fn list_stays_valid_while_the_offset_moves() {
    // a cold square lattice (spacing 0.5, density 4) on a fast linear profile: the particles
    // follow the flow, so their displacements in the flow's frame stay tiny, while the shear
    // moves the image offset by 0.14 and shears neighbours apart by up to 0.026 per step; the
    // staleness criterion must account for the shearing or pairs are missed
    let l = 7.0;
    let b = LeesEdwards::<D2>::steady(l, 2.0).expect("box");
    let mut p = Particles::<D2>::new();
    for i in 0..14 {
        for j in 0..14 {
            let r = DVec2::new(0.25 + 0.5 * i as f64, 0.25 + 0.5 * j as f64);
            p.push(r, b.streaming_velocity(r), 1.0, 0).expect("push");
        }
    }
    let force = conservative_force(18.75);
    let mut sim = SimulationBuilder::new(b, p, force).build().expect("sim");
    let ctx = PairContext::new(PairNoise::new(0), 0, 0.01);
    for step in 0..300 {
        sim.step().expect("step");
        let (reference, _) =
            brute_force(sim.particles(), None, sim.boundary(), &force, &ctx).expect("brute force");
        // on a lattice the net forces nearly cancel: judge round-off against one pair's force
        // scale a = 18.75 (a missed pair is an error of that order)
        let scale = reference.iter().map(|f| f.length()).fold(18.75, f64::max);
        for (f, g) in sim.particles().forces().iter().zip(&reference) {
            assert!(
                (*f - *g).length() <= 1e-12 * scale,
                "step {step}: {f} vs {g}"
            );
        }
    }
    assert!(
        sim.interactions().list().builds() > 20,
        "the shear should force rebuilds"
    );
}

#[test]
fn oscillatory_shear_moves_the_images_with_the_strain_and_conserves_momentum() {
    let l = 8.0;
    let (amplitude, omega) = (0.5, 2.0 * std::f64::consts::PI / 3.0); // period 3
    let protocol = ShearProtocol::Oscillatory {
        strain_amplitude: amplitude,
        angular_frequency: omega,
    };
    let b = LeesEdwards::<D3>::new(DVec3::splat(l), protocol).expect("box");
    let (_, p) = fluid::<D3>(l, 3.0, 1.0, 63);
    let dt = 0.01;
    // Shardlow: the scheme whose pair updates use the sliding images' velocity shift directly
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .integrator(Shardlow::new())
        .dt(dt)
        .seed(64)
        .build()
        .expect("sim");
    let mut expected = total_momentum(sim.particles());
    let scale: f64 = sim
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .sum();
    let mut crossings = 0;
    for k in 1..=600u32 {
        let y0 = by_id(sim.particles(), sim.particles().positions());
        sim.step().expect("step");
        // the boundary's clock (steps of dt summed, so within round-off of k dt)
        let t = sim.boundary().lees_edwards().expect("sheared").time();
        assert!((t - f64::from(k) * dt).abs() < 1e-9);
        // the image above is displaced by strain(t) L_y, folded into [-L_x/2, L_x/2)
        let want = (amplitude * (omega * t).sin() * l + 0.5 * l).rem_euclid(l) - 0.5 * l;
        let got = sim.boundary().image_offset();
        assert!(
            (got - want).abs() < 1e-12,
            "t = {t}: offset {got}, strain says {want}"
        );
        let u = amplitude * omega * (omega * t).cos() * l;
        assert!((sim.boundary().shear_rate() * l - u).abs() < 1e-12);
        let y1 = by_id(sim.particles(), sim.particles().positions());
        // a crossing in this step takes the image velocity at the end of the step
        let (dp, n) = pushes(&y0, &y1, l, u);
        expected.x += dp;
        crossings += n;
        let p = total_momentum(sim.particles());
        assert!(
            (p - expected).length() <= 1e-12 * scale,
            "t = {t}: momentum {p}, expected {expected}"
        );
    }
    assert!(
        crossings > 20,
        "the test needs face crossings, saw {crossings}"
    );
}
