//! Dense suspensions: the lattice start (`Placement::Lattice`, scene `placement = "lattice"`),
//! the per-fraction solvent (`bodies.excluded_volumes`, `bodies.solvent_clearance`) and the
//! pressure-matched fill (`study::fill`). The lattice keeps every two centres at least the
//! minimum distance apart (minimum image) where random placement gives up, reproduces its bits
//! from the seed and refuses a fraction it cannot hold by name; the hard-sphere equation of
//! state agrees with the contact values through the virial theorem; the fill's pressure falls
//! as the excluded volume grows and it keeps the trial closest to its target.

use dpd_core::bodies::{lattice_placements, random_placements};
use dpd_core::geometry::{D2, D3, Vect, Vector};
use dpd_core::prelude::*;
use dpd_core::scene::Scene;
use dpd_core::study::fill::{
    FillSpec, hard_sphere_compressibility, osmotic_target, pressure_matched_fill,
};
use dpd_core::study::hard_spheres::{carnahan_starling_contact, henderson_contact};

/// The smallest minimum-image distance between two of `centres`.
fn closest<D: dpd_core::bodies::RigidDim, B: Boundary<D>>(b: &B, centres: &[Vect<D>]) -> f64 {
    let mut d = f64::INFINITY;
    for (i, a) in centres.iter().enumerate() {
        for c in &centres[..i] {
            d = d.min(b.minimum_image(*a - *c).0.length_squared().sqrt());
        }
    }
    d
}

#[test]
fn the_lattice_holds_fractions_random_placement_cannot() {
    // 327 spheres of radius 0.69 in a box of 10 (phi 0.45) at least 1.4 apart: random
    // placement jams, the lattice does not
    let b = LeesEdwards::<D3>::steady(10.0, 0.1).expect("box");
    assert!(random_placements::<D3, _>(&b, 327, 1.4, 1).is_err());
    let placed = lattice_placements::<D3, _>(&b, 327, 1.4, 1).expect("lattice");
    assert_eq!(placed.len(), 327);
    let centres: Vec<_> = placed.iter().map(|p| p.0).collect();
    let d = closest(&b, &centres);
    assert!(d >= 1.4 - 1e-12, "two centres {d} apart");
    // inside the box, every site once
    for c in &centres {
        for a in 0..3 {
            assert!((0.0..10.0).contains(&c.get(a)), "{c:?} outside the box");
        }
    }
    // the same seed, the same bits; another seed, another subset
    let again = lattice_placements::<D3, _>(&b, 327, 1.4, 1).expect("lattice");
    assert!(placed == again);
    let other = lattice_placements::<D3, _>(&b, 327, 1.4, 2).expect("lattice");
    assert!(placed != other);
    // a fraction the lattice cannot hold at this distance is refused, naming the count
    match lattice_placements::<D3, _>(&b, 600, 1.4, 1) {
        Err(DpdError::InvalidParameter { name, .. }) => assert_eq!(name, "n_bodies"),
        other => panic!("600 spheres at 1.4 accepted: {other:?}"),
    }
    // 2D: the centred rectangular lattice, 80 disks in a box of 10 at 1.0
    let b2 = Periodic::<D2>::cube(10.0).expect("box");
    let placed = lattice_placements::<D2, _>(&b2, 80, 1.0, 3).expect("lattice");
    let centres: Vec<_> = placed.iter().map(|p| p.0).collect();
    assert!(closest(&b2, &centres) >= 1.0 - 1e-12);
}

#[test]
fn the_equation_of_state_meets_the_contact_value() {
    // the virial theorem of hard spheres: Z = 1 + 4 phi g(sigma+) in 3D, 1 + 2 phi g(sigma+)
    // in 2D; Carnahan-Starling and Henderson satisfy it exactly
    for phi in [0.0, 0.1, 0.2, 0.3, 0.45] {
        let z3 = hard_sphere_compressibility(3, phi).expect("3D");
        let z2 = hard_sphere_compressibility(2, phi).expect("2D");
        assert!((z3 - (1.0 + 4.0 * phi * carnahan_starling_contact(phi))).abs() < 1e-12);
        assert!((z2 - (1.0 + 2.0 * phi * henderson_contact(phi))).abs() < 1e-12);
    }
    // the target adds n kBT Z to the solvent's pressure
    let t = osmotic_target(23.7, 327, 1000.0, 1.0, 3, 0.45).expect("target");
    assert!((t - 23.7 - 0.327 * hard_sphere_compressibility(3, 0.45).unwrap()).abs() < 1e-12);
    assert!(hard_sphere_compressibility(3, 1.0).is_err());
    assert!(hard_sphere_compressibility(4, 0.1).is_err());
}

