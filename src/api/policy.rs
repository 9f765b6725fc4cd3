//! Policies as JSON: joint `P(a, p | r, s)` or decentralised (control and power apart).

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::tables::{Table2, by_name, distribution};
use crate::model::{Distribution, Policy, PowerRule, Spec, ValidationError};

/// A stationary randomised policy. Give `joint`, or `control` with `power_by_state` or `power`.
/// When several are present (as in a `/v1/codesign` response, pasted as-is) the most detailed one
/// is used: `joint`, then `control` with `power_by_state`, then `control` with `power`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PolicyDto {
    /// `joint[r][s][a][p]` = `P(a, p | r, s)`; each `(r, s)` table sums to 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>>,
    /// `control[s][a]` = `P(a | s)`, the environment's control policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<IndexMap<String, IndexMap<String, f64>>>,
    /// `power[r][p]` = `P(p | r)`, the power policy given the rate alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power: Option<IndexMap<String, IndexMap<String, f64>>>,
    /// `power_by_state[r][s][p]` = `P(p | r, s)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power_by_state: Option<IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
}

impl PolicyDto {
    /// Checks the policy against `spec` (names and sums), as the field `policy`.
    pub fn to_policy(&self, spec: &Spec) -> Result<Policy, ValidationError> {
        let (rates, states, actions, powers) = spec.names();
        if let Some(joint) = &self.joint {
            let mut rows = Vec::new();
            for (r, by_state) in by_name("policy.joint", joint, rates, "rate")?
                .into_iter()
                .enumerate()
            {
                let field = format!("policy.joint.{}", rates.name(r));
                let empty = IndexMap::new();
                let by_state = by_name(&field, by_state.unwrap_or(&empty), states, "state")?;
                for (s, table) in by_state.into_iter().enumerate() {
                    let field = format!("{field}.{}", states.name(s));
                    rows.push(joint_row(&field, table, spec)?);
                }
            }
            return Ok(Policy::joint(spec, rows));
        }
        let Some(control) = &self.control else {
            return Err(ValidationError::new(
                "policy",
                "give joint, or control with power_by_state or power",
            ));
        };
        let control = by_name("policy.control", control, states, "state")?
            .into_iter()
            .enumerate()
            .map(|(s, row)| {
                distribution(
                    &format!("policy.control.{}", states.name(s)),
                    row,
                    actions,
                    "action",
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let power = if let Some(table) = &self.power_by_state {
            let rows = power_by_state("policy.power_by_state", table, spec)?;
            PowerRule::ByRateAndState(rows)
        } else if let Some(table) = &self.power {
            let rows = by_name("policy.power", table, rates, "rate")?
                .into_iter()
                .enumerate()
                .map(|(r, row)| {
                    distribution(
                        &format!("policy.power.{}", rates.name(r)),
                        row,
                        powers,
                        "power",
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            PowerRule::ByRate(rows)
        } else {
            return Err(ValidationError::new(
                "policy",
                "control needs power_by_state or power beside it",
            ));
        };
        Ok(Policy::decentralised(spec, &control, &power))
    }
}

/// The rows `P(. | r, s)` of a table `{r: {s: {p: prob}}}` at `field`, at index `r * S + s`.
pub fn power_by_state(
    field: &str,
    table: &IndexMap<String, IndexMap<String, IndexMap<String, f64>>>,
    spec: &Spec,
) -> Result<Vec<Distribution>, ValidationError> {
    let (rates, states, _, powers) = spec.names();
    let mut rows = Vec::new();
    for (r, by_state) in by_name(field, table, rates, "rate")?
        .into_iter()
        .enumerate()
    {
        let field = format!("{field}.{}", rates.name(r));
        let empty = IndexMap::new();
        for (s, row) in by_name(&field, by_state.unwrap_or(&empty), states, "state")?
            .into_iter()
            .enumerate()
        {
            let field = format!("{field}.{}", states.name(s));
            rows.push(distribution(&field, row, powers, "power")?);
        }
    }
    Ok(rows)
}

/// One `(r, s)` table `{a: {p: prob}}` of a joint policy, flattened to `a * P + p`.
fn joint_row(
    field: &str,
    table: Option<&Table2>,
    spec: &Spec,
) -> Result<Distribution, ValidationError> {
    let (actions, powers) = (spec.environment().actions(), spec.power_names());
    let table = table.ok_or_else(|| {
        ValidationError::new(field, "missing: give a distribution over (action, power)")
    })?;
    let mut probs = vec![0.0; actions.len() * powers.len()];
    for (a, by_power) in by_name(field, table, actions, "action")?
        .into_iter()
        .enumerate()
    {
        let Some(by_power) = by_power else { continue };
        let at = format!("{field}.{}", actions.name(a));
        for (p, prob) in by_name(&at, by_power, powers, "power")?
            .into_iter()
            .enumerate()
        {
            probs[a * powers.len() + p] = prob.copied().unwrap_or(0.0);
        }
    }
    Distribution::parse(field, probs)
}
