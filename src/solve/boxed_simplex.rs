//! A simplex for boxed LPs with a dense basis inverse, for the many small LPs of the
//! branch-and-bound, with warm starts.
//!
//! Every variable is boxed: structural bounds must be finite, and each row's activity gets the
//! range its terms imply. Then any basis turns dual feasible by putting each nonbasic variable at
//! the bound its reduced cost asks for, so a warm start from a neighbouring node's basis is as
//! simple as a cold start: invert that basis and run the dual simplex. A start that is already
//! primal feasible (the same rows under another cost, as in bound tightening) runs the primal
//! simplex instead. The constraint matrix stays sparse; only the basis inverse (rows x rows) is
//! dense, which suits LPs of a few hundred rows.
//!
//! Each answer carries its own proof, checked against the original data rather than the
//! iterate: an optimal point must meet every row, and its cost must match the Lagrangian value
//! of the final duals (a lower bound for any duals, because every variable is boxed); an
//! infeasible verdict needs a combination of rows that no point of the box can meet. Where a
//! proof falls short the engine says `Failed`, and the fallback engine answers instead.

use std::time::{Duration, Instant};

use super::lp::{Basis, LinearProgram, LpEngine, LpFailure, LpOutcome, Sense, Solved};
use super::sensitivity::{Reduced, Sensitivity};
use crate::control::deadline_after;

/// Largest bound violation of a basic variable taken as feasible (rows are scaled to a largest
/// coefficient of 1).
const PRIMAL_TOL: f64 = 1e-11;
/// Wrong-signed reduced cost tolerated by the Harris ratio test.
const DUAL_TOL: f64 = 1e-11;
/// Smallest tableau entry the ratio test pivots on.
const PIVOT_TOL: f64 = 1e-9;
/// What the proofs must meet: row violation of the point, gap between the cost and the dual
/// bound (relative to `max(1, |cost|)`), and margin of an infeasibility certificate.
const ACCEPT: f64 = 1e-9;
/// LPs with more rows than this (a 32 MiB inverse) are left to the fallback engine.
const MAX_ROWS: usize = 2048;
/// Iterations between recomputations of the basic values from the nonbasic ones.
const REFRESH: usize = 64;

/// The simplex for boxed LPs. It declines (answers `Failed`) LPs with an infinite bound or too
/// many rows for a dense basis inverse.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoxedSimplex;

impl LpEngine for BoxedSimplex {
    fn solve(&self, lp: &LinearProgram, time_limit: Duration) -> LpOutcome {
        self.solve_from(lp, time_limit, None).outcome
    }

    fn solve_from(
        &self,
        lp: &LinearProgram,
        time_limit: Duration,
        start: Option<&Basis>,
    ) -> Solved {
        let deadline = deadline_after(Instant::now(), time_limit);
        let mut it = match Iterate::new(lp) {
            Ok(it) => it,
            Err(outcome) => return outcome.into(),
        };
        let start = start.filter(|b| b.head.len() == it.m);
        if let Some(basis) = start {
            it.rebuild(basis);
        }
        // A start that is primal feasible (an LP whose cost alone changed) goes on with the
        // primal simplex; any other becomes dual feasible for the dual simplex.
        let mut outcome = None;
        if start.is_some() && it.primal_start() {
            match it.run_primal(lp, deadline) {
                LpOutcome::Failed(LpFailure::Numerical(_)) => it.certificate = None,
                answer => outcome = Some(answer),
            }
        }
        let outcome = outcome.unwrap_or_else(|| {
            it.start();
            it.run(lp, deadline)
        });
        match it.certificate.take() {
            Some((reduced, bound)) if matches!(outcome, LpOutcome::Optimal { .. }) => Solved {
                outcome,
                basis: Some(it.basis()),
                sensitivity: Some(it.sensitivity(&reduced, bound)),
            },
            _ => outcome.into(),
        }
    }

    fn name(&self) -> &'static str {
        "boxed_simplex"
    }
}

