//! `POST /v1/channels/estimate`: the channel (and, with actions, the environment's transitions)
//! estimated from link logs, with credible intervals, the rows never logged and an order check.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::channel::{LinkCounts, LogPosterior, LogShape, RowEstimate, Slot};
use crate::model::{Names, SizeLimits, ValidationError};

/// A rate as a spec gives it, with the SNR from which a slot counts as that rate.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoggedRateDto {
    /// Rate name.
    pub name: String,
    /// The SNR (dB) from which a slot logged with `snr_db` has this rate: a slot's rate is the
    /// fastest whose threshold it meets. Needed by every rate when slots log `snr_db`.
    #[serde(default)]
    pub min_snr_db: Option<f64>,
    /// Accepted, so that a spec's rates paste in; not used here.
    #[serde(default)]
    pub lambda: Option<f64>,
    /// Accepted, so that a spec's rates paste in; not used here.
    #[serde(default)]
    pub bits: Option<u32>,
    /// Accepted, so that a spec's rates paste in; not used here.
    #[serde(default)]
    pub cost: Option<f64>,
}

/// A power as a spec gives it.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoggedPowerDto {
    /// Power name.
    pub name: String,
    /// Accepted, so that a spec's powers paste in; not used here.
    #[serde(default)]
    pub cost: Option<f64>,
}

/// The environment's names; its `transitions` and `cost`, when a spec's environment is pasted,
/// are accepted and not used.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoggedEnvironmentDto {
    /// State names.
    #[schema(min_items = 1)]
    pub states: Vec<String>,
    /// Action names, when the log has each slot's action: the environment's transitions are
    /// then estimated too.
    #[serde(default)]
    pub actions: Option<Vec<String>>,
    /// A spec's `transitions[s][a][s']`: accepted and not used.
    #[serde(default)]
    pub transitions: Option<IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
    /// A spec's `cost[s][a]`: accepted and not used.
    #[serde(default)]
    pub cost: Option<IndexMap<String, IndexMap<String, f64>>>,
}

/// One logged transmission slot.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SlotDto {
    /// The environment's state.
    pub state: String,
    /// Its action, when the environment names actions.
    #[serde(default)]
    pub action: Option<String>,
    /// The transmission power.
    pub power: String,
    /// The rate; or give `snr_db`.
    #[serde(default)]
    pub rate: Option<String>,
    /// The slot's SNR in dB instead of its rate.
    #[serde(default)]
    pub snr_db: Option<f64>,
}

/// The prior of every row.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PriorDto {
    /// The symmetric Dirichlet's parameter per entry, `> 0`: 0.5 (Jeffreys) by default, 1 a
    /// uniform prior.
    #[schema(exclusive_minimum = 0)]
    pub dirichlet: f64,
}

impl Default for PriorDto {
    fn default() -> Self {
        Self { dirichlet: 0.5 }
    }
}

/// Link logs and the names they use.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::estimate))]
pub struct EstimateRequest {
    /// The rates, ascending (a spec's `rates` paste in).
    #[schema(min_items = 1)]
    pub rates: Vec<LoggedRateDto>,
    /// The powers (a spec's `powers` paste in).
    #[schema(min_items = 1)]
    pub powers: Vec<LoggedPowerDto>,
    /// The environment's states and, when logged, actions.
    pub environment: LoggedEnvironmentDto,
    /// Traces, each a time-ordered list of at least two slots.
    #[schema(min_items = 1)]
    pub traces: Vec<Vec<SlotDto>>,
    /// The prior (default Jeffreys, 0.5 per entry).
    #[serde(default)]
    pub prior: Option<PriorDto>,
    /// The credible intervals' probability, in (0, 1); default 0.95.
    #[serde(default)]
    #[schema(exclusive_minimum = 0, exclusive_maximum = 1)]
    pub credibility: Option<f64>,
}

/// The names of a log, resolved.
#[derive(Debug, Clone)]
pub struct LogNames {
    /// Rates.
    pub rates: Names,
    /// Each rate's SNR threshold, when every rate has one.
    pub min_snr_db: Option<Vec<f64>>,
    /// Powers.
    pub powers: Names,
    /// States.
    pub states: Names,
    /// Actions, when logged.
    pub actions: Option<Names>,
}

