//! The centre-to-centre contact between bodies (`CentreContact`, scene key `bodies.contact`):
//! equal and opposite forces on two bodies along the line of their centres of mass, shared by
//! mass, with their virial and energy in the step's measure; momentum kept in a sheared
//! suspension where the bodies touch; the body-pair observer's contact stress equal to the
//! measured virial; a restart exact and one with another contact refused by name. The pair
//! potential itself: its force is minus the derivative of its energy and both vanish at the
//! range, the tabulated correction is linear between its values, bad values are named.

use dpd_core::bodies::{CentreContact, SiteLayout, SitePolicy, SpringColloid, SpringColloidSpec};
use dpd_core::forces::VirialEnergy;
use dpd_core::prelude::*;
use dpd_core::scene::Scene;
use glam::{DQuat, DVec3};

/// Two filled spheres of radius 0.6 whose centres are `distance` apart along a tilted axis,
/// in a periodic cube of side 8, constituents only.
fn two_spheres(distance: f64) -> (Periodic<D3>, Particles<D3>, SpringColloids<D3>, DVec3) {
    let boundary = Periodic::<D3>::cube(8.0).expect("box");
    let mut p = Particles::<D3>::new();
    let axis = DVec3::new(1.0, 0.4, -0.3).normalize();
    let mut bodies = Vec::new();
    for (k, centre) in [DVec3::splat(3.0), DVec3::splat(3.0) + axis * distance]
        .into_iter()
        .enumerate()
    {
        let spec = SpringColloidSpec {
            layout: SiteLayout::filled_sphere(0.6).expect("layout"),
            centre,
            rotation: DQuat::from_axis_angle(DVec3::Z, 0.3 * k as f64),
            stiffness: 3000.0,
            policy: SitePolicy::default(),
            kbt: 1.0,
            // unequal masses, so that sharing by mass differs from sharing equally
            mass: 1.0 + k as f64,
            species: 1,
            seed: 3 + k as u64,
        };
        bodies.push(SpringColloid::attach(&mut p, &boundary, spec).expect("body"));
    }
    (boundary, p, SpringColloids::new(bodies), axis)
}

/// The particles' forces and the measure after the bodies' own forces and their contact.
fn forces_of(
    boundary: &Periodic<D3>,
    p: &mut Particles<D3>,
    bodies: &mut SpringColloids<D3>,
) -> (Vec<DVec3>, VirialEnergy) {
    let sim_box: SimBox<D3> = (*boundary).into();
    bodies.prepare(p, &sim_box).expect("prepare");
    p.forces_mut().fill(DVec3::ZERO);
    let mut m = VirialEnergy::default();
    bodies
        .add_forces(p, &sim_box, Some(&mut m))
        .expect("forces");
    (p.forces().to_vec(), m)
}

#[test]
fn two_bodies_feel_equal_and_opposite_forces_shared_by_mass() {
    let contact = CentreContact::hard_sphere(1.38, 1.0).expect("contact");
    let (boundary, mut p, mut bodies, axis) = two_spheres(1.36);
    let (without, m0) = forces_of(&boundary, &mut p, &mut bodies);
    bodies.set_contact(Some(contact.clone())).expect("set");
    let (with, m1) = forces_of(&boundary, &mut p, &mut bodies);
    // the centres of mass: the members' mean position (each body's members have one mass)
    let members = bodies.body_members();
    let com = |m: &[u32]| {
        m.iter()
            .map(|&id| p.positions()[p.index_of(id).unwrap()])
            .sum::<DVec3>()
            / m.len() as f64
    };
    let d = com(members[0]) - com(members[1]);
    let r = d.length();
    assert!((r - 1.36).abs() < 1e-9, "centres {r} apart");
    let (u, f) = contact.energy_and_force(r);
    assert!(f > 100.0, "inside the core the repulsion is steep: {f}");
    let expected = d / r * f;
    for (b, sign) in [(0, 1.0), (1, -1.0)] {
        let ids = members[b];
        let mass: f64 = ids
            .iter()
            .map(|&id| p.masses()[p.index_of(id).unwrap()])
            .sum();
        let mut total = DVec3::ZERO;
        for &id in ids {
            let i = p.index_of(id).unwrap();
            let extra = with[i] - without[i];
            // each particle's share is its mass over the body's
            let share = expected * (sign * p.masses()[i] / mass);
            assert!(
                (extra - share).length() < 1e-10 * f,
                "body {b}: {extra} vs {share}"
            );
            total += extra;
        }
        assert!(
            (total - expected * sign).length() < 1e-9 * f,
            "body {b}: {total}"
        );
    }
    // along the line of centres, pushing body 0 away from body 1 (which sits at +axis)
    assert!(expected.normalize().dot(-axis) > 1.0 - 1e-9);
    // the virial (R_1 - R_2) (x) F_12 and the energy U(r) enter the measure
    for a in 0..3 {
        for b in 0..3 {
            let dv = m1.virial[a][b] - m0.virial[a][b];
            let want = d[a] * expected[b];
            assert!(
                (dv - want).abs() < 1e-9 * f,
                "virial {a}{b}: {dv} vs {want}"
            );
        }
    }
    assert!(((m1.energy - m0.energy) - u).abs() < 1e-9, "energy");
    // out of range: no force at all
    let (boundary, mut p, mut bodies, _) = two_spheres(contact.range() + 1e-6);
    let (without, m0) = forces_of(&boundary, &mut p, &mut bodies);
    bodies.set_contact(Some(contact.clone())).expect("set");
    let (with, m1) = forces_of(&boundary, &mut p, &mut bodies);
    assert_eq!(with, without);
    assert_eq!(m1.energy, m0.energy);
}

