//! The co-design instance as JSON (mathematics section 1) and its conversion into [`Spec`].

use indexmap::IndexMap;
use serde::Deserialize;
use utoipa::ToSchema;

use super::tables::{Table3, Table4, by_name, distribution, numbers};
use crate::analysis::StabilityParams;
use crate::model::{Channel, Environment, Names, Power, Rate, SizeLimits, Spec, ValidationError};

/// A channel data rate.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RateDto {
    /// Unique name, used as a key in the tables.
    pub name: String,
    /// Error-growth factor `lambda_i > 0` at a transmission with this rate.
    pub lambda: f64,
    /// Bits per state dimension a packet carries (default 0).
    #[serde(default)]
    pub bits: u32,
    /// Cost of a transmission at this rate, in `[0, 1e300]` (default 0).
    #[serde(default)]
    #[schema(minimum = 0, maximum = 1e300)]
    pub cost: f64,
}

/// A transmission power level.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PowerDto {
    /// Unique name, used as a key in the tables.
    pub name: String,
    /// Cost of transmitting at this power, in `[0, 1e300]` (default 0).
    #[serde(default)]
    #[schema(minimum = 0, maximum = 1e300)]
    pub cost: f64,
}

/// The environment MDP.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDto {
    /// State names.
    pub states: Vec<String>,
    /// Action names.
    pub actions: Vec<String>,
    /// `transitions[s][a][s']` = `q(s' | s, a)`; every `(s, a)` row sums to 1, absent entries are 0.
    pub transitions: IndexMap<String, IndexMap<String, IndexMap<String, f64>>>,
    /// `cost[s][a]` = control cost `c_m(s, a)` (absent entries 0).
    #[serde(default)]
    pub cost: Option<IndexMap<String, IndexMap<String, f64>>>,
}

/// Stability parameters: `lambda_bar` directly, or `interval_s` with `L` and `zeta` for the largest
/// `lambda_bar` whose MATI is at least that interval.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StabilityDto {
    /// Contraction level of Theorem 1, `0 < lambda_bar < 1`.
    #[serde(default)]
    pub lambda_bar: Option<f64>,
    /// A required transmission interval in seconds (instead of `lambda_bar`; needs `L`, `zeta`).
    #[serde(default)]
    pub interval_s: Option<f64>,
    /// Assumption 1 constant `L > 0` (for the batch reactor, the infinity norm of `A`).
    #[serde(default, rename = "L")]
    pub l: Option<f64>,
    /// Assumption 1 constant `zeta > 0`.
    #[serde(default)]
    pub zeta: Option<f64>,
}

/// Declares a request body made of the instance's fields (rates, powers, environment, channel,
/// comm_cost, stability) followed by the endpoint's own, with `to_spec` and `stability_params`.
///
/// Written out rather than `#[serde(flatten)]`, which would hide the path of a bad field from the
/// error message.
macro_rules! spec_request {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$fmeta:meta])* pub $field:ident : $ty:ty,)*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, serde::Deserialize, utoipa::ToSchema)]
        pub struct $name {
            /// Channel data rates, ascending.
            pub rates: Vec<$crate::http::dto::spec::RateDto>,
            /// Transmission power levels.
            pub powers: Vec<$crate::http::dto::spec::PowerDto>,
            /// The environment MDP.
            pub environment: $crate::http::dto::spec::EnvironmentDto,
            /// `channel[from][state][power][to]` = `P(to | from, state, power)`; every row sums to
            /// 1, absent entries are 0.
            pub channel: indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>>,
            /// Extra communication cost `comm_cost[rate][state][power]`, added to the rate's and
            /// the power's cost (absent entries 0).
            #[serde(default)]
            pub comm_cost: Option<indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>>,
            /// Stability parameters.
            #[serde(default)]
            pub stability: Option<$crate::http::dto::spec::StabilityDto>,
            $($(#[$fmeta])* pub $field: $ty,)*
        }

        impl $name {
            /// Validates the instance against `limits` and resolves every name.
            pub fn to_spec(
                &self,
                limits: &$crate::model::SizeLimits,
            ) -> Result<$crate::model::Spec, $crate::model::ValidationError> {
                $crate::http::dto::spec::spec_from_parts(
                    limits,
                    &self.rates,
                    &self.powers,
                    &self.environment,
                    &self.channel,
                    self.comm_cost.as_ref(),
                )
            }

            /// The stability parameters, all absent when no `stability` object is given.
            pub fn stability_params(
                &self,
            ) -> Result<$crate::analysis::StabilityParams, $crate::model::ValidationError> {
                self.stability.clone().unwrap_or_default().to_params()
            }
        }
    };
}
pub(crate) use spec_request;

spec_request! {
    /// A complete co-design instance: rates, powers, the environment MDP, the channel, extra
    /// communication costs and the stability parameters.
    pub struct SpecDto {}
}

