//! The primal simplex of the boxed simplex, for a start that is already primal feasible (an LP
//! whose cost alone changed).

use crate::control::Limit;

use super::Iterate;
use super::{DUAL_TOL, PIVOT_TOL, PRIMAL_TOL};
use crate::solve::lp::{LinearProgram, LpFailure, LpOutcome};

impl Iterate {
    /// Reduced costs at the current basis and the basic values implied by the nonbasic columns
    /// at the bounds the start named (recomputed unless `values_current`: the values of the
    /// last optimum, same rows and bounds); whether those basic values are within their bounds.
    pub(super) fn primal_start(&mut self, values_current: bool) -> bool {
        self.d = self.reduced_costs();
        for j in 0..self.width {
            if self.is_basic[j] {
                self.d[j] = 0.0;
            }
        }
        if !values_current {
            self.refresh();
        }
        self.leaving_row().is_none()
    }

    /// The nonbasic column whose reduced cost gains most by moving it off its bound, if any
    /// gains: `(column, direction)`.
    pub(super) fn primal_entering(&self) -> Option<(usize, f64)> {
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
    pub(super) fn primal_ratio(&self, q: usize, direction: f64) -> (Option<usize>, f64) {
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
    pub(super) fn run_primal(&mut self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        for iteration in 0..self.max_iterations() {
            if let Err(failed) = self.between_iterations(iteration, limit) {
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
}
