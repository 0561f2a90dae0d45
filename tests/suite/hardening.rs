//! The inputs that once ended in a panic, a hang, a huge allocation or a silently wrong
//! result (issue 12), each now refused with a named error, or served correctly, and checked
//! here through the public API. The heap is counted by the allocator of `counting`.

use crate::common::*;
use crate::counting;
use dpd_core::bodies::{MAX_SITES, SiteLayout};
use dpd_core::forces::pair_loop::brute_force;
use dpd_core::forces::{Coefficients, Interactions, MAX_SPECIES, PairContext, Pass};
use dpd_core::neighbours::CellGrid;
use dpd_core::noise::PairNoise;
use dpd_core::observe::total_momentum;
use dpd_core::prelude::*;
use glam::{DVec2, DVec3};

/// The name of an `InvalidParameter`, or a panic naming what came instead.
fn name_of<T: std::fmt::Debug>(r: dpd_core::Result<T>) -> &'static str {
    match r {
        Err(DpdError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

/// Heap memory a simulation of `n` ideal-gas particles holds in a cube of side `l` after a few
/// steps, by its own account and by the allocator's count of the build and the steps.
fn held<D: Dim>(l: f64, n: usize) -> (usize, usize) {
    counting::reset();
    let b = Periodic::<D>::cube(l).expect("box");
    let p = Particles::random_fluid(&b, n, 1.0, 1.0, 3).expect("particles");
    let mut sim = SimulationBuilder::new(b, p, conservative_force(0.0))
        .threads(1)
        .build()
        .expect("a huge box with few particles builds");
    for _ in 0..5 {
        sim.step().expect("and steps");
    }
    (sim.memory_bytes(), counting::usage().peak)
}

#[test]
fn a_huge_box_with_few_particles_holds_memory_in_proportion_to_them() {
    // The cell grid is capped at max(4 N, 4096) cells: a box of side 10^6 (2D) or 10^5 (3D),
    // which half-size cells would cut into 2^40 or 2^51 cells, holds no more than a box of
    // normal density with the same particles, and ten times the particles hold about ten
    // times the memory.
    for (dim, huge, dense, n) in [(2, 1e6, 22.4, 2000), (3, 1e5, 8.7, 2000)] {
        let ((huge_own, huge_peak), (dense_own, dense_peak), (ten_own, _)) = if dim == 2 {
            (
                held::<D2>(huge, n),
                held::<D2>(dense, n),
                held::<D2>(huge, 10 * n),
            )
        } else {
            (
                held::<D3>(huge, n),
                held::<D3>(dense, n),
                held::<D3>(huge, 10 * n),
            )
        };
        eprintln!(
            "{dim}D, N = {n}: huge box {huge_own} bytes (peak heap {huge_peak}), dense box \
             {dense_own} ({dense_peak}); 10 N in the huge box {ten_own}"
        );
        assert!(
            huge_own <= 2 * dense_own,
            "{dim}D: {huge_own} bytes in the huge box against {dense_own} at normal density"
        );
        assert!(
            huge_peak <= 2 * dense_peak.max(1 << 20),
            "{dim}D: the build and steps peaked at {huge_peak} bytes against {dense_peak}"
        );
        // per particle: 10 N costs about 10 times as much (the grid grows with N too)
        let ratio = ten_own as f64 / huge_own as f64;
        assert!(
            (5.0..=12.0).contains(&ratio),
            "{dim}D: memory grew {ratio:.2} times for 10 times the particles"
        );
    }
}

#[test]
fn layouts_refuse_site_counts_beyond_the_bound_before_allocating() {
    for radius in [1e300, 1e8, f64::MAX] {
        counting::reset();
        assert_eq!(name_of(SiteLayout::ring(radius)), "radius", "{radius}");
        let used = counting::usage();
        assert!(
            used.largest < 1 << 16,
            "ring({radius}) allocated {} bytes before refusing",
            used.largest
        );
    }
    assert!(SiteLayout::ring(RING_LIMIT_RADIUS).is_ok());
    for n in [MAX_SITES + 1, usize::MAX] {
        counting::reset();
        assert_eq!(name_of(SiteLayout::polygon(n, 1.0)), "sites");
        assert!(counting::usage().largest < 1 << 16);
    }
    assert_eq!(
        SiteLayout::polygon(MAX_SITES, 200.0)
            .expect("at the bound")
            .len(),
        MAX_SITES
    );
    let too_many = vec![DVec2::ZERO; MAX_SITES + 1];
    assert_eq!(name_of(SiteLayout::<D2>::from_offsets(too_many)), "sites");
    // offsets whose sum or squares overflow: refused, never a layout of NaN offsets
    let huge = 1.5e308;
    for offsets in [
        vec![DVec2::new(huge, 0.0), DVec2::new(huge, 1.0)],
        vec![DVec2::new(1e200, 0.0), DVec2::new(-1e200, 0.0)],
    ] {
        assert_eq!(
            name_of(SiteLayout::<D2>::from_offsets(offsets)),
            "site offset"
        );
    }
}

/// A ring just inside [`MAX_SITES`].
const RING_LIMIT_RADIUS: f64 = 160.0;

#[test]
fn species_tables_are_bounded_and_their_lookups_checked() {
    let c = PairCoefficients::from_sigma_kbt(25.0, 3.0, 1.0).expect("c");
    for n in [0, MAX_SPECIES + 1, 65_535] {
        counting::reset();
        assert_eq!(name_of(SpeciesTable::new(n, c)), "n_species", "{n}");
        assert!(counting::usage().largest < 1 << 16, "{n} species allocated");
    }
    let mut t = SpeciesTable::new(3, c).expect("table");
    let special = PairCoefficients { a: 40.0, ..c };
    t.set(1, 2, special).expect("set");
    assert_eq!(t.pair(2, 1), Ok(special));
    assert!(matches!(
        t.pair(0, 3),
        Err(DpdError::UnknownSpecies {
            index: 1,
            species: 3,
            n_species: 3
        })
    ));
    assert!(matches!(
        t.pair(7, 0),
        Err(DpdError::UnknownSpecies { index: 0, .. })
    ));
    // the unchecked lookup of the pair loop: species (0, 5) of 3 used to read entry 5, which
    // is pair (1, 2); now it is NaN, never another pair's entry, never a panic
    let unknown = Coefficients::get(&t, 0, 5);
    assert!(unknown.a.is_nan() && unknown.gamma.is_nan() && unknown.sigma.is_nan());
    assert!(Coefficients::get(&t, u16::MAX, u16::MAX).a.is_nan());
    assert_eq!(Coefficients::get(&t, 2, 1), special);
    // and so through the public brute-force sum: forces that are not finite, not a panic
    let force: Dpd<WeightS2, SpeciesTable> = Dpd::new(WeightS2, t, 1.0).expect("force");
    let b = Periodic::<D2>::cube(5.0).expect("box");
    let mut p = Particles::<D2>::new();
    p.push(DVec2::new(1.0, 1.0), DVec2::ZERO, 1.0, 0)
        .expect("push");
    p.push(DVec2::new(1.5, 1.0), DVec2::ZERO, 1.0, 9)
        .expect("push");
    let ctx = PairContext::new(PairNoise::new(1), 0, 0.01);
    let (f, _) = brute_force(&p, None, &b, &force, &ctx).expect("brute force");
    assert!(
        !f[0].is_finite(),
        "an unknown species gave the force {}",
        f[0]
    );
    // a simulation refuses it by name before any force is computed
    assert!(matches!(
        SimulationBuilder::new(b, p, force).build(),
        Err(DpdError::UnknownSpecies { species: 9, .. })
    ));
}

#[test]
fn coefficients_that_overflow_are_refused() {
    // gamma = sigma^2 / (2 kBT) and sigma = sqrt(2 gamma kBT) can overflow or vanish from
    // finite inputs; each is refused by name instead of returning an infinite coefficient
    assert_eq!(
        name_of(PairCoefficients::from_sigma_kbt(25.0, 1e200, 1.0)),
        "gamma"
    );
    assert_eq!(
        name_of(PairCoefficients::from_sigma_kbt(25.0, 3.0, 5e-324)),
        "gamma"
    );
    assert_eq!(
        name_of(PairCoefficients::from_gamma_kbt(25.0, 1e300, 1e300)),
        "sigma"
    );
    assert!(matches!(
        PairCoefficients::from_sigma_kbt(25.0, 1e-200, 1.0),
        Err(DpdError::InconsistentThermostat { .. })
    ));
    let ok = PairCoefficients::from_gamma_kbt(25.0, 4.5, 1.0).expect("paper");
    assert_eq!((ok.gamma, ok.sigma), (4.5, 3.0));
}

#[test]
fn lees_edwards_clocks_refuse_times_without_an_offset() {
    let mut b = LeesEdwards::<D2>::steady(10.0, 0.1).expect("box");
    b.set_time(2.5).expect("a finite time");
    assert!((b.image_offset() - 2.5).abs() < 1e-12);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(name_of(b.set_time(bad)), "time", "{bad}");
    }
    // gamma L_y = 0.5 * 1e308 * 10 overflows: no finite offset exists at that time
    let mut fast = LeesEdwards::<D2>::steady(10.0, 0.5).expect("box");
    assert_eq!(name_of(fast.set_time(1e308)), "time");
    assert_eq!(fast.time(), 0.0);
    // a refused time leaves the clock as it was
    assert_eq!(b.time(), 2.5);
    assert!((b.image_offset() - 2.5).abs() < 1e-12);
    // oscillatory: any finite time has a finite offset
    let mut osc = LeesEdwards::<D3>::new(
        DVec3::splat(6.0),
        ShearProtocol::Oscillatory {
            strain_amplitude: 0.5,
            angular_frequency: 0.3,
        },
    )
    .expect("box");
    osc.set_time(1e300).expect("bounded strain");
    assert!(osc.image_offset().abs() <= 3.0);
    assert_eq!(name_of(osc.set_time(f64::NAN)), "time");
}

#[test]
fn a_cell_outside_the_grid_and_a_short_velocity_slice_are_errors() {
    let grid = CellGrid::<D2>::new(DVec2::splat(10.0), 1.3, 400).expect("grid");
    let n = grid.n_cells();
    // cells at least as wide as the range: a 3 x 3 stencil, as 3 rows of 3 cells
    assert_eq!(grid.stencil_rows(n - 1).expect("last cell").len(), 3);
    for c in [n, n + 7, usize::MAX] {
        assert_eq!(name_of(grid.stencil_rows(c)), "cell", "{c}");
    }
    let grid3 = CellGrid::<D3>::new(DVec3::splat(6.0), 1.3, 600).expect("grid");
    // 3 x 3 rows of 3 cells in 3D
    assert_eq!(grid3.stencil_rows(0).expect("first cell").len(), 9);
    assert_eq!(name_of(grid3.stencil_rows(grid3.n_cells())), "cell");

    let (b, p) = fluid::<D2>(5.0, 4.0, 1.0, 4);
    let ctx = PairContext::new(PairNoise::new(1), 0, 0.01);
    let short = vec![DVec2::ZERO; p.len() - 1];
    assert!(matches!(
        brute_force(&p, Some(&short), &b, &paper_force(1.0), &ctx),
        Err(DpdError::LengthMismatch {
            name: "velocities",
            ..
        })
    ));
}

/// The largest difference between `got` and `want`, relative to the largest of `want`.
fn relative_difference<V: Vector>(got: &[V], want: &[V]) -> f64 {
    let scale = want
        .iter()
        .map(|f| f.length_squared().sqrt())
        .fold(0.0, f64::max);
    got.iter()
        .zip(want)
        .map(|(a, b)| (*a - *b).length_squared().sqrt())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn a_list_made_for_another_box_is_refused() {
    // the list of a 10 x 10 box asked to serve a 12 x 12 one would miss every pair across
    // the faces that differ; it refuses by name instead, in refresh and in compute
    let (b10, mut p) = fluid::<D2>(10.0, 4.0, 1.0, 5);
    let b10 = SimBox::from(b10);
    let b12 = SimBox::from(Periodic::<D2>::cube(12.0).expect("box"));
    let mut inter = Interactions::new(Box::new(paper_force(1.0)), &b10, 0.3).expect("interactions");
    assert_eq!(name_of(inter.refresh(&mut p, &b12, 0)), "boundary");
    inter.refresh(&mut p, &b10, 0).expect("the right box");
    let ctx = PairContext::new(PairNoise::new(2), 0, 0.01);
    assert_eq!(
        name_of(inter.compute(&mut p, None, &b12, &ctx, Pass::All, false)),
        "boundary"
    );
    // a Lees-Edwards box of the same size is served (same sides), and a sheared one of
    // another size is refused
    let le = SimBox::from(LeesEdwards::<D2>::steady(12.0, 0.1).expect("box"));
    let mut inter_le =
        Interactions::new(Box::new(paper_force(1.0)), &b10, 0.3).expect("interactions");
    assert_eq!(name_of(inter_le.refresh(&mut p, &le, 0)), "boundary");
}

#[test]
fn a_list_serves_only_the_particle_set_it_was_built_for() {
    let ctx = PairContext::new(PairNoise::new(3), 4, 0.01);
    let force = paper_force(1.0);
    let (b, mut a) = fluid::<D2>(8.0, 4.0, 1.0, 6);
    let b = SimBox::from(b);
    let (_, mut other) = fluid::<D2>(8.0, 4.0, 1.0, 7);
    assert_eq!(a.len(), other.len());
    let mut inter = Interactions::new(Box::new(force), &b, 0.3).expect("interactions");
    inter.refresh(&mut a, &b, 0).expect("built for a");
    // another set of the same size: computing with a's list is an error, not a's pairs
    assert_eq!(
        name_of(inter.compute(&mut other, None, &b, &ctx, Pass::All, false)),
        "neighbour list"
    );
    // refreshing for it rebuilds, and the forces are the brute-force ones of the new set
    assert!(
        inter.refresh(&mut other, &b, 1).expect("refresh"),
        "no rebuild"
    );
    inter
        .compute(&mut other, None, &b, &ctx, Pass::All, false)
        .expect("compute");
    let (want, _) = brute_force(&other, None, &b, &force, &ctx).expect("brute force");
    assert!(relative_difference(other.forces(), &want) < 1e-12);
    // a particle added to a set changes it: the old list is refused again
    inter.refresh(&mut a, &b, 2).expect("back to a");
    a.push(DVec2::new(4.0, 4.0), DVec2::ZERO, 1.0, 0)
        .expect("push");
    assert_eq!(
        name_of(inter.compute(&mut a, None, &b, &ctx, Pass::All, false)),
        "neighbour list"
    );
    assert!(inter.refresh(&mut a, &b, 3).expect("refresh"));
    inter
        .compute(&mut a, None, &b, &ctx, Pass::All, false)
        .expect("compute");
    let (want, _) = brute_force(&a, None, &b, &force, &ctx).expect("brute force");
    assert!(relative_difference(a.forces(), &want) < 1e-12);
}

#[test]
fn a_simulation_whose_particles_are_swapped_rebuilds_and_steps_on_them() {
    // Without noise the trajectory does not depend on the step number: a simulation whose
    // particle set is replaced through `particles_mut` must step like a fresh simulation of
    // the new set (its list is keyed to the set, so it rebuilds), with the forces of the new
    // set at every step. (Not bit for bit: the fresh run's list was built at other positions,
    // so its pairs are summed in another order.)
    let force = conservative_force(25.0);
    let build = |p: Particles<D2>| {
        SimulationBuilder::new(Periodic::<D2>::cube(8.0).expect("box"), p, force)
            .dt(0.005)
            .threads(1)
            .build()
            .expect("sim")
    };
    let ctx = PairContext::new(PairNoise::new(0), 0, 0.005);
    let forces_are_exact = |sim: &Simulation<D2>, label: &str| {
        let (want, _) =
            brute_force(sim.particles(), None, sim.boundary(), &force, &ctx).expect("brute force");
        let d = relative_difference(sim.particles().forces(), &want);
        assert!(
            d < 1e-12,
            "{label}: forces differ from brute force by {d:e}"
        );
    };
    let (_, a) = fluid::<D2>(8.0, 4.0, 0.5, 8);
    let (_, other) = fluid::<D2>(8.0, 4.0, 0.5, 9);
    let mut fresh = build(other);
    let replacement = fresh.particles().clone();
    let mut swapped = build(a);
    for _ in 0..7 {
        swapped.step().expect("step");
    }
    *swapped.particles_mut() = replacement;
    for step in 0..20 {
        swapped.step().expect("swapped");
        fresh.step().expect("fresh");
        forces_are_exact(&swapped, &format!("step {step} after the swap"));
        let ps = by_id(swapped.particles(), swapped.particles().positions());
        let pf = by_id(fresh.particles(), fresh.particles().positions());
        let apart = ps
            .iter()
            .zip(&pf)
            .map(|(x, y)| swapped.boundary().minimum_image(*x - *y).0.length())
            .fold(0.0, f64::max);
        assert!(apart < 1e-9, "step {step}: {apart:e} from the fresh run");
    }
    // and the same set put back after it moved on is served from a list for it
    let saved = swapped.particles().clone();
    for _ in 0..3 {
        swapped.step().expect("step");
    }
    *swapped.particles_mut() = saved;
    for step in 0..5 {
        swapped.step().expect("step on the restored set");
        forces_are_exact(&swapped, &format!("step {step} after the restore"));
    }
}

#[test]
fn a_box_with_one_huge_side_builds_or_refuses() {
    // The grid's coarsening halved the axis with the most cells per length; in a box of
    // 8 x 7 x 1e300 that was x or y once they were at their floor, so the loop never ended
    // while z kept the total above the budget (found by tests/properties.rs). It now coarsens
    // only the axes above their floor.
    let (done, finished) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let b = Periodic::<D3>::new(DVec3::new(8.0, 7.0, 1e300)).expect("box");
        let p = Particles::random_fluid(&b, 100, 1.0, 1.0, 1).expect("particles");
        let built = SimulationBuilder::new(b, p, conservative_force(25.0))
            .threads(1)
            .build()
            .and_then(|mut sim| sim.run(10));
        let _ = done.send(built);
    });
    // a hang detector, not a speed check: the build takes milliseconds when it ends
    match finished.recv_timeout(std::time::Duration::from_secs(60)) {
        // the grid coarsens z until the cells fit the budget: the box builds and steps
        Ok(r) => assert!(r.is_ok(), "{r:?}"),
        Err(_) => panic!("building a simulation in a box of 8 x 7 x 1e300 did not end"),
    }
}

