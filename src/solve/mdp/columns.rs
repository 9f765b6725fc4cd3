//! Several side rows (the one-norm program of `lp`, a row per rate): Dantzig-Wolfe over
//! deterministic policies (mathematics section 12). The master LP mixes the policies found so
//! far; its duals price the next policy, found by policy iteration on the Lagrangian cost; when
//! none prices out, the mixture is optimal, and the last pricing's duals prove it against the LP.

use super::chain::JointMdp;
use super::{ACCEPT, Column, Side, Solved, duals, improve, occupation, prove};
use crate::control::Limit;
use crate::solve::boxed_simplex::BoxedSimplex;
use crate::solve::lp::{LinearProgram, LpEngine, LpFailure, LpOutcome, Sense, Solved as LpSolved};

/// Most policies priced in one phase.
const MAX_COLUMNS: usize = 500;
/// A policy prices out when its reduced cost is below minus this, relative to the master's
/// objective: well inside the proof's 1e-9, which the gap then meets.
const PRICED_OUT: f64 = 1e-11;

/// The master's duals: the convexity row's and each side row's (`>= 0`).
struct MasterDuals {
    convexity: f64,
    sides: Vec<f64>,
}

/// Minimises `cost z` over the occupation polytope with every `g_i z >= b_i` of `sides`, from
/// the cheapest policy `cheapest`.
pub(super) fn column_generation(
    mdp: &mut JointMdp,
    lp: &LinearProgram,
    sides: &[Side],
    cheapest: Solved,
    limit: &Limit,
) -> Result<LpOutcome, LpFailure> {
    let (n, width) = (mdp.n, mdp.width);
    let cost = &lp.cost;
    let column = |policy: Solved| Column::new(policy, cost, sides, width);
    let mut columns = vec![column(cheapest)];
    for side in sides {
        let negated: Vec<f64> = side.g.iter().map(|v| -v).collect();
        let start = columns[0].policy.choice.clone();
        columns.push(column(improve(mdp, &negated, start, limit)?));
    }
    // Phase 1 finds a mixture that meets every side row, phase 2 the cheapest one.
    for phase in [Phase::Feasible, Phase::Cheapest] {
        let mut settled = false;
        for _ in 0..MAX_COLUMNS {
            if limit.is_reached() {
                return Err(LpFailure::TimeLimit);
            }
            let (master, objective, weights) = solve_master(&columns, sides, phase, limit)?;
            let priced: Vec<f64> = (0..lp.n_vars())
                .map(|j| {
                    let own = if phase == Phase::Cheapest {
                        cost[j]
                    } else {
                        0.0
                    };
                    let pull: f64 = sides
                        .iter()
                        .zip(&master.sides)
                        .map(|(s, y)| y * s.g[j])
                        .sum();
                    own - pull
                })
                .collect();
            let start = columns[heaviest(&weights)].policy.choice.clone();
            let next = improve(mdp, &priced, start, limit)?;
            if next.eval.gain - master.convexity < -PRICED_OUT * objective.abs().max(1.0) {
                columns.push(column(next));
                continue;
            }
            // No policy prices out: the master's duals with the pricing's bias and gain are
            // duals of the whole LP (for phase 1, of the LP with no cost).
            let mut all_duals = duals(&next.eval, n, None);
            all_duals.extend(sides.iter().zip(&master.sides).map(|(s, y)| s.sign * y));
            match phase {
                Phase::Feasible if objective > ACCEPT => {
                    let mut feasibility = lp.clone();
                    feasibility.cost = vec![0.0; lp.n_vars()];
                    return if feasibility.dual_bound(&all_duals) > ACCEPT {
                        Ok(LpOutcome::Infeasible)
                    } else {
                        Err(LpFailure::Numerical("infeasibility not proven"))
                    };
                }
                Phase::Feasible => {
                    settled = true;
                    break;
                }
                Phase::Cheapest => {
                    let mut x = vec![0.0; lp.n_vars()];
                    for (c, w) in columns.iter().zip(&weights).filter(|(_, w)| **w > 0.0) {
                        for (xj, zj) in x.iter_mut().zip(occupation(&c.policy, width)) {
                            *xj += w * zj;
                        }
                    }
                    return prove(lp, x, all_duals);
                }
            }
        }
        if !settled {
            break;
        }
    }
    Err(LpFailure::Numerical("column generation did not settle"))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Least total shortfall of the side rows.
    Feasible,
    /// Least cost, no shortfall.
    Cheapest,
}

/// The index of the largest weight.
fn heaviest(weights: &[f64]) -> usize {
    (0..weights.len())
        .max_by(|a, b| weights[*a].total_cmp(&weights[*b]))
        .unwrap_or(0)
}

/// The master LP over the columns: weights `theta_k` in `[0, 1]` summing to 1, each side row
/// `sum_k G_ik theta_k - s_i + a_i = b_i` with its surplus `s_i` and shortfall `a_i` boxed by
/// what the columns can reach, and a fixed `t` on the convexity row whose reduced cost is minus
/// that row's dual (as each surplus's is its row's). Phase 1 minimises the shortfall, phase 2
/// the cost with no shortfall. Returns the duals, the objective and the weights.
fn solve_master(
    columns: &[Column],
    sides: &[Side],
    phase: Phase,
    limit: &Limit,
) -> Result<(MasterDuals, f64, Vec<f64>), LpFailure> {
    let k = columns.len();
    let mut master = LinearProgram::default();
    for c in columns {
        let cost = if phase == Phase::Cheapest {
            c.cost
        } else {
            0.0
        };
        master.add_var(cost, 0.0, 1.0);
    }
    let t = master.add_var(0.0, 0.0, 0.0);
    let mut surplus = Vec::with_capacity(sides.len());
    let mut convexity: Vec<(usize, f64)> = (0..k).map(|j| (j, 1.0)).collect();
    convexity.push((t, 1.0));
    master.add_row(convexity, Sense::Eq, 1.0);
    for (i, side) in sides.iter().enumerate() {
        let values = columns.iter().map(|c| c.sides[i]);
        let (low, high) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
        let s = master.add_var(0.0, 0.0, (high - side.b).max(0.0) + 1.0);
        let shortfall_cost = if phase == Phase::Feasible { 1.0 } else { 0.0 };
        let shortfall_upper = if phase == Phase::Feasible {
            (side.b - low).max(0.0) + 1.0
        } else {
            0.0
        };
        let a = master.add_var(shortfall_cost, 0.0, shortfall_upper);
        surplus.push(s);
        let mut terms: Vec<(usize, f64)> = (0..k).map(|j| (j, columns[j].sides[i])).collect();
        terms.push((s, -1.0));
        terms.push((a, 1.0));
        master.add_row(terms, Sense::Eq, side.b);
    }
    let LpSolved {
        outcome,
        sensitivity,
        ..
    } = BoxedSimplex.solve_from(&master, limit, None);
    let (LpOutcome::Optimal { x, objective }, Some(sensitivity)) = (outcome, sensitivity) else {
        return Err(LpFailure::Numerical("the master LP"));
    };
    let reduced = |j: usize| sensitivity.variables[j].cost;
    let duals = MasterDuals {
        convexity: -reduced(t),
        sides: surplus.iter().map(|&s| reduced(s).max(0.0)).collect(),
    };
    Ok((duals, objective, x[..k].to_vec()))
}
