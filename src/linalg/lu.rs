//! LU factorisation of a sparse matrix without pivoting, for the diagonally dominant systems of
//! Markov chains: the stationary equations `(I - P)' pi = 0` and the policy evaluation
//! `(I - P) h + g 1 = c`, with one column of `I - P` replaced by ones.
//!
//! A matrix that is diagonally dominant by columns needs no pivoting: Gaussian elimination keeps
//! every multiplier at most 1 in size (Wilkinson), in any symmetric order. So the order can be
//! chosen for sparsity alone ([`super::fill_reducing_order`]) and the factors are computed
//! column by column, each column a sparse triangular solve over the pattern it reaches
//! (Gilbert and Peierls), in time proportional to the arithmetic done.

use super::Sparse;

/// A pivot of this size or less, relative to the largest entry of its column, means the matrix
/// is singular in working precision (a chain with a closed class that the replaced column's
/// state is not in, say).
const SINGULAR: f64 = 1e-13;

/// Why a factorisation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singular {
    /// The original index of the column whose pivot vanished.
    pub column: usize,
}

/// `Q' A Q = L U` for a permutation `Q`, with `L` unit lower triangular and `U` upper triangular,
/// both stored by columns in the permuted numbering.
#[derive(Debug, Clone)]
pub struct SparseLu {
    /// `order[k]`: the original index at position `k`.
    order: Vec<usize>,
    /// `position[i]`: where original index `i` sits.
    position: Vec<usize>,
    /// Below-diagonal entries of `L`, by column.
    lower: Sparse,
    /// Above-diagonal entries of `U`, by column.
    upper: Sparse,
    /// The diagonal of `U`.
    pivots: Vec<f64>,
}

impl SparseLu {
    /// Factors the square matrix whose columns are `columns` (original row indices), in the
    /// symmetric order `order` (new position to original index).
    pub fn factor(columns: &Sparse, order: Vec<usize>) -> Result<Self, Singular> {
        let n = order.len();
        let mut position = vec![0; n];
        for (k, &i) in order.iter().enumerate() {
            position[i] = k;
        }
        let mut lower = Sparse::with_capacity(n, 4 * columns.nnz());
        let mut upper = Sparse::with_capacity(n, 4 * columns.nnz());
        let mut pivots = Vec::with_capacity(n);
        let mut x = vec![0.0; n];
        let mut mark = vec![usize::MAX; n];
        let mut reach: Vec<usize> = Vec::new();
        let mut stack: Vec<(usize, usize)> = Vec::new();
        for j in 0..n {
            // The pattern of column j of L U: every row its entries reach through L, in
            // topological order (the reverse of a depth-first postorder).
            reach.clear();
            let mut largest: f64 = 0.0;
            for (i, v) in columns.line(order[j]) {
                let k = position[i];
                x[k] += v;
                largest = largest.max(v.abs());
                if mark[k] == j {
                    continue;
                }
                mark[k] = j;
                stack.push((k, 0));
                while let Some(&mut (node, ref mut next)) = stack.last_mut() {
                    let children = if node < j { lower.entries(node) } else { &[] };
                    if let Some(&(child, _)) = children.get(*next) {
                        *next += 1;
                        if mark[child] != j {
                            mark[child] = j;
                            stack.push((child, 0));
                        }
                    } else {
                        stack.pop();
                        reach.push(node);
                    }
                }
            }
            for &k in reach.iter().rev() {
                if k < j {
                    let xk = x[k];
                    for &(i, l) in lower.entries(k) {
                        x[i] -= l * xk;
                    }
                }
            }
            let pivot = x[j];
            if !pivot.is_finite() || pivot.abs() <= SINGULAR * largest {
                return Err(Singular { column: order[j] });
            }
            let mut below: Vec<(usize, f64)> = Vec::new();
            for &k in reach.iter().rev() {
                let v = std::mem::take(&mut x[k]);
                if k < j {
                    upper.push(k, v);
                } else if k > j && v != 0.0 {
                    below.push((k, v / pivot));
                }
            }
            x[j] = 0.0;
            for (k, l) in below {
                lower.push(k, l);
            }
            upper.end_line();
            lower.end_line();
            pivots.push(pivot);
        }
        Ok(Self {
            order,
            position,
            lower,
            upper,
            pivots,
        })
    }

