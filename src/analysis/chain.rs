//! The (rate, state) chain of a policy, stored sparse: a floor of thousands of cells has a few
//! successors per state, so its rows, and everything computed from them, stay linear in its size.

use nalgebra::DMatrix;

use crate::linalg::Sparse;
use crate::model::{Policy, Spec};

/// A finite Markov chain (or a nonnegative matrix of the same shape), row by row: each row's
/// positive entries `(column, value)`, in ascending column order.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    rows: Sparse,
}

impl Chain {
    /// The chain with these rows (`(column, value)` pairs, ascending, no zeros needed).
    pub fn from_rows(n: usize, rows: impl IntoIterator<Item = Vec<(usize, f64)>>) -> Self {
        let mut sparse = Sparse::with_capacity(n, 4 * n);
        for row in rows {
            for (j, v) in row {
                if v != 0.0 {
                    sparse.push(j, v);
                }
            }
            sparse.end_line();
        }
        assert_eq!(sparse.lines(), n, "a chain of {n} states needs {n} rows");
        Self { rows: sparse }
    }

    /// The chain of the dense matrix `t`.
    pub fn from_dense(t: &DMatrix<f64>) -> Self {
        let n = t.nrows();
        Self::from_rows(
            n,
            (0..n).map(|i| (0..n).map(|j| (j, t[(i, j)])).collect::<Vec<_>>()),
        )
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.rows.lines()
    }

    /// Number of positive entries.
    pub fn nnz(&self) -> usize {
        self.rows.nnz()
    }

    /// Row `i`: its positive entries `(column, value)`, ascending.
    pub fn row(&self, i: usize) -> &[(usize, f64)] {
        self.rows.entries(i)
    }

    /// The entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let row = self.row(i);
        row.binary_search_by_key(&j, |e| e.0)
            .map_or(0.0, |k| row[k].1)
    }

    /// The states `row(i)` leads to.
    pub fn successors(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.row(i).iter().map(|e| e.0)
    }

    /// The matrix on `states` alone (ascending), renumbered `0..states.len()`, each entry
    /// scaled by `weight` of its row's state: rows are not renormalised.
    pub fn restrict(&self, states: &[usize], weight: impl Fn(usize) -> f64) -> Chain {
        let mut local = vec![usize::MAX; self.n()];
        for (k, &i) in states.iter().enumerate() {
            local[i] = k;
        }
        Chain::from_rows(
            states.len(),
            states.iter().map(|&i| {
                let w = weight(i);
                self.row(i)
                    .iter()
                    .filter(|(j, _)| local[*j] != usize::MAX)
                    .map(|&(j, v)| (local[j], w * v))
                    .collect::<Vec<_>>()
            }),
        )
    }

    /// `d P`: the distribution one step after `d`.
    pub fn step(&self, d: &[f64]) -> Vec<f64> {
        let mut next = vec![0.0; self.n()];
        for (y, &mass) in d.iter().enumerate() {
            for &(z, p) in self.row(y) {
                next[z] += mass * p;
            }
        }
        next
    }

    /// The dense matrix, for small chains.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = self.n();
        let mut t = DMatrix::zeros(n, n);
        for i in 0..n {
            for &(j, v) in self.row(i) {
                t[(i, j)] = v;
            }
        }
        t
    }

    /// Whether any entry is not finite.
    pub fn has_non_finite(&self) -> bool {
        (0..self.n()).any(|i| self.row(i).iter().any(|e| !e.1.is_finite()))
    }
}

/// Transition matrix of the (rate, state) chain under `policy`, row-stochastic, state index
/// `r * S + s`: `T[(r,s)][(r',s')] = sum_{a,p} P(a,p | r,s) P(r' | r,s,p) q(s' | s,a)`.
pub fn rate_state_chain(spec: &Spec, policy: &Policy) -> Chain {
    let (m, ns, na, np) = spec.dims();
    let env = spec.environment();
    let channel = spec.channel();
    let n = m * ns;
    // One row at a time in a dense scratch row, with the columns it touched.
    let mut scratch = vec![0.0; n];
    let mut touched: Vec<usize> = Vec::new();
    let mut rows = Vec::with_capacity(n);
    for r in 0..m {
        for s in 0..ns {
            for a in 0..na {
                let next_state = env.successors(s, a);
                for p in 0..np {
                    let mu = policy.prob(r, s, a, p);
                    if mu == 0.0 {
                        continue;
                    }
                    for (r2, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                        if *pr == 0.0 {
                            continue;
                        }
                        for &(s2, ps) in next_state {
                            let to = r2 * ns + s2;
                            if scratch[to] == 0.0 {
                                touched.push(to);
                            }
                            scratch[to] += mu * pr * ps;
                        }
                    }
                }
            }
            touched.sort_unstable();
            touched.dedup();
            rows.push(
                touched
                    .drain(..)
                    .map(|j| (j, std::mem::take(&mut scratch[j])))
                    .collect::<Vec<_>>(),
            );
        }
    }
    Chain::from_rows(n, rows)
}
