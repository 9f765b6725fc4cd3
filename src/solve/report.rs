//! From a method's occupation measure to what a client gets: cleaned measure, policies, `Pbar`,
//! costs, and the independent re-evaluation of the returned policy.

use super::program::{Model, OccupationProgram};
use crate::model::{Distribution, Policy, PowerRule, Spec};

/// The policies read off an occupation measure (mathematics section 4).
#[derive(Debug, Clone, PartialEq)]
pub struct SolvedPolicy {
    /// Joint model: `P(a, p | r, s)` at `((r * S + s) * A + a) * P + p`.
    pub joint: Option<Vec<f64>>,
    /// `P(p | r)` at `r * P + p`.
    pub power: Vec<f64>,
    /// `P(p | r, s)` at `(r * S + s) * P + p`.
    pub power_by_state: Vec<f64>,
    /// `P(a | s)` at `s * A + a`.
    pub control: Vec<f64>,
    /// Conditioning states with no occupation, given the uniform distribution: `(Some(r), s)`
    /// for a row of the joint (or, in the paper model, the power) policy, `(None, s)` for a row of
    /// the paper model's control policy.
    pub uniform: Vec<(Option<usize>, usize)>,
    /// The policy as the evaluation engine takes it.
    pub policy: Policy,
}

/// Clamps solver noise (tiny negatives) to 0 and rescales each block to sum to 1.
pub fn clean(program: &OccupationProgram, spec: &Spec, x: &[f64]) -> Vec<f64> {
    let mut x: Vec<f64> = x.iter().map(|v| v.max(0.0)).collect();
    let split = match program.model {
        Model::Joint => x.len(),
        Model::Paper => spec.n_rates() * spec.n_states() * spec.n_powers(),
    };
    for block in [0..split, split..x.len()] {
        let sum: f64 = x[block.clone()].iter().sum();
        if sum > 0.0 {
            x[block].iter_mut().for_each(|v| *v /= sum);
        }
    }
    x
}

/// `values` scaled to sum to 1, or uniform (and `true`) when they sum to 0.
fn normalised(values: Vec<f64>) -> (Vec<f64>, bool) {
    let sum: f64 = values.iter().sum();
    if sum > 0.0 {
        (values.iter().map(|v| v / sum).collect(), false)
    } else {
        let n = values.len();
        (vec![1.0 / n as f64; n], true)
    }
}

/// Rows of equal `width` as distributions (they are normalised, so they parse).
fn rows(values: &[f64], width: usize) -> Vec<Distribution> {
    values
        .chunks(width)
        .map(|row| Distribution::parse("policy", row.to_vec()).expect("normalised row"))
        .collect()
}

/// The policies of the cleaned occupation measure `x`.
pub fn policies(program: &OccupationProgram, spec: &Spec, x: &[f64]) -> SolvedPolicy {
    let (m, ns, na, np) = spec.dims();
    let mut uniform = Vec::new();
    let mut collect = |values: Vec<f64>, at: (Option<usize>, usize), out: &mut Vec<f64>| {
        let (row, was_uniform) = normalised(values);
        if was_uniform {
            uniform.push(at);
        }
        out.extend(row);
    };
    let (mut joint, mut power, mut power_by_state, mut control) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    match program.model {
        Model::Joint => {
            let z = |r: usize, s: usize, a: usize, p: usize| x[((r * ns + s) * na + a) * np + p];
            for r in 0..m {
                for s in 0..ns {
                    let row = (0..na).flat_map(|a| (0..np).map(move |p| (a, p)));
                    collect(
                        row.map(|(a, p)| z(r, s, a, p)).collect(),
                        (Some(r), s),
                        &mut joint,
                    );
                    let by_power = (0..np)
                        .map(|p| (0..na).map(|a| z(r, s, a, p)).sum())
                        .collect();
                    normalised_into(by_power, &mut power_by_state);
                }
                let by_power = (0..np)
                    .map(|p| {
                        (0..ns)
                            .flat_map(|s| (0..na).map(move |a| (s, a)))
                            .map(|(s, a)| z(r, s, a, p))
                            .sum()
                    })
                    .collect();
                normalised_into(by_power, &mut power);
            }
            for s in 0..ns {
                let by_action = (0..na)
                    .map(|a| {
                        (0..m)
                            .flat_map(|r| (0..np).map(move |p| (r, p)))
                            .map(|(r, p)| z(r, s, a, p))
                            .sum()
                    })
                    .collect();
                normalised_into(by_action, &mut control);
            }
            let policy = Policy::joint(spec, rows(&joint, na * np));
            SolvedPolicy {
                joint: Some(joint),
                power,
                power_by_state,
                control,
                uniform,
                policy,
            }
        }
        Model::Paper => {
            let n_x = m * ns * np;
            let xv = |r: usize, s: usize, p: usize| x[(r * ns + s) * np + p];
            for r in 0..m {
                for s in 0..ns {
                    let row = (0..np).map(|p| xv(r, s, p)).collect();
                    collect(row, (Some(r), s), &mut power_by_state);
                }
                let by_power = (0..np)
                    .map(|p| (0..ns).map(|s| xv(r, s, p)).sum())
                    .collect();
                normalised_into(by_power, &mut power);
            }
            for s in 0..ns {
                let row = x[n_x + s * na..n_x + (s + 1) * na].to_vec();
                collect(row, (None, s), &mut control);
            }
            let policy = Policy::decentralised(
                spec,
                &rows(&control, na),
                &PowerRule::ByRateAndState(rows(&power_by_state, np)),
            );
            SolvedPolicy {
                joint: None,
                power,
                power_by_state,
                control,
                uniform,
                policy,
            }
        }
    }
}

fn normalised_into(values: Vec<f64>, out: &mut Vec<f64>) {
    out.extend(normalised(values).0);
}
