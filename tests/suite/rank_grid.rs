//! The rank grid of the domain decomposition (`distributed::RankGrid`, pure geometry, without
//! MPI): the chosen grid has the least halo (slabs in a small box, bricks in a large one, a
//! long box cut across its long axis) and is the one a scan of every grid picks, for up to a
//! million ranks (the same least-halo rule over every grid, `RankGrid::choose_among`); the
//! factorisations are complete and ordered; every point has one owner inside its bounds; the
//! halo ranks follow the Lees-Edwards offset.

use dpd_core::distributed::RankGrid;
use dpd_core::geometry::{D2, D3, Dim, Vect};
use glam::{DVec2, DVec3};

#[test]
fn chosen_grids_have_the_least_halo() {
    let h = 1.3;
    let cube = DVec3::splat(10.0);
    assert_eq!(
        RankGrid::<D3>::choose(1, cube, h).unwrap().dims(),
        [1, 1, 1]
    );
    // equal halos: the first in (n_x, n_y, n_z) order
    assert_eq!(
        RankGrid::<D3>::choose(2, cube, h).unwrap().dims(),
        [1, 1, 2]
    );
    // a small cube: slabs (halo 260 per rank) beat 2 x 2 x 2 bricks (314)
    assert_eq!(
        RankGrid::<D3>::choose(8, cube, h).unwrap().dims(),
        [1, 1, 8]
    );
    // a large one: bricks; of 8, 1 x 2 x 4 (3390) beats 2 x 2 x 2 (3543) and slabs (4160),
    // of 64, 4 x 4 x 4 (1000) beats 2 x 4 x 8 (1164)
    let big = DVec3::splat(40.0);
    assert_eq!(RankGrid::<D3>::choose(8, big, h).unwrap().dims(), [1, 2, 4]);
    assert_eq!(
        RankGrid::<D3>::choose(64, big, h).unwrap().dims(),
        [4, 4, 4]
    );
    assert_eq!(
        RankGrid::<D2>::choose(16, DVec2::splat(40.0), h)
            .unwrap()
            .dims(),
        [4, 4, 1]
    );
    // a long box is cut across its long axis
    let long = DVec2::new(10.0, 40.0);
    assert_eq!(
        RankGrid::<D2>::choose(4, long, h).unwrap().dims(),
        [1, 4, 1]
    );
    assert!(RankGrid::<D2>::choose(0, long, h).is_err());
    assert!(RankGrid::<D2>::choose(2, long, f64::NAN).is_err());
    assert!(RankGrid::<D2>::new(&[2, 0], long).is_err());
    assert!(RankGrid::<D2>::new(&[2, 1, 1], long).is_err());
}

/// The grid `choose` picked before it enumerated divisors: every `(n_x, n_y, n_z)` up to
/// `n_ranks` on each axis whose product is `n_ranks`, in lexicographic order.
fn choose_by_scanning<D: Dim>(n_ranks: usize, lengths: Vect<D>, halo: f64) -> [usize; 3] {
    let nz_range = if D::D == 3 { n_ranks } else { 1 };
    let grids = (1..=n_ranks).flat_map(|nx| {
        (1..=n_ranks).flat_map(move |ny| (1..=nz_range).map(move |nz| [nx, ny, nz]))
    });
    RankGrid::<D>::choose_among(
        grids.filter(|d| d.iter().product::<usize>() == n_ranks),
        lengths,
        halo,
    )
    .unwrap()
    .dims()
}

/// The divisors of `n` in increasing order, read off the 2D factorisations `[d, n / d, 1]`.
fn divisors(n: usize) -> Vec<usize> {
    RankGrid::<D2>::factorisations(n)
        .iter()
        .map(|d| d[0])
        .collect()
}

#[test]
fn divisors_are_complete_and_ordered() {
    assert_eq!(divisors(1), [1]);
    assert_eq!(divisors(12), [1, 2, 3, 4, 6, 12]);
    assert_eq!(divisors(49), [1, 7, 49]);
    for n in 1..=500 {
        let by_scan: Vec<usize> = (1..=n).filter(|d| n % d == 0).collect();
        assert_eq!(divisors(n), by_scan, "n = {n}");
    }
}

