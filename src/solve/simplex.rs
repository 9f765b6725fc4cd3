//! The simplex engine (microlp, pure Rust): vertex solutions, fast on the small LPs of the
//! branch-and-bound.

use microlp::{ComparisonOp, Error, OptimizationDirection, Problem, SolveOptions, SolveOutcome};

/// Feasibility tolerance asked of the simplex: the stability row divides flows by marginals, so
/// the default `1e-7` would show as a `1e-7` excess of the required level.
const FEASIBILITY: f64 = 1e-10;

use super::lp::{LinearProgram, LpEngine, LpFailure, LpOutcome, Sense};
use crate::control::Limit;

/// Dual simplex from the `microlp` crate.
#[derive(Debug, Clone, Copy, Default)]
pub struct Simplex;

impl LpEngine for Simplex {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        let mut problem = Problem::new(OptimizationDirection::Minimize);
        let vars: Vec<_> = (0..lp.n_vars())
            .map(|j| problem.add_var(lp.cost[j], (lp.lower[j], lp.upper[j])))
            .collect();
        for row in &lp.rows {
            let op = match row.sense {
                Sense::Eq => ComparisonOp::Eq,
                Sense::Le => ComparisonOp::Le,
                Sense::Ge => ComparisonOp::Ge,
            };
            problem.add_constraint(row.terms.iter().map(|(j, c)| (vars[*j], *c)), op, row.rhs);
        }
        let mut options = SolveOptions::default();
        // microlp stops at a time limit only; the cancellation is checked when it returns.
        options.time_limit = Some(limit.remaining());
        options.tolerances.feasibility = FEASIBILITY;
        match problem.solve_with(options) {
            Ok(SolveOutcome::Solution(solution)) => {
                let x: Vec<f64> = vars.iter().map(|v| solution.var_value(*v)).collect();
                LpOutcome::Optimal {
                    objective: lp.objective(&x),
                    x,
                }
            }
            Ok(SolveOutcome::Interrupted(_)) => LpOutcome::Failed(LpFailure::TimeLimit),
            Err(Error::Infeasible) => LpOutcome::Infeasible,
            Err(_) => LpOutcome::Failed(LpFailure::Numerical("microlp")),
        }
    }

    fn name(&self) -> &'static str {
        "simplex"
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn solves_the_reference_lps() {
        super::super::lp::tests::check_engine(&super::Simplex);
    }
}