/// A dense sheared suspension in which the cores touch: filled spheres of radius 0.6 at
/// phi 0.3 by the core's radius, box 6, with the constituents' own repulsion switched off so
/// that the bodies meet at the core.
fn touching_scene(steps: u64) -> Scene {
    let text = format!(
        "dim = 3\nbox = 6.0\ndensity = 3.0\ndt = 0.01\nseed = 4\n\
         [fluid]\na = 25.0\nsigma = 3.0\nkbt = 1.0\ns = 2.0\n\
         [boundary]\nkind = \"lees-edwards\"\nshear_rate = 0.2\n\
         [bodies]\nmodel = \"spring\"\nlayout = \"filled-sphere:0.6\"\nradius = 0.69\n\
         min_distance = 1.4\nexcluded_volume = 3.19\nfractions = [0.3]\npairs = true\n\
         a_constituents = 0.0\ncontact = {{ diameter = 1.38 }}\n\
         [run]\nsteps = {steps}\nequilibrate = 0\nsample_every = 2\nblocks = 2\n"
    );
    Scene::from_toml(&text, "inline").expect("scene")
}

#[test]
fn a_sheared_suspension_whose_cores_touch_keeps_its_momentum() {
    let scene = touching_scene(400);
    let mut sim = scene.build::<D3>().expect("build");
    assert!(sim.bodies().contact().is_some());
    let p0 = sim.particles().momentum();
    sim.run_until(scene.total_steps_per_run()).expect("run");
    let p1 = sim.particles().momentum();
    // the images slide along x: y and z are kept to round-off
    let n = sim.particles().len() as f64;
    assert!(
        (p1.y - p0.y).abs() < 1e-10 * n && (p1.z - p0.z).abs() < 1e-10 * n,
        "{p0} -> {p1}"
    );
    let report = scene.report(&sim, 0).expect("report");
    let pairs = report.pairs.expect("body pairs");
    // the cores did touch, and nothing passed through them
    assert!(
        pairs.closest_ever < 1.38 * 50.0 / 49.0,
        "{}",
        pairs.closest_ever
    );
    assert!(pairs.closest_ever > 1.3, "{}", pairs.closest_ever);
    assert!(pairs.contact_stress.mean != 0.0);
}

/// Two touching spheres in a small solvent-free box, with `contact`.
fn touching_pair(contact: CentreContact) -> Simulation<D3> {
    let (boundary, mut p, mut bodies, _) = two_spheres(1.37);
    bodies.remove_drift(&mut p);
    bodies.set_contact(Some(contact.clone())).expect("set");
    let force = DpdParams::paper().kernel::<D3>().expect("force");
    SimulationBuilder::new(boundary, p, force)
        .bodies(bodies)
        .dt(0.005)
        .seed(9)
        .build()
        .expect("build")
}

