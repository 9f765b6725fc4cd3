//! `POST /v1/simulate` and `POST /v1/simulate/mati`: Monte Carlo validation of the loop.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::policy::PolicyDto;
use super::spec::{EnvironmentDto, PowerDto, RateDto, spec_from_parts};
use super::tables::{distribution, named};
use crate::analysis::{check_lambda_bar, evaluate, mati};
use crate::model::{Names, SizeLimits, ValidationError, positive};
use crate::sim::{Plant, RateLaw, RunSetup, SimReport};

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

/// A rate law without a channel.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RateLawDto {
    /// `iid[rate]`: each rate drawn afresh with this probability (the paper's Fig. 3).
    pub iid: IndexMap<String, f64>,
}

/// A simulation of the loop. For `/v1/simulate` give `interval_s`; for `/v1/simulate/mati` give
/// `lo_s` and `hi_s` instead. Give `policy` (with `powers`, `environment` and `channel`) or
/// `rate_law`.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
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
    pub xi0: Option<f64>,
    /// Transmission interval `T` in seconds (`/v1/simulate`).
    #[serde(default)]
    pub interval_s: Option<f64>,
    /// Simulated time per run in seconds.
    pub horizon_s: f64,
    /// Number of runs (default 1000).
    #[serde(default)]
    pub runs: Option<usize>,
    /// Seed of the random streams (default 0); the same seed gives the same output.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Envelope points, evenly spread over the horizon (default 101).
    #[serde(default)]
    pub samples: Option<usize>,
    /// Rates with their `bits` (and `lambda`, `cost`).
    pub rates: Vec<RateDto>,
    /// Powers (with `policy`).
    #[serde(default)]
    pub powers: Option<Vec<PowerDto>>,
    /// Environment (with `policy`).
    #[serde(default)]
    pub environment: Option<EnvironmentDto>,
    /// Channel `channel[from][state][power][to]` (with `policy`).
    #[serde(default)]
    pub channel:
        Option<IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>>,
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
    pub divergence_factor: Option<f64>,
    /// Assumption 1 constant `zeta`, for the sufficient MATI (with `lambda_bar`).
    #[serde(default)]
    pub zeta: Option<f64>,
    /// Contraction level, for the sufficient MATI (with `zeta`).
    #[serde(default)]
    pub lambda_bar: Option<f64>,
    /// Smallest interval to probe, seconds (`/v1/simulate/mati`).
    #[serde(default)]
    pub lo_s: Option<f64>,
    /// Largest interval to probe, seconds (`/v1/simulate/mati`).
    #[serde(default)]
    pub hi_s: Option<f64>,
    /// Largest share of diverged runs still counted as stable (default 0) (`/v1/simulate/mati`).
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Bisection probes (default 12, at most 40) (`/v1/simulate/mati`).
    #[serde(default)]
    pub probes: Option<usize>,
}

/// A validated simulation, before the interval is fixed.
pub struct SimulationInput {
    plant: Plant,
    x0: Vec<f64>,
    xhat0: Vec<f64>,
    xi0: f64,
    horizon_s: f64,
    /// Number of runs.
    pub runs: usize,
    /// Seed.
    pub seed: u64,
    samples: usize,
    bits: Vec<u32>,
    law: RateLaw,
    initial_rate: usize,
    initial_state: usize,
    divergence_factor: f64,
    rate_names: Names,
    state_names: Option<Names>,
    predicted: Option<PredictedDto>,
    sufficient_mati_s: Option<f64>,
    max_steps: u64,
}

/// Defaults and caps.
const DEFAULT_RUNS: usize = 1000;
const DEFAULT_SAMPLES: usize = 101;
const MAX_SAMPLES: usize = 10_000;