impl LogNames {
    /// Resolves the names, within `limits`.
    pub fn new(
        rates: Vec<String>,
        min_snr_db: Option<Vec<f64>>,
        powers: Vec<String>,
        states: Vec<String>,
        actions: Option<Vec<String>>,
        limits: &SizeLimits,
    ) -> Result<Self, ValidationError> {
        let names = Self {
            rates: Names::parse("rates", rates)?,
            min_snr_db,
            powers: Names::parse("powers", powers)?,
            states: Names::parse("environment.states", states)?,
            actions: actions
                .map(|a| Names::parse("environment.actions", a))
                .transpose()?,
        };
        let na = names.actions.as_ref().map_or(1, Names::len);
        limits.check(
            names.rates.len(),
            names.states.len(),
            na,
            names.powers.len(),
        )?;
        if let Some(t) = &names.min_snr_db
            && let Some(i) =
                (0..t.len()).find(|&i| !t[i].is_finite() || (i > 0 && t[i] <= t[i - 1]))
        {
            return Err(ValidationError::new(
                format!("rates[{i}].min_snr_db"),
                "must be finite and ascending with the rates",
            ));
        }
        Ok(names)
    }

    /// The sizes.
    pub fn shape(&self) -> LogShape {
        LogShape {
            rates: self.rates.len(),
            states: self.states.len(),
            actions: self.actions.as_ref().map(Names::len),
            powers: self.powers.len(),
        }
    }

    /// One slot read from its names; errors name `at` (`traces[0][4]`, `line 18`) and the
    /// column, joined by `sep` (`.` in JSON, `: ` in CSV).
    pub fn slot(
        &self,
        at: &str,
        sep: &str,
        (state, action, power): (&str, Option<&str>, &str),
        (rate, snr_db): (Option<&str>, Option<f64>),
    ) -> Result<Slot, ValidationError> {
        let field = |column: &str| format!("{at}{sep}{column}");
        let find = |names: &Names, name: &str, column: &str, what: &str| {
            names.index_of(name).ok_or_else(|| {
                ValidationError::new(
                    field(column),
                    format!(
                        "unknown {what} {name:?}; the {what}s are {}",
                        names.as_slice().join(", ")
                    ),
                )
            })
        };
        let state = find(&self.states, state, "state", "state")?;
        let power = find(&self.powers, power, "power", "power")?;
        let action = match (&self.actions, action) {
            (Some(actions), Some(a)) => Some(find(actions, a, "action", "action")?),
            (Some(_), None) => {
                return Err(ValidationError::new(
                    field("action"),
                    "is missing: the environment names actions, so every slot logs one",
                ));
            }
            (None, Some(_)) => {
                return Err(ValidationError::new(
                    field("action"),
                    "is logged but the environment names no actions: give environment.actions",
                ));
            }
            (None, None) => None,
        };
        let rate = match (rate, snr_db) {
            (Some(r), None) => find(&self.rates, r, "rate", "rate")?,
            (None, Some(snr)) => self.rate_of_snr(&field("snr_db"), snr)?,
            (Some(_), Some(_)) => {
                return Err(ValidationError::new(
                    field("snr_db"),
                    "give the slot's rate or its snr_db, not both",
                ));
            }
            (None, None) => {
                return Err(ValidationError::new(
                    field("rate"),
                    "is missing: give the slot's rate or its snr_db",
                ));
            }
        };
        Ok(Slot {
            state,
            action,
            power,
            rate,
        })
    }

    /// The fastest rate whose threshold `snr` meets.
    fn rate_of_snr(&self, field: &str, snr: f64) -> Result<usize, ValidationError> {
        let Some(thresholds) = &self.min_snr_db else {
            return Err(ValidationError::new(
                field,
                "needs every rate's min_snr_db, the SNR from which a slot has that rate",
            ));
        };
        if !snr.is_finite() {
            return Err(ValidationError::new(field, "must be a finite number"));
        }
        thresholds.iter().rposition(|&t| snr >= t).ok_or_else(|| {
            ValidationError::new(
                field,
                format!(
                    "{snr} dB is below every rate's min_snr_db (the slowest needs {})",
                    thresholds[0]
                ),
            )
        })
    }
}

