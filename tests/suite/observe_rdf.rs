//! Radial distribution functions (paper eq. 25 in 2D and 3D) and group temperatures.
//!
//! Statistical checks use block-averaged standard errors (50 blocks) and fixed seeds; each bin
//! must lie within 5 standard errors, and the mean squared z-score over the bins must be near 1
//! so that the error bars are neither inflated (a toothless check) nor too small.
//!
//! Exact checks: the shells add up to the ball, the bin count tolerates rounding, and the
//! cells the histograms sort their targets into count every close pair once, periodic and
//! sheared, as the brute-force loop does.

use dpd_core::DpdError;
use dpd_core::geometry::Vect;
use dpd_core::neighbours::VerletList;
use dpd_core::observe::{
    EXCLUSION_THRESHOLD, RadialDistribution, kinetic_temperature_of, kinetic_temperature_where,
    rdf_l2_difference, shell_volume,
};
use dpd_core::parallel::Threads;
use dpd_core::prelude::*;
use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const BLOCKS: usize = 50;

fn uniform<D: Dim>(rng: &mut Xoshiro256PlusPlus, l: Vect<D>) -> Vect<D> {
    Vect::<D>::from_fn(|a| rng.r#gen::<f64>() * l.get(a))
}

fn gaussian(rng: &mut Xoshiro256PlusPlus) -> f64 {
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn name_of(e: DpdError) -> &'static str {
    match e {
        DpdError::InvalidParameter { name, .. } => name,
        other => panic!("unexpected error {other:?}"),
    }
}

/// Every bin within 5 standard errors of 1; returns (max |z|, mean z^2).
fn assert_flat<D: Dim>(rdf: &RadialDistribution<D>, what: &str) -> (f64, f64) {
    let est = rdf.estimates(BLOCKS);
    let mut max_z = 0.0f64;
    let mut z2 = 0.0;
    for (k, e) in est.iter().enumerate() {
        let se = e.stderr.unwrap_or(0.0);
        assert!(se > 0.0, "{what}: bin {k} has no error bar: {e}");
        let z = (e.mean - 1.0) / se;
        assert!(z.abs() < 5.0, "{what}: bin {k}: g = {e}, z = {z:.2}");
        max_z = max_z.max(z.abs());
        z2 += z * z;
    }
    let mean_z2 = z2 / est.len() as f64;
    assert!(
        (0.5..1.6).contains(&mean_z2),
        "{what}: mean z^2 = {mean_z2:.3}, error bars dishonest"
    );
    (max_z, mean_z2)
}

/// Ideal gas around random centres: `g = 1` in every bin, for centres anywhere in the box;
/// returns the RDFs seen from random centres, a corner centre and a middle centre.
fn ideal_gas<D: Dim>(
    l: f64,
    density: f64,
    dq: f64,
    samples: usize,
    seed: u64,
) -> [RadialDistribution<D>; 3] {
    let b = Periodic::<D>::cube(l).unwrap();
    let lengths = b.lengths();
    let n = (density * b.volume()).round() as usize;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let q_max = 0.5 * l;
    let mut random = RadialDistribution::new(&b, dq, q_max).unwrap();
    let mut corner = random.clone();
    let mut middle = random.clone();
    let corner_centre = [Vect::<D>::splat(1e-9)];
    let middle_centre = [lengths * 0.5];
    let mut targets = Vec::with_capacity(n);
    for _ in 0..samples {
        targets.clear();
        targets.extend((0..n).map(|_| uniform::<D>(&mut rng, lengths)));
        let centres: Vec<_> = (0..8).map(|_| uniform::<D>(&mut rng, lengths)).collect();
        random
            .sample(&b, &centres, targets.iter().copied())
            .unwrap();
        corner
            .sample(&b, &corner_centre, targets.iter().copied())
            .unwrap();
        middle
            .sample(&b, &middle_centre, targets.iter().copied())
            .unwrap();
    }
    [random, corner, middle]
}

#[test]
fn ideal_gas_is_flat_2d() {
    // the paper's box and density; dq = 0.05 so the first bins hold enough counts for a
    // Gaussian error bar
    let [random, corner, middle] = ideal_gas::<D2>(10.0, 4.0, 0.05, 2000, 1);
    assert_eq!(random.n_bins(), 100);
    for (rdf, what) in [
        (&random, "2D random"),
        (&corner, "2D corner"),
        (&middle, "2D middle"),
    ] {
        let (max_z, z2) = assert_flat(rdf, what);
        println!("{what}: max |z| = {max_z:.2}, mean z^2 = {z2:.3}");
    }
}

#[test]
fn ideal_gas_is_flat_3d() {
    let [random, corner, middle] = ideal_gas::<D3>(6.0, 3.0, 0.1, 2000, 2);
    assert_eq!(random.n_bins(), 30);
    for (rdf, what) in [
        (&random, "3D random"),
        (&corner, "3D corner"),
        (&middle, "3D middle"),
    ] {
        let (max_z, z2) = assert_flat(rdf, what);
        println!("{what}: max |z| = {max_z:.2}, mean z^2 = {z2:.3}");
    }
}

/// A centre at a corner sees, through the minimum image, exactly what a centre in the middle
/// sees of the same configuration translated (and wrapped) with it.
#[test]
fn corner_centre_sees_through_the_faces() {
    let l = 10.0;
    let b = Periodic::<D2>::cube(l).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let targets: Vec<DVec2> = (0..400)
        .map(|_| uniform::<D2>(&mut rng, b.lengths()))
        .collect();
    let c_corner = DVec2::new(0.013, 9.991);
    let c_middle = DVec2::new(5.0, 5.0);
    let moved: Vec<DVec2> = targets
        .iter()
        .map(|&t| {
            let mut r = t + (c_middle - c_corner);
            b.wrap(&mut r);
            r
        })
        .collect();
    let mut corner = RadialDistribution::new(&b, 0.01, 5.0).unwrap();
    let mut middle = corner.clone();
    corner
        .sample(&b, &[c_corner], targets.iter().copied())
        .unwrap();
    middle
        .sample(&b, &[c_middle], moved.iter().copied())
        .unwrap();
    let mut occupied = 0;
    for ((q, gc), (_, gm)) in corner.g().into_iter().zip(middle.g()) {
        assert!((gc - gm).abs() <= 1e-9 * gm.abs(), "q = {q}: {gc} vs {gm}");
        occupied += usize::from(gc > 0.0);
    }
    assert!(occupied > 200, "{occupied} bins occupied");
    // one target across the x face: 0.013 + 0.03 away
    let mut one = RadialDistribution::new(&b, 0.01, 5.0).unwrap();
    one.sample(&b, &[c_corner], [DVec2::new(l - 0.03, 9.991)])
        .unwrap();
    assert!((one.exclusion_radius(EXCLUSION_THRESHOLD).unwrap() - 0.04).abs() < 1e-12);
}

/// Sites of a simple (square / cubic) lattice of spacing `a`, `m` per side, centre on one site
/// and the other sites as targets: `g = 0` below the spacing, the first peak in the bin of the
/// spacing with exactly the expected height, and the exclusion radius at that bin's lower edge.
fn lattice<D: Dim>(m: usize) {
    let a = 1.005; // a / dq = 100.5: the spacing sits mid-bin, far from any edge
    let l = m as f64 * a;
    let b = Periodic::<D>::cube(l).unwrap();
    let half = m / 2;
    let centre = Vect::<D>::splat(half as f64 * a);
    let mut targets = Vec::new();
    for k in 0..m.pow(D::D as u32) {
        let idx: Vec<usize> = (0..D::D).map(|ax| (k / m.pow(ax as u32)) % m).collect();
        if idx.iter().all(|&i| i == half) {
            continue;
        }
        targets.push(Vect::<D>::from_fn(|ax| idx[ax] as f64 * a));
    }
    let n_t = targets.len();
    let mut rdf = RadialDistribution::with_default_dq(&b, 0.5 * l - 0.01).unwrap();
    rdf.sample(&b, &[centre], targets.iter().copied()).unwrap();
    rdf.sample(&b, &[centre], targets.iter().copied()).unwrap();
    let g = rdf.g();
    let dq = rdf.dq();
    let first = g.iter().position(|&(_, g)| g > 0.0).unwrap();
    assert_eq!(first, 100, "{}: first occupied bin", D::NAME);
    assert!(g[..100].iter().all(|&(_, g)| g == 0.0));
    assert!((g[first].0 - a).abs() < 0.5 * dq, "peak at {}", g[first].0);
    // 2 d nearest neighbours, normalised by eq. 25 with the exact shell
    let expected = (2 * D::D) as f64 / (n_t as f64 / b.volume() * shell_volume::<D>(1.0, dq));
    assert!(
        (g[first].1 / expected - 1.0).abs() < 1e-12,
        "{} vs {expected}",
        g[first].1
    );
    // the first peak is the largest value of g (shells grow with q, neighbours per shell do not
    // grow as fast at these distances)
    let max = g.iter().map(|&(_, g)| g).fold(0.0, f64::max);
    assert_eq!(max, g[first].1);
    // next shell: the diagonal a sqrt(2), 2 d (d - 1) sites
    let second = first + 1 + g[first + 1..].iter().position(|&(_, g)| g > 0.0).unwrap();
    assert_eq!(second, (a * 2f64.sqrt() / dq) as usize);
    let radius = rdf.exclusion_radius(EXCLUSION_THRESHOLD).unwrap();
    assert!((radius - 1.00).abs() < 1e-12, "exclusion radius {radius}");
    // every target within range is counted once per sample
    let in_range = targets
        .iter()
        .filter(|&&t| b.minimum_image(t - centre).0.length_squared().sqrt() < rdf.range())
        .count();
    let counted: f64 = g
        .iter()
        .enumerate()
        .map(|(k, &(_, g))| g * n_t as f64 / b.volume() * shell_volume::<D>(k as f64 * dq, dq))
        .sum();
    assert!(
        (counted - in_range as f64).abs() < 1e-9,
        "{counted} vs {in_range}"
    );
}

#[test]
fn square_lattice() {
    lattice::<D2>(10);
}

#[test]
fn cubic_lattice() {
    lattice::<D3>(6);
}

#[test]
fn fluid_fluid_ideal_gas_and_pair_list() {
    let b = Periodic::<D2>::cube(10.0).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut rdf = RadialDistribution::new(&b, 0.05, 5.0).unwrap();
    let mut pos = Vec::new();
    for _ in 0..800 {
        pos.clear();
        pos.extend((0..200).map(|_| uniform::<D2>(&mut rng, b.lengths())));
        rdf.sample_pairs(&b, &pos).unwrap();
    }
    let (max_z, z2) = assert_flat(&rdf, "2D pairs");
    println!("2D pairs: max |z| = {max_z:.2}, mean z^2 = {z2:.3}");

    // Verlet-list pairs give the same histogram as all pairs, up to the list's cutoff
    for seed in [5, 6] {
        let b3 = Periodic::<D3>::cube(6.0).unwrap();
        let mut p = Particles::random_fluid(&b3, 648, 1.0, 1.0, seed).unwrap();
        let mut list = VerletList::new(&b3, 1.0, 0.3).unwrap();
        list.build(&mut p, &b3, 0, Threads::serial()).unwrap();
        let mut all = RadialDistribution::new(&b3, 0.01, list.cutoff()).unwrap();
        let mut listed = all.clone();
        all.sample_pairs(&b3, p.positions()).unwrap();
        listed
            .sample_pair_list(&b3, p.positions(), list.pairs())
            .unwrap();
        assert_eq!(all.g(), listed.g());
        assert!(all.g().iter().filter(|&&(_, g)| g > 0.0).count() > 80);
    }
}

#[test]
fn l2_difference() {
    let [a, corner, _] = ideal_gas::<D2>(10.0, 4.0, 0.05, 200, 7);
    assert_eq!(rdf_l2_difference(&a, &a, 5.0).unwrap(), 0.0);
    let d = rdf_l2_difference(&a, &corner, 2.0).unwrap();
    assert_eq!(d, rdf_l2_difference(&corner, &a, 2.0).unwrap());
    let manual: f64 = a
        .g()
        .iter()
        .zip(corner.g())
        .filter(|((q, _), _)| *q < 2.0)
        .map(|((_, x), (_, y))| (x - y).powi(2) * 0.05)
        .sum::<f64>()
        .sqrt();
    assert!((d - manual).abs() < 1e-14 && d > 0.0);
    // a lattice is far from an ideal gas
    let b = Periodic::<D2>::cube(10.0).unwrap();
    let mut lat = RadialDistribution::new(&b, 0.05, 5.0).unwrap();
    let sites: Vec<DVec2> = (0..100)
        .map(|k| DVec2::new((k % 10) as f64, (k / 10) as f64) + 0.5)
        .collect();
    lat.sample_pairs(&b, &sites).unwrap();
    let far = rdf_l2_difference(&a, &lat, 2.0).unwrap();
    println!("ideal vs ideal (corner) L2 = {d:.4}, ideal vs lattice L2 = {far:.4}");
    assert!(far > 10.0 * d);
}

#[test]
fn rejected_inputs_are_named() {
    let b = Periodic::<D2>::new(DVec2::new(10.0, 6.0)).unwrap();
    for dq in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert_eq!(
            name_of(RadialDistribution::new(&b, dq, 2.0).unwrap_err()),
            "dq"
        );
    }
    // 3.5 fits along x (10) but not along y (6)
    for q_max in [3.5, 0.0, -1.0, f64::NAN, 0.005] {
        let e = RadialDistribution::new(&b, 0.01, q_max).unwrap_err();
        assert_eq!(name_of(e.clone()), "q_max", "{q_max}: {e}");
    }
    assert!(RadialDistribution::new(&b, 0.01, 3.0).is_ok());

    let mut rdf = RadialDistribution::new(&b, 0.01, 3.0).unwrap();
    let c = [DVec2::new(1.0, 1.0)];
    assert_eq!(name_of(rdf.sample(&b, &[], c).unwrap_err()), "centres");
    assert_eq!(name_of(rdf.sample(&b, &c, []).unwrap_err()), "targets");
    let bad = DVec2::new(f64::NAN, 1.0);
    assert_eq!(name_of(rdf.sample(&b, &c, [bad]).unwrap_err()), "targets");
    assert_eq!(name_of(rdf.sample_pairs(&b, &c).unwrap_err()), "positions");
    let two = [c[0], DVec2::new(2.0, 2.0)];
    let e = rdf.sample_pair_list(&b, &two, [[0, 2]]).unwrap_err();
    assert_eq!(name_of(e), "pairs");
    assert_eq!(rdf.samples(), 0, "rejected samples leave no trace");
    assert_eq!(rdf.exclusion_radius(EXCLUSION_THRESHOLD), None);

    let mut coarse = RadialDistribution::new(&b, 0.02, 3.0).unwrap();
    let mut short = RadialDistribution::new(&b, 0.01, 2.0).unwrap();
    assert_eq!(
        name_of(rdf_l2_difference(&rdf, &rdf, 1.0).unwrap_err()),
        "samples"
    );
    rdf.sample(&b, &c, two).unwrap();
    coarse.sample(&b, &c, two).unwrap();
    short.sample(&b, &c, two).unwrap();
    assert_eq!(
        name_of(rdf_l2_difference(&rdf, &coarse, 1.0).unwrap_err()),
        "dq"
    );
    assert_eq!(
        name_of(rdf_l2_difference(&rdf, &short, 1.0).unwrap_err()),
        "n_bins"
    );
    assert_eq!(
        name_of(rdf_l2_difference(&rdf, &rdf, 3.5).unwrap_err()),
        "r_max"
    );
    assert_eq!(
        name_of(rdf_l2_difference(&rdf, &rdf, 0.0).unwrap_err()),
        "r_max"
    );
}

