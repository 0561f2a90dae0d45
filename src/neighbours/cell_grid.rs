//! A regular grid of cells over the box, with a margin of cells around it for ghost images.

use crate::error::invalid;
use crate::error::{DpdError, Result, positive};
use crate::geometry::{Dim, Vect, Vector};

/// Cells per list range along each axis: cells are at least `range / CELLS_PER_RANGE` wide.
/// Full-size cells (1) make a build test more candidates than half-size ones (2) but in a
/// third as many contiguous runs (2D: 2 against 3, 3D: 5 against 13 per particle for the half
/// stencil), and the runs are what a vectorised range test pays for.
pub const CELLS_PER_RANGE: usize = 1;

/// Cells of margin beyond each face: enough to hold every ghost image within `range` of the
/// box.
pub const MARGIN: usize = CELLS_PER_RANGE;

/// Most cells the primary grid may have per particle (at least [`MIN_CELL_BUDGET`]): memory
/// follows the particle count, not the box, so a huge box holds few large cells.
const CELLS_PER_PARTICLE: usize = 4;
/// Cells a grid may always have, however few the particles: [`CellGrid::new`] caps the primary
/// cells at `max(4 n_particles, MIN_CELL_BUDGET)`.
pub const MIN_CELL_BUDGET: usize = 4096;

/// Cells of side `>= range / CELLS_PER_RANGE` covering the box `[0, L)` (the primary cells, numbered x
/// fastest), surrounded by `MARGIN` cells on every side for ghost images (the extended grid).
/// A particle within `range` of a particle in primary cell `c` lies in the `5^d` extended cells
/// around `c`.
#[derive(Clone, Debug, PartialEq)]
pub struct CellGrid<D: Dim> {
    lengths: Vect<D>,
    range: f64,
    /// Primary cells per axis (1 beyond the dimension).
    counts: [usize; 3],
    /// `counts / L` per axis.
    scale: Vect<D>,
    /// Cell side per axis.
    side: Vect<D>,
}

impl<D: Dim> CellGrid<D> {
    /// The grid for a box of sides `lengths`, interaction range `range` and (at most about)
    /// `n_particles` particles. Every side must be at least `2 range` (minimum imaging is then
    /// unambiguous); the number of cells is capped at `max(4 n_particles, 4096)`.
    pub fn new(lengths: Vect<D>, range: f64, n_particles: usize) -> Result<Self> {
        positive("range", range)?;
        let mut counts = [1usize; 3];
        for (a, c) in counts.iter_mut().enumerate().take(D::D) {
            let l = lengths.get(a);
            positive("box length", l)?;
            if l < 2.0 * range {
                return Err(DpdError::BoxTooSmall {
                    axis: a,
                    length: l,
                    required: 2.0 * range,
                });
            }
            *c = ((CELLS_PER_RANGE as f64 * l / range).floor()).min(f64::from(1u32 << 20)) as usize;
        }
        let budget = CELLS_PER_PARTICLE
            .saturating_mul(n_particles)
            .max(MIN_CELL_BUDGET) as f64;
        let total = |c: &[usize; 3]| c.iter().take(D::D).map(|&k| k as f64).product::<f64>();
        let floor = 2 * CELLS_PER_RANGE;
        while total(&counts) > budget {
            // coarsen the finest axis among those still above the floor (an axis at its floor
            // cannot shrink, and choosing it again would never end while a long axis keeps the
            // total above the budget); cells only grow, so the stencil still covers `range`
            let Some(a) = (0..D::D).filter(|&x| counts[x] > floor).max_by(|&x, &y| {
                (counts[x] as f64 / lengths.get(x)).total_cmp(&(counts[y] as f64 / lengths.get(y)))
            }) else {
                break;
            };
            counts[a] = (counts[a] / 2).max(floor);
        }
        Ok(Self {
            lengths,
            range,
            counts,
            scale: Vect::<D>::from_fn(|a| counts[a] as f64 / lengths.get(a)),
            side: Vect::<D>::from_fn(|a| lengths.get(a) / counts[a] as f64),
        })
    }

    /// Box side lengths.
    pub fn lengths(&self) -> Vect<D> {
        self.lengths
    }

    /// The range the stencil covers.
    pub fn range(&self) -> f64 {
        self.range
    }

    /// Primary cells per axis (1 beyond the dimension).
    pub fn counts(&self) -> [usize; 3] {
        self.counts
    }

    /// Number of primary cells.
    pub fn n_cells(&self) -> usize {
        self.counts.iter().take(D::D).product()
    }