impl StabilityDto {
    /// Checks the parameters and resolves `interval_s`.
    pub fn to_params(&self) -> Result<StabilityParams, ValidationError> {
        StabilityParams::parse(
            "stability",
            self.lambda_bar,
            self.interval_s,
            self.l,
            self.zeta,
        )
    }
}

/// Validates an instance given by its parts against `limits` and resolves every name.
pub fn spec_from_parts(
    limits: &SizeLimits,
    rates: &[RateDto],
    powers: &[PowerDto],
    env: &EnvironmentDto,
    channel_table: &Table4,
    comm_cost_table: Option<&Table3>,
) -> Result<Spec, ValidationError> {
    limits.check(
        rates.len(),
        env.states.len(),
        env.actions.len(),
        powers.len(),
    )?;
    let rate_names = Names::parse("rates", rates.iter().map(|r| r.name.clone()).collect())?;
    let power_names = Names::parse("powers", powers.iter().map(|p| p.name.clone()).collect())?;
    let states = Names::parse("environment.states", env.states.clone())?;
    let actions = Names::parse("environment.actions", env.actions.clone())?;
    let rate_values = rates
        .iter()
        .enumerate()
        .map(|(i, r)| Rate::parse(&format!("rates[{i}]"), r.lambda, r.bits, r.cost))
        .collect::<Result<Vec<_>, _>>()?;
    let power_values = powers
        .iter()
        .enumerate()
        .map(|(i, p)| Power::parse(&format!("powers[{i}]"), p.cost))
        .collect::<Result<Vec<_>, _>>()?;
    let environment = environment(env, states.clone(), actions)?;
    let channel = channel(channel_table, &rate_names, &states, &power_names)?;
    let extra = comm_cost(comm_cost_table, &rate_names, &states, &power_names)?;
    Ok(Spec::new(
        rate_names,
        rate_values,
        power_names,
        power_values,
        environment,
        channel,
        extra,
    ))
}

fn environment(
    env: &EnvironmentDto,
    states: Names,
    actions: Names,
) -> Result<Environment, ValidationError> {
    let mut transitions = Vec::new();
    let mut cost = Vec::new();
    let from = by_name(
        "environment.transitions",
        &env.transitions,
        &states,
        "state",
    )?;
    let cost_rows = match &env.cost {
        Some(c) => by_name("environment.cost", c, &states, "state")?,
        None => vec![None; states.len()],
    };
    for (s, state) in states.as_slice().iter().enumerate() {
        let field = format!("environment.transitions.{state}");
        let rows = match from[s] {
            Some(rows) => by_name(&field, rows, &actions, "action")?,
            None => vec![None; actions.len()],
        };
        for (a, action) in actions.as_slice().iter().enumerate() {
            transitions.push(distribution(
                &format!("{field}.{action}"),
                rows[a],
                &states,
                "state",
            )?);
        }
        let field = format!("environment.cost.{state}");
        cost.extend(numbers(&field, cost_rows[s], &actions, "action")?);
    }
    Ok(Environment::new(states, actions, transitions, cost))
}

fn channel(
    table: &Table4,
    rates: &Names,
    states: &Names,
    powers: &Names,
) -> Result<Channel, ValidationError> {
    let mut rows = Vec::new();
    for (r, by_state) in by_name("channel", table, rates, "rate")?
        .into_iter()
        .enumerate()
    {
        let field = format!("channel.{}", rates.name(r));
        let by_state = match by_state {
            Some(t) => by_name(&field, t, states, "state")?,
            None => vec![None; states.len()],
        };
        for (s, by_power) in by_state.into_iter().enumerate() {
            let field = format!("{field}.{}", states.name(s));
            let by_power = match by_power {
                Some(t) => by_name(&field, t, powers, "power")?,
                None => vec![None; powers.len()],
            };
            for (p, row) in by_power.into_iter().enumerate() {
                let field = format!("{field}.{}", powers.name(p));
                rows.push(distribution(&field, row, rates, "rate")?);
            }
        }
    }
    Ok(Channel::new(rates.len(), states.len(), powers.len(), rows))
}

fn comm_cost(
    table: Option<&Table3>,
    rates: &Names,
    states: &Names,
    powers: &Names,
) -> Result<Vec<f64>, ValidationError> {
    let Some(table) = table else {
        return Ok(vec![0.0; rates.len() * states.len() * powers.len()]);
    };
    let mut out = Vec::new();
    for (r, by_state) in by_name("comm_cost", table, rates, "rate")?
        .into_iter()
        .enumerate()
    {
        let field = format!("comm_cost.{}", rates.name(r));
        let by_state = match by_state {
            Some(t) => by_name(&field, t, states, "state")?,
            None => vec![None; states.len()],
        };
        for (s, row) in by_state.into_iter().enumerate() {
            let field = format!("{field}.{}", states.name(s));
            out.extend(numbers(&field, row, powers, "power")?);
        }
    }
    Ok(out)
}