impl EstimateRequest {
    /// The names, the prior, the credibility and the slots of every trace; each trace must have
    /// at least two slots (a transition).
    pub fn to_log(
        &self,
        limits: &SizeLimits,
    ) -> Result<(LogNames, f64, f64, Vec<Vec<Slot>>), ValidationError> {
        let thresholds: Option<Vec<f64>> = self.rates.iter().map(|r| r.min_snr_db).collect();
        let names = LogNames::new(
            self.rates.iter().map(|r| r.name.clone()).collect(),
            thresholds,
            self.powers.iter().map(|p| p.name.clone()).collect(),
            self.environment.states.clone(),
            self.environment.actions.clone(),
            limits,
        )?;
        let (prior, credibility) = posterior_parameters(self.prior, self.credibility)?;
        if self.traces.is_empty() {
            return Err(ValidationError::new(
                "traces",
                "is empty: give at least one trace",
            ));
        }
        let mut traces = Vec::with_capacity(self.traces.len());
        for (i, trace) in self.traces.iter().enumerate() {
            check_trace_length(&format!("traces[{i}]"), trace.len() as u64)?;
            let slots = trace
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    names.slot(
                        &format!("traces[{i}][{k}]"),
                        ".",
                        (&s.state, s.action.as_deref(), &s.power),
                        (s.rate.as_deref(), s.snr_db),
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            traces.push(slots);
        }
        Ok((names, prior, credibility, traces))
    }
}

/// The prior's parameter and the credibility, defaulted and checked.
pub fn posterior_parameters(
    prior: Option<PriorDto>,
    credibility: Option<f64>,
) -> Result<(f64, f64), ValidationError> {
    let prior = prior.unwrap_or_default().dirichlet;
    if !(prior.is_finite() && prior > 0.0) {
        return Err(ValidationError::new(
            "prior.dirichlet",
            format!("must be a positive number, got {prior}"),
        ));
    }
    let credibility = credibility.unwrap_or(0.95);
    if !(credibility > 0.0 && credibility < 1.0) {
        return Err(ValidationError::new(
            "credibility",
            format!("must lie strictly between 0 and 1, got {credibility}"),
        ));
    }
    Ok((prior, credibility))
}

/// A trace needs two slots for one transition.
pub fn check_trace_length(field: &str, slots: u64) -> Result<(), ValidationError> {
    match slots {
        0 => Err(ValidationError::new(
            field,
            "is empty: a trace needs two slots at least",
        )),
        1 => Err(ValidationError::new(
            field,
            "has one slot: a transition needs two consecutive slots",
        )),
        _ => Ok(()),
    }
}

/// A count per name, nested as the channel is.
pub type Counts4 = IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, u64>>>>;
/// Intervals per name, nested as the channel is.
pub type Intervals4 =
    IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, [f64; 2]>>>>;

/// The posterior of the environment's transitions.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct EstimatedEnvironmentDto {
    /// Posterior means, `transitions[s][a][s']`, as a spec gives them.
    pub transitions: IndexMap<String, IndexMap<String, IndexMap<String, f64>>>,
}

/// Per-row figures of the channel and, with actions, the environment.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct RowFiguresDto<C, E> {
    /// `channel[from][state][power]...`.
    pub channel: C,
    /// `environment[state][action]...`, with actions.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment: Option<E>,
}

/// A row with no logged transition.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, ToSchema)]
pub struct UnobservedDto {
    /// The row, as a path into the answer (`channel.r2.s2.H`, `environment.transitions.s1.go`).
    pub row: String,
    /// What its estimate is: `prior`, the prior's mean (uniform).
    pub filled_with: String,
}

