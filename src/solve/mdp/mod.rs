//! Policy iteration for the joint model's large LPs (mathematics section 12): the occupation LP
//! with one side row (the almost-sure one) is an average-cost MDP with one constraint, whose
//! optimum mixes two deterministic policies that are both optimal for the Lagrangian cost
//! `c - mu g` at the right `mu`; with several (the one-norm rows of `lp`), column generation over
//! policies finds the mixture (`columns.rs`). Each policy is evaluated by one sparse LU, so a
//! floor of thousands of cells costs a few dozen factorisations where a simplex pivots
//! thousands of times.
//!
//! Every answer is proven against the LP it was given, as the simplex's are: the point must meet
//! every row, and its cost must match the Lagrangian bound of the duals read off the last
//! evaluation (the bias for the balance rows, the gain for the normalisation, `mu` for the side
//! row). Where a proof falls short (a policy whose chain has several closed classes, which
//! average-cost policy iteration does not handle, or round-off), the engine answers `Failed`
//! and the fallback engine solves the LP.

mod chain;
mod columns;

use chain::{Evaluated, JointMdp};
use columns::column_generation;

use super::lp::{LinearProgram, LpEngine, LpFailure, LpOutcome, Sense};
use crate::control::Limit;
use crate::model::Spec;

/// What the proofs must meet, as the boxed simplex's: row violation of the point, and the gap
/// between its cost and the dual bound relative to `max(1, |cost|)`.
const ACCEPT: f64 = 1e-9;
/// Smallest improvement, relative to the bias's scale, that makes policy iteration switch a
/// state's choice: below it the two are equal in working precision, and switching could cycle.
const SWITCH: f64 = 1e-12;
/// Most evaluations of one policy iteration.
const MAX_EVALUATIONS: usize = 1_000;
/// Most Lagrangian costs tried before the multiplier is found.
const MAX_MULTIPLIERS: usize = 200;

/// Policy iteration on the joint occupation LP of `spec`: its first rows are the program's
/// balance rows (every state but the last) and its normalisation; side rows follow (none, the
/// almost-sure row, or the one-norm rows of `lp`).
pub struct PolicyIteration<'s> {
    spec: &'s Spec,
}

impl<'s> PolicyIteration<'s> {
    /// The engine for the joint program of `spec`.
    pub fn new(spec: &'s Spec) -> Self {
        Self { spec }
    }
}

/// A side row as `g z >= b`: `sign` is 1 for a `>=` row of the LP and -1 for a `<=` one.
struct Side {
    g: Vec<f64>,
    b: f64,
    sign: f64,
}

/// A deterministic policy and its long run under the cost it was optimised for.
struct Solved {
    choice: Vec<usize>,
    eval: Evaluated,
}

/// A policy with its occupation's cost `c z` and side-row values `g_i z`, computed once.
struct Column {
    policy: Solved,
    cost: f64,
    sides: Vec<f64>,
}

impl Column {
    fn new(policy: Solved, cost: &[f64], sides: &[Side], width: usize) -> Self {
        let z = occupation(&policy, width);
        Self {
            cost: dot(cost, &z),
            sides: sides.iter().map(|s| dot(&s.g, &z)).collect(),
            policy,
        }
    }
}

impl LpEngine for PolicyIteration<'_> {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        match self.try_solve(lp, limit) {
            Ok(outcome) => outcome,
            Err(failure) => LpOutcome::Failed(failure),
        }
    }

    fn name(&self) -> &'static str {
        "policy_iteration"
    }
}

