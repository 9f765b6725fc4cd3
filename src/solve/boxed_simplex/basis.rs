//! The iterate of the boxed simplex: the scaled data, the basis and its dense inverse, and what
//! follows from them (columns and rows of the tableau, values, duals, reduced costs).

use super::Iterate;
use std::sync::Arc;

use super::{ACCEPT, MAX_REUSED_UPDATES, MAX_ROWS, REBUILD_PIVOT_TOL, Sparse};
use crate::solve::lp::{Basis, Factor, LinearProgram, LpFailure, LpOutcome, Sense, Solved};

/// Where a solve starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Start {
    /// The slack basis.
    Slack,
    /// Another LP's basis.
    Warm,
    /// The iterate of the last optimum, under a new cost: its values stand.
    Live,
}

impl Iterate {
    /// The slack basis of `lp`, or the outcome where none is needed (or possible).
    /// The iterate of `lp`, its columns taken from `start`'s factor when that factor belongs to
    /// the same matrix. Its inverse is empty until [`Self::reuse`] or [`Self::identity`].
    pub(super) fn new(lp: &LinearProgram, start: Option<&Basis>) -> Result<Self, LpOutcome> {
        let (n, m) = (lp.n_vars(), lp.rows.len());
        let width = n + m;
        if m > MAX_ROWS {
            return Err(LpOutcome::Failed(LpFailure::Declined("too many rows")));
        }
        let mut lower = Vec::with_capacity(width);
        let mut upper = Vec::with_capacity(width);
        for j in 0..n {
            let (l, u) = (lp.lower[j], lp.upper[j]);
            if !l.is_finite() || !u.is_finite() {
                return Err(LpOutcome::Failed(LpFailure::Declined(
                    "an unbounded variable",
                )));
            }
            if l > u + ACCEPT {
                return Err(LpOutcome::Infeasible);
            }
            lower.push(l);
            upper.push(u.max(l));
        }
        let mut rows = Sparse::with_capacity(m, lp.rows.iter().map(|r| r.terms.len()).sum());
        for row in &lp.rows {
            let largest = row.terms.iter().fold(0.0_f64, |a, (_, c)| a.max(c.abs()));
            let scale = if largest > 0.0 { 1.0 / largest } else { 1.0 };
            let (mut lo, mut hi) = (0.0, 0.0);
            for (j, c) in &row.terms {
                let c = c * scale;
                rows.push(*j, c);
                let (a, b) = (c * lower[*j], c * upper[*j]);
                lo += a.min(b);
                hi += a.max(b);
            }
            let rhs = row.rhs * scale;
            let (want_lo, want_hi) = match row.sense {
                Sense::Eq => (rhs, rhs),
                Sense::Le => (lo, rhs),
                Sense::Ge => (rhs, hi),
            };
            let (mut l, mut u) = (want_lo.max(lo), want_hi.min(hi));
            if l > u + ACCEPT {
                // No point of the box meets this row.
                return Err(LpOutcome::Infeasible);
            }
            if l > u {
                let mid = 0.5 * (l + u);
                (l, u) = (mid, mid);
            }
            lower.push(-u);
            upper.push(-l);
            rows.end_line();
        }
        let matrix = rows.fingerprint(n);
        let kept = start
            .and_then(|b| b.factor.as_ref())
            .filter(|f| f.matrix == matrix)
            .and_then(|f| f.matrix_data.clone().downcast::<Sparse>().ok());
        let cols = kept.unwrap_or_else(|| Arc::new(rows.transpose(n)));
        let mut cost = lp.cost.clone();
        cost.resize(width, 0.0);
        let mut is_basic = vec![false; width];
        is_basic[n..].iter_mut().for_each(|b| *b = true);
        Ok(Self {
            n,
            m,
            width,
            rows,
            cols,
            matrix,
            updates: 0,
            binv: Vec::new(),
            head: (n..width).collect(),
            is_basic,
            at_upper: vec![false; width],
            lower,
            upper,
            cost,
            x: vec![0.0; width],
            d: vec![0.0; width],
            alpha_row: vec![0.0; width],
            alpha_col: vec![0.0; m],
            row_weights: vec![0.0; m],
            certificate: None,
            nonzero: Vec::with_capacity(m),
        })
    }

    /// The iterate of `lp` at `start`'s basis (its own inverse where it has a usable one), or
    /// at the slack basis; which of the two.
    pub(super) fn at(
        lp: &LinearProgram,
        start: Option<&Basis>,
    ) -> Result<(Self, Start), LpOutcome> {
        let mut it = Self::new(lp, start)?;
        let start = start.filter(|b| b.head.len() == it.m);
        match start {
            Some(basis) if it.reuse(basis) => {}
            Some(basis) => {
                it.identity();
                it.rebuild(basis);
            }
            None => it.identity(),
        }
        let start = if start.is_some() {
            Start::Warm
        } else {
            Start::Slack
        };
        Ok((it, start))
    }

    /// Column `k` of `B^-1`.
    pub(super) fn binv_column(&self, k: usize) -> &[f64] {
        &self.binv[k * self.m..(k + 1) * self.m]
    }

