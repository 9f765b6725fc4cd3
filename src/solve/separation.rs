//! `separation`: the baseline of the paper's Fig. 5. The control policy minimises the control
//! cost alone; then, with it fixed, the power policy minimises the communication cost under the
//! infinity-norm condition, exactly.

use super::branch::branch_and_bound;
use super::lp::{LinearProgram, LpOutcome, Sense};
use super::options::SolveOptions;
use super::outcome::{MethodResult, Solver, Status};
use super::program::{Model, OccupationProgram};
use crate::model::{Channel, Distribution, Environment, Names, Power, Rate, Spec};

/// The control policy `P(a | s)` minimising the long-run control cost (the Theorem 5 LP without
/// the marginal constraint), at `s * A + a`; `None` when the LP fails.
fn control_policy(spec: &Spec, solver: &mut Solver) -> Option<Vec<f64>> {
    let env = spec.environment();
    let (ns, na) = (env.n_states(), env.n_actions());
    let mut lp = LinearProgram::default();
    for s in 0..ns {
        for a in 0..na {
            // A probability: the upper bound is implied, and boxes the LP.
            lp.add_var(env.cost(s, a), 0.0, 1.0);
        }
    }
    let mut balance: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ns];
    for s in 0..ns {
        for a in 0..na {
            balance[s].push((s * na + a, 1.0));
            for &(s2, q) in env.successors(s, a) {
                balance[s2].push((s * na + a, -q));
            }
        }
    }
    balance.pop();
    for row in balance {
        lp.add_row(row, Sense::Eq, 0.0);
    }
    lp.add_row((0..ns * na).map(|v| (v, 1.0)).collect(), Sense::Eq, 1.0);
    let LpOutcome::Optimal { x, .. } = solver.solve(&lp) else {
        return None;
    };
    let mut policy = Vec::with_capacity(ns * na);
    for s in 0..ns {
        let row: Vec<f64> = x[s * na..(s + 1) * na].iter().map(|v| v.max(0.0)).collect();
        let sum: f64 = row.iter().sum();
        if sum > 0.0 {
            policy.extend(row.iter().map(|v| v / sum));
        } else {
            policy.extend(std::iter::repeat_n(1.0 / na as f64, na));
        }
    }
    Some(policy)
}

/// `spec` with the control policy folded into the environment: one action whose transition is
/// `sum_a P(a|s) q(.|s,a)` and whose cost is `sum_a P(a|s) c_m(s,a)`.
fn with_fixed_control(spec: &Spec, control: &[f64]) -> Spec {
    let env = spec.environment();
    let (ns, na) = (env.n_states(), env.n_actions());
    let mut transitions = Vec::with_capacity(ns);
    let mut cost = Vec::with_capacity(ns);
    for s in 0..ns {
        let mut row = vec![0.0; ns];
        let mut c = 0.0;
        for a in 0..na {
            let w = control[s * na + a];
            c += w * env.cost(s, a);
            for &(s2, q) in env.successors(s, a) {
                row[s2] += w * q;
            }
        }
        let sum: f64 = row.iter().sum();
        row.iter_mut().for_each(|v| *v /= sum);
        transitions.push(Distribution::parse("separation", row).expect("mixture of distributions"));
        cost.push(c);
    }
    let actions = Names::parse("separation", vec!["fixed-control".into()]).expect("one name");
    let environment = Environment::new(env.states().clone(), actions, transitions, cost);
    let (m, np) = (spec.n_rates(), spec.n_powers());
    let channel_rows = (0..m * ns * np)
        .map(|i| {
            let (r, s, p) = (i / (ns * np), (i / np) % ns, i % np);
            Distribution::parse("separation", spec.channel().next_rate(r, s, p).to_vec())
                .expect("channel row")
        })
        .collect();
    // The rate and power costs move into the per-(r, s, p) term, so that c(r, s, p) is unchanged.
    let powers: Vec<Power> = (0..np).map(|_| Power { cost: 0.0 }).collect();
    let rates_free: Vec<Rate> = spec
        .rates()
        .iter()
        .map(|r| Rate {
            cost: 0.0,
            ..r.clone()
        })
        .collect();
    let extra = (0..m * ns * np)
        .map(|i| spec.comm_cost(i / (ns * np), (i / np) % ns, i % np))
        .collect();
    Spec::new(
        spec.rate_names().clone(),
        rates_free,
        spec.power_names().clone(),
        powers,
        environment,
        Channel::new(m, ns, np, channel_rows),
        extra,
    )
}

/// Control first, then the exact power policy under that control; the occupation measure is
/// returned in `model`'s layout for the original spec.
pub fn separation(
    spec: &Spec,
    model: Model,
    lambda_bar: f64,
    options: &SolveOptions,
    solver: &mut Solver,
) -> MethodResult {
    let Some(control) = control_policy(spec, solver) else {
        let mut result = MethodResult::bare(Status::NumericalError);
        result.lp_solves = solver.solves;
        return result;
    };
    let fixed = with_fixed_control(spec, &control);
    let program = OccupationProgram::new(&fixed, model);
    let mut result = branch_and_bound(&program, lambda_bar, options, solver);
    result.x = result.x.map(|x| expand(spec, model, &control, &x));
    result
}

/// The occupation measure of the one-action spec, spread over the actions by the control policy.
fn expand(spec: &Spec, model: Model, control: &[f64], x: &[f64]) -> Vec<f64> {
    let (m, ns, na, np) = spec.dims();
    match model {
        Model::Joint => {
            let mut z = vec![0.0; m * ns * na * np];
            for r in 0..m {
                for s in 0..ns {
                    for p in 0..np {
                        let v = x[(r * ns + s) * np + p];
                        for a in 0..na {
                            z[((r * ns + s) * na + a) * np + p] = control[s * na + a] * v;
                        }
                    }
                }
            }
            z
        }
        Model::Paper => {
            let n_x = m * ns * np;
            let mut out = x[..n_x].to_vec();
            for s in 0..ns {
                let y = x[n_x + s];
                out.extend((0..na).map(|a| control[s * na + a] * y));
            }
            out
        }
    }
}
