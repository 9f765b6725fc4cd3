//! `POST /v1/simulate` and `POST /v1/simulate/mati`: Monte Carlo validation of the loop.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::policy::PolicyDto;
use super::spec::{EnvironmentDto, GrowthDto, PlantDto, PowerDto, RateDto, spec_from_parts};
use super::tables::{Table3, Table4, distribution, named};
use crate::model::{Names, Plant, SizeLimits, ValidationError};
use crate::sim::{
    MatiSearch, RateLaw, RunSetup, SearchStatus, SimLimits, SimReport, Simulation, SimulationInput,
};

/// A rate law without a channel.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RateLawDto {
    /// `iid[rate]`: each rate drawn afresh with this probability (the paper's Fig. 3).
    pub iid: IndexMap<String, f64>,
}

/// Declares a simulation request body: the fields `/v1/simulate` and `/v1/simulate/mati` share,
/// followed by the endpoint's own, with `to_simulation`. Written out rather than
/// `#[serde(flatten)]`, which cannot deny unknown fields.
macro_rules! simulation_request {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$fmeta:meta])* pub $field:ident : $ty:ty,)*
        }
    ) => {
        #[derive(Debug, Clone, Deserialize, ToSchema)]
        #[serde(deny_unknown_fields)]
        $(#[$meta])*
        pub struct $name {
            /// The plant.
            pub plant: PlantDto,
            /// Initial state (default all ones).
            #[serde(default)]
            pub x0: Option<Vec<f64>>,
            /// Initial estimate (default zeros).
            #[serde(default)]
            pub xhat0: Option<Vec<f64>>,
            /// Initial quantizer half-size; must contain `x0` (default `||x0 - xhat0||_inf`).
            #[serde(default)]
            #[schema(exclusive_minimum = 0)]
            pub xi0: Option<f64>,
            /// Simulated time per run in seconds.
            #[schema(exclusive_minimum = 0)]
            pub horizon_s: f64,
            /// Number of runs (default 1000).
            #[serde(default)]
            #[schema(minimum = 1, maximum = 1000000)]
            pub runs: Option<usize>,
            /// Seed of the random streams, in `[0, 2^53)` (default 0); the same seed gives the
            /// same output.
            #[serde(default)]
            #[schema(maximum = 9_007_199_254_740_991u64)]
            pub seed: Option<u64>,
            /// Envelope points, evenly spread over the horizon (default 101, at most 10000).
            #[serde(default)]
            #[schema(minimum = 2, maximum = 10000)]
            pub samples: Option<usize>,
            /// Rates with their `bits` (and `lambda`, `cost`).
            #[schema(min_items = 1)]
            pub rates: Vec<RateDto>,
            /// Powers (with `policy`).
            #[serde(default)]
            pub powers: Option<Vec<PowerDto>>,
            /// Environment (with `policy`).
            #[serde(default)]
            pub environment: Option<EnvironmentDto>,
            /// Channel `channel[from][state][power][to]` (with `policy`).
            #[serde(default)]
            pub channel: Option<IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>>,
            /// Extra communication cost, as in the spec.
            #[serde(default)]
            pub comm_cost: Option<IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
            /// A policy, e.g. the `policy` of a `/v1/codesign` response.
            #[serde(default)]
            pub policy: Option<PolicyDto>,
            /// An i.i.d. rate law instead of a channel and policy.
            #[serde(default)]
            pub rate_law: Option<RateLawDto>,
            /// Initial rate (default the first).
            #[serde(default)]
            pub initial_rate: Option<String>,
            /// Initial environment state (default the first).
            #[serde(default)]
            pub initial_state: Option<String>,
            /// A run diverges when `||x||_inf` exceeds this times `||x0||_inf` (default 1e6).
            #[serde(default)]
            #[schema(exclusive_minimum = 0)]
            pub divergence_factor: Option<f64>,
            /// Assumption 1 constant `zeta`, for Theorem 1's sufficient MATI (with `lambda_bar`).
            #[serde(default)]
            #[schema(exclusive_minimum = 0)]
            pub zeta: Option<f64>,
            /// Contraction level, for Theorem 1's sufficient MATI (with `zeta`).
            #[serde(default)]
            #[schema(exclusive_minimum = 0, exclusive_maximum = 1)]
            pub lambda_bar: Option<f64>,
            /// How the quantizer's box grows between transmissions (default `norm`, at
            /// `||A||_inf`); `log_norm` grows it at `mu_inf(A)`, as the certificates with the same
            /// `growth` assume.
            #[serde(default)]
            pub growth: Option<GrowthDto>,
            $($(#[$fmeta])* pub $field: $ty,)*
        }

        impl $name {
            /// Resolves the names and checks the fields both endpoints share, within the
            /// service's caps.
            pub fn to_simulation(
                &self,
                limits: &SizeLimits,
                sim_limits: SimLimits,
            ) -> Result<Simulation, ValidationError> {
                simulation(
                    SimulationFields {
                        plant: &self.plant,
                        x0: &self.x0,
                        xhat0: &self.xhat0,
                        xi0: self.xi0,
                        horizon_s: self.horizon_s,
                        runs: self.runs,
                        seed: self.seed,
                        samples: self.samples,
                        rates: &self.rates,
                        powers: &self.powers,
                        environment: &self.environment,
                        channel: &self.channel,
                        comm_cost: &self.comm_cost,
                        policy: &self.policy,
                        rate_law: &self.rate_law,
                        initial_rate: &self.initial_rate,
                        initial_state: &self.initial_state,
                        divergence_factor: self.divergence_factor,
                        zeta: self.zeta,
                        lambda_bar: self.lambda_bar,
                        growth: self.growth,
                    },
                    limits,
                    sim_limits,
                )
            }
        }
    };
}

simulation_request! {
    /// A simulation of the loop at one transmission interval. Give `policy` (with `powers`,
    /// `environment` and `channel`) or `rate_law`.
    #[schema(examples(crate::api::examples::simulate))]
    pub struct SimulateRequest {
        /// Transmission interval `T` in seconds.
        #[schema(exclusive_minimum = 0)]
        pub interval_s: f64,
        /// What the simulation must show; when it does not, a 422 `requirement-not-met` with
        /// the answer inside.
        #[serde(default)]
        pub require: Option<super::require::SimulateRequireDto>,
    }
}

simulation_request! {
    /// A search for the empirical (necessary) MATI: simulations at intervals bisected within
    /// `[lo_s, hi_s]`. Give `policy` (with `powers`, `environment` and `channel`) or `rate_law`.
    #[schema(examples(crate::api::examples::simulate_mati))]
    pub struct SimulateMatiRequest {
        /// Smallest interval to probe, seconds.
        #[schema(exclusive_minimum = 0)]
        pub lo_s: f64,
        /// Largest interval to probe, seconds.
        #[schema(exclusive_minimum = 0)]
        pub hi_s: f64,
        /// Largest share of diverged runs still counted as stable, in `[0, 1)` (default 0).
        #[serde(default)]
        #[schema(minimum = 0, exclusive_maximum = 1)]
        pub tolerance: Option<f64>,
        /// Bisection probes, in `[2, 40]` (default 12).
        #[serde(default)]
        #[schema(minimum = 2, maximum = 40)]
        pub probes: Option<usize>,
        /// What the search must find; when it does not, a 422 `requirement-not-met` with the
        /// answer inside.
        #[serde(default)]
        pub require: Option<super::require::SimulateMatiRequireDto>,
    }
}

simulation_request! {
    /// The empirical MATI search at every value of one parameter (the paper's Fig. 4): a
    /// `/v1/simulate/mati` request and the `sweep` to run on it.
    #[schema(examples(crate::api::examples::simulate_mati_sweep))]
    pub struct SimulateMatiSweepRequest {
        /// Smallest interval to probe, seconds.
        #[schema(exclusive_minimum = 0)]
        pub lo_s: f64,
        /// Largest interval to probe, seconds.
        #[schema(exclusive_minimum = 0)]
        pub hi_s: f64,
        /// Largest share of diverged runs still counted as stable, in `[0, 1)` (default 0).
        #[serde(default)]
        #[schema(minimum = 0, exclusive_maximum = 1)]
        pub tolerance: Option<f64>,
        /// Bisection probes per point, in `[2, 40]` (default 12).
        #[serde(default)]
        #[schema(minimum = 2, maximum = 40)]
        pub probes: Option<usize>,
        /// The parameter and its values.
        pub sweep: super::sweep::SweepAxisDto,
    }
}

/// The shared fields of a simulation request, borrowed.
struct SimulationFields<'a> {
    plant: &'a PlantDto,
    x0: &'a Option<Vec<f64>>,
    xhat0: &'a Option<Vec<f64>>,
    xi0: Option<f64>,
    horizon_s: f64,
    runs: Option<usize>,
    seed: Option<u64>,
    samples: Option<usize>,
    rates: &'a [RateDto],
    powers: &'a Option<Vec<PowerDto>>,
    environment: &'a Option<EnvironmentDto>,
    channel: &'a Option<Table4>,
    comm_cost: &'a Option<Table3>,
    policy: &'a Option<PolicyDto>,
    rate_law: &'a Option<RateLawDto>,
    initial_rate: &'a Option<String>,
    initial_state: &'a Option<String>,
    divergence_factor: Option<f64>,
    zeta: Option<f64>,
    lambda_bar: Option<f64>,
    growth: Option<GrowthDto>,
}

/// Parses the shared fields into the core's [`Simulation`]: names resolved, the spec and policy
/// checked.
fn simulation(
    f: SimulationFields<'_>,
    limits: &SizeLimits,
    sim_limits: SimLimits,
) -> Result<Simulation, ValidationError> {
    let plant = Plant::parse(&f.plant.a, &f.plant.b, &f.plant.k)?;
    limits.check(f.rates.len(), 1, 1, 1)?;
    let rate_names = Names::parse("rates", f.rates.iter().map(|r| r.name.clone()).collect())?;
    RateDto::parse_all(f.rates)?;
    let (law, state_names) = match (f.policy, f.rate_law) {
        (Some(_), Some(_)) => {
            return Err(ValidationError::new(
                "rate_law",
                "give policy or rate_law, not both",
            ));
        }
        (None, None) => {
            return Err(ValidationError::new(
                "policy",
                "give policy (with powers, environment and channel) or rate_law",
            ));
        }
        (None, Some(law)) => {
            let probs = distribution("rate_law.iid", Some(&law.iid), &rate_names, "rate")?;
            (RateLaw::Iid(probs.to_dense()), None)
        }
        (Some(policy), None) => {
            let missing = |field: &str| ValidationError::new(field, "is required with policy");
            let powers = f.powers.as_ref().ok_or_else(|| missing("powers"))?;
            let env = f
                .environment
                .as_ref()
                .ok_or_else(|| missing("environment"))?;
            let channel = f.channel.as_ref().ok_or_else(|| missing("channel"))?;
            let spec =
                spec_from_parts(limits, f.rates, powers, env, channel, f.comm_cost.as_ref())?;
            let policy = policy.to_policy(&spec)?;
            let states = spec.environment().states().clone();
            (
                RateLaw::Channel {
                    spec: Box::new(spec),
                    policy: Box::new(policy),
                },
                Some(states),
            )
        }
    };
    let initial_rate = match f.initial_rate {
        None => 0,
        Some(name) => rate_names.index_of(name).ok_or_else(|| {
            ValidationError::new("initial_rate", format!("unknown rate {name:?}"))
        })?,
    };
    let initial_state = match (f.initial_state, &state_names) {
        (None, _) => 0,
        (Some(name), Some(states)) => states.index_of(name).ok_or_else(|| {
            ValidationError::new("initial_state", format!("unknown state {name:?}"))
        })?,
        (Some(_), None) => {
            return Err(ValidationError::new(
                "initial_state",
                "needs an environment (policy mode)",
            ));
        }
    };
    let theorem1 = match (f.zeta, f.lambda_bar) {
        (Some(zeta), Some(lb)) => Some((zeta, lb)),
        (None, None) => None,
        (Some(_), None) => return Err(ValidationError::new("lambda_bar", "is required with zeta")),
        (None, Some(_)) => return Err(ValidationError::new("zeta", "is required with lambda_bar")),
    };
    Simulation::new(SimulationInput {
        plant,
        rate_names,
        state_names,
        x0: f.x0.clone(),
        xhat0: f.xhat0.clone(),
        xi0: f.xi0,
        horizon_s: f.horizon_s,
        runs: f.runs,
        seed: f.seed.unwrap_or(0),
        samples: f.samples,
        bits: f.rates.iter().map(|r| r.bits.unwrap_or(0)).collect(),
        lambdas: f.rates.iter().map(|r| r.lambda).collect(),
        law,
        initial_rate,
        initial_state,
        divergence_factor: f.divergence_factor,
        growth: f.growth.unwrap_or_default().into(),
        theorem1,
        limits: sim_limits,
    })
}

impl SimulateResponse {
    /// The answer for `report` of `setup`, a run of `sim`.
    pub fn new(sim: &Simulation, setup: &RunSetup, report: &SimReport) -> Self {
        let finite = |v: f64| v.is_finite().then_some(v);
        let e = &report.envelope;
        let (rates, states) = (sim.rate_names(), sim.state_names());
        let empirical = EmpiricalDto {
            rate_frequency: named(rates, report.rate_frequency.iter().map(|e| e.mean)),
            state_frequency: states
                .map(|s| named(s, report.state_frequency.iter().map(|e| e.mean))),
            average_cost: states.map(|_| report.average_cost.mean),
            standard_error: StandardErrorDto {
                rate_frequency: named(
                    rates,
                    report.rate_frequency.iter().map(|e| e.standard_error),
                ),
                state_frequency: states
                    .map(|s| named(s, report.state_frequency.iter().map(|e| e.standard_error))),
                average_cost: states.map(|_| report.average_cost.standard_error),
            },
        };
        let (predicted, prediction_problem) = match sim.prediction() {
            None => (None, None),
            Some(Ok(p)) => (
                Some(PredictedDto {
                    rate_frequency: named(rates, p.rate_frequency.iter().copied()),
                    state_frequency: states
                        .map(|s| named(s, p.state_frequency.iter().copied()))
                        .unwrap_or_default(),
                    average_cost: p.average_cost,
                }),
                None,
            ),
            Some(Err(e)) => (None, Some(e.to_string())),
        };
        SimulateResponse {
            interval_s: setup.interval_s,
            time_s: setup.sample_times(),
            envelope: EnvelopeDto {
                max: e.max.iter().map(|v| finite(*v)).collect(),
                min: e.min.iter().map(|v| finite(*v)).collect(),
                components: e
                    .component_max
                    .iter()
                    .zip(&e.component_min)
                    .map(|(hi, lo)| ComponentEnvelopeDto {
                        max: hi.iter().map(|v| finite(*v)).collect(),
                        min: lo.iter().map(|v| finite(*v)).collect(),
                    })
                    .collect(),
            },
            runs: report.runs,
            diverged_runs: report.diverged_runs,
            final_norm: report
                .final_norm_summary()
                .map(|(min, median, max)| FinalNormDto { min, median, max }),
            box_contained_state: report.contained,
            empirical,
            predicted,
            prediction_problem,
            l: sim.l(),
            sufficient_mati_s: sim.sufficient_mati_s(),
            box_exponent: BoxExponentDto {
                growth: sim.growth().into(),
                growth_rate: sim.growth_rate(),
                empirical: report.box_exponent.mean,
                standard_error: report.box_exponent.standard_error,
                predicted: sim.predicted_box_exponent(setup),
            },
            cancelled: report.cancelled,
        }
    }
}

/// The box's Lyapunov exponent per transmission, `lim (1/K) ln(xi_K / xi_0)`: negative when the
/// box, and with it the estimation error, shrinks to 0 almost surely.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BoxExponentDto {
    /// How the box grew.
    pub growth: GrowthDto,
    /// `L_b`, per second.
    pub growth_rate: f64,
    /// The mean over runs of `ln(xi_K / xi_0) / K`.
    pub empirical: f64,
    /// Its standard error.
    pub standard_error: f64,
    /// What the chain predicts over the runs' horizon from the initial rate and state:
    /// `L_b T - (ln 2 / K) sum_k E[bits(R_k)]`, which tends to `L_b T - ln 2 sum_r pi(r) bits(r)`
    /// (absent where the policy's long run is not unique).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted: Option<f64>,
}