impl SimulateRequest {
    /// Validates the fields both endpoints share; `max_steps` caps `runs x steps`.
    pub fn to_input(
        &self,
        limits: &SizeLimits,
        max_steps: u64,
    ) -> Result<SimulationInput, ValidationError> {
        let plant = Plant::parse(&self.plant.a, &self.plant.b, &self.plant.k)?;
        let n = plant.dim();
        let vector = |field: &str,
                      v: &Option<Vec<f64>>,
                      default: f64|
         -> Result<Vec<f64>, ValidationError> {
            match v {
                None => Ok(vec![default; n]),
                Some(v) if v.len() != n => Err(ValidationError::new(
                    field,
                    format!("must have {n} entries, got {}", v.len()),
                )),
                Some(v) => match v.iter().find(|x| !x.is_finite()) {
                    Some(x) => Err(ValidationError::new(field, format!("{x} is not finite"))),
                    None => Ok(v.clone()),
                },
            }
        };
        let x0 = vector("x0", &self.x0, 1.0)?;
        let xhat0 = vector("xhat0", &self.xhat0, 0.0)?;
        let gap = x0
            .iter()
            .zip(&xhat0)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let xi0 = match self.xi0 {
            None => gap.max(f64::MIN_POSITIVE),
            Some(xi) if !(xi.is_finite() && xi >= gap && xi > 0.0) => {
                return Err(ValidationError::new(
                    "xi0",
                    format!(
                        "must be finite, positive and at least ||x0 - xhat0||_inf = {gap} so that the box contains x0, got {xi}"
                    ),
                ));
            }
            Some(xi) => xi,
        };
        positive("horizon_s", self.horizon_s)?;
        let runs = self.runs.unwrap_or(DEFAULT_RUNS);
        if runs == 0 {
            return Err(ValidationError::new("runs", "must be at least 1"));
        }
        let samples = self.samples.unwrap_or(DEFAULT_SAMPLES);
        if !(2..=MAX_SAMPLES).contains(&samples) {
            return Err(ValidationError::new(
                "samples",
                format!("must lie in [2, {MAX_SAMPLES}], got {samples}"),
            ));
        }
        let divergence_factor = self.divergence_factor.unwrap_or(1e6);
        positive("divergence_factor", divergence_factor)?;

        limits.check(self.rates.len(), 1, 1, 1)?;
        let rate_names =
            Names::parse("rates", self.rates.iter().map(|r| r.name.clone()).collect())?;
        for (i, r) in self.rates.iter().enumerate() {
            crate::model::Rate::parse(&format!("rates[{i}]"), r.lambda, r.bits, r.cost)?;
        }
        let bits = self.rates.iter().map(|r| r.bits).collect();
        let (law, state_names, predicted) = match (&self.policy, &self.rate_law) {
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
                (RateLaw::Iid(probs.probs().to_vec()), None, None)
            }
            (Some(policy), None) => {
                let missing = |f: &str| ValidationError::new(f, "is required with policy");
                let powers = self.powers.as_ref().ok_or_else(|| missing("powers"))?;
                let env = self
                    .environment
                    .as_ref()
                    .ok_or_else(|| missing("environment"))?;
                let channel = self.channel.as_ref().ok_or_else(|| missing("channel"))?;
                let spec = spec_from_parts(
                    limits,
                    &self.rates,
                    powers,
                    env,
                    channel,
                    self.comm_cost.as_ref(),
                )?;
                let policy = policy.to_policy(&spec)?;
                let predicted = evaluate(&spec, &policy).ok().map(|e| {
                    let (m, ns) = (spec.n_rates(), spec.n_states());
                    PredictedDto {
                        rate_frequency: named(
                            spec.rate_names(),
                            (0..m).map(|r| e.stationary[r * ns..(r + 1) * ns].iter().sum()),
                        ),
                        state_frequency: named(
                            spec.environment().states(),
                            (0..ns).map(|s| (0..m).map(|r| e.stationary[r * ns + s]).sum()),
                        ),
                        average_cost: e.communication_cost + e.control_cost,
                    }
                });
                let states = spec.environment().states().clone();
                (
                    RateLaw::Channel {
                        spec: Box::new(spec),
                        policy: Box::new(policy),
                    },
                    Some(states),
                    predicted,
                )
            }
        };
        let initial_rate = match &self.initial_rate {
            None => 0,
            Some(name) => rate_names.index_of(name).ok_or_else(|| {
                ValidationError::new("initial_rate", format!("unknown rate {name:?}"))
            })?,
        };
        let initial_state = match (&self.initial_state, &state_names) {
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
        let sufficient_mati_s = match (self.zeta, self.lambda_bar) {
            (Some(zeta), Some(lb)) => {
                positive("zeta", zeta)?;
                check_lambda_bar("lambda_bar", lb)?;
                let l = plant.a_inf_norm();
                (l > 0.0).then(|| mati(lb, l, zeta))
            }
            (None, None) => None,
            (Some(_), None) => {
                return Err(ValidationError::new("lambda_bar", "is required with zeta"));
            }
            (None, Some(_)) => {
                return Err(ValidationError::new("zeta", "is required with lambda_bar"));
            }
        };
        Ok(SimulationInput {
            plant,
            x0,
            xhat0,
            xi0,
            horizon_s: self.horizon_s,
            runs,
            seed: self.seed.unwrap_or(0),
            samples,
            bits,
            law,
            initial_rate,
            initial_state,
            divergence_factor,
            rate_names,
            state_names,
            predicted,
            sufficient_mati_s,
            max_steps,
        })
    }
}

