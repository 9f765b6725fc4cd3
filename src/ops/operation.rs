//! The operations table: every operation the service answers, its name (the CLI command and
//! the job kind), its route, and how its request is read and answered. The HTTP routes, the
//! job worker and the CLI all go through [`Request::parse`] and [`Request::answer`].

use std::time::Duration;

use serde_json::Value;

use super::{Answer, run};
use crate::api::codesign::CodesignRequest;
use crate::api::estimate::EstimateRequest;
use crate::api::floor::{FloorCodesignRequest, FloorStabilityRequest};
use crate::api::floor_sweep::FloorSweepRequest;
use crate::api::floor_sweep::FloorSweepResponse;
use crate::api::mati::MatiRequest;
use crate::api::mati_sweep::MatiSweepResponse;
use crate::api::rayleigh::RayleighRequest;
use crate::api::simulate::{SimulateMatiRequest, SimulateMatiSweepRequest, SimulateRequest};
use crate::api::simulate::{SimulateMatiResponse, SimulateResponse};
use crate::api::stability::StabilityRequest;
use crate::api::sweep::SweepRequest;
use crate::api::sweep::SweepResponse;
use crate::api::tradeoff::TradeoffRequest;
use crate::api::tradeoff::TradeoffResponse;
use crate::api::{ApiError, Tabular, parse};
use crate::config::Settings;
use crate::control::Stop;

/// An operation of the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operation {
    /// Co-design the environment's control policy and the radio's power policy.
    Codesign,
    /// Evaluate a policy: its stationary behaviour, levels, MATI and certificates.
    Stability,
    /// Theorem 1's MATI bound, or the level an interval or a rate chain needs.
    Mati,
    /// A channel from Rayleigh-fading radio physics.
    Rayleigh,
    /// A channel (and the environment's transitions) estimated from link logs.
    Estimate,
    /// Monte Carlo runs of the loop.
    Simulate,
    /// The empirical MATI.
    SimulateMati,
    /// The empirical MATI at every value of a parameter.
    SimulateMatiSweep,
    /// Co-designs at every value of one or two parameters.
    Sweep,
    /// The cost against the interval or level, with its exact breakpoints.
    Tradeoff,
    /// Co-design the shared environment and every loop's radio on one floor.
    FloorCodesign,
    /// Every loop's certificates on a floor under given policies.
    FloorStability,
    /// Floor co-designs at every value of one or two numbers of the floor.
    FloorSweep,
}

/// Every operation, in the order `--help` lists them.
pub const OPERATIONS: [Operation; 13] = [
    Operation::Codesign,
    Operation::Stability,
    Operation::Mati,
    Operation::Rayleigh,
    Operation::Estimate,
    Operation::Simulate,
    Operation::SimulateMati,
    Operation::SimulateMatiSweep,
    Operation::Sweep,
    Operation::Tradeoff,
    Operation::FloorCodesign,
    Operation::FloorStability,
    Operation::FloorSweep,
];