impl PolicyIteration<'_> {
    fn try_solve(&self, lp: &LinearProgram, limit: &Limit) -> Result<LpOutcome, LpFailure> {
        let mut mdp = JointMdp::new(self.spec);
        let (n, width) = (mdp.n, mdp.width);
        if lp.n_vars() != n * width || lp.rows.len() < n {
            return Err(LpFailure::Declined("not a joint occupation program"));
        }
        let boxed = (0..lp.n_vars()).all(|j| lp.lower[j] == 0.0 && lp.upper[j] >= 1.0);
        if !boxed {
            return Err(LpFailure::Declined("bounds other than the occupation's"));
        }
        let sides = lp.rows[n..]
            .iter()
            .map(|row| {
                let sign = match row.sense {
                    Sense::Ge => 1.0,
                    Sense::Le => -1.0,
                    Sense::Eq => return Err(LpFailure::Declined("an equality side row")),
                };
                let mut g = vec![0.0; lp.n_vars()];
                for &(j, a) in &row.terms {
                    g[j] = sign * a;
                }
                Ok(Side {
                    g,
                    b: sign * row.rhs,
                    sign,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let cost = &lp.cost;
        let greedy = (0..n)
            .map(|y| {
                (0..width)
                    .min_by(|a, b| cost[y * width + a].total_cmp(&cost[y * width + b]))
                    .unwrap_or(0)
            })
            .collect();
        let cheapest = improve(&mut mdp, cost, greedy, limit)?;
        let (g, b, sign) = match sides.as_slice() {
            [] => {
                let x = occupation(&cheapest, width);
                return prove(lp, x, duals(&cheapest.eval, n, None));
            }
            [side] => (&side.g, side.b, side.sign),
            _ => return column_generation(&mut mdp, lp, &sides, cheapest, limit),
        };
        let column = |policy: Solved| Column::new(policy, cost, &sides, width);
        let slack = |c: &Column| c.sides[0] - b;
        let lagrangian = |c: &Column, mu: f64| c.cost - mu * slack(c);
        let cheapest = column(cheapest);
        if slack(&cheapest) >= 0.0 {
            let x = occupation(&cheapest.policy, width);
            return prove(lp, x, duals(&cheapest.policy.eval, n, Some(0.0)));
        }
        // The policy that makes `g z` largest: if even it falls short, no policy meets the row.
        let negated: Vec<f64> = g.iter().map(|v| -v).collect();
        let widest = column(improve(
            &mut mdp,
            &negated,
            cheapest.policy.choice.clone(),
            limit,
        )?);
        // Short by more than the rows' tolerance: infeasible; by less, the row is met as well
        // as any point can be shown to meet it.
        if slack(&widest) < -ACCEPT * b.abs().max(1.0) {
            return prove_infeasible(lp, &widest.policy.eval, n, &negated);
        }
        let (mut lo, mut hi) = (cheapest, widest);
        for _ in 0..MAX_MULTIPLIERS {
            let (slo, shi) = (slack(&lo), slack(&hi));
            let mu = ((lagrangian(&hi, 0.0) - lagrangian(&lo, 0.0)) / (shi - slo)).max(0.0);
            let at_mu: Vec<f64> = cost.iter().zip(g).map(|(c, g)| c - mu * g).collect();
            let best = column(improve(&mut mdp, &at_mu, lo.policy.choice.clone(), limit)?);
            let meet = lagrangian(&lo, mu);
            if lagrangian(&best, mu) >= meet - 1e-13 * meet.abs().max(1.0) {
                // Both lines are optimal at mu: mix them so that the row holds with equality.
                let theta = (shi / (shi - slo)).clamp(0.0, 1.0);
                let x: Vec<f64> = occupation(&lo.policy, width)
                    .iter()
                    .zip(occupation(&hi.policy, width))
                    .map(|(l, h)| theta * l + (1.0 - theta) * h)
                    .collect();
                return prove(lp, x, duals(&best.policy.eval, n, Some(sign * mu)));
            }
            if slack(&best) >= 0.0 {
                hi = best;
            } else {
                lo = best;
            }
        }
        Err(LpFailure::Numerical(
            "the Lagrange multiplier was not found",
        ))
    }
}

/// Policy iteration for the average cost `cost` (per variable) from the policy `choice`: each
/// state switches to a choice whose cost plus expected next bias is lower by more than
/// round-off, until none does.
fn improve(
    mdp: &mut JointMdp,
    cost: &[f64],
    mut choice: Vec<usize>,
    limit: &Limit,
) -> Result<Solved, LpFailure> {
    let width = mdp.width;
    for _ in 0..MAX_EVALUATIONS {
        if limit.is_reached() {
            return Err(LpFailure::TimeLimit);
        }
        let eval = mdp
            .evaluate(&choice, cost)
            .ok_or(LpFailure::Numerical("a policy with several closed classes"))?;
        let scale = eval.bias.iter().fold(1.0_f64, |m, h| m.max(h.abs()));
        let mut switched = false;
        for y in 0..mdp.n {
            let value = |u: usize| {
                cost[y * width + u]
                    + mdp
                        .next(y, u)
                        .iter()
                        .map(|&(z, p)| p * eval.bias[z])
                        .sum::<f64>()
            };
            let current = value(choice[y]);
            let (best, best_value) = (0..width)
                .map(|u| (u, value(u)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((choice[y], current));
            if best_value < current - SWITCH * scale {
                choice[y] = best;
                switched = true;
            }
        }
        if !switched {
            return Ok(Solved { choice, eval });
        }
    }
    Err(LpFailure::Numerical("policy iteration did not settle"))
}

/// The occupation measure of a deterministic policy: its stationary mass on its choices.
fn occupation(s: &Solved, width: usize) -> Vec<f64> {
    let mut x = vec![0.0; s.choice.len() * width];
    for (y, (&u, &p)) in s.choice.iter().zip(&s.eval.stationary).enumerate() {
        x[y * width + u] = p;
    }
    x
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// The LP's duals from an evaluation: the balance row of state `y` takes `h_y - h_last` (the
/// program leaves the last state's row out), the normalisation the gain, the side row `side`.
fn duals(eval: &Evaluated, n: usize, side: Option<f64>) -> Vec<f64> {
    let last = eval.bias[n - 1];
    let mut y: Vec<f64> = eval.bias[..n - 1].iter().map(|h| h - last).collect();
    y.push(eval.gain);
    y.extend(side);
    y
}

/// The optimum `x`, once it meets every row and its cost meets the duals' bound.
fn prove(lp: &LinearProgram, x: Vec<f64>, duals: Vec<f64>) -> Result<LpOutcome, LpFailure> {
    if lp.max_violation(&x) > ACCEPT {
        return Err(LpFailure::Numerical("inaccurate point"));
    }
    let objective = lp.objective(&x);
    let bound = lp.dual_bound(&duals);
    if objective.is_finite()
        && bound.is_finite()
        && objective - bound <= ACCEPT * objective.abs().max(1.0)
    {
        Ok(LpOutcome::Optimal { x, objective })
    } else {
        Err(LpFailure::Numerical("optimality not proven"))
    }
}

/// Infeasible, once the duals of the policy that makes the side row's left side `g z` largest
/// (optimal for the cost `negated = -g`) prove that no point reaches its right side: they bound
/// `-g z` from below over the whole occupation polytope.
fn prove_infeasible(
    lp: &LinearProgram,
    eval: &Evaluated,
    n: usize,
    negated: &[f64],
) -> Result<LpOutcome, LpFailure> {
    let row = &lp.rows[n];
    let mut widest = lp.clone();
    widest.rows.truncate(n);
    widest.cost = negated.to_vec();
    // Every point of the polytope has -g z >= bound, so g z <= -bound.
    let most = -widest.dual_bound(&duals(eval, n, None));
    let sign = if row.sense == Sense::Ge { 1.0 } else { -1.0 };
    let need = sign * row.rhs;
    if most.is_finite() && most < need - ACCEPT * need.abs().max(1.0) {
        Ok(LpOutcome::Infeasible)
    } else {
        Err(LpFailure::Numerical("infeasibility not proven"))
    }
}
