//! The occupation-measure programs of mathematics section 4, as a base LP plus the linear maps that the
//! stability conditions are written in: rate marginals `m_j(x)` and rate flows `w_ij(x)`.

use super::lp::{LinearProgram, Sense};
use crate::analysis::RateTransitions;
use crate::model::Spec;

/// Which occupation-measure program (mathematics section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// The exact constrained MDP on (rate, state) x (action, power): variables `Z(r, s, a, p)`.
    Joint,
    /// The paper's decomposition, `X(r, s, p)` and `Y(s, a)` linked by the environment marginal.
    Paper,
}

/// A sparse linear form `sum coef * x[var]`.
pub type Form = Vec<(usize, f64)>;

/// An occupation-measure program without its stability condition.
#[derive(Debug, Clone)]
pub struct OccupationProgram {
    /// Which program this is.
    pub model: Model,
    /// `0 <= x <= 1` (every variable is a probability, so the upper bound is implied; stating it
    /// boxes the LPs for the boxed simplex), the balance and normalisation rows, and the cost
    /// objective divided by `cost_scale`.
    pub base: LinearProgram,
    /// The largest cost coefficient (1 when all are 0). Every LP objective and bound of the
    /// methods is in this unit, so that their tolerances mean the same for costs of 1e-150 and
    /// of 1e150; the methods report bounds in the spec's own unit.
    pub cost_scale: f64,
    /// `marginal[j]` = `m_j(x)`, the occupation of rate `j`.
    pub marginal: Vec<Form>,
    /// `flow[j][i]` = `w_ij(x) = sum_{s,p} P(r_i | r_j, s, p) X(r_j, s, p)`, from `j` to `i`.
    pub flow: Vec<Vec<Form>>,
    /// `t_range[j][i]` = min and max of `P(r_i | r_j, s, p)` over `(s, p)`: the range of
    /// `Pbar[i][j]` under any policy.
    pub t_range: Vec<Vec<(f64, f64)>>,
    /// `lambda_i^2`.
    pub lambda_sq: Vec<f64>,
    /// Communication cost of each variable (0 for environment variables).
    pub comm_cost: Vec<f64>,
    /// Control cost of each variable (0 for channel variables of the paper model).
    pub control_cost: Vec<f64>,
}

impl OccupationProgram {
    /// The program of `model` for `spec`.
    pub fn new(spec: &Spec, model: Model) -> Self {
        match model {
            Model::Joint => joint(spec),
            Model::Paper => paper(spec),
        }
    }

    /// Number of rates `M`.
    pub fn n_rates(&self) -> usize {
        self.marginal.len()
    }

    /// Number of occupation variables.
    pub fn n_vars(&self) -> usize {
        self.base.n_vars()
    }

    /// `m_j(x)` for every rate.
    pub fn marginals(&self, x: &[f64]) -> Vec<f64> {
        self.marginal.iter().map(|f| eval(f, x)).collect()
    }

    /// `Pbar` of the occupation measure `x`; rates with no mass have no row.
    pub fn pbar(&self, x: &[f64]) -> RateTransitions {
        let rows = (0..self.n_rates())
            .map(|j| {
                let m = eval(&self.marginal[j], x);
                if m <= 0.0 {
                    return None;
                }
                let mut row: Vec<f64> = self.flow[j]
                    .iter()
                    .map(|f| eval(f, x).max(0.0) / m)
                    .collect();
                let sum: f64 = row.iter().sum();
                row.iter_mut().for_each(|v| *v /= sum);
                Some(row)
            })
            .collect();
        RateTransitions::from_rows(rows)
    }

    /// The smallest `lambda_bar` meeting the infinity-norm condition at `x`.
    pub fn required_lambda_bar(&self, x: &[f64]) -> f64 {
        let lambdas: Vec<f64> = self.lambda_sq.iter().map(|l| l.sqrt()).collect();
        crate::analysis::required_lambda_bar(&lambdas, &self.pbar(x))
    }

    /// Long-run communication and control cost of `x`.
    pub fn cost_breakdown(&self, x: &[f64]) -> (f64, f64) {
        let dot = |c: &[f64]| c.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        (dot(&self.comm_cost), dot(&self.control_cost))
    }
}

/// `f(x)`.
pub fn eval(form: &[(usize, f64)], x: &[f64]) -> f64 {
    form.iter().map(|(j, c)| c * x[*j]).sum()
}

fn t_range(spec: &Spec) -> Vec<Vec<(f64, f64)>> {
    let (m, ns, np) = (spec.n_rates(), spec.n_states(), spec.n_powers());
    (0..m)
        .map(|j| {
            (0..m)
                .map(|i| {
                    let probs = (0..ns).flat_map(|s| (0..np).map(move |p| (s, p)));
                    probs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (s, p)| {
                        let v = spec.channel().next_rate(j, s, p)[i];
                        (lo.min(v), hi.max(v))
                    })
                })
                .collect()
        })
        .collect()
}

/// The program of `model` from its base LP, its `(marginal, flow)` forms and its
/// `(communication, control)` costs per variable: the objective divided by its largest
/// coefficient (1 when all are 0), and the ranges both models share.
fn assemble(
    spec: &Spec,
    model: Model,
    mut base: LinearProgram,
    (marginal, flow): (Vec<Form>, Vec<Vec<Form>>),
    (comm_cost, control_cost): (Vec<f64>, Vec<f64>),
) -> OccupationProgram {
    let largest = base.cost.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let cost_scale = if largest > 0.0 { largest } else { 1.0 };
    base.cost.iter_mut().for_each(|c| *c /= cost_scale);
    OccupationProgram {
        model,
        cost_scale,
        base,
        marginal,
        flow,
        t_range: t_range(spec),
        lambda_sq: lambda_sq(spec),
        comm_cost,
        control_cost,
    }
}

