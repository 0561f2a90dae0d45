//! Cyclic Jacobi eigen-solver for small real symmetric matrices (3 x 3 inertia tensors, Horn's
//! 4 x 4 fitting matrix).
//!
//! Jacobi is slow for large matrices but for `N <= 4` it converges quadratically in a handful of
//! sweeps, is unconditionally stable, and gives eigenvectors that are orthonormal to round-off
//! even when eigenvalues are equal (a sphere-like body, a linear body), which is what the callers
//! need.

// Index loops here read as the textbook algorithm (rows p and q updated together).
#![allow(clippy::needless_range_loop)]

/// Largest number of sweeps; quadratic convergence needs about 6 for `N <= 4`.
const MAX_SWEEPS: usize = 64;

/// Eigen-decomposition of a symmetric matrix: `a = V diag(values) V^T`, that is
/// `a v_k = values[k] v_k` for each column `v_k` of `V`, with `V^T V = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymmetricEigen<const N: usize> {
    /// Eigenvalues, ascending.
    pub values: [f64; N],
    /// Eigenvectors as columns: `vectors[row][k]` is component `row` of eigenvector `k`.
    pub vectors: [[f64; N]; N],
}

impl<const N: usize> SymmetricEigen<N> {
    /// Eigenvector `k` (column `k` of `V`) as an array.
    pub fn vector(&self, k: usize) -> [f64; N] {
        std::array::from_fn(|row| self.vectors[row][k])
    }
}

/// Diagonalise the symmetric matrix `a` (only its upper triangle is read) by cyclic Jacobi
/// rotations, `a <- J^T a J` with each `J` the plane rotation that zeroes one off-diagonal
/// element, until `a` is diagonal: `a = V diag(lambda) V^T` ([`SymmetricEigen`]). Meant for
/// small matrices (`N <= 4`: the inertia tensors, Horn's fitting matrix), where it converges
/// in a handful of sweeps and gives eigenvectors orthonormal to round-off even for equal
/// eigenvalues. Eigenvalues come back ascending; ties keep the order of the diagonal they came
/// from (so the zero matrix gives the identity as eigenvectors). Non-finite input gives
/// non-finite output, never a panic or an endless loop.
pub fn symmetric_eigen<const N: usize>(a: [[f64; N]; N]) -> SymmetricEigen<N> {
    let mut a = a;
    for p in 0..N {
        for q in 0..p {
            a[p][q] = a[q][p];
        }
    }
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for sweep in 0..MAX_SWEEPS {
        let mut off = 0.0;
        for p in 0..N {
            for q in p + 1..N {
                off += a[p][q] * a[p][q];
            }
        }
        if off == 0.0 || !off.is_finite() {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                // Once converged an off-diagonal element too small to change either diagonal
                // one is set to zero (Numerical Recipes' criterion).
                let g = 100.0 * apq.abs();
                if sweep > 3
                    && a[p][p].abs() + g == a[p][p].abs()
                    && a[q][q].abs() + g == a[q][q].abs()
                {
                    a[p][q] = 0.0;
                    a[q][p] = 0.0;
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // a <- J^T a J with J the rotation in the (p, q) plane that zeroes a[p][q]
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                a[p][q] = 0.0;
                a[q][p] = 0.0;
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    // stable: equal eigenvalues keep their diagonal order
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    SymmetricEigen {
        values: std::array::from_fn(|k| a[order[k]][order[k]]),
        vectors: std::array::from_fn(|row| std::array::from_fn(|k| v[row][order[k]])),
    }
}
