//! Targets sorted into cells at least as wide as a histogram's range, so that counting the
//! pairs closer than the range costs `N x` (targets in 3^d cells) instead of `N^2`
//! ([`super::RadialDistribution`]).
//!
//! The cells only choose candidates: every distance is still the boundary's minimum image, so
//! the counts equal those of the brute-force loops exactly. Under Lees-Edwards the row of
//! cells across a y face is searched around the centre's x moved by the image offset (both
//! signs: a superset), each candidate cell once.

use crate::boundary::Boundary;
use crate::geometry::{Dim, Vect, Vector};

/// Targets by cell: cell `c` holds `order[start[c]..start[c + 1]]` (indices into the targets).
pub(crate) struct TargetCells {
    n: [usize; 3],
    width: [f64; 3],
    start: Vec<u32>,
    order: Vec<u32>,
    /// Offset along x of the image across the upper y face (0 when not sheared).
    offset: f64,
    lx: f64,
}

impl TargetCells {
    /// Cells of `targets` at least `range` wide in `boundary`, or `None` when an axis has
    /// fewer than three cells (the 3^d neighbourhood would repeat a cell: use brute force) or
    /// more cells than targets allow.
    pub(crate) fn new<D: Dim, B: Boundary<D>>(
        boundary: &B,
        targets: &[Vect<D>],
        range: f64,
    ) -> Option<Self> {
        let l = boundary.lengths();
        let mut n = [1usize; 3];
        let mut width = [1.0f64; 3];
        for a in 0..D::D {
            let cells = (l.get(a) / range).floor();
            // NaN lengths fail too
            if cells.is_nan() || cells < 3.0 {
                return None;
            }
            // no more cells along an axis than targets overall: memory follows N
            n[a] = (cells as usize).min(targets.len().max(3));
            width[a] = l.get(a) / n[a] as f64;
        }
        let total = n[0] * n[1] * n[2];
        if total > 4 * targets.len().max(1024) {
            return None;
        }
        let cell_of: Vec<u32> = targets
            .iter()
            .map(|&t| Self::cell(&n, &width, boundary, t) as u32)
            .collect();
        let mut start = vec![0u32; total + 1];
        for &c in &cell_of {
            start[c as usize + 1] += 1;
        }
        for c in 0..total {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; targets.len()];
        for (k, &c) in cell_of.iter().enumerate() {
            order[fill[c as usize] as usize] = k as u32;
            fill[c as usize] += 1;
        }
        Some(Self {
            n,
            width,
            start,
            order,
            offset: if boundary.sheared() {
                boundary.image_offset()
            } else {
                0.0
            },
            lx: l.get(0),
        })
    }

    /// Cell coordinates of `r` and `r` wrapped into the box.
    fn coords<D: Dim, B: Boundary<D>>(
        n: &[usize; 3],
        width: &[f64; 3],
        boundary: &B,
        r: Vect<D>,
    ) -> ([usize; 3], Vect<D>) {
        let mut w = r;
        boundary.wrap(&mut w);
        let mut c = [0usize; 3];
        for a in 0..D::D {
            let k = (w.get(a) / width[a]).floor();
            // NaN and round-off at the upper face land in a valid cell; distances decide
            c[a] = if k >= 0.0 {
                (k as usize).min(n[a] - 1)
            } else {
                0
            };
        }
        (c, w)
    }

    fn cell<D: Dim, B: Boundary<D>>(
        n: &[usize; 3],
        width: &[f64; 3],
        boundary: &B,
        r: Vect<D>,
    ) -> usize {
        let (c, _) = Self::coords(n, width, boundary, r);
        (c[2] * n[1] + c[1]) * n[0] + c[0]
    }

    /// Call `f(k)` for every target `k` in the cells next to `centre` (each target once).
    pub(crate) fn for_candidates<D: Dim, B: Boundary<D>>(
        &self,
        boundary: &B,
        centre: Vect<D>,
        mut f: impl FnMut(u32),
    ) {
        let n = &self.n;
        let (c, wrapped) = Self::coords(n, &self.width, boundary, centre);
        let wrap = |k: isize, m: usize| k.rem_euclid(m as isize) as usize;
        let (z_lo, z_hi) = if D::D == 3 { (-1isize, 1isize) } else { (0, 0) };
        for dz in z_lo..=z_hi {
            let z = wrap(c[2] as isize + dz, n[2]);
            for dy in -1isize..=1 {
                let y_raw = c[1] as isize + dy;
                let y = wrap(y_raw, n[1]);
                let mut xs = [0usize; 6];
                let mut count = 0;
                let add = |x: usize, xs: &mut [usize; 6], count: &mut usize| {
                    if !xs[..*count].contains(&x) {
                        xs[*count] = x;
                        *count += 1;
                    }
                };
                if self.offset != 0.0 && (y_raw < 0 || y_raw >= n[1] as isize) {
                    // across a sliding face: the cells around x moved by the image offset
                    let x0 = wrapped.get(0);
                    for shifted in [x0 + self.offset, x0 - self.offset] {
                        let s = shifted.rem_euclid(self.lx);
                        let k = ((s / self.width[0]).floor() as isize).clamp(0, n[0] as isize - 1);
                        for dx in -1isize..=1 {
                            add(wrap(k + dx, n[0]), &mut xs, &mut count);
                        }
                    }
                } else {
                    for dx in -1isize..=1 {
                        add(wrap(c[0] as isize + dx, n[0]), &mut xs, &mut count);
                    }
                }
                for &x in &xs[..count] {
                    let cell = (z * n[1] + y) * n[0] + x;
                    let (a, b) = (self.start[cell] as usize, self.start[cell + 1] as usize);
                    for &k in &self.order[a..b] {
                        f(k);
                    }
                }
            }
        }
    }
}
