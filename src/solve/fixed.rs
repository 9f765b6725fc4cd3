//! The infinity-norm program at fixed rate marginals: an LP (mathematics section 5, "key fact").

use super::lp::{LinearProgram, Sense};
use super::program::OccupationProgram;

/// Marginals below this are taken as exactly zero: the rate never occurs and its column of
/// `Pbar` drops out, as in the policy evaluation.
pub const ZERO_MASS: f64 = 1e-12;

/// The base program with `m_j(x) = marginals[j]` for every rate and, for every rate `i`,
/// `lambda_i^2 sum_{j: m_j > 0} w_ij(x) / m_j <= lambda_bar^2`. Every feasible point is a feasible
/// point of the infinity-norm program, so its optimum is an upper bound.
pub fn fixed_marginal_lp(
    program: &OccupationProgram,
    lambda_bar: f64,
    marginals: &[f64],
) -> LinearProgram {
    let mut lp = program.base.clone();
    let m = program.n_rates();
    let level = lambda_bar * lambda_bar;
    for (j, mass) in marginals.iter().enumerate() {
        let target = if *mass < ZERO_MASS { 0.0 } else { *mass };
        lp.add_row(program.marginal[j].clone(), Sense::Eq, target);
    }
    for i in 0..m {
        let mut terms = Vec::new();
        for (j, mass) in marginals.iter().enumerate() {
            if *mass >= ZERO_MASS {
                let weight = program.lambda_sq[i] / mass;
                terms.extend(program.flow[j][i].iter().map(|(v, c)| (*v, weight * c)));
            }
        }
        lp.add_row(terms, Sense::Le, level);
    }
    lp
}