/// A small 2D suspension of the paper's colloids at phi 0.2 on a lattice, with one excluded
/// volume per fraction.
fn small_scene(volumes: &str) -> Result<Scene> {
    Scene::from_toml(
        &format!(
            r#"
dim = 2
box = 10.0
density = 4.0
seed = 5
[bodies]
layout = "paper"
radius = 0.4
fractions = [0.0, 0.2]
placement = "lattice"
excluded_volumes = {volumes}
[run]
steps = 600
equilibrate = 200
"#
        ),
        "inline",
    )
}

#[test]
fn one_excluded_volume_per_fraction_sets_each_runs_solvent() {
    let scene = small_scene("[0.0, 0.3]").expect("scene");
    let n = scene.body_counts().expect("counts")[1];
    let sim = scene.simulation::<D2>(1).expect("run 1");
    // the solvent fills V - n v at density 4, the four sites of each colloid in addition
    let solvent = (4.0 * (100.0 - n as f64 * 0.3)).round() as usize;
    assert_eq!(sim.particles().len(), solvent + 4 * n);
    // one volume per fraction, and not both keys
    for (bad, name) in [
        ("[0.3]", "bodies.excluded_volumes"),
        ("[0.0, -0.3]", "bodies.excluded_volumes"),
    ] {
        match small_scene(bad) {
            Err(DpdError::SceneFile { key, .. }) => assert_eq!(key, name),
            other => panic!("{bad} accepted: {other:?}"),
        }
    }
    let both = Scene::from_toml(
        "dim = 2\nbox = 10.0\n[bodies]\nradius = 0.4\nfractions = [0.2]\nexcluded_volume = 0.3\nexcluded_volumes = [0.3]\n",
        "inline",
    );
    match both {
        Err(DpdError::SceneFile { key, .. }) => assert_eq!(key, "bodies.excluded_volumes"),
        other => panic!("both keys accepted: {other:?}"),
    }
}

#[test]
fn the_fill_lowers_the_pressure_as_the_excluded_volume_grows() {
    let scene = small_scene("[0.0, 0.3]").expect("scene");
    let spec = FillSpec {
        steps: 600,
        equilibrate: 200,
        first: (0.0, 0.6),
        tolerance: 1e-9,
        max_runs: 4,
    };
    // a target between the two first trials' pressures
    let f = pressure_matched_fill(&scene, 1, 0.0, &spec).expect("fill");
    let (p0, p1) = (f.trials[0].pressure.mean, f.trials[1].pressure.mean);
    assert!(p1 < p0, "more excluded volume, less solvent: {p0} -> {p1}");
    assert!(f.trials[1].n_particles < f.trials[0].n_particles);
    let target = 0.5 * (p0 + p1);
    let f = pressure_matched_fill(&scene, 1, target, &spec).expect("fill");
    assert_eq!(f.trials.len(), 4);
    // the secant's trial lands between the first two, nearer the target than either
    let v = f.trials[2].excluded_volume;
    assert!(v > 0.0 && v < 0.6, "secant trial {v}");
    let miss = |t: &dpd_core::study::fill::FillTrial| (t.pressure.mean - target).abs();
    assert!(miss(&f.trials[2]) < miss(&f.trials[0]).min(miss(&f.trials[1])));
    let best = f
        .trials
        .iter()
        .min_by(|a, b| miss(a).total_cmp(&miss(b)))
        .expect("trials");
    assert_eq!(f.excluded_volume, best.excluded_volume);
    // the fluid run has nothing to fill around
    assert!(pressure_matched_fill(&scene, 0, target, &spec).is_err());
}
