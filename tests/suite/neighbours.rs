//! The neighbour search's cell grid (`neighbours::CellGrid`): cells at least the range wide,
//! their number capped by the particle count (a huge box holds few large cells, a huge side
//! coarsens without looping), the stencil's rows and the mappings from positions and cell
//! coordinates to primary and extended cells; and the cell sort of a list build, which
//! reorders the particles' storage with every id kept on its particle.

use dpd_core::geometry::{D2, D3};
use dpd_core::neighbours::{CELLS_PER_RANGE, CellGrid, MARGIN, MIN_CELL_BUDGET, VerletList};
use dpd_core::parallel::Threads;
use dpd_core::prelude::*;
use glam::{DVec2, DVec3};

#[test]
fn cells_cover_the_range_and_are_capped_by_particles() {
    let k = CELLS_PER_RANGE;
    let g = CellGrid::<D2>::new(DVec2::new(10.0, 10.0), 1.3, 400).unwrap();
    let per_axis = (k as f64 * 10.0 / 1.3).floor() as usize;
    assert_eq!(g.counts()[..2], [per_axis, per_axis]);
    assert!(g.side().min_element() >= 1.3 / k as f64);
    assert_eq!(
        g.extended_counts()[..2],
        [per_axis + 2 * k, per_axis + 2 * k]
    );
    // a huge box with few particles: the cell count follows the particles
    let g = CellGrid::<D3>::new(DVec3::splat(1e6), 1.3, 10).unwrap();
    assert!(g.n_cells() <= MIN_CELL_BUDGET);
    assert!(g.side().min_element() >= 1.3 / k as f64);
    // one huge side: the short axes reach their floor of 2 cells first, then the long one
    // is coarsened until the total fits (this looped for ever while the finest axis was
    // chosen whether or not it could still shrink)
    let g = CellGrid::<D3>::new(DVec3::new(8.0, 7.0, 1e300), 1.3, 100).unwrap();
    assert_eq!(g.counts()[..2], [2, 2]);
    assert!(g.n_cells() <= MIN_CELL_BUDGET, "{g:?}");
    assert!(g.side().min_element() >= 1.3 / k as f64);
    let g = CellGrid::<D2>::new(DVec2::new(1e300, 2.6), 1.3, 1).unwrap();
    assert_eq!(g.counts()[1], 2);
    assert!(g.n_cells() <= MIN_CELL_BUDGET, "{g:?}");
    // a particle count whose budget would overflow `usize` saturates instead
    let g = CellGrid::<D2>::new(DVec2::new(10.0, 10.0), 1.3, usize::MAX).unwrap();
    assert_eq!(g.counts()[..2], [per_axis, per_axis]);
    assert!(CellGrid::<D2>::new(DVec2::new(2.5, 10.0), 1.3, 10).is_err());
    assert!(CellGrid::<D2>::new(DVec2::new(f64::NAN, 10.0), 1.3, 10).is_err());
}

#[test]
fn stencil_rows_cover_the_range() {
    let g = CellGrid::<D3>::new(DVec3::new(7.0, 6.5, 5.2), 1.3, 100).unwrap();
    let rows = g.stencil_rows(0).unwrap();
    assert_eq!(rows.len(), (2 * MARGIN + 1).pow(2));
    // the first row of primary cell 0 starts at extended cell 0 (the margin corner)
    assert_eq!(rows[0], 0);
    assert!(g.stencil_rows(g.n_cells()).is_err());
    let c = g.cell_of(DVec3::new(3.0, 3.0, 3.0)).unwrap();
    assert_eq!(g.cell_in_box(DVec3::new(3.0, 3.0, 3.0)), c);
    assert_eq!(
        g.extended_cell(DVec3::new(3.0, 3.0, 3.0)),
        g.extended_of(g.coords(c))
    );
    assert!(g.cell_of(DVec3::new(-0.1, 3.0, 3.0)).is_none());
}

/// A list build sorts the particles by cell (a stable counting sort: storage order changes),
/// and every particle keeps its id, position and velocity; the momentum stays zero, and a
/// massless particle is still refused afterwards.
#[test]
fn the_cell_sort_keeps_ids_attached() {
    let b = Periodic::<D2>::cube(5.0).unwrap();
    let mut p = Particles::<D2>::random_fluid(&b, 50, 1.0, 1.0, 3).unwrap();
    let before: Vec<(u32, DVec2)> = p
        .ids()
        .iter()
        .copied()
        .zip(p.positions().iter().copied())
        .collect();
    let mut list = VerletList::new(&b, 1.0, 0.3).unwrap();
    list.build(&mut p, &b, 0, Threads::serial()).unwrap();
    assert!(
        p.ids().iter().zip(&before).any(|(id, (was, _))| id != was),
        "the sort left the storage order as it was: nothing was checked"
    );
    for (id, r) in before {
        assert_eq!(p.positions()[p.index_of(id).unwrap()], r);
    }
    assert!(p.momentum().length() < 1e-12);
    assert!(p.push(DVec2::ZERO, DVec2::ZERO, 0.0, 0).is_err());
}