impl Operation {
    /// Its name: the CLI's command and, for those that can be, the job kind.
    pub fn name(self) -> &'static str {
        match self {
            Operation::Codesign => "codesign",
            Operation::Stability => "stability",
            Operation::Mati => "mati",
            Operation::Rayleigh => "rayleigh",
            Operation::Estimate => "estimate",
            Operation::Simulate => "simulate",
            Operation::SimulateMati => "simulate_mati",
            Operation::SimulateMatiSweep => "simulate_mati_sweep",
            Operation::Sweep => "sweep",
            Operation::Tradeoff => "tradeoff",
            Operation::FloorCodesign => "floor_codesign",
            Operation::FloorStability => "floor_stability",
            Operation::FloorSweep => "floor_sweep",
        }
    }

    /// The route that answers it.
    pub fn path(self) -> &'static str {
        match self {
            Operation::Codesign => "/v1/codesign",
            Operation::Stability => "/v1/stability",
            Operation::Mati => "/v1/mati",
            Operation::Rayleigh => "/v1/channels/rayleigh",
            Operation::Estimate => "/v1/channels/estimate",
            Operation::Simulate => "/v1/simulate",
            Operation::SimulateMati => "/v1/simulate/mati",
            Operation::SimulateMatiSweep => "/v1/simulate/mati/sweep",
            Operation::Sweep => "/v1/sweep",
            Operation::Tradeoff => "/v1/tradeoff",
            Operation::FloorCodesign => "/v1/floor/codesign",
            Operation::FloorStability => "/v1/floor/stability",
            Operation::FloorSweep => "/v1/floor/sweep",
        }
    }

    /// What it does, in a line (for `--help`).
    pub fn summary(self) -> &'static str {
        match self {
            Operation::Codesign => "co-design the control and power policies",
            Operation::Stability => "evaluate a policy: levels, MATI, certificates, costs",
            Operation::Mati => "Theorem 1's MATI, or the level an interval or rate chain needs",
            Operation::Rayleigh => "a channel from Rayleigh-fading radio physics",
            Operation::Estimate => "a channel estimated from link logs, with credible intervals",
            Operation::Simulate => "Monte Carlo runs of the loop",
            Operation::SimulateMati => "the empirical MATI by bisection",
            Operation::SimulateMatiSweep => "the empirical MATI at every value of a parameter",
            Operation::Sweep => "co-designs at every value of one or two parameters",
            Operation::Tradeoff => "cost against interval or level, with its breakpoints",
            Operation::FloorCodesign => {
                "co-design every loop and the shared environment of a floor"
            }
            Operation::FloorStability => {
                "every loop's certificates on a floor under given policies"
            }
            Operation::FloorSweep => "floor co-designs at every value of one or two parameters",
        }
    }

    /// The operation named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        OPERATIONS.into_iter().find(|o| o.name() == name)
    }

    /// The operation whose route is `path`.
    pub fn from_path(path: &str) -> Option<Self> {
        OPERATIONS.into_iter().find(|o| o.path() == path)
    }

    /// Whether it runs as a job (the long ones; the others answer in milliseconds).
    pub fn is_job_kind(self) -> bool {
        !matches!(
            self,
            Operation::Stability
                | Operation::Mati
                | Operation::Rayleigh
                | Operation::Estimate
                | Operation::FloorStability
        )
    }
}

impl Operation {
    /// An answer this operation gave before, as it was stored (a job's result), ready to be
    /// written again in every form it has: its table and its chart are drawn from it, and
    /// nothing is computed again.
    pub fn stored_answer(self, answer: Value) -> Result<Answer, ApiError> {
        fn read<T: Tabular + serde::de::DeserializeOwned + Send + 'static>(
            answer: Value,
        ) -> Result<Answer, ApiError> {
            serde_json::from_value::<T>(answer)
                .map(Answer::tabular)
                .map_err(|e| ApiError::Internal(format!("a stored answer does not read back: {e}")))
        }
        match self {
            Operation::Simulate => read::<SimulateResponse>(answer),
            Operation::SimulateMati => read::<SimulateMatiResponse>(answer),
            Operation::SimulateMatiSweep => read::<MatiSweepResponse>(answer),
            Operation::Sweep => read::<SweepResponse>(answer),
            Operation::Tradeoff => read::<TradeoffResponse>(answer),
            Operation::FloorSweep => read::<FloorSweepResponse>(answer),
            _ => Ok(Answer::json(answer)),
        }
    }
}

/// Told of a co-design solve: its method, its status and how long it took.
pub type OnSolve<'a> = dyn Fn(&str, &str, Duration) + Sync + 'a;

/// What an operation runs with: the service's settings, how it learns to stop, and whom it
/// tells of each co-design solve.
pub struct Context<'a> {
    /// The settings (limits, time caps).
    pub settings: &'a Settings,
    /// The cancellation flag and the progress listener.
    pub stop: &'a Stop,
    /// Told of every co-design solve: its method, its status and how long it took.
    pub on_solve: Option<&'a OnSolve<'a>>,
}

/// A request read for its operation, before any work.
pub enum Request {
    /// `codesign`.
    Codesign(Box<CodesignRequest>),
    /// `stability`.
    Stability(Box<StabilityRequest>),
    /// `mati`.
    Mati(Box<MatiRequest>),
    /// `rayleigh`.
    Rayleigh(Box<RayleighRequest>),
    /// `estimate` from JSON traces.
    Estimate(Box<EstimateRequest>),
    /// `simulate`.
    Simulate(Box<SimulateRequest>),
    /// `simulate_mati`.
    SimulateMati(Box<SimulateMatiRequest>),
    /// `simulate_mati_sweep`, with the document it was read from (its points are made from it).
    SimulateMatiSweep(Box<SimulateMatiSweepRequest>, Value),
    /// `sweep`, with its document.
    Sweep(Box<SweepRequest>, Value),
    /// `tradeoff`, with its document.
    Tradeoff(Box<TradeoffRequest>, Value),
    /// `floor_codesign`.
    FloorCodesign(Box<FloorCodesignRequest>),
    /// `floor_stability`.
    FloorStability(Box<FloorStabilityRequest>),
    /// `floor_sweep`, with its document.
    FloorSweep(Box<FloorSweepRequest>, Value),
}