fn lambda_sq(spec: &Spec) -> Vec<f64> {
    spec.lambdas().iter().map(|l| l * l).collect()
}

/// Joint model: `Z(r, s, a, p)` at `((r * S + s) * A + a) * P + p`.
fn joint(spec: &Spec) -> OccupationProgram {
    let (m, ns, na, np) = spec.dims();
    let env = spec.environment();
    let channel = spec.channel();
    let index = |r: usize, s: usize, a: usize, p: usize| ((r * ns + s) * na + a) * np + p;
    let mut base = LinearProgram::default();
    let (mut comm_cost, mut control_cost) = (Vec::new(), Vec::new());
    for r in 0..m {
        for s in 0..ns {
            for a in 0..na {
                for p in 0..np {
                    let (cc, cm) = (spec.comm_cost(r, s, p), spec.control_cost(s, a));
                    base.add_var(cc + cm, 0.0, 1.0);
                    comm_cost.push(cc);
                    control_cost.push(cm);
                }
            }
        }
    }
    // Balance of every (r', s') but the last, which the others imply.
    let mut balance: Vec<Form> = vec![Vec::new(); m * ns];
    for r in 0..m {
        for s in 0..ns {
            for a in 0..na {
                for p in 0..np {
                    let var = index(r, s, a, p);
                    balance[r * ns + s].push((var, 1.0));
                    for (r2, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                        for &(s2, ps) in env.successors(s, a) {
                            if pr * ps != 0.0 {
                                balance[r2 * ns + s2].push((var, -pr * ps));
                            }
                        }
                    }
                }
            }
        }
    }
    balance.pop();
    for row in balance {
        base.add_row(row, Sense::Eq, 0.0);
    }
    base.add_row(
        (0..base.n_vars()).map(|v| (v, 1.0)).collect(),
        Sense::Eq,
        1.0,
    );

    let mut marginal = vec![Vec::new(); m];
    let mut flow = vec![vec![Vec::new(); m]; m];
    for r in 0..m {
        for s in 0..ns {
            for a in 0..na {
                for p in 0..np {
                    let var = index(r, s, a, p);
                    marginal[r].push((var, 1.0));
                    for (i, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                        if *pr != 0.0 {
                            flow[r][i].push((var, *pr));
                        }
                    }
                }
            }
        }
    }
    assemble(
        spec,
        Model::Joint,
        base,
        (marginal, flow),
        (comm_cost, control_cost),
    )
}

/// Paper model: `X(r, s, p)` at `(r * S + s) * P + p`, then `Y(s, a)` at `M S P + s * A + a`.
fn paper(spec: &Spec) -> OccupationProgram {
    let (m, ns, na, np) = spec.dims();
    let env = spec.environment();
    let channel = spec.channel();
    let x_index = |r: usize, s: usize, p: usize| (r * ns + s) * np + p;
    let n_x = m * ns * np;
    let y_index = |s: usize, a: usize| n_x + s * na + a;
    let mut base = LinearProgram::default();
    let (mut comm_cost, mut control_cost) = (Vec::new(), Vec::new());
    for r in 0..m {
        for s in 0..ns {
            for p in 0..np {
                base.add_var(spec.comm_cost(r, s, p), 0.0, 1.0);
                comm_cost.push(spec.comm_cost(r, s, p));
                control_cost.push(0.0);
            }
        }
    }
    for s in 0..ns {
        for a in 0..na {
            base.add_var(spec.control_cost(s, a), 0.0, 1.0);
            comm_cost.push(0.0);
            control_cost.push(spec.control_cost(s, a));
        }
    }
    // Rate balance (all but the last rate) and normalisation of X.
    let mut rate_balance: Vec<Form> = vec![Vec::new(); m];
    let mut marginal = vec![Vec::new(); m];
    let mut flow = vec![vec![Vec::new(); m]; m];
    for r in 0..m {
        for s in 0..ns {
            for p in 0..np {
                let var = x_index(r, s, p);
                rate_balance[r].push((var, 1.0));
                marginal[r].push((var, 1.0));
                for (i, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                    if *pr != 0.0 {
                        rate_balance[i].push((var, -pr));
                        flow[r][i].push((var, *pr));
                    }
                }
            }
        }
    }
    rate_balance.pop();
    for row in rate_balance {
        base.add_row(row, Sense::Eq, 0.0);
    }
    base.add_row((0..n_x).map(|v| (v, 1.0)).collect(), Sense::Eq, 1.0);
    // Environment balance (all but the last state) and the link of the two marginals.
    let mut env_balance: Vec<Form> = vec![Vec::new(); ns];
    for s in 0..ns {
        for a in 0..na {
            let var = y_index(s, a);
            env_balance[s].push((var, 1.0));
            for &(s2, q) in env.successors(s, a) {
                env_balance[s2].push((var, -q));
            }
        }
    }
    env_balance.pop();
    for row in env_balance {
        base.add_row(row, Sense::Eq, 0.0);
    }
    for s in 0..ns {
        let mut link: Form = (0..na).map(|a| (y_index(s, a), 1.0)).collect();
        for r in 0..m {
            for p in 0..np {
                link.push((x_index(r, s, p), -1.0));
            }
        }
        base.add_row(link, Sense::Eq, 0.0);
    }
    assemble(
        spec,
        Model::Paper,
        base,
        (marginal, flow),
        (comm_cost, control_cost),
    )
}
