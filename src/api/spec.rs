//! The co-design instance as JSON (mathematics section 1) and its conversion into [`Spec`].

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::tables::{Table3, Table4, by_name, distribution, numbers};
use crate::analysis::{Certificate, LinearLoop, StabilityFields, StabilityParams, check_box_rates};
use crate::model::{
    Channel, Environment, Growth, Names, Plant, Power, Rate, SizeLimits, Spec, ValidationError,
};

/// A channel data rate.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RateDto {
    /// Unique name, used as a key in the tables.
    pub name: String,
    /// Error-growth factor `lambda_i > 0` at a transmission with this rate.
    #[schema(exclusive_minimum = 0)]
    pub lambda: f64,
    /// Bits per state dimension a packet carries: the box quantizer shrinks by `2^-bits` at
    /// this rate. Required by the certificates of a linear plant; 0 when absent elsewhere (a
    /// simulated packet at this rate then leaves the box as it is).
    #[serde(default)]
    #[schema(maximum = 30)]
    pub bits: Option<u32>,
    /// Cost of a transmission at this rate, in `[0, 1e300]` (default 0).
    #[serde(default)]
    #[schema(minimum = 0, maximum = 1e300)]
    pub cost: f64,
}

impl RateDto {
    /// The rates of a request, each checked as `rates[i]` (an absent `bits` is 0).
    pub fn parse_all(rates: &[RateDto]) -> Result<Vec<Rate>, ValidationError> {
        rates
            .iter()
            .enumerate()
            .map(|(i, r)| {
                Rate::parse(
                    &format!("rates[{i}]"),
                    r.lambda,
                    r.bits.unwrap_or(0),
                    r.cost,
                )
            })
            .collect()
    }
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
    #[schema(min_items = 1)]
    pub states: Vec<String>,
    /// Action names.
    #[schema(min_items = 1)]
    pub actions: Vec<String>,
    /// `transitions[s][a][s']` = `q(s' | s, a)`; every `(s, a)` row sums to 1, absent entries are 0.
    pub transitions: IndexMap<String, IndexMap<String, IndexMap<String, f64>>>,
    /// `cost[s][a]` = control cost `c_m(s, a)` (absent entries 0).
    #[serde(default)]
    pub cost: Option<IndexMap<String, IndexMap<String, f64>>>,
}

/// The plant `x' = A x + B u`, `u = K xhat`, matrices row-major.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlantDto {
    /// `A`, n x n.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// `B`, n x m.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// `K`, m x n.
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
}

impl PlantDto {
    /// The validated plant.
    pub fn to_plant(&self) -> Result<Plant, ValidationError> {
        Plant::parse(&self.a, &self.b, &self.k)
    }
}

/// How fast the quantizer's box grows between transmissions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GrowthDto {
    /// At `||A||_inf`, the largest absolute row sum of `A` (the paper's quantizer).
    #[default]
    Norm,
    /// At the log-norm `mu_inf(A) = max_i (a_ii + sum_{j != i} |a_ij|)`, the least rate that
    /// keeps the box around the state.
    LogNorm,
}

impl From<Growth> for GrowthDto {
    fn from(g: Growth) -> Self {
        match g {
            Growth::Norm => GrowthDto::Norm,
            Growth::LogNorm => GrowthDto::LogNorm,
        }
    }
}

impl From<GrowthDto> for Growth {
    fn from(g: GrowthDto) -> Self {
        match g {
            GrowthDto::Norm => Growth::Norm,
            GrowthDto::LogNorm => Growth::LogNorm,
        }
    }
}