#[test]
fn choosing_over_divisors_picks_the_scanned_grid() {
    // ties (cubes, squares) and clear winners (long and flat boxes), small and large halos
    let boxes3 = [
        DVec3::splat(10.0),
        DVec3::splat(40.0),
        DVec3::new(60.0, 20.0, 10.0),
        DVec3::new(8.0, 8.0, 90.0),
    ];
    let boxes2 = [
        DVec2::splat(10.0),
        DVec2::splat(200.0),
        DVec2::new(10.0, 300.0),
    ];
    for n in 1..=72 {
        for h in [0.0, 1.3, 4.0] {
            for l in boxes3 {
                let got = RankGrid::<D3>::choose(n, l, h).unwrap().dims();
                assert_eq!(
                    got,
                    choose_by_scanning::<D3>(n, l, h),
                    "{n} ranks, {l}, {h}"
                );
            }
            for l in boxes2 {
                let got = RankGrid::<D2>::choose(n, l, h).unwrap().dims();
                assert_eq!(
                    got,
                    choose_by_scanning::<D2>(n, l, h),
                    "{n} ranks, {l}, {h}"
                );
            }
        }
    }
}

#[test]
fn a_thousand_ranks_and_a_million_are_gridded() {
    // 10^9 candidate triples at 1,000 ranks before; the divisors are 16 (10^3) and 49
    // (10^6): 10 x 10 x 10 and 100 x 100 x 100 bricks of a large cube
    let cube = DVec3::splat(1000.0);
    assert_eq!(
        RankGrid::<D3>::choose(1000, cube, 1.3).unwrap().dims(),
        [10, 10, 10]
    );
    assert_eq!(
        RankGrid::<D3>::choose(1_000_000, DVec3::splat(10_000.0), 1.3)
            .unwrap()
            .dims(),
        [100, 100, 100]
    );
    // a prime count can only be slabs: across the longest axis
    let flat = DVec3::new(50.0, 500.0, 50.0);
    assert_eq!(
        RankGrid::<D3>::choose(997, flat, 1.3).unwrap().dims(),
        [1, 997, 1]
    );
    let g = RankGrid::<D2>::choose(1024, DVec2::splat(3200.0), 1.3).unwrap();
    assert_eq!(g.dims(), [32, 32, 1]);
    assert_eq!(g.n_ranks(), 1024);
}

#[test]
fn every_point_has_one_owner_inside_its_bounds() {
    let g = RankGrid::<D3>::new(&[3, 2, 2], DVec3::new(9.0, 4.0, 5.0)).unwrap();
    for k in 0..1000 {
        let t = k as f64 * 0.618_033_988_75;
        let r = DVec3::new((t * 9.1) % 9.0, (t * 4.3) % 4.0, (t * 5.7) % 5.0);
        let o = g.owner(r);
        let (lo, hi) = g.bounds(o);
        assert!(r.cmpge(lo).all() && r.cmplt(hi).all(), "{r} in {lo}..{hi}");
        assert_eq!(g.rank_at(g.coords(o)), o);
    }
}

#[test]
fn halo_ranks_follow_the_sliding_offset() {
    // slabs along x: a particle near the top face, seen through the sliding face, is
    // needed by the slab its shifted image lands in
    let g = RankGrid::<D2>::new(&[4, 1], DVec2::new(8.0, 8.0)).unwrap();
    let r = DVec2::new(1.0, 7.9);
    let with = |offset: f64| {
        let mut out = vec![7; 3]; // cleared first
        g.halo_ranks(r, offset, 0.5, &mut out);
        out
    };
    // offset 0: only its own slab (0) in x
    assert_eq!(with(0.0), [0]);
    // the image below sits at x = 1 - offset: offset -4 puts it in slab 2
    assert_eq!(with(-4.0), [0, 2]);
    // and near a slab boundary both neighbours see it
    assert_eq!(with(-2.8), [0, 1, 2]);
}