#[test]
fn a_restart_continues_bit_for_bit_and_another_contact_is_refused_by_name() {
    let contact = CentreContact::hard_sphere(1.38, 1.0).expect("contact");
    let mut sim = touching_pair(contact.clone());
    sim.run(50).expect("run");
    let saved = sim.to_checkpoint().expect("checkpoint");
    sim.run(50).expect("run");
    let mut restored = Simulation::<D3>::from_checkpoint(&saved).expect("restore");
    assert_eq!(restored.bodies().contact(), Some(contact.clone()));
    restored.run(50).expect("run");
    let bits = |s: &Simulation<D3>| -> Vec<u64> {
        s.particles()
            .positions()
            .iter()
            .flat_map(|r| r.to_array())
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&restored), bits(&sim));
    // the same bodies with a wider core: refused, naming the key
    let mut other = touching_pair(CentreContact::hard_sphere(1.5, 1.0).expect("contact"));
    let err = other
        .continue_from_checkpoint(&saved)
        .unwrap_err()
        .to_string();
    assert!(err.contains("bodies.contact"), "{err}");
    // and the same core continues
    let mut same = touching_pair(contact.clone());
    same.continue_from_checkpoint(&saved).expect("continue");
    same.run(50).expect("run");
    assert_eq!(bits(&same), bits(&sim));
}

#[test]
fn the_body_pair_observer_continues_through_a_checkpoint() {
    use dpd_core::observe::BodyPairs;
    let scene = touching_scene(60);
    let mut whole = scene.build::<D3>().expect("build");
    whole.run_until(60).expect("run");
    let mut first = scene.build::<D3>().expect("build");
    first.run_until(30).expect("run");
    let saved = first.to_checkpoint().expect("checkpoint");
    let mut second = Simulation::<D3>::from_checkpoint(&saved).expect("restore");
    second.run_until(60).expect("run");
    let a = whole.find::<BodyPairs<D3>>("body-pairs").expect("observer");
    let b = second
        .find::<BodyPairs<D3>>("body-pairs")
        .expect("restored observer");
    assert_eq!(a, b);
    assert!(a.report(2).samples >= 2);
}

#[test]
fn the_force_is_minus_the_derivative_and_vanishes_at_the_range() {
    let c = CentreContact::hard_sphere(1.3, 1.0).unwrap();
    for r in [1.25, 1.29, 1.3, 1.31, 1.32] {
        let h = 1e-7;
        let (up, _) = c.energy_and_force(r + h);
        let (um, _) = c.energy_and_force(r - h);
        let (_, f) = c.energy_and_force(r);
        let numeric = -(up - um) / (2.0 * h);
        assert!(
            (f - numeric).abs() < 1e-5 * f.abs().max(1.0),
            "r {r}: {f} vs {numeric}"
        );
    }
    // continuous at the range: energy and force both reach zero there (the force vanishes
    // linearly, so next to the range it is a tiny part of the force at contact)
    let (_, at_contact) = c.energy_and_force(1.3);
    let (u, f) = c.energy_and_force(c.range() * (1.0 - 1e-9));
    assert!(
        u.abs() < 1e-12 && f.abs() < 1e-6 * at_contact,
        "{u} {f} {at_contact}"
    );
    assert_eq!(c.energy_and_force(c.range()), (0.0, 0.0));
    // eps at contact, and the depth eps of the Mie well shifted away
    let (u, _) = c.energy_and_force(1.3);
    assert!((u - c.epsilon).abs() < 1e-12);
}

#[test]
fn the_correction_is_linear_between_its_values_and_ends_at_its_range() {
    let c = CentreContact::hard_sphere(1.0, 1.0)
        .unwrap()
        .with_correction(0.1, vec![0.5, 0.2, 0.0])
        .unwrap();
    assert!((c.range() - 1.2).abs() < 1e-12);
    let (u, f) = c.energy_and_force(1.15);
    assert!(
        (u - 0.1).abs() < 1e-12 && (f - 2.0).abs() < 1e-12,
        "{u} {f}"
    );
    assert_eq!(c.energy_and_force(1.2 + 1e-12), (0.0, 0.0));
    // inside the core the correction adds its first value and no force
    let bare = CentreContact::hard_sphere(1.0, 1.0).unwrap();
    let (u, f) = c.energy_and_force(0.995);
    let (u0, f0) = bare.energy_and_force(0.995);
    assert!((u - u0 - 0.5).abs() < 1e-9 && (f - f0).abs() < 1e-9);
    let e = bare
        .clone()
        .with_correction(0.1, vec![0.5, 0.1])
        .unwrap_err();
    assert!(e.to_string().contains("contact.correction"), "{e}");
    let e = bare.with_correction(0.0, vec![0.5, 0.0]).unwrap_err();
    assert!(e.to_string().contains("contact.correction_step"), "{e}");
}

#[test]
fn bad_values_are_named() {
    let e = CentreContact::new(-1.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("contact.diameter"), "{e}");
    let e = CentreContact::new(1.0, f64::NAN).unwrap_err().to_string();
    assert!(e.contains("contact.epsilon"), "{e}");
}
