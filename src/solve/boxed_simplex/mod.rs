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

use std::sync::Arc;

use super::lp::{Basis, LinearProgram, LpEngine, LpOutcome, Recost, Solved};
use crate::control::Limit;

mod basis;
mod certificate;
mod dual;
mod primal;

use crate::linalg::Sparse;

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
/// Smallest tableau entry a warm start pivots a wanted column in on: below it the column is
/// left out of the rebuilt basis rather than made basic on round-off.
const REBUILD_PIVOT_TOL: f64 = 1e-7;
/// Largest relative disagreement between the two computations of a pivot entry (from the row and
/// from the column of the tableau) before the inverse counts as drifted.
const DRIFT_TOL: f64 = 1e-7;
/// LPs with more rows than this (a 32 MiB inverse) are left to the fallback engine.
const MAX_ROWS: usize = 2048;
/// Iterations between recomputations of the basic values from the nonbasic ones.
const REFRESH: usize = 64;
/// Most updates an inverse may have had and still start another LP; past it the basis is
/// factored afresh, so that round-off does not pile up from LP to LP.
const MAX_REUSED_UPDATES: usize = 256;

/// The simplex for boxed LPs. It declines (answers `Failed`) LPs with an infinite bound or too
/// many rows for a dense basis inverse.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoxedSimplex;

impl LpEngine for BoxedSimplex {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        self.solve_from(lp, limit, None).outcome
    }

    fn solve_from(&self, lp: &LinearProgram, limit: &Limit, start: Option<&Basis>) -> Solved {
        let (mut it, from) = match Iterate::at(lp, start) {
            Ok(prepared) => prepared,
            Err(outcome) => return outcome.into(),
        };
        let outcome = it.run_from_basis(lp, limit, from);
        it.answer(outcome, true)
    }

    fn recost<'e>(&'e self, _lp: &LinearProgram, start: Option<&Basis>) -> Box<dyn Recost + 'e> {
        Box::new(BoxedRun {
            live: None,
            start: start.cloned(),
        })
    }

    fn name(&self) -> &'static str {
        "boxed_simplex"
    }
}

/// [`BoxedSimplex`]'s run of LPs under changing costs: the iterate of the last optimum stays,
/// so the next LP (primal feasible at it) goes on from there with no new iterate, inverse or
/// basis copy. Until the first optimum, and after a solve that ends otherwise, each LP is a
/// plain warm start from `start`.
struct BoxedRun {
    live: Option<Iterate>,
    start: Option<Basis>,
}

impl Recost for BoxedRun {
    fn solve(&mut self, lp: &LinearProgram, limit: &Limit) -> Solved {
        let (mut it, from) = match self.live.take() {
            Some(mut it) => {
                let from = it.recost(lp);
                (it, from)
            }
            None => match Iterate::at(lp, self.start.as_ref()) {
                Ok(prepared) => prepared,
                Err(outcome) => return outcome.into(),
            },
        };
        let outcome = it.run_from_basis(lp, limit, from);
        let solved = it.answer(outcome, false);
        if matches!(solved.outcome, LpOutcome::Optimal { .. }) {
            self.live = Some(it);
        }
        solved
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
    /// The scaled structural columns, by row (shared with the factors made from this matrix).
    cols: Arc<Sparse>,
    /// A fingerprint of the scaled matrix, which the basis inverse depends on alone.
    matrix: u64,
    /// Pivots applied to `binv` since it was the identity.
    updates: usize,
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
    /// Scratch: weights on the rows (a row of `B^-1`, the duals).
    row_weights: Vec<f64>,
    /// The reduced costs and dual bound that proved the optimum.
    certificate: Option<(Vec<f64>, f64)>,
    /// Scratch: the rows where `alpha_col` is not zero.
    nonzero: Vec<usize>,
}

#[cfg(test)]
mod tests {
    use super::super::lp::Sense;
    use super::super::lp::tests::{check_engine, small_lp};
    use super::super::simplex::Simplex;
    use super::*;
    use std::time::Duration;

    #[test]
    fn solves_the_reference_lps() {
        check_engine(&BoxedSimplex);
    }

    #[test]
    fn an_unbounded_time_limit_is_no_deadline() {
        match BoxedSimplex.solve(&small_lp(), &Limit::after(Duration::MAX)) {
            LpOutcome::Optimal { objective, .. } => assert!((objective + 2.8).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn declines_an_unbounded_variable() {
        let mut lp = small_lp();
        lp.upper[0] = f64::INFINITY;
        let t = &Limit::after(Duration::from_secs(5));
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
        let t = &Limit::after(Duration::from_secs(5));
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

    /// A run under changing costs (each a single entry, as in bound tightening, or dense) from
    /// a solved LP's basis gives the reference simplex's optimum every time.
    #[test]
    fn a_recost_run_agrees_with_the_reference_simplex() {
        let t = &Limit::after(Duration::from_secs(5));
        let mut live = 0;
        for seed in 0..120 {
            let (n, m) = (3 + (seed as usize % 12), 2 + (seed as usize % 9));
            let mut lp = random_lp(seed, n, m, 0.0);
            let first = BoxedSimplex.solve_from(&lp, t, None);
            if !matches!(first.outcome, LpOutcome::Optimal { .. }) {
                continue;
            }
            let mut run = BoxedSimplex.recost(&lp, first.basis.as_ref());
            for k in 0..3 * n {
                lp.cost.fill(0.0);
                if k % 3 == 2 {
                    lp.cost.iter_mut().enumerate().for_each(|(j, c)| {
                        *c = ((j * 7 + k) % 5) as f64 - 2.0;
                    });
                } else {
                    lp.cost[k % n] = if k % 2 == 0 { 1.0 } else { -1.0 };
                }
                let ours = run.solve(&lp, t);
                assert!(ours.basis.is_none());
                match (ours.outcome, Simplex.solve(&lp, t)) {
                    (
                        LpOutcome::Optimal { x, objective },
                        LpOutcome::Optimal {
                            objective: theirs, ..
                        },
                    ) => {
                        assert!((objective - theirs).abs() < 1e-7, "seed {seed}, cost {k}");
                        assert!(lp.max_violation(&x) <= ACCEPT, "seed {seed}");
                        live += 1;
                    }
                    (ours, theirs) => panic!("seed {seed}, cost {k}: {ours:?} vs {theirs:?}"),
                }
            }
        }
        assert!(live > 500, "{live}");
    }
}
