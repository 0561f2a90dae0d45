//! The rank grid of a spatial domain decomposition: which rank owns which part of the box, and
//! which ranks need a copy of a particle (its halo destinations).
//!
//! Pure geometry, without MPI, so that it is tested in every build.

use crate::error::{Result, invalid};
use crate::geometry::{Dim, Vect, Vector};

/// A grid of `n_x x n_y (x n_z)` ranks over the box: rank `r` owns the brick of grid
/// coordinates `c` (x fastest: `r = c_x + n_x (c_y + n_y c_z)`), the points with
/// `c_a L_a / n_a <= r_a < (c_a + 1) L_a / n_a` on every axis. One axis split gives slabs,
/// two or three give bricks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RankGrid<D: Dim> {
    dims: [usize; 3],
    lengths: Vect<D>,
}

impl<D: Dim> RankGrid<D> {
    /// The grid `dims` (`n_x, n_y[, n_z]`; the entries beyond the dimension must be 1) over a
    /// box of side lengths `lengths`.
    pub fn new(dims: &[usize], lengths: Vect<D>) -> Result<Self> {
        if dims.len() != D::D || dims.contains(&0) {
            return Err(invalid(
                "rank grid",
                format!("{dims:?}"),
                "needs one positive count per axis of the box",
            ));
        }
        check_lengths::<D>(lengths)?;
        let mut d = [1; 3];
        d[..D::D].copy_from_slice(dims);
        Ok(Self { dims: d, lengths })
    }

    /// The grid for `n_ranks` ranks whose domains have the smallest halo of width `halo`
    /// (`r_c + skin`): among all ways of writing `n_ranks` as a product of one count per axis,
    /// the one that minimises `prod_a (w_a + 2 halo [n_a > 1]) - prod_a w_a` with
    /// `w_a = L_a / n_a` (an axis left whole needs no halo: the rank's own periodic images
    /// serve it), which is the number of halo copies per rank at uniform density; the first
    /// in lexicographic order of `(n_x, n_y, n_z)` on a tie. A long box is cut across its long
    /// axis; a small box is cut into slabs (thin bricks would be all halo), a large one into
    /// bricks.
    pub fn choose(n_ranks: usize, lengths: Vect<D>, halo: f64) -> Result<Self> {
        if n_ranks == 0 {
            return Err(invalid("ranks", "0", "must be at least 1"));
        }
        Self::choose_among(Self::factorisations(n_ranks), lengths, halo)
    }

    /// Of the candidate grids `grids` (each `[n_x, n_y, n_z]`: every count at least 1, and 1
    /// beyond the dimension), the one whose domains have the smallest halo of width `halo` by
    /// the measure of [`Self::choose`], `prod_a (w_a + 2 halo [n_a > 1]) - prod_a w_a` with
    /// `w_a = L_a / n_a`; the first in the order given on a tie. [`Self::choose`] is this over
    /// [`Self::factorisations`]; a program that may use only some grids (slabs, or the counts
    /// its nodes allow) passes those. Errors: `halo` not finite and `>= 0`, bad box lengths, no
    /// candidate, or a candidate with a zero count or a count other than 1 beyond the
    /// dimension (named `"rank grid"`).
    pub fn choose_among(
        grids: impl IntoIterator<Item = [usize; 3]>,
        lengths: Vect<D>,
        halo: f64,
    ) -> Result<Self> {
        if !(halo.is_finite() && halo >= 0.0) {
            return Err(invalid("halo", halo, "must be finite and >= 0"));
        }
        check_lengths::<D>(lengths)?;
        let grids: Vec<[usize; 3]> = grids.into_iter().collect();
        if let Some(bad) = grids
            .iter()
            .find(|d| d.contains(&0) || d[D::D..].iter().any(|&n| n != 1))
        {
            return Err(invalid(
                "rank grid",
                format!("{bad:?}"),
                "needs a positive count per axis of the box and 1 beyond it",
            ));
        }
        let dims = least_halo::<D>(grids.into_iter(), lengths, halo)
            .ok_or_else(|| invalid("rank grid", "[]", "needs at least one candidate grid"))?;
        Self::new(&dims[..D::D], lengths)
    }