/// Velocities with exactly known kinetic energy: each group of `2 d` particles of one species
/// moves with `+-s` along each axis (zero own momentum); then every particle gets `drift[species]`,
/// a common drift, and the streaming profile.
fn two_species<D: Dim, B: Boundary<D>>(
    b: &B,
    n: [usize; 2],
    mass: [f64; 2],
    scale: [f64; 2],
    drift: [Vect<D>; 2],
    common: Vect<D>,
) -> Particles<D> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let mut p = Particles::new();
    for s in 0..2 {
        for k in 0..n[s] {
            let axis = (k / 2) % D::D;
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let v = Vect::<D>::from_fn(|a| if a == axis { sign * scale[s] } else { 0.0 });
            let r = uniform::<D>(&mut rng, b.lengths());
            p.push(r, v + drift[s] + common, mass[s], s as u16).unwrap();
        }
    }
    p.add_streaming_velocity(b);
    p
}

fn check_groups<D: Dim>() {
    let b = LeesEdwards::<D>::steady(8.0, 0.7).unwrap();
    let n = [240usize, 48];
    let (m, s) = ([1.0, 2.5], [1.3, 0.4]);
    let d = D::D as f64;
    let common = Vect::<D>::from_fn(|a| 0.3 - 0.2 * a as f64);
    let solvent = |sp: u16| sp == 0;
    let bodies = |sp: u16| sp == 1;
    // each group's share of the `d (N - 1)` degrees of freedom: `N_g - M_g / M`
    let m_all = n[0] as f64 * m[0] + n[1] as f64 * m[1];
    let share = [0, 1].map(|g| n[g] as f64 - n[g] as f64 * m[g] / m_all);
    let n_all = (n[0] + n[1]) as f64;
    assert!((share[0] + share[1] - (n_all - 1.0)).abs() < 1e-12);

    // no relative drift: each group holds `N_g m s^2` of twice the kinetic energy, to round-off
    let p = two_species::<D, _>(&b, n, m, s, [Vect::<D>::ZERO; 2], common);
    let t0 = kinetic_temperature_where(&p, &b, solvent);
    let t1 = kinetic_temperature_where(&p, &b, bodies);
    let e0 = n[0] as f64 * m[0] * s[0] * s[0] / (d * share[0]);
    let e1 = n[1] as f64 * m[1] * s[1] * s[1] / (d * share[1]);
    assert!((t0 / e0 - 1.0).abs() < 1e-12, "{t0} vs {e0}");
    assert!((t1 / e1 - 1.0).abs() < 1e-12, "{t1} vs {e1}");
    let total = kinetic_temperature(&p, &b);
    let combined = (share[0] * t0 + share[1] * t1) / (n_all - 1.0);
    assert!(
        (combined / total - 1.0).abs() < 1e-13,
        "{combined} vs {total}"
    );
    // the domain temperature against its value from the construction: twice the kinetic
    // energy `sum_g N_g m_g s_g^2` (the groups carry no drift, the common one is removed)
    // over the `d (N - 1)` degrees of freedom
    let twice_ke = n[0] as f64 * m[0] * s[0] * s[0] + n[1] as f64 * m[1] * s[1] * s[1];
    let expected = twice_ke / (d * (n_all - 1.0));
    assert!(
        (total / expected - 1.0).abs() < 1e-12,
        "{total} vs {expected}"
    );
    // every species selected is the whole system: the domain temperature bit for bit
    assert_eq!(kinetic_temperature_where(&p, &b, |_| true), total);
    assert_eq!(kinetic_temperature_where(&p, &b, |sp| sp == 7), 0.0);
    // selecting by storage index is the same group as selecting by species
    let by_index = kinetic_temperature_of(&p, &b, |k| p.species()[k] == 1);
    assert_eq!(by_index, t1);

    // the groups drift against each other at zero total momentum: the drift of a group relative
    // to the whole system is part of its temperature (whole-system centre of mass subtracted)
    let w = Vect::<D>::from_fn(|a| if a == 0 { 0.5 } else { 0.0 });
    let w1 = w * -(n[0] as f64 * m[0] / (n[1] as f64 * m[1]));
    let p = two_species::<D, _>(&b, n, m, s, [w, w1], common);
    let t0 = kinetic_temperature_where(&p, &b, solvent);
    let t1 = kinetic_temperature_where(&p, &b, bodies);
    let e0 = n[0] as f64 * m[0] * (s[0] * s[0] + w.length_squared()) / (d * share[0]);
    let e1 = n[1] as f64 * m[1] * (s[1] * s[1] + w1.length_squared()) / (d * share[1]);
    assert!((t0 / e0 - 1.0).abs() < 1e-12, "{t0} vs {e0}");
    assert!((t1 / e1 - 1.0).abs() < 1e-12, "{t1} vs {e1}");
    let combined = (share[0] * t0 + share[1] * t1) / (n_all - 1.0);
    assert!((combined / kinetic_temperature(&p, &b) - 1.0).abs() < 1e-13);
}

