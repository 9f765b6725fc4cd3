//! Long-run evaluation of a policy: the engine behind `/v1/stability`, and the independent check
//! of every solver result.

use thiserror::Error;

use super::conditions::meets_level;
use super::{
    RateTransitions, StationaryError, closed_classes, rate_state_chain, reachable_from,
    required_lambda_bar, required_lambda_bar_one_norm, stationary,
};
use crate::model::{Policy, Spec};

/// What a stationary policy does in the long run.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Stationary distribution of (rate, state), index `r * S + s`.
    pub stationary: Vec<f64>,
    /// The rate transition matrix `Pbar` of the policy in the long run (rows of rates with no
    /// stationary mass are absent).
    pub pbar: RateTransitions,
    /// Rates the loop passes through from its start but never in the long run, ascending.
    pub transient_rates: Vec<usize>,
    /// Smallest `lambda_bar` meeting the infinity-norm condition (Theorem 1) from the start.
    pub required_lambda_bar: f64,
    /// Smallest `lambda_bar` meeting the one-norm condition (Theorem 4) from the start.
    pub required_lambda_bar_one_norm: f64,
    /// Long-run average communication cost per transmission, `E[c(r, s, p)]`.
    pub communication_cost: f64,
    /// Long-run average control cost per transmission, `E[c_m(s, a)]`.
    pub control_cost: f64,
}

/// Why a policy could not be evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EvaluationError {
    /// Several closed classes of (rate, state) pairs, each listed as `(rate, state)` names.
    #[error(
        "under this policy the (rate, state) chain has {} closed classes, {}; each has its own \
         stationary distribution and the long-run behaviour depends on the initial rate and \
         state, so no single answer exists",
        .0.len(),
        list_classes(.0)
    )]
    MultipleStationary(Vec<Vec<(String, String)>>),
    /// The stationary equations could not be solved accurately.
    #[error("the stationary equations of this policy could not be solved accurately")]
    Numerical,
}

/// `{(r1, s1), (r2, s1)} and {(r1, s2)}`.
fn list_classes(classes: &[Vec<(String, String)>]) -> String {
    let listed: Vec<String> = classes
        .iter()
        .map(|class| {
            let pairs: Vec<String> = class.iter().map(|(r, s)| format!("({r}, {s})")).collect();
            format!("{{{}}}", pairs.join(", "))
        })
        .collect();
    listed.join(" and ")
}

impl Evaluation {
    /// Whether the policy meets the infinity-norm condition at `lambda_bar` (Theorem 1).
    pub fn satisfies(&self, lambda_bar: f64) -> bool {
        meets_level(self.required_lambda_bar, lambda_bar)
    }

    /// Whether the policy meets the one-norm condition at `lambda_bar` (Theorem 4).
    pub fn satisfies_one_norm(&self, lambda_bar: f64) -> bool {
        meets_level(self.required_lambda_bar_one_norm, lambda_bar)
    }

    /// Long-run average cost per transmission, communication plus control.
    pub fn total_cost(&self) -> f64 {
        self.communication_cost + self.control_cost
    }
}

/// Evaluates `policy` on `spec` for a loop that starts in `initial = (rate, state)`: stationary
/// distribution, `Pbar`, stability levels and costs.
///
/// The levels hold from the start, not only in the long run: a rate the chain reaches from
/// `initial` but leaves for good (a transient rate) has no stationary `P(s, p | r)`, and its row
/// of `Pbar` at step `k` is a mixture, over the states it is met in, of their rows. It counts
/// with the entrywise largest of those rows, which bounds every mixture. Rates the chain never
/// reaches from `initial` drop out.
pub fn evaluate(
    spec: &Spec,
    policy: &Policy,
    initial: (usize, usize),
) -> Result<Evaluation, EvaluationError> {
    let (m, ns, na, np) = spec.dims();
    let (rates, states) = (spec.rate_names(), spec.environment().states());
    let chain = rate_state_chain(spec, policy);
    let mut pi = stationary(&chain).map_err(|e| match e {
        StationaryError::MultipleClosedClasses(classes) => EvaluationError::MultipleStationary(
            classes
                .into_iter()
                .map(|c| {
                    c.into_iter()
                        .map(|i| (rates.name(i / ns).into(), states.name(i % ns).into()))
                        .collect()
                })
                .collect(),
        ),
        StationaryError::Numerical => EvaluationError::Numerical,
    })?;
    // The stationary solve leaves round-off on transient pairs; their mass is exactly 0.
    let mut recurrent = vec![false; pi.len()];
    for y in closed_classes(&chain).into_iter().flatten() {
        recurrent[y] = true;
    }
    pi.iter_mut()
        .zip(&recurrent)
        .filter(|(_, r)| !**r)
        .for_each(|(p, _)| *p = 0.0);

    let mut rate_state_power = vec![0.0; pi.len() * np];
    let (mut communication_cost, mut control_cost) = (0.0, 0.0);
    for (rs, weight) in pi.iter().enumerate() {
        let (r, s) = (rs / ns, rs % ns);
        let row = policy.row(r, s);
        for a in 0..na {
            for p in 0..np {
                let mass = weight * row[a * np + p];
                rate_state_power[rs * np + p] += mass;
                communication_cost += mass * spec.comm_cost(r, s, p);
                control_cost += mass * spec.control_cost(s, a);
            }
        }
    }
    let pbar = RateTransitions::from_joint(spec, &rate_state_power);

    let reached = reachable_from(&chain, initial.0 * ns + initial.1);
    let transient_rates: Vec<usize> = (0..m)
        .filter(|&r| pbar.row(r).is_none() && (0..ns).any(|s| reached[r * ns + s]))
        .collect();
    let mut from_start: Vec<Option<Vec<f64>>> =
        (0..m).map(|r| pbar.row(r).map(<[f64]>::to_vec)).collect();
    for &r in &transient_rates {
        let mut worst = vec![0.0; m];
        for s in (0..ns).filter(|&s| reached[r * ns + s]) {
            let mut into = vec![0.0; m];
            for &(z, p) in chain.row(r * ns + s) {
                into[z / ns] += p;
            }
            for (w, into) in worst.iter_mut().zip(into) {
                *w = f64::max(*w, into);
            }
        }
        from_start[r] = Some(worst);
    }
    let from_start = RateTransitions::from_rows(from_start);
    let lambdas = spec.lambdas();
    Ok(Evaluation {
        stationary: pi,
        required_lambda_bar: required_lambda_bar(&lambdas, &from_start),
        required_lambda_bar_one_norm: required_lambda_bar_one_norm(&lambdas, &from_start),
        transient_rates,
        pbar,
        communication_cost,
        control_cost,
    })
}