/// A fit of the rate's transitions.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FitDto {
    /// The maximised log-likelihood.
    pub log_likelihood: f64,
    /// Free parameters.
    pub parameters: usize,
    /// Bayesian information criterion; smaller is better.
    pub bic: f64,
}

/// First- against second-order Markov fit of the rate in one state and power.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct OrderCheckDto {
    /// The state.
    pub state: String,
    /// The power.
    pub power: String,
    /// The transitions both fits use (those with a slot before them in their trace).
    pub transitions: u64,
    /// `P(r' | r, s, p)`.
    pub first_order: FitDto,
    /// `P(r' | r_prev, r, s, p)`.
    pub second_order: FitDto,
    /// Present when the first-order model is clearly worse (its BIC exceeds the second-order
    /// one's by more than 10): the channel has memory the SD-MC does not model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

/// The estimate.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct EstimateResponse {
    /// Posterior means, `channel[from][state][power][to]`: paste into `/v1/codesign`.
    #[schema(value_type = Object)]
    pub channel: IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
    /// With actions: the environment's transitions, posterior means.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment: Option<EstimatedEnvironmentDto>,
    /// The transitions counted in every row, by target.
    #[schema(value_type = Object)]
    pub counts: RowFiguresDto<Counts4, IndexMap<String, IndexMap<String, IndexMap<String, u64>>>>,
    /// Each entry's equal-tailed credible interval `[low, high]` at `credibility`.
    #[schema(value_type = Object)]
    pub intervals:
        RowFiguresDto<Intervals4, IndexMap<String, IndexMap<String, IndexMap<String, [f64; 2]>>>>,
    /// `rate_counts[from][to]`: the rate transitions counted, whatever the state and power
    /// (`counts.channel` summed over them): the logged rate chain, for `/v1/mati`'s
    /// `pbar_posterior`.
    pub rate_counts: IndexMap<String, IndexMap<String, u64>>,
    /// The transitions observed from each row.
    #[schema(value_type = Object)]
    pub slots: RowFiguresDto<
        IndexMap<String, IndexMap<String, IndexMap<String, u64>>>,
        IndexMap<String, IndexMap<String, u64>>,
    >,
    /// Every row with no logged transition, and what its estimate is.
    pub unobserved: Vec<UnobservedDto>,
    /// Per state and power, whether a first-order chain fits the rate.
    pub order_check: Vec<OrderCheckDto>,
    /// The prior used.
    pub prior: PriorDto,
    /// The intervals' probability.
    pub credibility: f64,
    /// Traces read.
    pub traces: usize,
    /// Slots read.
    pub logged_slots: u64,
}

fn by_names<T>(names: &Names, value: impl Fn(usize) -> T) -> IndexMap<String, T> {
    (0..names.len())
        .map(|i| (names.name(i).to_string(), value(i)))
        .collect()
}

type Nested2<T> = IndexMap<String, IndexMap<String, T>>;
type Nested3<T> = IndexMap<String, Nested2<T>>;

fn nest2<T>(a: &Names, b: &Names, value: impl Fn(usize, usize) -> T) -> Nested2<T> {
    by_names(a, |i| by_names(b, |j| value(i, j)))
}

fn nest3<T>(
    a: &Names,
    b: &Names,
    c: &Names,
    value: impl Fn(usize, usize, usize) -> T,
) -> Nested3<T> {
    by_names(a, |i| by_names(b, |j| by_names(c, |k| value(i, j, k))))
}

fn interval(e: &RowEstimate, j: usize) -> [f64; 2] {
    [e.intervals[j].0, e.intervals[j].1]
}