impl SimulationInput {
    /// The setup of runs at transmission interval `interval_s`, checked against the step cap.
    pub fn setup(&self, field: &str, interval_s: f64) -> Result<RunSetup, ValidationError> {
        positive(field, interval_s)?;
        let steps = (self.horizon_s / interval_s).round().max(1.0);
        let total = steps * self.runs as f64;
        if total > self.max_steps as f64 {
            return Err(ValidationError::new(
                field,
                format!(
                    "runs x steps = {} x {steps} exceeds this service's limit of {} simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs",
                    self.runs, self.max_steps
                ),
            ));
        }
        let steps = steps as usize;
        let mut sample_steps: Vec<usize> = (0..self.samples)
            .map(|i| ((i as f64) * steps as f64 / (self.samples - 1) as f64).round() as usize)
            .collect();
        sample_steps.dedup();
        let x0_norm = self.x0.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        Ok(RunSetup {
            n: self.plant.dim(),
            phi: self.plant.transition(interval_s),
            growth: (self.plant.a_inf_norm() * interval_s).exp(),
            bits: self.bits.clone(),
            law: self.law.clone(),
            x0: self.x0.clone(),
            xhat0: self.xhat0.clone(),
            xi0: self.xi0,
            steps,
            sample_steps,
            divergence_threshold: self.divergence_factor * x0_norm.max(f64::MIN_POSITIVE),
            initial_rate: self.initial_rate,
            initial_state: self.initial_state,
        })
    }

    /// `||A||_inf`.
    pub fn l(&self) -> f64 {
        self.plant.a_inf_norm()
    }

    /// The sufficient MATI of Theorem 1, when `zeta` and `lambda_bar` were given.
    pub fn sufficient_mati_s(&self) -> Option<f64> {
        self.sufficient_mati_s
    }

    /// The simulate response for `report` of `setup` at `interval_s`.
    pub fn response(
        &self,
        setup: &RunSetup,
        interval_s: f64,
        report: &SimReport,
    ) -> SimulateResponse {
        let finite = |v: f64| v.is_finite().then_some(v);
        let e = &report.envelope;
        let norms = &report.final_norms;
        let empirical = EmpiricalDto {
            rate_frequency: named(
                &self.rate_names,
                report.rate_frequency.iter().map(|e| e.mean),
            ),
            state_frequency: self
                .state_names
                .as_ref()
                .map(|s| named(s, report.state_frequency.iter().map(|e| e.mean))),
            average_cost: self.state_names.as_ref().map(|_| report.average_cost.mean),
            standard_error: StandardErrorDto {
                rate_frequency: named(
                    &self.rate_names,
                    report.rate_frequency.iter().map(|e| e.standard_error),
                ),
                state_frequency: self
                    .state_names
                    .as_ref()
                    .map(|s| named(s, report.state_frequency.iter().map(|e| e.standard_error))),
                average_cost: self
                    .state_names
                    .as_ref()
                    .map(|_| report.average_cost.standard_error),
            },
        };
        SimulateResponse {
            interval_s,
            time_s: setup
                .sample_steps
                .iter()
                .map(|k| *k as f64 * interval_s)
                .collect(),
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
            final_norm: (!norms.is_empty()).then(|| FinalNormDto {
                min: norms[0],
                median: norms[norms.len() / 2],
                max: norms[norms.len() - 1],
            }),
            box_contained_state: report.contained,
            empirical,
            predicted: self.predicted.clone(),
            l: self.l(),
            sufficient_mati_s: self.sufficient_mati_s,
            cancelled: report.cancelled,
        }
    }
}