/// The document a study's request was read from.
fn document(bytes: &[u8]) -> Result<Value, ApiError> {
    serde_json::from_slice(bytes).map_err(|e| ApiError::MalformedJson(format!("invalid JSON: {e}")))
}

impl Request {
    /// Whether it needs a computation slot. The others are microseconds of work, answered on
    /// the request's own task so that long solves holding every slot do not turn them away: a
    /// Rayleigh channel, and a MATI question unless it draws from a chain's posterior.
    pub fn needs_slot(&self) -> bool {
        match self {
            Request::Rayleigh(_) => false,
            Request::Mati(req) => req.pbar_posterior.is_some(),
            _ => true,
        }
    }

    /// Reads `bytes` as a request of `operation`: strict JSON, every failure a problem naming
    /// the place.
    pub fn parse(operation: Operation, bytes: &[u8]) -> Result<Self, ApiError> {
        Ok(match operation {
            Operation::Codesign => Request::Codesign(parse(bytes)?),
            Operation::Stability => Request::Stability(parse(bytes)?),
            Operation::Mati => Request::Mati(parse(bytes)?),
            Operation::Rayleigh => Request::Rayleigh(parse(bytes)?),
            Operation::Estimate => Request::Estimate(parse(bytes)?),
            Operation::Simulate => Request::Simulate(parse(bytes)?),
            Operation::SimulateMati => Request::SimulateMati(parse(bytes)?),
            Operation::SimulateMatiSweep => {
                Request::SimulateMatiSweep(parse(bytes)?, document(bytes)?)
            }
            Operation::Sweep => Request::Sweep(parse(bytes)?, document(bytes)?),
            Operation::Tradeoff => Request::Tradeoff(parse(bytes)?, document(bytes)?),
            Operation::FloorCodesign => Request::FloorCodesign(parse(bytes)?),
            Operation::FloorStability => Request::FloorStability(parse(bytes)?),
            Operation::FloorSweep => Request::FloorSweep(parse(bytes)?, document(bytes)?),
        })
    }

    /// Its operation.
    pub fn operation(&self) -> Operation {
        match self {
            Request::Codesign(_) => Operation::Codesign,
            Request::Stability(_) => Operation::Stability,
            Request::Mati(_) => Operation::Mati,
            Request::Rayleigh(_) => Operation::Rayleigh,
            Request::Estimate(_) => Operation::Estimate,
            Request::Simulate(_) => Operation::Simulate,
            Request::SimulateMati(_) => Operation::SimulateMati,
            Request::SimulateMatiSweep(..) => Operation::SimulateMatiSweep,
            Request::Sweep(..) => Operation::Sweep,
            Request::Tradeoff(..) => Operation::Tradeoff,
            Request::FloorCodesign(_) => Operation::FloorCodesign,
            Request::FloorStability(_) => Operation::FloorStability,
            Request::FloorSweep(..) => Operation::FloorSweep,
        }
    }

    /// Answers the request: validates it, runs the core's use case under `cx.stop` and judges
    /// the answer against the request's `require`.
    pub fn answer(self, cx: &Context) -> Result<Answer, ApiError> {
        match self {
            Request::Codesign(req) => run::codesign(*req, cx).map(Answer::json),
            Request::Stability(req) => run::stability(*req, cx).map(Answer::json),
            Request::Mati(req) => run::mati(*req, cx).map(Answer::json),
            Request::Rayleigh(req) => run::rayleigh(*req, cx).map(Answer::json),
            Request::Estimate(req) => {
                super::estimate::estimate(&req, &cx.settings.limits).map(Answer::json)
            }
            Request::Simulate(req) => run::simulate(*req, cx).map(Answer::tabular),
            Request::SimulateMati(req) => run::simulate_mati(*req, cx).map(Answer::tabular),
            Request::SimulateMatiSweep(req, doc) => {
                run::simulate_mati_sweep(*req, &doc, cx).map(Answer::tabular)
            }
            Request::Sweep(req, doc) => run::sweep(*req, &doc, cx).map(Answer::tabular),
            Request::Tradeoff(req, doc) => run::tradeoff(*req, &doc, cx).map(Answer::tabular),
            Request::FloorCodesign(req) => run::floor_codesign(*req, cx).map(Answer::json),
            Request::FloorStability(req) => run::floor_stability(*req, cx).map(Answer::json),
            Request::FloorSweep(req, doc) => run::floor_sweep(*req, &doc, cx).map(Answer::tabular),
        }
    }
}
