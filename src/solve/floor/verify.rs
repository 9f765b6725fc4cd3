//! A floor's policies checked loop by loop: each loop's (rate, state) chain under `pi(a | s)`
//! and its own `mu_i(p | r, s)` run through the evaluation engine of `/v1/stability` and the
//! box-quantizer certificates of every closed class it reaches (mathematics sections 9 and 13).

use super::problem::{Floor, FloorLoop};
use crate::analysis::{BoxCertificates, EvaluationError, evaluate, policy_certificates};
use crate::model::{Distribution, Policy, PowerRule};
use crate::solve::codesign::INTERVAL_TOLERANCE;

/// A floor's policies: the environment's and each loop's radio's.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorPolicy {
    /// `pi(. | s)`, one per state.
    pub environment: Vec<Distribution>,
    /// Per loop, `mu_i(. | r, s)` at `r * S + s`.
    pub power: Vec<Vec<Distribution>>,
}

/// What one loop does under a floor's policies.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopCheck {
    /// Long-run communication and control cost, when the loop's chain has one long run.
    pub costs: Result<(f64, f64), EvaluationError>,
    /// The certificates of every closed class the loop's chain reaches; none when a class
    /// could not be solved.
    pub certificates: Option<BoxCertificates>,
    /// Whether every one of those classes certifies the loop's interval.
    pub all_classes_certified: bool,
}

/// Loop `l` of `floor` under `policy`'s environment rows and its own power rows `power`.
pub fn check_loop(
    floor: &Floor,
    l: &FloorLoop,
    environment: &[Distribution],
    power: &[Distribution],
) -> LoopCheck {
    let policy = Policy::decentralised(
        &l.spec,
        environment,
        &PowerRule::ByRateAndState(power.to_vec()),
    );
    let initial = (l.initial_rate, floor.initial_state);
    let costs = evaluate(&l.spec, &policy, initial).map(|e| (e.communication_cost, e.control_cost));
    let certificates = policy_certificates(&l.spec, &policy, initial, l.growth_rate).ok();
    let all_classes_certified = certificates.as_ref().is_some_and(|c| {
        c.classes
            .iter()
            .all(|class| class.mati_s(l.growth_rate) >= l.interval_s * (1.0 - INTERVAL_TOLERANCE))
    });
    LoopCheck {
        costs,
        certificates,
        all_classes_certified,
    }
}

/// Every loop of `floor` under `policy`.
pub fn check_floor(floor: &Floor, policy: &FloorPolicy) -> Vec<LoopCheck> {
    floor
        .loops
        .iter()
        .zip(&policy.power)
        .map(|(l, power)| check_loop(floor, l, &policy.environment, power))
        .collect()
}

/// The floor's long-run cost under its policies: the control cost plus every loop's weighted
/// communication; `None` when a loop has no single long run.
pub fn evaluated_cost(floor: &Floor, checks: &[LoopCheck]) -> Option<f64> {
    let costs: Vec<(f64, f64)> = checks
        .iter()
        .map(|c| c.costs.as_ref().ok().copied())
        .collect::<Option<_>>()?;
    let control = costs.first()?.1;
    Some(
        control
            + floor
                .loops
                .iter()
                .zip(&costs)
                .map(|(l, (c, _))| l.weight * c)
                .sum::<f64>(),
    )
}