#[test]
fn group_temperatures_exact_2d() {
    check_groups::<D2>();
}

#[test]
fn group_temperatures_exact_3d() {
    check_groups::<D3>();
}

/// Maxwell-Boltzmann velocities at two temperatures, species mixed at random, under shear: each
/// group reads its own temperature within 5 sigma (`sigma = kBT sqrt(2 / (d N_S))`), and the
/// groups recombine exactly to the domain temperature.
#[test]
fn group_temperatures_thermal() {
    let b = LeesEdwards::<D3>::steady(8.0, 1.1).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let kbt: [f64; 2] = [1.0, 0.5];
    let mut p = Particles::new();
    let mut n = [0usize; 2];
    for _ in 0..3000 {
        let sp = usize::from(rng.r#gen::<f64>() < 0.2);
        n[sp] += 1;
        let sd = kbt[sp].sqrt();
        let v = DVec3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng)) * sd;
        p.push(uniform::<D3>(&mut rng, b.lengths()), v, 1.0, sp as u16)
            .unwrap();
    }
    p.add_streaming_velocity(&b);
    let t: Vec<f64> = (0..2u16)
        .map(|sp| kinetic_temperature_where(&p, &b, |x| x == sp))
        .collect();
    for sp in 0..2 {
        let sigma = kbt[sp] * (2.0 / (3.0 * n[sp] as f64)).sqrt();
        let z = (t[sp] - kbt[sp]) / sigma;
        println!(
            "species {sp}: N = {}, kBT = {:.4} (z = {z:.2})",
            n[sp], t[sp]
        );
        assert!(z.abs() < 5.0);
    }
    let total = kinetic_temperature(&p, &b);
    let share = n.map(|k| k as f64 * (1.0 - 1.0 / 3000.0));
    let combined = (share[0] * t[0] + share[1] * t[1]) / (3000.0 - 1.0);
    assert!((combined / total - 1.0).abs() < 1e-13);
}

