//! The spectral radius of a nonnegative matrix, for the moment certificates of large chains.
//!
//! `rho(M)` of a nonnegative matrix is the largest spectral radius of its strongly connected
//! blocks (in block triangular form the eigenvalues are the blocks'). A small block's is read
//! from all its eigenvalues (Schur, cubic in its size), as is a small matrix's whole. A large block is irreducible, so
//! `M_C + I` is primitive with Perron root `rho(M_C) + 1`, and for every positive `v` the
//! Collatz-Wielandt bounds `min_i (Av)_i / v_i <= rho(A) <= max_i (Av)_i / v_i` hold; power
//! iteration on `A = M_C + I` closes them geometrically. The answer is the upper bound: never
//! below `rho`, so a moment MATI computed from it is never above the true one, even should the
//! iteration stop before the bounds meet.

use nalgebra::DMatrix;

use super::chain::Chain;
use super::stationary::strongly_connected;
use crate::model::eigenvalues;

/// Largest matrix whose spectral radius is read from all its eigenvalues at once.
const DENSE_UP_TO: usize = 128;

/// Relative width of the Collatz-Wielandt bounds at which the iteration stops.
const WIDTH: f64 = 1e-14;

/// Most matrix-vector products one block's iteration may take.
const MAX_PRODUCTS: usize = 200_000;

/// `rho(m)` of the nonnegative square matrix `m` (stored by rows); infinite if `m` has a
/// non-finite entry (no decay is certified then). Where the eigenvalues of a small block do not
/// converge (a cycle, say), its Perron root is found by the iteration instead.
pub fn spectral_radius(m: &Chain) -> f64 {
    let n = m.n();
    if m.has_non_finite() {
        return f64::INFINITY;
    }
    if n <= DENSE_UP_TO {
        let rho = dense_radius(&m.to_dense());
        if rho.is_finite() {
            return rho;
        }
    }
    let succ: Vec<Vec<usize>> = (0..n).map(|i| m.successors(i).collect()).collect();
    let component = strongly_connected(&succ);
    let count = component.iter().max().map_or(0, |c| c + 1);
    let mut blocks: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (i, c) in component.iter().enumerate() {
        blocks[*c].push(i);
    }
    blocks
        .iter()
        .map(|block| match block.len() {
            1 => m.get(block[0], block[0]),
            len => {
                let sub = m.restrict(block, |_| 1.0);
                // The eigenvalues of a cyclic block may not converge; its Perron root does.
                let rho = if len <= DENSE_UP_TO {
                    dense_radius(&sub.to_dense())
                } else {
                    f64::INFINITY
                };
                if rho.is_finite() {
                    rho
                } else {
                    perron_bound(&sub)
                }
            }
        })
        .fold(0.0, f64::max)
}

fn dense_radius(m: &DMatrix<f64>) -> f64 {
    eigenvalues(m).map_or(f64::INFINITY, |values| {
        values
            .iter()
            .map(|(re, im)| re.hypot(*im))
            .fold(0.0, f64::max)
    })
}

/// The Collatz-Wielandt upper bound on `rho` of the irreducible nonnegative matrix `m`.
fn perron_bound(m: &Chain) -> f64 {
    let n = m.n();
    let mut v = vec![1.0; n];
    let mut w = vec![0.0; n];
    let mut upper = f64::INFINITY;
    for _ in 0..MAX_PRODUCTS {
        let (mut lo, mut hi, mut top) = (f64::INFINITY, 0.0_f64, 0.0_f64);
        for k in 0..n {
            let av = v[k] + m.row(k).iter().map(|(j, a)| a * v[*j]).sum::<f64>();
            w[k] = av;
            let ratio = av / v[k];
            lo = lo.min(ratio);
            hi = hi.max(ratio);
            top = top.max(av);
        }
        upper = upper.min(hi);
        if upper - lo <= WIDTH * upper {
            break;
        }
        v.iter_mut().zip(&w).for_each(|(v, w)| *v = w / top);
    }
    (upper - 1.0).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random walk with holding on a cycle of `n` states, each step weighted by `d(i)`: large
    /// enough for the iteration, periodic without the shift.
    fn weighted_cycle(n: usize, d: impl Fn(usize) -> f64) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| {
            let p = if j == (i + 1) % n {
                0.7
            } else if j == (i + n - 1) % n {
                0.3
            } else {
                0.0
            };
            d(i) * p
        })
    }

    /// `S^-1 C S` with `C` of constant row sums `c` and `S` a positive diagonal: its spectral
    /// radius is `c`, though no row of it sums to `c`.
    #[test]
    fn a_large_block_finds_a_radius_known_by_similarity() {
        let n = 150;
        let c = weighted_cycle(n, |_| 0.8);
        let s = |i: usize| 1.0 + (i % 7) as f64;
        let m = DMatrix::from_fn(n, n, |i, j| c[(i, j)] * s(j) / s(i));
        let bound = spectral_radius(&Chain::from_dense(&m));
        assert!(bound >= 0.8 - 1e-15, "{bound} below 0.8");
        assert!(bound - 0.8 <= 1e-12, "{bound}");
    }

    #[test]
    fn a_stochastic_block_has_radius_one_and_transient_blocks_count_too() {
        // 140 states: a transient cycle (weighted 0.9) feeding a closed stochastic cycle.
        let (n, half) = (140, 70);
        let mut m = DMatrix::zeros(n, n);
        let cycle = weighted_cycle(half, |_| 1.0);
        for i in 0..half {
            for j in 0..half {
                m[(half + i, half + j)] = cycle[(i, j)];
                m[(i, j)] = 0.9 * cycle[(i, j)] * 0.99;
            }
            m[(i, half)] = 0.9 * 0.01;
        }
        let rho = spectral_radius(&Chain::from_dense(&m));
        assert!((rho - 1.0).abs() <= 1e-12, "{rho}");
        // Scaled down, the closed block falls below the transient one.
        for i in half..n {
            for j in half..n {
                m[(i, j)] *= 0.5;
            }
        }
        assert!((spectral_radius(&Chain::from_dense(&m)) - 0.9 * 0.99).abs() <= 1e-12);
    }
}