    /// Every grid of `n_ranks` ranks in dimension `D`, the candidates of [`Self::choose`]: each
    /// `[n_x, n_y, n_z]` with `n_x n_y n_z = n_ranks` (`n_z = 1` in 2D), in lexicographic
    /// order. Only the factorisations are visited: `n_x` runs over the divisors of `n_ranks`
    /// and `n_y` over those of the rest (`n_z` is what is left), in increasing order as a scan
    /// of every `(n_x, n_y, n_z)` would meet them, at a cost of about `sqrt(n_ranks)` divisions
    /// each. Empty for 0 ranks.
    pub fn factorisations(n_ranks: usize) -> Vec<[usize; 3]> {
        if n_ranks == 0 {
            return Vec::new();
        }
        let divisors = divisors(n_ranks);
        divisors
            .iter()
            .flat_map(|&nx| {
                let rest = n_ranks / nx;
                divisors
                    .iter()
                    .filter(move |&&d| rest.is_multiple_of(d))
                    .map(move |&ny| [nx, ny, rest / ny])
                    .filter(|d| D::D == 3 || d[2] == 1)
            })
            .collect()
    }

    /// Ranks per axis (`n_x, n_y, n_z`; `n_z = 1` in 2D).
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of ranks.
    pub fn n_ranks(&self) -> usize {
        self.dims.iter().product()
    }

    /// Side lengths of the box.
    pub fn lengths(&self) -> Vect<D> {
        self.lengths
    }

    /// Grid coordinates of `rank`.
    pub fn coords(&self, rank: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [rank % nx, (rank / nx) % ny, rank / (nx * ny)]
    }

