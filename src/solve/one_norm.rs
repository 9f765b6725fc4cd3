//! `lp`: the one-norm program of Theorem 4 / Proposition 1, a single LP.

use super::lp::{LinearProgram, LpFailure, LpOutcome, Sense};
use super::outcome::{MethodResult, Solver, Status};
use super::program::OccupationProgram;

/// The base program plus, for every rate `j`,
/// `sum_i lambda_i^2 w_ij(x) <= (lambda_bar^2 / M) m_j(x)` (mathematics section 4).
pub fn one_norm_lp(program: &OccupationProgram, lambda_bar: f64) -> LinearProgram {
    let mut lp = program.base.clone();
    let m = program.n_rates();
    let level = lambda_bar * lambda_bar / m as f64;
    for j in 0..m {
        let mut terms: Vec<(usize, f64)> = program.marginal[j]
            .iter()
            .map(|(v, c)| (*v, -level * c))
            .collect();
        for i in 0..m {
            let weight = program.lambda_sq[i];
            terms.extend(program.flow[j][i].iter().map(|(v, c)| (*v, weight * c)));
        }
        lp.add_row(terms, Sense::Le, 0.0);
    }
    lp
}

/// Solves the one-norm program.
pub fn solve_one_norm(
    program: &OccupationProgram,
    lambda_bar: f64,
    solver: &mut Solver,
) -> MethodResult {
    let lp = one_norm_lp(program, lambda_bar);
    let outcome = solver.solve(&lp);
    let mut result = match outcome {
        LpOutcome::Optimal { x, objective } => MethodResult {
            x: Some(x),
            lower_bound: Some(objective * program.cost_scale),
            ..MethodResult::bare(Status::Optimal)
        },
        LpOutcome::Infeasible => MethodResult::bare(Status::Infeasible),
        LpOutcome::Failed(LpFailure::TimeLimit) => MethodResult::bare(solver.stopped()),
        LpOutcome::Failed(_) => MethodResult::bare(Status::NumericalError),
    };
    result.lp_solves = solver.solves;
    result
}