/// Envelope of one state component.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComponentEnvelopeDto {
    /// Largest `x_i` over the runs at each sample (null once every run has diverged).
    pub max: Vec<Option<f64>>,
    /// Smallest `x_i`.
    pub min: Vec<Option<f64>>,
}

/// Max and min over the runs at each sample time; diverged runs drop out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EnvelopeDto {
    /// Largest `||x||_inf`.
    pub max: Vec<Option<f64>>,
    /// Smallest `||x||_inf`.
    pub min: Vec<Option<f64>>,
    /// Per state component.
    pub components: Vec<ComponentEnvelopeDto>,
}

/// `||x||_inf` at the end of the runs that did not diverge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FinalNormDto {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
}

/// Standard errors of the empirical values (standard deviation over runs / sqrt(runs)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StandardErrorDto {
    /// Of each rate frequency.
    pub rate_frequency: IndexMap<String, f64>,
    /// Of each state frequency (policy mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_frequency: Option<IndexMap<String, f64>>,
    /// Of the average cost (policy mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub average_cost: Option<f64>,
}

/// What the runs did, per transmission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EmpiricalDto {
    /// Share of transmissions at each rate.
    pub rate_frequency: IndexMap<String, f64>,
    /// Share of transmissions in each environment state (policy mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_frequency: Option<IndexMap<String, f64>>,
    /// Average cost per transmission (policy mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub average_cost: Option<f64>,
    /// Standard errors.
    pub standard_error: StandardErrorDto,
}