    /// The rank at grid coordinates `c`.
    pub fn rank_at(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Lower and upper corners of the domain of `rank`.
    pub fn bounds(&self, rank: usize) -> (Vect<D>, Vect<D>) {
        let c = self.coords(rank);
        let w = |a: usize| self.lengths.get(a) / self.dims[a] as f64;
        (
            Vect::<D>::from_fn(|a| c[a] as f64 * w(a)),
            Vect::<D>::from_fn(|a| (c[a] + 1) as f64 * w(a)),
        )
    }

    /// Grid coordinate along `axis` of the domain holding coordinate `x` of a point in the
    /// box (clamped, so that round-off at the upper face cannot name a rank beyond the grid).
    fn cell(&self, axis: usize, x: f64) -> usize {
        let n = self.dims[axis];
        let c = (x / self.lengths.get(axis) * n as f64).floor();
        if c >= 0.0 { (c as usize).min(n - 1) } else { 0 }
    }

    /// The rank that owns a point `r` inside the box.
    pub fn owner(&self, r: Vect<D>) -> usize {
        let mut c = [0; 3];
        for (a, slot) in c.iter_mut().enumerate().take(D::D) {
            *slot = self.cell(a, r.get(a));
        }
        self.rank_at(c)
    }

    /// Range of grid coordinates along `axis` whose domains, widened by `halo` on both sides,
    /// contain coordinate `x` (of an image: it may lie outside the box); `None` when none does.
    fn cells_near(&self, axis: usize, x: f64, halo: f64) -> Option<(usize, usize)> {
        let (n, l) = (self.dims[axis], self.lengths.get(axis));
        if !(x >= -halo && x < l + halo) {
            return None;
        }
        let w = l / n as f64;
        // domain c widened covers [c w - halo, (c + 1) w + halo)
        let lo = ((x - halo) / w).floor();
        let hi = ((x + halo) / w).floor();
        let lo = if lo < 0.0 {
            0
        } else {
            (lo as usize).min(n - 1)
        };
        let hi = if hi < 0.0 {
            0
        } else {
            (hi as usize).min(n - 1)
        };
        Some((lo, hi))
    }

    /// Set `out` to the ranks, in increasing order and each once, whose domain widened by
    /// `halo` contains some periodic image of the point `r` (inside the box). `offset` is the
    /// Lees-Edwards image offset along x of the image across the upper y face
    /// (`r + (offset, L_y)`; 0 for a periodic box): the image across a sliding face is
    /// shifted along x by it, so the ranks a sliding face connects follow the offset as it
    /// moves. Images are enumerated, each tested against the widened bricks, so any grid
    /// (slabs or bricks, any number of ranks along an axis, down to one) is served by the
    /// same rule. The cost is that of the bricks near the images, not of the rank count.
    pub fn halo_ranks(&self, r: Vect<D>, offset: f64, halo: f64, out: &mut Vec<usize>) {
        out.clear();
        let l = self.lengths;
        let z_images: &[f64] = if D::D == 3 { &[-1.0, 0.0, 1.0] } else { &[0.0] };
        for ky in [-1.0, 0.0, 1.0] {
            let y = r.get(1) + ky * l.get(1);
            let Some((y0, y1)) = self.cells_near(1, y, halo) else {
                continue;
            };
            let x_base = r.get(0) + ky * offset;
            for &kz in z_images {
                let (z0, z1) = if D::D == 3 {
                    match self.cells_near(2, r.get(2) + kz * l.get(2), halo) {
                        Some(z) => z,
                        None => continue,
                    }
                } else {
                    (0, 0)
                };
                // the sliding offset can move the image by up to L_x / 2: two periods either way
                for kx in [-2.0, -1.0, 0.0, 1.0, 2.0] {
                    let Some((x0, x1)) = self.cells_near(0, x_base + kx * l.get(0), halo) else {
                        continue;
                    };
                    for cz in z0..=z1 {
                        for cy in y0..=y1 {
                            for cx in x0..=x1 {
                                out.push(self.rank_at([cx, cy, cz]));
                            }
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

fn check_lengths<D: Dim>(lengths: Vect<D>) -> Result<()> {
    if !(lengths.is_finite() && lengths.min_element() > 0.0) {
        return Err(invalid("box lengths", lengths, "must be finite and > 0"));
    }
    Ok(())
}

/// Of the rank grids `grids`, the first whose domains have the least halo volume
/// `prod_a (w_a + 2 halo [n_a > 1]) - prod_a w_a`, `w_a = L_a / n_a` (see
/// [`RankGrid::choose_among`]).
fn least_halo<D: Dim>(
    grids: impl Iterator<Item = [usize; 3]>,
    lengths: Vect<D>,
    halo: f64,
) -> Option<[usize; 3]> {
    let mut best: Option<([usize; 3], f64)> = None;
    for dims in grids {
        let (mut widened, mut own) = (1.0, 1.0);
        for (a, &n) in dims.iter().enumerate().take(D::D) {
            let w = lengths.get(a) / n as f64;
            own *= w;
            widened *= if n > 1 { w + 2.0 * halo } else { w };
        }
        let volume = widened - own;
        // strictly smaller only: the first of equal volumes stays
        if best.is_none_or(|(_, b)| volume < b - 1e-12 * (1.0 + b.abs())) {
            best = Some((dims, volume));
        }
    }
    best.map(|(dims, _)| dims)
}

/// The divisors of `n` (at least 1), in increasing order: trial division up to `sqrt(n)`.
fn divisors(n: usize) -> Vec<usize> {
    let (mut low, mut high) = (Vec::new(), Vec::new());
    let mut d = 1;
    while d * d <= n {
        if n.is_multiple_of(d) {
            low.push(d);
            if d * d != n {
                high.push(n / d);
            }
        }
        d += 1;
    }
    low.extend(high.into_iter().rev());
    low
}