/// A stability certificate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CertificateDto {
    /// Theorem 1 of the paper, for nonlinear plants: the infinity-norm condition at
    /// `lambda_bar`, with the MATI its `L` and `zeta` give.
    #[default]
    Theorem1,
    /// Theorem 1 for a linear `plant` in the limit `zeta -> 0`: MATI `ln(1/lambda_bar) / L_b`;
    /// an `interval_s` asks for `lambda_bar = exp(-L_b interval_s)`.
    Theorem1Linear,
    /// Almost-sure stability of the linear plant's box-quantizer loop, exact for that loop:
    /// `T_as = sum_r pi(r) ln(1/lambda_r) / L_b` on every closed class the chain reaches. A
    /// co-design under it is one LP, at `interval_s` or with `maximize_interval`.
    AlmostSure,
    /// Decay of the box's mean: `T_1 = ln(1/rho(D_1 P)) / L_b` (evaluation only).
    FirstMoment,
    /// Decay of the box's mean square: `T_2 = ln(1/rho(D_2 P)) / (2 L_b)` (evaluation only).
    MeanSquare,
}

impl From<CertificateDto> for Certificate {
    fn from(c: CertificateDto) -> Self {
        match c {
            CertificateDto::Theorem1 => Certificate::Theorem1,
            CertificateDto::Theorem1Linear => Certificate::Theorem1Linear,
            CertificateDto::AlmostSure => Certificate::AlmostSure,
            CertificateDto::FirstMoment => Certificate::FirstMoment,
            CertificateDto::MeanSquare => Certificate::MeanSquare,
        }
    }
}

impl From<Certificate> for CertificateDto {
    fn from(c: Certificate) -> Self {
        match c {
            Certificate::Theorem1 => CertificateDto::Theorem1,
            Certificate::Theorem1Linear => CertificateDto::Theorem1Linear,
            Certificate::AlmostSure => CertificateDto::AlmostSure,
            Certificate::FirstMoment => CertificateDto::FirstMoment,
            Certificate::MeanSquare => CertificateDto::MeanSquare,
        }
    }
}

/// Stability parameters: `lambda_bar` directly, or `interval_s` with `L` and `zeta` for the largest
/// `lambda_bar` whose MATI is at least that interval.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StabilityDto {
    /// Contraction level of Theorem 1, `0 < lambda_bar < 1`.
    #[serde(default)]
    #[schema(exclusive_minimum = 0, exclusive_maximum = 1)]
    pub lambda_bar: Option<f64>,
    /// A required transmission interval in seconds (instead of `lambda_bar`; needs `L`, `zeta`).
    #[serde(default)]
    #[schema(exclusive_minimum = 0)]
    pub interval_s: Option<f64>,
    /// Assumption 1 constant `L > 0` (for the batch reactor, the infinity norm of `A`).
    #[serde(default, rename = "L")]
    #[schema(exclusive_minimum = 0)]
    pub l: Option<f64>,
    /// Assumption 1 constant `zeta > 0`.
    #[serde(default)]
    #[schema(exclusive_minimum = 0)]
    pub zeta: Option<f64>,
    /// The certificate (default `theorem1`); all but `theorem1` need `plant`.
    #[serde(default)]
    pub certificate: Option<CertificateDto>,
    /// How the box grows (default `norm`), for the certificates of a linear plant.
    #[serde(default)]
    pub growth: Option<GrowthDto>,
    /// With certificate `almost_sure` in `/v1/codesign`: find the largest certified interval and
    /// the cheapest policy at it, instead of giving `interval_s`.
    #[serde(default)]
    pub maximize_interval: Option<bool>,
}