// ---------------------------------------------------------------- shells, bins and cells

#[test]
fn shell_volumes_sum_to_the_ball() {
    let dq = 0.01;
    let area: f64 = (0..100)
        .map(|k| shell_volume::<D2>(k as f64 * dq, dq))
        .sum();
    assert!((area - std::f64::consts::PI).abs() < 1e-12);
    let vol: f64 = (0..100)
        .map(|k| shell_volume::<D3>(k as f64 * dq, dq))
        .sum();
    assert!((vol - 4.0 / 3.0 * std::f64::consts::PI).abs() < 1e-12);
    // the paper's 2 pi q dq agrees to O(dq / q)
    let q = 2.0;
    let rel = shell_volume::<D2>(q, dq) / (2.0 * std::f64::consts::PI * q * dq) - 1.0;
    assert!((rel - dq / (2.0 * q)).abs() < 1e-12);
}

#[test]
fn bin_count_tolerates_rounding() {
    let b = Periodic::<D2>::cube(10.0).unwrap();
    assert_eq!(RadialDistribution::new(&b, 0.1, 0.3).unwrap().n_bins(), 3);
    assert_eq!(
        RadialDistribution::with_default_dq(&b, 5.0)
            .unwrap()
            .n_bins(),
        500
    );
    let b3 = Periodic::<D3>::new(DVec3::new(4.0, 5.0, 6.0)).unwrap();
    assert!(RadialDistribution::new(&b3, 0.1, 2.0).is_ok());
}