/// The stationary values the evaluation engine predicts for the policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PredictedDto {
    /// Stationary probability of each rate.
    pub rate_frequency: IndexMap<String, f64>,
    /// Stationary probability of each environment state.
    pub state_frequency: IndexMap<String, f64>,
    /// Long-run average cost per transmission.
    pub average_cost: f64,
}

/// The simulation's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulateResponse {
    /// The transmission interval simulated.
    pub interval_s: f64,
    /// Sample times, seconds.
    pub time_s: Vec<f64>,
    /// Envelopes of `x` over the runs.
    pub envelope: EnvelopeDto,
    /// Runs simulated.
    pub runs: usize,
    /// Runs whose `||x||_inf` exceeded `divergence_factor ||x0||_inf` or stopped being finite.
    pub diverged_runs: usize,
    /// Final `||x||_inf` of the runs that did not diverge (absent when all did).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_norm: Option<FinalNormDto>,
    /// Whether the quantizer box held `x` at every transmission of every run.
    pub box_contained_state: bool,
    /// What the runs did.
    pub empirical: EmpiricalDto,
    /// What the evaluation engine predicts (policy mode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted: Option<PredictedDto>,
    /// Why there is no prediction in policy mode: the policy has no single long-run behaviour.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction_problem: Option<String>,
    /// `||A||_inf`, the `L` of Assumption 1 for this plant.
    #[serde(rename = "L")]
    pub l: f64,
    /// Sufficient MATI of Theorem 1 (with `zeta`, `lambda_bar`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sufficient_mati_s: Option<f64>,
    /// The box's Lyapunov exponent per transmission, measured and predicted.
    pub box_exponent: BoxExponentDto,
    /// Whether the client went away before all runs were done.
    pub cancelled: bool,
}

