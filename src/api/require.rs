//! `require`: what a caller needs of an answer, so that a pipeline can fail on the design with
//! `curl --fail`. A met requirement changes nothing; an unmet one turns the 200 into a 422
//! `requirement-not-met` problem that lists what was missed and carries the whole answer.
//!
//! This file holds the requirements as the wire format has them and the problem of an unmet one;
//! `ops::require` judges an answer against them.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use super::codesign::StatusDto;

/// One requirement the answer misses.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct UnmetDto {
    /// The requirement, as named in `require` (`max_cost`), under `points[i].results[j].` for
    /// a point of a study.
    pub requirement: String,
    /// What `require` asked for.
    pub wanted: Value,
    /// What the answer has there (`null` when it has nothing, e.g. no cost when infeasible).
    pub got: Value,
}

/// Requirements of a co-design answer (`/v1/codesign`, a `codesign` job). Every one given must
/// hold.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CodesignRequireDto {
    /// The statuses accepted, e.g. `["optimal"]`.
    #[serde(default)]
    #[schema(min_items = 1)]
    pub status: Option<Vec<StatusDto>>,
    /// Most long-run cost (`cost`).
    #[serde(default)]
    pub max_cost: Option<f64>,
    /// Largest relative optimality gap (`gap`).
    #[serde(default)]
    pub max_gap: Option<f64>,
    /// Least MATI the answer's certificate gives, seconds (`mati_s`).
    #[serde(default)]
    pub min_mati_s: Option<f64>,
    /// Largest `required_lambda_bar`.
    #[serde(default)]
    pub max_required_lambda_bar: Option<f64>,
    /// `true`: the returned policy, re-evaluated in the real closed loop, meets the stability
    /// condition (`verification.satisfied`) and, for `almost_sure`, every closed class it
    /// reaches is certified (`verification.almost_sure.all_classes_certified`).
    #[serde(default)]
    pub certified: Option<bool>,
}

/// Requirements of a policy's evaluation (`/v1/stability`).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StabilityRequireDto {
    /// `true`: the policy meets the condition at `lambda_bar` (`satisfied`).
    #[serde(default)]
    pub certified: Option<bool>,
    /// Most long-run cost (`cost.total`).
    #[serde(default)]
    pub max_cost: Option<f64>,
    /// Largest `required_lambda_bar`.
    #[serde(default)]
    pub max_required_lambda_bar: Option<f64>,
    /// Least MATI the policy certifies, seconds (`mati_at_required_s`).
    #[serde(default)]
    pub min_mati_s: Option<f64>,
}

/// Which points of a study must meet the requirements.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PointsDto {
    /// Every result of every point (default).
    #[default]
    All,
    /// At least one result of one point.
    Any,
}

/// Requirements of a study (`/v1/sweep`, `/v1/tradeoff`): each result of each point is held to
/// them, and `points` says whether all must pass or one is enough.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StudyRequireDto {
    /// `all` (default) or `any`.
    #[serde(default)]
    pub points: PointsDto,
    /// The statuses accepted, e.g. `["optimal"]`.
    #[serde(default)]
    #[schema(min_items = 1)]
    pub status: Option<Vec<StatusDto>>,
    /// Most long-run cost (`cost`).
    #[serde(default)]
    pub max_cost: Option<f64>,
    /// Largest relative optimality gap (`gap`).
    #[serde(default)]
    pub max_gap: Option<f64>,
    /// Least MATI, seconds, of the certificate the result's series designs under
    /// (`mati_s[certificate]`).
    #[serde(default)]
    pub min_mati_s: Option<f64>,
    /// Largest `required_lambda_bar`.
    #[serde(default)]
    pub max_required_lambda_bar: Option<f64>,
}

/// Requirements of a simulation (`/v1/simulate`).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequireDto {
    /// Most runs that diverge (`diverged_runs`).
    #[serde(default)]
    pub max_diverged_runs: Option<u64>,
    /// `true`: the quantizer's box held the state throughout (`box_contained_state`).
    #[serde(default)]
    pub box_contained: Option<bool>,
}

/// Requirements of an empirical MATI search (`/v1/simulate/mati`).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateMatiRequireDto {
    /// Least empirical MATI, seconds (`empirical_mati_s`).
    #[serde(default)]
    pub min_empirical_mati_s: Option<f64>,
}

/// A value as the problem's `detail` shows it: a fractional number to 10 decimals, which is
/// past what any requirement needs and short of the last bits that differ from CPU to CPU
/// (`unmet` has the exact numbers).
fn shown(v: &Value) -> String {
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or_default();
            let text = format!("{x:.10}");
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        }
        other => other.to_string(),
    }
}

/// The problem document of an answer that misses `unmet`.
pub fn unmet_problem(unmet: Vec<UnmetDto>, answer: Value) -> crate::api::Problem {
    const LISTED: usize = 5;
    let mut listed: Vec<String> = unmet
        .iter()
        .take(LISTED)
        .map(|u| {
            format!(
                "{} (wanted {}, got {})",
                u.requirement,
                shown(&u.wanted),
                shown(&u.got)
            )
        })
        .collect();
    if unmet.len() > LISTED {
        listed.push(format!("and {} more (see unmet)", unmet.len() - LISTED));
    }
    crate::api::Problem {
        kind: crate::api::ProblemType::RequirementNotMet,
        title: "The answer does not meet the request's requirements".into(),
        status: 422,
        detail: format!(
            "{} requirement(s) of require not met: {}; the whole answer is in answer",
            unmet.len(),
            listed.join(", ")
        ),
        field: Some("require".into()),
        unmet: Some(unmet),
        answer: Some(Box::new(answer)),
    }
}