    /// `alpha_col = B^-1 a_j`.
    pub(super) fn load_column(&mut self, j: usize) {
        let m = self.m;
        if j >= self.n {
            let k = j - self.n;
            self.alpha_col
                .copy_from_slice(&self.binv[k * m..(k + 1) * m]);
            return;
        }
        self.alpha_col.iter_mut().for_each(|v| *v = 0.0);
        for (k, c) in self.cols.line(j) {
            let column = &self.binv[k * m..(k + 1) * m];
            self.alpha_col
                .iter_mut()
                .zip(column)
                .for_each(|(a, b)| *a += c * b);
        }
    }

    /// `w' [A | I]` for weights `w` on the rows, added to `out`.
    pub(super) fn add_combination(&self, weights: &[f64], out: &mut [f64]) {
        for (k, wk) in weights.iter().enumerate() {
            if *wk != 0.0 {
                for (j, c) in self.rows.line(k) {
                    out[j] += wk * c;
                }
                out[self.n + k] += wk;
            }
        }
    }

    /// Row `r` of `B^-1`.
    pub(super) fn binv_row(&self, r: usize) -> Vec<f64> {
        let mut row = vec![0.0; self.m];
        self.binv_row_into(r, &mut row);
        row
    }

    /// Row `r` of `B^-1`, into `out`.
    fn binv_row_into(&self, r: usize, out: &mut [f64]) {
        let m = self.m;
        out.iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = self.binv[k * m + r]);
    }

    /// `alpha_row` = row `r` of `B^-1 [A | I]`.
    pub(super) fn load_row(&mut self, r: usize) {
        let mut weights = std::mem::take(&mut self.row_weights);
        weights.resize(self.m, 0.0);
        self.binv_row_into(r, &mut weights);
        let mut row = std::mem::take(&mut self.alpha_row);
        row.fill(0.0);
        self.add_combination(&weights, &mut row);
        self.alpha_row = row;
        self.row_weights = weights;
    }

    /// Makes column `q` basic in row `r`; `alpha_col` must hold `B^-1 a_q`.
    pub(super) fn pivot(&mut self, r: usize, q: usize) {
        let m = self.m;
        let inv = 1.0 / self.alpha_col[r];
        // The entering column's nonzeros: on a floor's program (loops coupled only through the
        // environment) it is mostly zeros, and the update skips those rows, which changes no
        // value (`v - p * 0 == v`, up to the sign of a zero); a dense column takes the dense
        // loop, which vectorises.
        self.nonzero.clear();
        self.nonzero
            .extend((0..m).filter(|&i| self.alpha_col[i] != 0.0));
        let sparse = 4 * self.nonzero.len() < m;
        for k in 0..m {
            let column = &mut self.binv[k * m..(k + 1) * m];
            let p = column[r] * inv;
            if p != 0.0 {
                if sparse {
                    for &i in &self.nonzero {
                        column[i] -= p * self.alpha_col[i];
                    }
                } else {
                    column
                        .iter_mut()
                        .zip(&self.alpha_col)
                        .for_each(|(v, a)| *v -= p * a);
                }
                column[r] = p;
            }
        }
        self.is_basic[self.head[r]] = false;
        self.is_basic[q] = true;
        self.head[r] = q;
        self.updates += 1;
    }

    /// Pivots the structural columns of `basis` into the slack basis, each into the row (still
    /// held by an unwanted logical) where its column has its largest entry. A column without a
    /// usable entry stays out: the logical keeps its row, and the basis stays regular.
    pub(super) fn rebuild(&mut self, basis: &Basis) {
        let mut wanted = vec![false; self.width];
        for &j in &basis.head {
            if j < self.width {
                wanted[j] = true;
            }
        }
        let n = self.n;
        for &j in basis.head.iter().filter(|&&j| j < n) {
            self.load_column(j);
            let mut best: Option<(usize, f64)> = None;
            for r in 0..self.m {
                let h = self.head[r];
                if h < self.n || wanted[h] {
                    continue;
                }
                let v = self.alpha_col[r].abs();
                if v > REBUILD_PIVOT_TOL && best.is_none_or(|(_, b)| v > b) {
                    best = Some((r, v));
                }
            }
            if let Some((r, _)) = best {
                self.pivot(r, j);
            }
        }
        for j in 0..self.width.min(basis.at_upper.len()) {
            self.at_upper[j] = basis.at_upper[j];
        }
    }

    /// `-y' = -c_B' B^-1`, the negated duals of the scaled rows, into `out`. Only the rows with
    /// a costed basic column count: a bound-tightening LP's cost is a single entry.
    fn minus_duals_into(&self, out: &mut Vec<f64>) {
        let m = self.m;
        out.clear();
        out.resize(m, 0.0);
        for (r, j) in self.head.iter().enumerate() {
            let c = self.cost[*j];
            if c != 0.0 {
                out.iter_mut()
                    .enumerate()
                    .for_each(|(k, y)| *y -= c * self.binv[k * m + r]);
            }
        }
    }

    /// `c - [A | I]' y` for the current duals, from the data.
    pub(super) fn reduced_costs(&mut self) -> Vec<f64> {
        let mut minus_y = std::mem::take(&mut self.row_weights);
        self.minus_duals_into(&mut minus_y);
        let mut d = self.cost.clone();
        d[self.n..].fill(0.0);
        self.add_combination(&minus_y, &mut d);
        self.row_weights = minus_y;
        d
    }

    /// Nonbasic columns at their bounds, basic ones from `x_B = -B^-1 N x_N`.
    pub(super) fn refresh(&mut self) {
        let (n, m) = (self.n, self.m);
        for j in 0..self.width {
            if !self.is_basic[j] {
                self.x[j] = if self.at_upper[j] {
                    self.upper[j]
                } else {
                    self.lower[j]
                };
            }
        }
        let mut basic = vec![0.0; m];
        for k in 0..m {
            let slack = if self.is_basic[n + k] {
                0.0
            } else {
                self.x[n + k]
            };
            let terms = self.rows.line(k).filter(|(j, _)| !self.is_basic[*j]);
            let v = slack + terms.map(|(j, c)| c * self.x[j]).sum::<f64>();
            if v != 0.0 {
                let column = self.binv_column(k);
                basic.iter_mut().zip(column).for_each(|(x, b)| *x -= v * b);
            }
        }
        for (r, value) in basic.into_iter().enumerate() {
            self.x[self.head[r]] = value;
        }
    }

    /// From the current basis: the primal simplex when the basis is primal feasible (a warm
    /// start of an LP whose cost alone changed), else the dual simplex.
    pub(super) fn run_from_basis(
        &mut self,
        lp: &LinearProgram,
        limit: &crate::control::Limit,
        start: Start,
    ) -> LpOutcome {
        let feasible = match start {
            Start::Slack => false,
            Start::Warm => self.primal_start(false),
            Start::Live => self.primal_start(true),
        };
        if feasible {
            match self.run_primal(lp, limit) {
                LpOutcome::Failed(LpFailure::Numerical(_)) => self.certificate = None,
                answer => return answer,
            }
        }
        self.start();
        self.run(lp, limit)
    }

    /// The answer for `outcome`: with an optimum's reduced costs, and its basis where
    /// `with_basis`.
    pub(super) fn answer(&mut self, outcome: LpOutcome, with_basis: bool) -> Solved {
        match self.certificate.take() {
            Some((reduced, bound)) if matches!(outcome, LpOutcome::Optimal { .. }) => Solved {
                outcome,
                basis: with_basis.then(|| self.basis()),
                sensitivity: Some(self.sensitivity(&reduced, bound)),
            },
            _ => outcome.into(),
        }
    }

    /// Takes `lp`'s cost (the same rows and bounds), refactoring the inverse first when it has
    /// had too many updates (then the values are recomputed too); where the next solve starts.
    pub(super) fn recost(&mut self, lp: &LinearProgram) -> Start {
        self.cost[..self.n].copy_from_slice(&lp.cost);
        self.certificate = None;
        if self.updates < MAX_REUSED_UPDATES {
            Start::Live
        } else {
            let basis = Basis {
                head: self.head.clone(),
                at_upper: self.at_upper.clone(),
                factor: None,
            };
            self.identity();
            self.head = (self.n..self.width).collect();
            self.is_basic.fill(false);
            self.is_basic[self.n..].fill(true);
            self.rebuild(&basis);
            Start::Warm
        }
    }

    /// The current basis, for a warm start.
    pub(super) fn basis(&self) -> Basis {
        Basis {
            head: self.head.clone(),
            at_upper: self.at_upper.clone(),
            factor: Some(Factor {
                matrix: self.matrix,
                updates: self.updates,
                inverse: Arc::new(self.binv.clone()),
                matrix_data: self.cols.clone(),
            }),
        }
    }

    /// The slack basis: every logical basic, `B^-1 = I`.
    pub(super) fn identity(&mut self) {
        let m = self.m;
        self.binv = vec![0.0; m * m];
        for k in 0..m {
            self.binv[k * m + k] = 1.0;
        }
        self.updates = 0;
    }

    /// Starts from `basis`'s own inverse when it inverts a basis of this very matrix and has not
    /// drifted through too many updates; false when it cannot (then [`Self::rebuild`]).
    pub(super) fn reuse(&mut self, basis: &Basis) -> bool {
        let Some(factor) = &basis.factor else {
            return false;
        };
        let m = self.m;
        let usable = factor.matrix == self.matrix
            && factor.updates < MAX_REUSED_UPDATES
            && factor.inverse.len() == m * m
            && basis.head.len() == m
            && basis.head.iter().all(|&j| j < self.width)
            && basis.at_upper.len() == self.width;
        if !usable {
            return false;
        }
        self.binv = factor.inverse.as_ref().clone();
        self.updates = factor.updates;
        self.is_basic.fill(false);
        for (r, &j) in basis.head.iter().enumerate() {
            self.head[r] = j;
            self.is_basic[j] = true;
        }
        self.at_upper.copy_from_slice(&basis.at_upper);
        true
    }
}
