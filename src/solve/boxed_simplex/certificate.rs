//! The proofs every answer of the boxed simplex carries, checked against the original data: an
//! optimum's point and its Lagrangian bound, an infeasibility's certificate row.

use super::ACCEPT;
use super::Iterate;
use crate::solve::lp::{LinearProgram, LpFailure, LpOutcome};
use crate::solve::sensitivity::{Reduced, Sensitivity};

impl Iterate {
    /// `sum_j` of the least of `coef_j x_j` over the box, for `coef` on every column.
    pub(super) fn box_min(&self, coef: &[f64]) -> f64 {
        coef.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(c, (l, u))| (c * l).min(c * u))
            .sum()
    }

    /// The point, once it meets the rows and its cost meets the dual bound (kept as the
    /// certificate).
    pub(super) fn optimal(&mut self, lp: &LinearProgram) -> LpOutcome {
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
    pub(super) fn sensitivity(&self, reduced: &[f64], bound: f64) -> Sensitivity {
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
    pub(super) fn infeasible(&self, r: usize) -> LpOutcome {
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
}
