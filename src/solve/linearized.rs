//! The infinity-norm program linearized at a point: one step of the sequential linear
//! programming that looks for incumbents near the relaxation's solution.

use super::fixed::ZERO_MASS;
use super::lp::{LinearProgram, Sense};
use super::program::{OccupationProgram, eval};

/// The base program with, for every rate `i`, the condition
/// `lambda_i^2 sum_j w_ij / m_j <= lambda_bar^2` linearized at `x0`: with `m0 = m(x0)` and
/// `t0 = w(x0) / m0`, each ratio becomes `w / m ~ t0 + (w - t0 m) / m0`. That is exact at `x0`
/// and off by `(t - t0)(m0 - m) / m0` elsewhere, second order in the step; so each marginal is
/// kept within `trust` (relative) of `m0`. A rate without mass at `x0` stays without mass.
///
/// Where `x0` meets the condition it is a point of this LP, so the LP is feasible; where `x0`
/// violates it (the relaxation's solution does), the LP moves towards points that meet it.
pub fn linearized_lp(
    program: &OccupationProgram,
    lambda_bar: f64,
    x0: &[f64],
    trust: f64,
) -> LinearProgram {
    let mut lp = program.base.clone();
    let m = program.n_rates();
    let m0 = program.marginals(x0);
    // The condition's row of every rate `i`: its terms and its right-hand side.
    let mut condition: Vec<(Vec<(usize, f64)>, f64)> =
        vec![(Vec::new(), lambda_bar * lambda_bar); m];
    for j in 0..m {
        if m0[j] < ZERO_MASS {
            lp.add_row(program.marginal[j].clone(), Sense::Eq, 0.0);
            continue;
        }
        lp.add_row(
            program.marginal[j].clone(),
            Sense::Ge,
            m0[j] * (1.0 - trust),
        );
        lp.add_row(
            program.marginal[j].clone(),
            Sense::Le,
            m0[j] * (1.0 + trust),
        );
        for (i, (terms, rhs)) in condition.iter_mut().enumerate() {
            let t0 = eval(&program.flow[j][i], x0).max(0.0) / m0[j];
            let weight = program.lambda_sq[i] / m0[j];
            terms.extend(program.flow[j][i].iter().map(|(v, c)| (*v, weight * c)));
            terms.extend(
                program.marginal[j]
                    .iter()
                    .map(|(v, c)| (*v, -weight * t0 * c)),
            );
            *rhs -= program.lambda_sq[i] * t0;
        }
    }
    for (terms, rhs) in condition {
        lp.add_row(terms, Sense::Le, rhs);
    }
    lp
}