/// Every target closer than `range` to every centre is counted once, in its bin, as the
/// brute-force loop over all targets counts it: `RadialDistribution::sample` sorts the targets
/// into cells at least `range` wide, and each centre's counts (one sample per centre, read back
/// from `g` times the normalisation) equal those of the minimum image of every target; some
/// positions lie outside the box (as between list rebuilds).
fn finds_every_close_target<D: Dim, B: Boundary<D>>(boundary: &B, range: f64, seed: u64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let l = boundary.lengths();
    let mut point = || Vect::<D>::from_fn(|a| rng.gen_range(-0.3..l.get(a) + 0.3));
    let targets: Vec<Vect<D>> = (0..3000).map(|_| point()).collect();
    let centres: Vec<Vect<D>> = (0..200).map(|_| point()).collect();
    let dq = range / 15.0;
    let mut rdf = RadialDistribution::new(boundary, dq, range).expect("rdf");
    let n_bins = rdf.n_bins();
    let mut close = 0;
    let mut want = Vec::new();
    for &c in &centres {
        rdf.sample(boundary, &[c], targets.iter().copied())
            .expect("sample");
        let mut counts = vec![0u64; n_bins];
        for &t in &targets {
            let k = boundary.minimum_image(t - c).0.length_squared().sqrt() / dq;
            if k < n_bins as f64 {
                counts[k as usize] += 1;
                close += 1;
            }
        }
        want.push(counts);
    }
    let norm = targets.len() as f64 / boundary.volume();
    for (k, bin) in rdf.bins().iter().enumerate() {
        let shell = shell_volume::<D>(k as f64 * dq, dq);
        for (s, &g) in bin.samples().iter().enumerate() {
            let got = (g * norm * shell).round() as u64;
            assert_eq!(got, want[s][k], "centre {} bin {k}", centres[s]);
        }
    }
    assert!(close > 100, "the check saw only {close} close pairs");
}

#[test]
fn cells_find_every_pair_periodic_and_sheared() {
    finds_every_close_target::<D2, _>(&Periodic::<D2>::cube(12.0).unwrap(), 1.5, 1);
    finds_every_close_target::<D3, _>(&Periodic::<D3>::cube(7.0).unwrap(), 1.2, 2);
    for (k, time) in [0.0, 3.7, 11.2, 40.0].into_iter().enumerate() {
        let mut b2 = LeesEdwards::<D2>::steady(12.0, 0.13).unwrap();
        b2.set_time(time).unwrap();
        finds_every_close_target::<D2, _>(&b2, 1.5, 10 + k as u64);
        let mut b3 = LeesEdwards::<D3>::steady(7.0, 0.21).unwrap();
        b3.set_time(time).unwrap();
        finds_every_close_target::<D3, _>(&b3, 1.2, 20 + k as u64);
    }
}

/// A box of fewer than three cells of the range along an axis (the `3^d` cells around a centre
/// would repeat a cell) falls back to the brute-force loop: its counts are still every close
/// target once.
#[test]
fn a_box_of_fewer_than_three_cells_falls_back() {
    finds_every_close_target::<D2, _>(&Periodic::<D2>::cube(5.0).unwrap(), 2.0, 3);
}