    /// Extended cells per axis (primary plus the margins; 1 beyond the dimension).
    pub fn extended_counts(&self) -> [usize; 3] {
        let mut e = [1usize; 3];
        for (a, x) in e.iter_mut().enumerate().take(D::D) {
            *x = self.counts[a] + 2 * MARGIN;
        }
        e
    }

    /// Number of extended cells.
    pub fn n_extended_cells(&self) -> usize {
        self.extended_counts().iter().product()
    }

    /// Cell side per axis.
    pub fn side(&self) -> Vect<D> {
        self.side
    }

    /// The primary cell holding `r`, or `None` when `r` is not inside the box (or not finite).
    pub fn cell_of(&self, r: Vect<D>) -> Option<usize> {
        let mut c = 0usize;
        for a in (0..D::D).rev() {
            let x = r.get(a);
            if !(x >= 0.0 && x < self.lengths.get(a)) {
                return None;
            }
            let k = ((x * self.scale.get(a)) as usize).min(self.counts[a] - 1);
            c = c * self.counts[a] + k;
        }
        Some(c)
    }

    /// The primary cell of `r` inside the box, without checks: [`Self::cell_of`] for an `r` in
    /// `[0, L)` (a position outside gives some cell of the grid, never a panic).
    #[inline(always)]
    pub fn cell_in_box(&self, r: Vect<D>) -> usize {
        let mut c = 0usize;
        for a in (0..D::D).rev() {
            // r >= 0 inside the box, so truncation is floor; the min guards r * scale == count
            let k = ((r.get(a) * self.scale.get(a)) as usize).min(self.counts[a] - 1);
            c = c * self.counts[a] + k;
        }
        c
    }

    /// The extended cell of a position in `[-range, L + range)`, clamped into the grid:
    /// `k_a = floor(r_a n_a / L_a + MARGIN)` per axis, numbered x fastest over
    /// [`Self::extended_counts`] (the numbering [`Self::stencil_rows`] returns).
    #[inline(always)]
    pub fn extended_cell(&self, r: Vect<D>) -> usize {
        let e = self.extended_counts();
        let mut c = 0usize;
        for a in (0..D::D).rev() {
            let k = (r.get(a) * self.scale.get(a) + MARGIN as f64).floor();
            let k = (k.max(0.0) as usize).min(e[a] - 1);
            c = c * e[a] + k;
        }
        c
    }

    /// Primary cell coordinates of primary cell `c` (x fastest:
    /// `c = k_x + n_x (k_y + n_y k_z)`).
    #[inline(always)]
    pub fn coords(&self, c: usize) -> [usize; 3] {
        let [nx, ny, _] = self.counts;
        [c % nx, (c / nx) % ny, c / (nx * ny)]
    }

    /// The extended cell with the same place as primary cell coordinates `k`:
    /// `m_x + e_x (m_y + e_y m_z)` with `m_a = k_a + MARGIN` and `e` the
    /// [`Self::extended_counts`].
    #[inline(always)]
    pub fn extended_of(&self, k: [usize; 3]) -> usize {
        let e = self.extended_counts();
        let m = |a: usize| if a < D::D { k[a] + MARGIN } else { 0 };
        m(0) + e[0] * (m(1) + e[1] * m(2))
    }

    /// The extended cells of the `(2 MARGIN + 1)^d` stencil of primary cell `c` (itself
    /// included; `3^d` with cells as wide as the interaction range), as rows
    /// along x: each item is the first extended cell of a row of `2 MARGIN + 1` consecutive
    /// cells. Fails for a cell outside the grid.
    pub fn stencil_rows(&self, c: usize) -> Result<Vec<usize>> {
        if c >= self.n_cells() {
            return Err(invalid(
                "cell",
                c.to_string(),
                "beyond the primary cells of the grid",
            ));
        }
        let mut rows = Vec::new();
        self.for_each_stencil_row(c, |e| rows.push(e));
        Ok(rows)
    }

    /// Call `f` with the first extended cell of each stencil row of primary cell `c`.
    #[inline(always)]
    pub(crate) fn for_each_stencil_row(&self, c: usize, mut f: impl FnMut(usize)) {
        let k = self.coords(c);
        let e = self.extended_counts();
        let m = MARGIN as isize;
        let (rz, ry) = (if D::D == 3 { m } else { 0 }, m);
        for dz in -rz..=rz {
            let z = if D::D == 3 {
                (k[2] as isize + m + dz) as usize
            } else {
                0
            };
            for dy in -ry..=ry {
                let y = (k[1] as isize + m + dy) as usize;
                // the row starts MARGIN cells left of c: extended x = k[0] + MARGIN - MARGIN
                f(k[0] + e[0] * (y + e[1] * z));
            }
        }
    }
}
