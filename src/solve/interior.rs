//! The interior-point engine (clarabel) for linear programs.

use std::time::Duration;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::lp::{LinearProgram, LpEngine, LpOutcome, Sense};

/// Clarabel's interior-point method on the LP (no PSD cone involved).
#[derive(Debug, Clone, Copy, Default)]
pub struct InteriorPoint;

impl LpEngine for InteriorPoint {
    fn solve(&self, lp: &LinearProgram, time_limit: Duration) -> LpOutcome {
        let n = lp.n_vars();
        // Rows as A x + s = b: equalities first (zero cone), then a'x <= b (nonnegative cone).
        let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut push =
            |terms: &mut dyn Iterator<Item = (usize, f64)>, rhs: f64, b: &mut Vec<f64>| {
                let row = b.len();
                for (j, c) in terms {
                    ri.push(row);
                    ci.push(j);
                    vals.push(c);
                }
                b.push(rhs);
            };
        for row in lp.rows.iter().filter(|r| r.sense == Sense::Eq) {
            push(&mut row.terms.iter().copied(), row.rhs, &mut b);
        }
        let n_eq = b.len();
        for row in lp.rows.iter().filter(|r| r.sense != Sense::Eq) {
            let sign = if row.sense == Sense::Le { 1.0 } else { -1.0 };
            push(
                &mut row.terms.iter().map(|(j, c)| (*j, sign * c)),
                sign * row.rhs,
                &mut b,
            );
        }
        for j in 0..n {
            if lp.lower[j].is_finite() {
                push(&mut std::iter::once((j, -1.0)), -lp.lower[j], &mut b);
            }
            if lp.upper[j].is_finite() {
                push(&mut std::iter::once((j, 1.0)), lp.upper[j], &mut b);
            }
        }
        let m = b.len();
        let a = CscMatrix::new_from_triplets(m, n, ri, ci, vals);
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
            .time_limit(time_limit.as_secs_f64())
            .build()
        {
            Ok(s) => s,
            Err(e) => return LpOutcome::Failed(format!("clarabel settings: {e:?}")),
        };
        let mut solver = match DefaultSolver::new(&p, &lp.cost, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return LpOutcome::Failed(format!("clarabel setup: {e:?}")),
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
            other => LpOutcome::Failed(format!("clarabel: {other:?}")),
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