    /// Size of the matrix.
    pub fn n(&self) -> usize {
        self.pivots.len()
    }

    /// Entries of both factors, diagonal included.
    pub fn nnz(&self) -> usize {
        self.lower.nnz() + self.upper.nnz() + self.n()
    }

    /// `x` with `A x = b`.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut y: Vec<f64> = self.order.iter().map(|&i| b[i]).collect();
        for k in 0..n {
            let yk = y[k];
            if yk != 0.0 {
                for &(i, l) in self.lower.entries(k) {
                    y[i] -= l * yk;
                }
            }
        }
        for k in (0..n).rev() {
            y[k] /= self.pivots[k];
            let yk = y[k];
            if yk != 0.0 {
                for &(i, u) in self.upper.entries(k) {
                    y[i] -= u * yk;
                }
            }
        }
        self.position.iter().map(|&k| y[k]).collect()
    }

    /// `x` with `A' x = b`.
    pub fn solve_transposed(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut y: Vec<f64> = self.order.iter().map(|&i| b[i]).collect();
        for k in 0..n {
            let dot: f64 = self.upper.entries(k).iter().map(|&(i, u)| u * y[i]).sum();
            y[k] = (y[k] - dot) / self.pivots[k];
        }
        for k in (0..n).rev() {
            let dot: f64 = self.lower.entries(k).iter().map(|&(i, l)| l * y[i]).sum();
            y[k] -= dot;
        }
        self.position.iter().map(|&k| y[k]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::fill_reducing_order;

    /// A random column diagonally dominant matrix with a few entries a column.
    fn dominant(n: usize, seed: u64) -> Vec<Vec<(usize, f64)>> {
        let mut state = seed;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|j| {
                let mut col: Vec<(usize, f64)> = Vec::new();
                let mut off = 0.0;
                for _ in 0..3 {
                    let i = (next() * n as f64) as usize % n;
                    if i != j && !col.iter().any(|(k, _)| *k == i) {
                        let v = -next();
                        off += -v;
                        col.push((i, v));
                    }
                }
                col.push((j, off + 0.1 + next()));
                col
            })
            .collect()
    }

    fn by_columns(cols: &[Vec<(usize, f64)>]) -> Sparse {
        let mut s = Sparse::with_capacity(cols.len(), cols.iter().map(Vec::len).sum());
        for col in cols {
            for &(i, v) in col {
                s.push(i, v);
            }
            s.end_line();
        }
        s
    }

    #[test]
    fn solves_both_systems_of_a_dominant_matrix_in_any_order() {
        let n = 300;
        let cols = dominant(n, 0x9E37_79B9);
        let a = by_columns(&cols);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let natural = (0..n).collect();
        let banded = fill_reducing_order(n, |j| cols[j].iter().map(|e| e.0).collect(), None);
        for order in [natural, banded] {
            let lu = SparseLu::factor(&a, order).unwrap();
            let x = lu.solve(&b);
            // A x, column by column.
            let mut ax = vec![0.0; n];
            for (j, col) in cols.iter().enumerate() {
                for &(i, v) in col {
                    ax[i] += v * x[j];
                }
            }
            let worst = ax
                .iter()
                .zip(&b)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-13, "A x - b: {worst}");
            let y = lu.solve_transposed(&b);
            let worst = cols
                .iter()
                .zip(&b)
                .map(|(col, bj)| (col.iter().map(|&(i, v)| v * y[i]).sum::<f64>() - bj).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-13, "A' y - b: {worst}");
        }
    }

    #[test]
    fn a_singular_matrix_names_its_column() {
        // Columns 0 and 1 are equal.
        let a = by_columns(&[
            vec![(0, 1.0), (1, -1.0)],
            vec![(0, 1.0), (1, -1.0)],
            vec![(2, 1.0)],
        ]);
        assert_eq!(
            SparseLu::factor(&a, vec![0, 1, 2]).unwrap_err(),
            Singular { column: 1 }
        );
    }
}