/// `[A | I] (x, s) = 0` with `A` row-scaled and the logical `s_k = -a_k x` boxed by its row's
/// range, at a basis `B` with its inverse.
struct Iterate {
    /// Structural variables.
    n: usize,
    /// Rows.
    m: usize,
    /// Columns, `n + m`.
    width: usize,
    /// The scaled rows.
    rows: Sparse,
    /// The scaled structural columns, by row.
    cols: Sparse,
    /// `B^-1`, column-major.
    binv: Vec<f64>,
    /// The basic column of each row.
    head: Vec<usize>,
    is_basic: Vec<bool>,
    at_upper: Vec<bool>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    cost: Vec<f64>,
    /// Value of every column.
    x: Vec<f64>,
    /// Reduced cost of every column.
    d: Vec<f64>,
    /// Scratch: a row of `B^-1 [A | I]`.
    alpha_row: Vec<f64>,
    /// Scratch: a column of `B^-1 [A | I]`.
    alpha_col: Vec<f64>,
    /// The reduced costs and dual bound that proved the optimum.
    certificate: Option<(Vec<f64>, f64)>,
}

/// A sparse matrix stored by lines (rows or columns): `(index, value)` pairs, line after line.
struct Sparse {
    /// Where each line starts in `entries`, and where the last ends.
    starts: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl Sparse {
    fn with_capacity(lines: usize, entries: usize) -> Self {
        let mut starts = Vec::with_capacity(lines + 1);
        starts.push(0);
        Self {
            starts,
            entries: Vec::with_capacity(entries),
        }
    }

    /// Adds an entry to the current line.
    fn push(&mut self, index: usize, value: f64) {
        self.entries.push((index, value));
    }

    /// Closes the current line.
    fn end_line(&mut self) {
        self.starts.push(self.entries.len());
    }

    /// The entries of line `k`.
    fn line(&self, k: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.entries[self.starts[k]..self.starts[k + 1]]
            .iter()
            .copied()
    }

    /// The same matrix by the other lines, of which there are `lines`.
    fn transpose(&self, lines: usize) -> Self {
        let mut counts = vec![0usize; lines + 1];
        for (j, _) in &self.entries {
            counts[j + 1] += 1;
        }
        for j in 0..lines {
            counts[j + 1] += counts[j];
        }
        let mut next = counts.clone();
        let mut entries = vec![(0, 0.0); self.entries.len()];
        for k in 0..self.starts.len() - 1 {
            for (j, c) in self.line(k) {
                entries[next[j]] = (k, c);
                next[j] += 1;
            }
        }
        Self {
            starts: counts,
            entries,
        }
    }
}

impl Iterate {
    /// The slack basis of `lp`, or the outcome where none is needed (or possible).
    fn new(lp: &LinearProgram) -> Result<Self, LpOutcome> {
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
        let cols = rows.transpose(n);
        let mut binv = vec![0.0; m * m];
        for k in 0..m {
            binv[k * m + k] = 1.0;
        }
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
            binv,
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
            certificate: None,
        })
    }

    /// Column `k` of `B^-1`.
    fn binv_column(&self, k: usize) -> &[f64] {
        &self.binv[k * self.m..(k + 1) * self.m]
    }

    /// `alpha_col = B^-1 a_j`.
    fn load_column(&mut self, j: usize) {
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
    fn add_combination(&self, weights: &[f64], out: &mut [f64]) {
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
    fn binv_row(&self, r: usize) -> Vec<f64> {
        (0..self.m).map(|k| self.binv[k * self.m + r]).collect()
    }

    /// `alpha_row` = row `r` of `B^-1 [A | I]`.
    fn load_row(&mut self, r: usize) {
        let weights = self.binv_row(r);
        let mut row = std::mem::take(&mut self.alpha_row);
        row.iter_mut().for_each(|v| *v = 0.0);
        self.add_combination(&weights, &mut row);
        self.alpha_row = row;
    }

    /// Makes column `q` basic in row `r`; `alpha_col` must hold `B^-1 a_q`.
    fn pivot(&mut self, r: usize, q: usize) {
        let m = self.m;
        let inv = 1.0 / self.alpha_col[r];
        for k in 0..m {
            let column = &mut self.binv[k * m..(k + 1) * m];
            let p = column[r] * inv;
            if p != 0.0 {
                column
                    .iter_mut()
                    .zip(&self.alpha_col)
                    .for_each(|(v, a)| *v -= p * a);
                column[r] = p;
            }
        }
        self.is_basic[self.head[r]] = false;
        self.is_basic[q] = true;
        self.head[r] = q;
    }

    /// Pivots the structural columns of `basis` into the slack basis, each into the row (still
    /// held by an unwanted logical) where its column has its largest entry. A column without a
    /// usable entry stays out: the logical keeps its row, and the basis stays regular.
    fn rebuild(&mut self, basis: &Basis) {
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
                if v > 1e-7 && best.is_none_or(|(_, b)| v > b) {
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

    /// `y' = c_B' B^-1`, the duals of the scaled rows.
    fn duals(&self) -> Vec<f64> {
        let basic_cost: Vec<f64> = self.head.iter().map(|j| self.cost[*j]).collect();
        (0..self.m)
            .map(|k| {
                let column = self.binv_column(k);
                column.iter().zip(&basic_cost).map(|(b, c)| b * c).sum()
            })
            .collect()
    }

    /// `c - [A | I]' y` for the current duals, from the data.
    fn reduced_costs(&self) -> Vec<f64> {
        let minus_y: Vec<f64> = self.duals().iter().map(|v| -v).collect();
        let mut d = self.cost.clone();
        d[self.n..].iter_mut().for_each(|c| *c = 0.0);
        self.add_combination(&minus_y, &mut d);
        d
    }

    /// Reduced costs at the current basis, nonbasic columns at the bounds those ask for, and
    /// the basic values they imply.
    fn start(&mut self) {
        self.d = self.reduced_costs();
        for j in 0..self.width {
            if self.is_basic[j] {
                self.d[j] = 0.0;
            } else if self.d[j] > DUAL_TOL {
                self.at_upper[j] = false;
            } else if self.d[j] < -DUAL_TOL {
                self.at_upper[j] = true;
            }
        }
        self.refresh();
    }

    /// Reduced costs at the current basis and the basic values implied by the nonbasic columns
    /// at the bounds the start named; whether those basic values are within their bounds.
    fn primal_start(&mut self) -> bool {
        self.d = self.reduced_costs();
        for j in 0..self.width {
            if self.is_basic[j] {
                self.d[j] = 0.0;
            }
        }
        self.refresh();
        self.leaving_row().is_none()
    }

    /// Nonbasic columns at their bounds, basic ones from `x_B = -B^-1 N x_N`.
    fn refresh(&mut self) {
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

    /// The row whose basic variable is furthest outside its bounds, if any is.
    fn leaving_row(&self) -> Option<usize> {
        let mut best = (PRIMAL_TOL, None);
        for r in 0..self.m {
            let j = self.head[r];
            let v = self.x[j];
            let excess = (self.lower[j] - v).max(v - self.upper[j]);
            if excess > best.0 {
                best = (excess, Some(r));
            }
        }
        best.1
    }

    /// Harris's two-pass ratio test on `alpha_row`, whose basic variable must rise
    /// (`sign = -1`) or fall (`sign = 1`): the entering column, or `None` when no column can
    /// move it.
    fn entering(&self, sign: f64) -> Option<usize> {
        let row = &self.alpha_row;
        // A candidate's entry (signed so that it is positive) and its reduced cost (signed so
        // that it is nonnegative when dual feasible).
        let candidate = |j: usize| -> Option<(f64, f64)> {
            if self.is_basic[j] || self.upper[j] <= self.lower[j] {
                return None;
            }
            let a = sign * row[j];
            if self.at_upper[j] {
                (a < -PIVOT_TOL).then(|| (-a, -self.d[j]))
            } else {
                (a > PIVOT_TOL).then(|| (a, self.d[j]))
            }
        };
        let mut bound = f64::INFINITY;
        for j in 0..self.width {
            if let Some((a, d)) = candidate(j) {
                bound = bound.min((d.max(0.0) + DUAL_TOL) / a);
            }
        }
        if bound.is_infinite() {
            return None;
        }
        let mut best: Option<(usize, f64)> = None;
        for j in 0..self.width {
            if let Some((a, d)) = candidate(j)
                && d.max(0.0) / a <= bound
                && best.is_none_or(|(_, b)| a > b)
            {
                best = Some((j, a));
            }
        }
        best.map(|(j, _)| j)
    }

    /// Iterations after which a run gives up (cycling, or an LP past this engine's reach).
    fn max_iterations(&self) -> usize {
        20 * (self.m + self.width) + 100
    }

    /// Before iteration `iteration`: the deadline, now and then, and a fresh computation of the
    /// basic values, so that round-off does not build up.
    fn between_iterations(&mut self, iteration: usize, deadline: Instant) -> Result<(), LpOutcome> {
        if iteration % 16 == 15 && Instant::now() >= deadline {
            return Err(LpOutcome::Failed(LpFailure::TimeLimit));
        }
        if iteration % REFRESH == REFRESH - 1 {
            self.refresh();
        }
        Ok(())
    }

    /// Dual simplex iterations until the basic values are within their bounds, then the proofs.
    fn run(&mut self, lp: &LinearProgram, deadline: Instant) -> LpOutcome {
        for iteration in 0..self.max_iterations() {
            if let Err(failed) = self.between_iterations(iteration, deadline) {
                return failed;
            }
            let Some(r) = self.leaving_row() else {
                return self.optimal(lp);
            };
            let leaving = self.head[r];
            let value = self.x[leaving];
            let (sign, target) = if value < self.lower[leaving] {
                (-1.0, self.lower[leaving])
            } else {
                (1.0, self.upper[leaving])
            };
            self.load_row(r);
            let Some(q) = self.entering(sign) else {
                return self.infeasible(r);
            };
            self.load_column(q);
            let delta = (value - target) / self.alpha_col[r];
            for i in 0..self.m {
                let a = self.alpha_col[i];
                if a != 0.0 {
                    self.x[self.head[i]] -= delta * a;
                }
            }
            self.x[q] += delta;
            self.x[leaving] = target;
            self.at_upper[leaving] = sign > 0.0;
            if let Err(failed) = self.exchange(r, q) {
                return failed;
            }
        }
        LpOutcome::Failed(LpFailure::Numerical("dual iteration limit"))
    }

    /// Column `q` replaces the basic column of row `r`, with `alpha_row` and `alpha_col` loaded
    /// for them: the reduced costs follow, then the inverse. Fails where the two computations of
    /// the pivot entry disagree (the inverse has drifted).
    fn exchange(&mut self, r: usize, q: usize) -> Result<(), LpOutcome> {
        let alpha = self.alpha_col[r];
        if (alpha - self.alpha_row[q]).abs() > 1e-7 * (1.0 + alpha.abs()) {
            return Err(LpOutcome::Failed(LpFailure::Numerical(
                "inaccurate basis inverse",
            )));
        }
        let theta = self.d[q] / alpha;
        self.d
            .iter_mut()
            .zip(&self.alpha_row)
            .for_each(|(d, a)| *d -= theta * a);
        self.d[q] = 0.0;
        self.pivot(r, q);
        Ok(())
    }

    /// The nonbasic column whose reduced cost gains most by moving it off its bound, if any
    /// gains: `(column, direction)`.
    fn primal_entering(&self) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64, f64)> = None;
        for j in 0..self.width {
            if self.is_basic[j] || self.upper[j] <= self.lower[j] {
                continue;
            }
            let (gain, direction) = if self.at_upper[j] {
                (self.d[j], -1.0)
            } else {
                (-self.d[j], 1.0)
            };
            if gain > DUAL_TOL && best.is_none_or(|(_, g, _)| gain > g) {
                best = Some((j, gain, direction));
            }
        }
        best.map(|(j, _, direction)| (j, direction))
    }

    /// Harris's two-pass ratio test for the entering column in `alpha_col` moving in
    /// `direction`: the row that blocks it and the step, or `None` for the row when the entering
    /// column reaches its own other bound first.
    fn primal_ratio(&self, q: usize, direction: f64) -> (Option<usize>, f64) {
        let limit = |i: usize, tol: f64| -> Option<f64> {
            let a = direction * self.alpha_col[i];
            let j = self.head[i];
            if a > PIVOT_TOL {
                Some((self.x[j] - self.lower[j] + tol) / a)
            } else if a < -PIVOT_TOL {
                Some((self.upper[j] - self.x[j] + tol) / -a)
            } else {
                None
            }
        };
        let span = self.upper[q] - self.lower[q];
        let bound = (0..self.m)
            .filter_map(|i| limit(i, PRIMAL_TOL))
            .fold(f64::INFINITY, f64::min);
        if span <= bound {
            return (None, span);
        }
        let mut best: Option<(usize, f64, f64)> = None;
        for i in 0..self.m {
            if let Some(step) = limit(i, 0.0)
                && step <= bound
            {
                let a = self.alpha_col[i].abs();
                if best.is_none_or(|(_, b, _)| a > b) {
                    best = Some((i, a, step.max(0.0)));
                }
            }
        }
        match best {
            Some((i, _, step)) => (Some(i), step),
            None => (None, span),
        }
    }

    /// Primal simplex iterations from a primal feasible basis until no reduced cost has the
    /// wrong sign, then the proofs.
    fn run_primal(&mut self, lp: &LinearProgram, deadline: Instant) -> LpOutcome {
        for iteration in 0..self.max_iterations() {
            if let Err(failed) = self.between_iterations(iteration, deadline) {
                return failed;
            }
            let Some((q, direction)) = self.primal_entering() else {
                return self.optimal(lp);
            };
            self.load_column(q);
            let (row, step) = self.primal_ratio(q, direction);
            for i in 0..self.m {
                let a = self.alpha_col[i];
                if a != 0.0 {
                    self.x[self.head[i]] -= direction * step * a;
                }
            }
            self.x[q] += direction * step;
            let Some(r) = row else {
                // The entering column crosses to its other bound; the basis stays.
                self.at_upper[q] = direction > 0.0;
                self.x[q] = if direction > 0.0 {
                    self.upper[q]
                } else {
                    self.lower[q]
                };
                continue;
            };
            let leaving = self.head[r];
            let falls = direction * self.alpha_col[r] > 0.0;
            self.at_upper[leaving] = !falls;
            self.x[leaving] = if falls {
                self.lower[leaving]
            } else {
                self.upper[leaving]
            };
            self.load_row(r);
            if let Err(failed) = self.exchange(r, q) {
                return failed;
            }
        }
        LpOutcome::Failed(LpFailure::Numerical("primal iteration limit"))
    }

    /// `sum_j` of the least of `coef_j x_j` over the box, for `coef` on every column.
    fn box_min(&self, coef: &[f64]) -> f64 {
        coef.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(c, (l, u))| (c * l).min(c * u))
            .sum()
    }

    /// The point, once it meets the rows and its cost meets the dual bound (kept as the
    /// certificate).
    fn optimal(&mut self, lp: &LinearProgram) -> LpOutcome {
        let x: Vec<f64> = (0..self.n)
            .map(|j| self.x[j].clamp(self.lower[j], self.upper[j]))
            .collect();
        if lp.max_violation(&x) > ACCEPT {
            return LpOutcome::Failed(LpFailure::Numerical("inaccurate point"));
        }
        let objective = lp.objective(&x);
        let reduced = self.reduced_costs();
        let bound = self.box_min(&reduced);
        let proven = objective.is_finite()
            && bound.is_finite()
            && objective - bound <= ACCEPT * objective.abs().max(1.0);
        if !proven {
            return LpOutcome::Failed(LpFailure::Numerical("optimality not proven"));
        }
        self.certificate = Some((reduced, bound));
        LpOutcome::Optimal { x, objective }
    }

    /// The certificate's bound and the variables' reduced costs; the logicals' terms are
    /// nonnegative too, and dropping them keeps every range valid.
    fn sensitivity(&self, reduced: &[f64], bound: f64) -> Sensitivity {
        let variables = (0..self.n).map(|j| Reduced {
            cost: reduced[j],
            lower: self.lower[j],
            upper: self.upper[j],
        });
        Sensitivity {
            bound,
            variables: variables.collect(),
        }
    }

    /// Row `r` of `B^-1` combines the rows into `alpha' (x, s) = 0`; the verdict stands when no
    /// point of the box can meet that equation.
    fn infeasible(&self, r: usize) -> LpOutcome {
        let mut alpha = vec![0.0; self.width];
        self.add_combination(&self.binv_row(r), &mut alpha);
        let lowest = self.box_min(&alpha);
        let negated: Vec<f64> = alpha.iter().map(|a| -a).collect();
        let highest = -self.box_min(&negated);
        if lowest.is_finite() && highest.is_finite() && (lowest > ACCEPT || highest < -ACCEPT) {
            LpOutcome::Infeasible
        } else {
            LpOutcome::Failed(LpFailure::Numerical("infeasibility not proven"))
        }
    }

    /// The current basis, for a warm start.
    fn basis(&self) -> Basis {
        Basis {
            head: self.head.clone(),
            at_upper: self.at_upper.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::lp::tests::{check_engine, small_lp};
    use super::super::simplex::Simplex;
    use super::*;

    #[test]
    fn solves_the_reference_lps() {
        check_engine(&BoxedSimplex);
    }

    #[test]
    fn an_unbounded_time_limit_is_no_deadline() {
        match BoxedSimplex.solve(&small_lp(), Duration::MAX) {
            LpOutcome::Optimal { objective, .. } => assert!((objective + 2.8).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn declines_an_unbounded_variable() {
        let mut lp = small_lp();
        lp.upper[0] = f64::INFINITY;
        let t = Duration::from_secs(5);
        assert!(matches!(BoxedSimplex.solve(&lp, t), LpOutcome::Failed(_)));
    }

    /// A random boxed LP with `n` variables and `m` rows of every sense; `shift` moves the
    /// right-hand sides, as a branch-and-bound child moves its box.
    fn random_lp(seed: u64, n: usize, m: usize, shift: f64) -> LinearProgram {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let mut lp = LinearProgram::default();
        for _ in 0..n {
            let cost = next() * 2.0 - 0.5;
            let upper = 0.5 + next();
            lp.add_var(cost, 0.0, upper);
        }
        for k in 0..m {
            let mut terms = Vec::new();
            for j in 0..n {
                if next() < 0.5 {
                    terms.push((j, next() * 2.0 - 1.0));
                }
            }
            let sense = [Sense::Le, Sense::Ge, Sense::Eq][k % 3];
            let rhs = (next() - 0.5) * 0.5 + shift;
            lp.add_row(terms, sense, rhs);
        }
        lp
    }

    #[test]
    fn agrees_with_the_reference_simplex_cold_and_warm() {
        let t = Duration::from_secs(5);
        let (mut optimal, mut infeasible) = (0, 0);
        for seed in 0..300 {
            let (n, m) = (3 + (seed as usize % 12), 2 + (seed as usize % 9));
            let lp = random_lp(seed, n, m, 0.0);
            let cold = BoxedSimplex.solve_from(&lp, t, None);
            let moved = random_lp(seed, n, m, 0.05);
            let warm = BoxedSimplex
                .solve_from(&moved, t, cold.basis.as_ref())
                .outcome;
            // The same rows under another cost: a primal feasible start.
            let mut recosted = lp.clone();
            recosted.cost.iter_mut().enumerate().for_each(|(j, c)| {
                *c = if j % 2 == 0 { -*c } else { *c + 0.3 };
            });
            let primal = BoxedSimplex
                .solve_from(&recosted, t, cold.basis.as_ref())
                .outcome;
            let cold = cold.outcome;
            for (ours, problem) in [(cold, &lp), (warm, &moved), (primal, &recosted)] {
                match (ours, Simplex.solve(problem, t)) {
                    (
                        LpOutcome::Optimal { x, objective },
                        LpOutcome::Optimal {
                            objective: theirs, ..
                        },
                    ) => {
                        assert!((objective - theirs).abs() < 1e-7, "seed {seed}");
                        assert!(problem.max_violation(&x) <= ACCEPT, "seed {seed}");
                        optimal += 1;
                    }
                    (LpOutcome::Infeasible, LpOutcome::Infeasible) => infeasible += 1,
                    (ours, theirs) => panic!("seed {seed}: {ours:?} vs {theirs:?}"),
                }
            }
        }
        // Both verdicts are exercised.
        assert!(optimal > 200 && infeasible > 200, "{optimal} {infeasible}");
    }
}