/// How an empirical MATI search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SearchStatusDto {
    /// The MATI lies between a stable and an unstable probe (`bracket_s`).
    Bracketed,
    /// Even `hi_s` was stable.
    StableAtHi,
    /// Even `lo_s` was not stable.
    UnstableAtLo,
    /// The client went away before the search finished; the probes so far are reported.
    Cancelled,
}

impl From<SearchStatus> for SearchStatusDto {
    fn from(s: SearchStatus) -> Self {
        match s {
            SearchStatus::Bracketed => SearchStatusDto::Bracketed,
            SearchStatus::StableAtHi => SearchStatusDto::StableAtHi,
            SearchStatus::UnstableAtLo => SearchStatusDto::UnstableAtLo,
            SearchStatus::Cancelled => SearchStatusDto::Cancelled,
        }
    }
}

impl SimulateMatiResponse {
    /// The answer for `search`, a search of `sim`.
    pub fn new(sim: &Simulation, search: &MatiSearch) -> Self {
        Self {
            status: search.status.into(),
            empirical_mati_s: search.stable,
            bracket_s: [search.stable, search.unstable],
            probes: search
                .probes
                .iter()
                .map(|(interval_s, diverged_fraction)| ProbeDto {
                    interval_s: *interval_s,
                    diverged_fraction: *diverged_fraction,
                })
                .collect(),
            sufficient_mati_s: sim.sufficient_mati_s(),
            ratio_to_sufficient: sim.ratio_to_sufficient(search.stable),
            l: sim.l(),
        }
    }
}

/// One bisection probe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProbeDto {
    /// Interval probed, seconds.
    pub interval_s: f64,
    /// Share of runs that diverged.
    pub diverged_fraction: f64,
}

/// The empirical (necessary) MATI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulateMatiResponse {
    /// How the search ended.
    pub status: SearchStatusDto,
    /// Largest probed interval at which at most `tolerance` of the runs diverged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub empirical_mati_s: Option<f64>,
    /// The last bracket `[stable, unstable]` (`null` where no probe is known).
    pub bracket_s: [Option<f64>; 2],
    /// Every probe, in order.
    pub probes: Vec<ProbeDto>,
    /// Sufficient MATI of Theorem 1 (with `zeta`, `lambda_bar`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sufficient_mati_s: Option<f64>,
    /// `empirical_mati_s / sufficient_mati_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_sufficient: Option<f64>,
    /// `||A||_inf`.
    #[serde(rename = "L")]
    pub l: f64,
}