impl EstimateResponse {
    /// The answer for `counts` of `traces` traces with their `posterior` under `prior` at
    /// `credibility`.
    pub fn new(
        names: &LogNames,
        counts: &LinkCounts,
        traces: usize,
        (prior, credibility): (f64, f64),
        posterior: &LogPosterior,
    ) -> Self {
        let channel = &posterior.channel;
        let environment = posterior.environment.as_deref();
        let order = &posterior.order;
        let (rates, states, powers) = (&names.rates, &names.states, &names.powers);
        let shape = counts.shape;
        let row = |r: usize, s: usize, p: usize| &channel[shape.channel_row(r, s, p)];
        let mut unobserved = Vec::new();
        for r in 0..rates.len() {
            for s in 0..states.len() {
                for p in 0..powers.len() {
                    if row(r, s, p).slots == 0 {
                        unobserved.push(UnobservedDto {
                            row: format!(
                                "channel.{}.{}.{}",
                                rates.name(r),
                                states.name(s),
                                powers.name(p)
                            ),
                            filled_with: "prior".into(),
                        });
                    }
                }
            }
        }
        let mut env = None;
        if let (Some(rows), Some(actions)) = (environment, names.actions.as_ref()) {
            let na = actions.len();
            let env_row = |s: usize, a: usize| &rows[s * na + a];
            for s in 0..states.len() {
                for a in 0..na {
                    if env_row(s, a).slots == 0 {
                        unobserved.push(UnobservedDto {
                            row: format!(
                                "environment.transitions.{}.{}",
                                states.name(s),
                                actions.name(a)
                            ),
                            filled_with: "prior".into(),
                        });
                    }
                }
            }
            env = Some((
                EstimatedEnvironmentDto {
                    transitions: nest3(states, actions, states, |s, a, j| env_row(s, a).mean[j]),
                },
                nest3(states, actions, states, |s, a, j| env_row(s, a).counts[j]),
                nest3(states, actions, states, |s, a, j| {
                    interval(env_row(s, a), j)
                }),
                nest2(states, actions, |s, a| env_row(s, a).slots),
            ));
        }
        let order_check = (0..states.len())
            .flat_map(|s| (0..powers.len()).map(move |p| (s, p)))
            .zip(order)
            .map(|((s, p), c)| OrderCheckDto {
                state: states.name(s).to_string(),
                power: powers.name(p).to_string(),
                transitions: c.transitions,
                first_order: fit_dto(&c.first),
                second_order: fit_dto(&c.second),
                warning: c.first_order_worse.then(|| {
                    format!(
                        "in {} at {} the rate depends on the slot before last (second-order BIC \
                         {:.1} against first-order {:.1}): the SD-MC's first-order channel \
                         misses this memory",
                        states.name(s),
                        powers.name(p),
                        c.second.bic,
                        c.first.bic
                    )
                }),
            })
            .collect();
        let (environment, env_counts, env_intervals, env_slots) = match env {
            Some((e, c, i, n)) => (Some(e), Some(c), Some(i), Some(n)),
            None => (None, None, None, None),
        };
        let by_target = |r, s, p, value: &dyn Fn(&RowEstimate, usize) -> f64| {
            by_names(rates, |j| value(row(r, s, p), j))
        };
        Self {
            channel: nest3(rates, states, powers, |r, s, p| {
                by_target(r, s, p, &|e, j| e.mean[j])
            }),
            environment,
            counts: RowFiguresDto {
                channel: nest3(rates, states, powers, |r, s, p| {
                    by_names(rates, |j| row(r, s, p).counts[j])
                }),
                environment: env_counts,
            },
            intervals: RowFiguresDto {
                channel: nest3(rates, states, powers, |r, s, p| {
                    by_names(rates, |j| interval(row(r, s, p), j))
                }),
                environment: env_intervals,
            },
            rate_counts: nest2(rates, rates, |r, j| {
                (0..states.len())
                    .flat_map(|s| (0..powers.len()).map(move |p| (s, p)))
                    .map(|(s, p)| row(r, s, p).counts[j])
                    .sum()
            }),
            slots: RowFiguresDto {
                channel: nest3(rates, states, powers, |r, s, p| row(r, s, p).slots),
                environment: env_slots,
            },
            unobserved,
            order_check,
            prior: PriorDto { dirichlet: prior },
            credibility,
            traces,
            logged_slots: counts.slots,
        }
    }
}

fn fit_dto(f: &crate::channel::Fit) -> FitDto {
    FitDto {
        log_likelihood: f.log_likelihood,
        parameters: f.parameters,
        bic: f.bic,
    }
}
