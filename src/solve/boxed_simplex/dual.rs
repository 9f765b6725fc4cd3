//! The dual simplex of the boxed simplex: from a dual feasible basis to an optimum, or to a row
//! that proves infeasibility.

use crate::control::Limit;

use super::Iterate;
use super::{DRIFT_TOL, DUAL_TOL, PIVOT_TOL, PRIMAL_TOL, REFRESH};
use crate::solve::lp::{LinearProgram, LpFailure, LpOutcome};

impl Iterate {
    /// Reduced costs at the current basis, nonbasic columns at the bounds those ask for, and
    /// the basic values they imply.
    pub(super) fn start(&mut self) {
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

    /// The row whose basic variable is furthest outside its bounds, if any is.
    pub(super) fn leaving_row(&self) -> Option<usize> {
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
    pub(super) fn entering(&self, sign: f64) -> Option<usize> {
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
    pub(super) fn max_iterations(&self) -> usize {
        20 * (self.m + self.width) + 100
    }

    /// Before iteration `iteration`: the limit (a cancellation or the deadline), now and then,
    /// and a fresh computation of the
    /// basic values, so that round-off does not build up.
    pub(super) fn between_iterations(
        &mut self,
        iteration: usize,
        limit: &Limit,
    ) -> Result<(), LpOutcome> {
        // The flag at every iteration (one load), the clock now and then.
        if limit.is_cancelled() || (iteration % 16 == 15 && limit.is_expired()) {
            return Err(LpOutcome::Failed(LpFailure::TimeLimit));
        }
        if iteration % REFRESH == REFRESH - 1 {
            self.refresh();
        }
        Ok(())
    }

    /// Dual simplex iterations until the basic values are within their bounds, then the proofs.
    pub(super) fn run(&mut self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        for iteration in 0..self.max_iterations() {
            if let Err(failed) = self.between_iterations(iteration, limit) {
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
    pub(super) fn exchange(&mut self, r: usize, q: usize) -> Result<(), LpOutcome> {
        let alpha = self.alpha_col[r];
        if (alpha - self.alpha_row[q]).abs() > DRIFT_TOL * (1.0 + alpha.abs()) {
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
}