/// Envelope of one state component.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ComponentEnvelopeDto {
    /// Largest `x_i` over the runs at each sample (null once every run has diverged).
    pub max: Vec<Option<f64>>,
    /// Smallest `x_i`.
    pub min: Vec<Option<f64>>,
}

/// Max and min over the runs at each sample time; diverged runs drop out.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct EnvelopeDto {
    /// Largest `||x||_inf`.
    pub max: Vec<Option<f64>>,
    /// Smallest `||x||_inf`.
    pub min: Vec<Option<f64>>,
    /// Per state component.
    pub components: Vec<ComponentEnvelopeDto>,
}

/// `||x||_inf` at the end of the runs that did not diverge.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FinalNormDto {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
}

/// Standard errors of the empirical values (standard deviation over runs / sqrt(runs)).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PredictedDto {
    /// Stationary probability of each rate.
    pub rate_frequency: IndexMap<String, f64>,
    /// Stationary probability of each environment state.
    pub state_frequency: IndexMap<String, f64>,
    /// Long-run average cost per transmission.
    pub average_cost: f64,
}

/// The simulation's summary.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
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
    /// `||A||_inf`, the `L` of Assumption 1 for this plant.
    #[serde(rename = "L")]
    pub l: f64,
    /// Sufficient MATI of Theorem 1 (with `zeta`, `lambda_bar`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sufficient_mati_s: Option<f64>,
    /// Whether the client went away before all runs were done.
    pub cancelled: bool,
}

/// One bisection probe.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ProbeDto {
    /// Interval probed, seconds.
    pub interval_s: f64,
    /// Share of runs that diverged.
    pub diverged_fraction: f64,
}

/// The empirical (necessary) MATI.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SimulateMatiResponse {
    /// `bracketed`, `stable_at_hi` (even `hi_s` is stable) or `unstable_at_lo` (even `lo_s` is not).
    pub status: String,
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

/// Checks the `/v1/simulate/mati` fields: `(lo, hi, tolerance, probes)`.
pub fn mati_search(req: &SimulateRequest) -> Result<(f64, f64, f64, usize), ValidationError> {
    if req.interval_s.is_some() {
        return Err(ValidationError::new(
            "interval_s",
            "is not used here: give lo_s and hi_s",
        ));
    }
    let lo = req
        .lo_s
        .ok_or_else(|| ValidationError::new("lo_s", "is required"))?;
    let hi = req
        .hi_s
        .ok_or_else(|| ValidationError::new("hi_s", "is required"))?;
    positive("lo_s", lo)?;
    if !(hi.is_finite() && hi > lo) {
        return Err(ValidationError::new(
            "hi_s",
            format!("must be finite and above lo_s = {lo}, got {hi}"),
        ));
    }
    let tolerance = req.tolerance.unwrap_or(0.0);
    if !(0.0..1.0).contains(&tolerance) {
        return Err(ValidationError::new(
            "tolerance",
            format!("must lie in [0, 1), got {tolerance}"),
        ));
    }
    let probes = req.probes.unwrap_or(12);
    if !(2..=40).contains(&probes) {
        return Err(ValidationError::new(
            "probes",
            format!("must lie in [2, 40], got {probes}"),
        ));
    }
    Ok((lo, hi, tolerance, probes))
}

/// Checks that `/v1/simulate` has its interval and none of the search fields.
pub fn simulate_interval(req: &SimulateRequest) -> Result<f64, ValidationError> {
    for (given, field) in [
        (req.lo_s.is_some(), "lo_s"),
        (req.hi_s.is_some(), "hi_s"),
        (req.tolerance.is_some(), "tolerance"),
        (req.probes.is_some(), "probes"),
    ] {
        if given {
            return Err(ValidationError::new(field, "belongs to /v1/simulate/mati"));
        }
    }
    req.interval_s
        .ok_or_else(|| ValidationError::new("interval_s", "is required"))
}
