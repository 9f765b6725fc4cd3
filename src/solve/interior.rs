//! The interior-point engine (clarabel) for linear programs.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::conic::ConicRows;
use super::lp::{LinearProgram, LpEngine, LpFailure, LpOutcome, Sense};
use crate::control::Limit;

/// Clarabel's interior-point method on the LP (no PSD cone involved).
#[derive(Debug, Clone, Copy, Default)]
pub struct InteriorPoint;

impl LpEngine for InteriorPoint {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        let n = lp.n_vars();
        // Rows as A x + s = b: equalities first (zero cone), then a'x <= b (nonnegative cone).
        let mut rows = ConicRows::default();
        for row in lp.rows.iter().filter(|r| r.sense == Sense::Eq) {
            rows.push(row.terms.iter().copied(), row.rhs);
        }
        let n_eq = rows.len();
        for row in lp.rows.iter().filter(|r| r.sense != Sense::Eq) {
            let sign = if row.sense == Sense::Le { 1.0 } else { -1.0 };
            rows.push(
                row.terms.iter().map(|(j, c)| (*j, sign * c)),
                sign * row.rhs,
            );
        }
        for j in 0..n {
            if lp.lower[j].is_finite() {
                rows.push([(j, -1.0)], -lp.lower[j]);
            }
            if lp.upper[j].is_finite() {
                rows.push([(j, 1.0)], lp.upper[j]);
            }
        }
        let m = rows.len();
        let (a, b) = rows.into_parts(n);
        let p = CscMatrix::zeros((n, n));
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if n_eq > 0 {
            cones.push(ZeroConeT(n_eq));
        }
        if m > n_eq {
            cones.push(NonnegativeConeT(m - n_eq));
        }
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            // clarabel stops at a time limit only; it is the fallback engine, for the rare LP
            // the simplex cannot finish.
            .time_limit(limit.remaining().as_secs_f64())
            .build()
        {
            Ok(s) => s,
            Err(_) => return LpOutcome::Failed(LpFailure::Numerical("clarabel settings")),
        };
        let mut solver = match DefaultSolver::new(&p, &lp.cost, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(_) => return LpOutcome::Failed(LpFailure::Numerical("clarabel setup")),
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = solver.solution.x.clone();
                LpOutcome::Optimal {
                    objective: lp.objective(&x),
                    x,
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                LpOutcome::Infeasible
            }
            SolverStatus::MaxTime => LpOutcome::Failed(LpFailure::TimeLimit),
            _ => LpOutcome::Failed(LpFailure::Numerical("clarabel")),
        }
    }

    fn name(&self) -> &'static str {
        "interior-point"
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn solves_the_reference_lps() {
        super::super::lp::tests::check_engine(&super::InteriorPoint);
    }
}