#[test]
fn a_new_simulation_starts_from_a_running_ones_particles_once_wrapped() {
    // Positions are wrapped into the box only at neighbour-list builds, so a running
    // simulation's particles may stand outside it; a new builder refuses them by name, and
    // `wrap_into` brings them in (with the Lees-Edwards push) so the state carries over.
    let b = LeesEdwards::<D2>::steady(6.0, 0.5).expect("box");
    let mut p = Particles::random_fluid(&b, 144, 1.0, 1.0, 41).expect("particles");
    p.add_streaming_velocity(&b);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .threads(1)
        .build()
        .expect("sim");
    let mut outside = None;
    for _ in 0..400 {
        sim.step().expect("step");
        if sim.particles().check_inside(sim.boundary()).is_err() {
            outside = Some(sim.particles().clone());
            break;
        }
    }
    let mut state = outside.expect("some particle outside the box between builds");
    let boundary = *sim.boundary();
    assert!(matches!(
        SimulationBuilder::new(boundary, state.clone(), paper_force(1.0)).build(),
        Err(DpdError::ParticleOutsideBox { .. })
    ));
    let momentum = total_momentum(&state);
    let wrapped: Vec<_> = (0..state.len())
        .map(|k| state.wrapped(&boundary, k).expect("k"))
        .collect();
    state.wrap_into(&boundary);
    assert!(state.check_inside(&boundary).is_ok());
    for (k, (r, v)) in wrapped.iter().enumerate() {
        assert_eq!((state.positions()[k], state.velocities()[k]), (*r, *v));
    }
    // the pushes change x momentum by whole multiples of m U only
    let u = boundary.image_velocity();
    let dp = (total_momentum(&state) - momentum).x / u;
    assert!((dp - dp.round()).abs() < 1e-9, "{dp}");
    let mut next = SimulationBuilder::new(boundary, state, paper_force(1.0))
        .threads(1)
        .build()
        .expect("a wrapped state builds");
    next.step().expect("and steps");
}
