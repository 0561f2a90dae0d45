//! Neighbour search: a cell grid with a margin for ghost images, and a half Verlet list with a
//! skin whose rows are grouped in coloured blocks for the threads.
//!
//! [`VerletList`] keeps, for each particle `i`, its neighbours within `r_c + skin` at the last
//! build, each pair once: the particles of the box after `i` in storage order, and the ghost
//! images (periodic or Lees-Edwards copies of particles near the faces) of particles after `i`.
//! It is rebuilt only when some particle may have come within `r_c` of one that was beyond
//! `r_c + skin` at the build, which guarantees that no pair is missed. At each build the
//! particles are wrapped into the box and sorted by cell, so that `i` and its neighbours lie
//! close in memory.

mod cell_grid;
mod verlet;

pub use cell_grid::{CELLS_PER_RANGE, CellGrid, MARGIN, MIN_CELL_BUDGET};
pub use verlet::{ListState, VerletList};