/// Declares a request body made of the instance's fields (rates, powers, environment, channel,
/// comm_cost, stability) followed by the endpoint's own, with `to_spec` and `stability_params`.
///
/// Written out rather than `#[serde(flatten)]`, which would hide the path of a bad field from the
/// error message and cannot deny unknown fields.
macro_rules! spec_request {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$fmeta:meta])* pub $field:ident : $ty:ty,)*
        }
    ) => {
        #[derive(Debug, Clone, serde::Deserialize, utoipa::ToSchema)]
        #[serde(deny_unknown_fields)]
        $(#[$meta])*
        pub struct $name {
            /// Channel data rates, ascending.
            #[schema(min_items = 1)]
            pub rates: Vec<$crate::api::spec::RateDto>,
            /// Transmission power levels.
            #[schema(min_items = 1)]
            pub powers: Vec<$crate::api::spec::PowerDto>,
            /// The environment MDP.
            pub environment: $crate::api::spec::EnvironmentDto,
            /// `channel[from][state][power][to]` = `P(to | from, state, power)`; every row sums to
            /// 1, absent entries are 0.
            pub channel: indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>>,
            /// Extra communication cost `comm_cost[rate][state][power]`, added to the rate's and
            /// the power's cost (absent entries 0).
            #[serde(default)]
            pub comm_cost: Option<indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>>,
            /// Stability parameters.
            #[serde(default)]
            pub stability: Option<$crate::api::spec::StabilityDto>,
            /// The linear plant `x' = A x + B u`, `u = K xhat`, for the certificates of a linear
            /// plant (`stability.certificate`); its `||A||_inf` is `L` when `L` is not given.
            #[serde(default)]
            pub plant: Option<$crate::api::spec::PlantDto>,
            /// The rate the loop starts in (default the first), for the certificates of a linear
            /// plant: they hold on the closed classes reachable from the initial rate and state.
            #[serde(default)]
            pub initial_rate: Option<String>,
            /// The environment state the loop starts in (default the first).
            #[serde(default)]
            pub initial_state: Option<String>,
            $($(#[$fmeta])* pub $field: $ty,)*
        }

        impl $name {
            /// Validates the instance against `limits` and resolves every name.
            pub fn to_spec(
                &self,
                limits: &$crate::model::SizeLimits,
            ) -> Result<$crate::model::Spec, $crate::model::ValidationError> {
                $crate::api::spec::spec_from_parts(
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
                self.stability
                    .clone()
                    .unwrap_or_default()
                    .to_params(self.plant.as_ref())
            }

            /// The `(rate, state)` the loop starts in, as indices of `spec`.
            pub fn initial(
                &self,
                spec: &$crate::model::Spec,
            ) -> Result<(usize, usize), $crate::model::ValidationError> {
                $crate::api::spec::initial_indices(
                    spec,
                    self.initial_rate.as_deref(),
                    self.initial_state.as_deref(),
                )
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
    /// Checks the parameters, with `plant` where one is given, and resolves `interval_s`.
    pub fn to_params(&self, plant: Option<&PlantDto>) -> Result<StabilityParams, ValidationError> {
        let growth = self.growth.unwrap_or_default().into();
        let linear = plant
            .map(|p| LinearLoop::new(&p.to_plant()?, growth, "stability.growth"))
            .transpose()?;
        StabilityParams::resolve(
            "stability",
            StabilityFields {
                lambda_bar: self.lambda_bar,
                interval_s: self.interval_s,
                l: self.l,
                zeta: self.zeta,
                certificate: self.certificate.unwrap_or_default().into(),
                maximize_interval: self.maximize_interval.unwrap_or(false),
            },
            linear,
        )
    }
}

/// The indices of the initial rate and state, the first of each by default.
pub fn initial_indices(
    spec: &Spec,
    rate: Option<&str>,
    state: Option<&str>,
) -> Result<(usize, usize), ValidationError> {
    let r = match rate {
        None => 0,
        Some(name) => spec.rate_names().index_of(name).ok_or_else(|| {
            ValidationError::new("initial_rate", format!("unknown rate {name:?}"))
        })?,
    };
    let s = match state {
        None => 0,
        Some(name) => spec.environment().states().index_of(name).ok_or_else(|| {
            ValidationError::new("initial_state", format!("unknown state {name:?}"))
        })?,
    };
    Ok((r, s))
}

/// The rates of a certificate of a linear plant's box quantizer: each must give its `bits`
/// (how far a packet shrinks the box) and have `lambda >= 2^-bits`.
pub fn check_box_rate_dtos(rates: &[RateDto], parsed: &[Rate]) -> Result<(), ValidationError> {
    if let Some(i) = rates.iter().position(|r| r.bits.is_none()) {
        return Err(ValidationError::new(
            format!("rates[{i}].bits"),
            "is missing: a certificate of a linear plant needs each rate's bits per state \
             dimension, by which its box quantizer shrinks (2^-bits)",
        ));
    }
    check_box_rates(parsed)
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
    let rate_values = RateDto::parse_all(rates)?;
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
