//! `POST /v1/codesign`: the co-design solvers.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::policy::PolicyDto;
use super::spec::spec_request;
use super::stability::pbar_table;
use super::tables::{named, table2, table3, table4};
use crate::analysis::StabilityParams;
use crate::model::{Spec, ValidationError};
use crate::solve::{Codesign, Method, Model, SolveOptions, SolvedPolicy, Status, Verification};

/// Which occupation-measure program to solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModelDto {
    /// The exact constrained MDP on (rate, state) x (action, power).
    #[default]
    Joint,
    /// The paper's decomposition: `X(r, s, p)` and `Y(s, a)` linked by the environment marginal.
    Paper,
}

/// Which method.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MethodDto {
    /// Global optimum of the infinity-norm program, certified by branch-and-bound.
    #[default]
    Exact,
    /// The one-norm LP of Theorem 4 (conservative).
    Lp,
    /// The Shor + RLT relaxation of Theorem 3, two-rate channels only.
    Sdp,
    /// The paper's baseline: control first, then power under stability.
    Separation,
}

/// How a solve ended. Every status is a 200 answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StatusDto {
    /// Optimal within the requested gap.
    Optimal,
    /// A policy with a proven bound whose gap the method cannot close (`sdp`).
    Feasible,
    /// A lower bound and no policy (`sdp`).
    BoundOnly,
    /// No policy meets the stability condition.
    Infeasible,
    /// The time limit stopped the search; the best policy and bound so far are reported.
    TimeLimit,
    /// The node limit stopped the search; the best policy and bound so far are reported.
    NodeLimit,
    /// Every LP engine failed on an LP the answer needed.
    NumericalError,
    /// The client went away before the solve finished.
    Cancelled,
}

impl From<Status> for StatusDto {
    fn from(s: Status) -> Self {
        match s {
            Status::Optimal => StatusDto::Optimal,
            Status::Feasible => StatusDto::Feasible,
            Status::BoundOnly => StatusDto::BoundOnly,
            Status::Infeasible => StatusDto::Infeasible,
            Status::TimeLimit => StatusDto::TimeLimit,
            Status::NodeLimit => StatusDto::NodeLimit,
            Status::NumericalError => StatusDto::NumericalError,
            Status::Cancelled => StatusDto::Cancelled,
        }
    }
}

/// Limits of a solve.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptionsDto {
    /// Relative optimality gap, in [1e-9, 1). Default 1e-6.
    #[serde(default)]
    pub gap: Option<f64>,
    /// Time limit in milliseconds. Default 10000; at most the service's `SDMC_MAX_TIME_LIMIT_MS`.
    #[serde(default)]
    pub time_limit_ms: Option<u64>,
    /// Most branch-and-bound nodes. Default 1000000.
    #[serde(default)]
    pub max_nodes: Option<u64>,
}

spec_request! {
    /// A co-design instance with the model, method and limits of the solve. `stability` must give
    /// `lambda_bar`, or `interval_s` with `L` and `zeta`.
    pub struct CodesignRequest {
        /// `joint` (default) or `paper`.
        #[serde(default)]
        pub model: ModelDto,
        /// `exact` (default), `lp`, `sdp` or `separation`.
        #[serde(default)]
        pub method: MethodDto,
        /// Limits of the solve.
        #[serde(default)]
        pub options: Option<OptionsDto>,
    }
}

/// A validated co-design request.
pub struct CodesignInput {
    /// The instance.
    pub spec: Spec,
    /// Its stability parameters, `lambda_bar` resolved.
    pub params: StabilityParams,
    /// The contraction level to design for.
    pub lambda_bar: f64,
    /// The model.
    pub model: Model,
    /// The method.
    pub method: Method,
    /// The limits.
    pub options: SolveOptions,
}

impl CodesignRequest {
    /// Validates everything but the method's own preconditions.
    pub fn to_input(
        &self,
        limits: &crate::model::SizeLimits,
        max_time_limit: std::time::Duration,
    ) -> Result<CodesignInput, ValidationError> {
        let spec = self.to_spec(limits)?;
        let params = self.stability_params()?;
        let lambda_bar = params.lambda_bar.ok_or_else(|| {
            ValidationError::new(
                "stability.lambda_bar",
                "is required: give lambda_bar, or interval_s with L and zeta",
            )
        })?;
        let given = self.options.clone().unwrap_or_default();
        let defaults = SolveOptions::default();
        let options = SolveOptions {
            gap: given.gap.unwrap_or(defaults.gap),
            time_limit: given.time_limit_ms.map_or(
                defaults.time_limit.min(max_time_limit),
                std::time::Duration::from_millis,
            ),
            max_nodes: given.max_nodes.unwrap_or(defaults.max_nodes),
        };
        options.validate(max_time_limit)?;
        Ok(CodesignInput {
            spec,
            params,
            lambda_bar,
            model: match self.model {
                ModelDto::Joint => Model::Joint,
                ModelDto::Paper => Model::Paper,
            },
            method: match self.method {
                MethodDto::Exact => Method::Exact,
                MethodDto::Lp => Method::Lp,
                MethodDto::Sdp => Method::Sdp,
                MethodDto::Separation => Method::Separation,
            },
            options,
        })
    }
}

/// Long-run cost split.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CostBreakdownDto {
    /// `E[c(r, s, p)]`.
    pub communication: f64,
    /// `E[c_m(s, a)]`.
    pub control: f64,
}

/// The occupation measure of the answer: `joint` for the joint model; `channel` and
/// `environment` for the paper model.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct OccupationDto {
    /// Joint model: `Z(r, s, a, p)` as `joint[r][s][a][p]`, the long-run share of transmissions
    /// at rate `r` in state `s` with action `a` and power `p`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>>,
    /// Paper model: `X(r, s, p)` as `channel[r][s][p]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channel: Option<IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
    /// Paper model: `Y(s, a)` as `environment[s][a]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment: Option<IndexMap<String, IndexMap<String, f64>>>,
}

/// The returned policy run through the evaluation engine of `/v1/stability`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct VerificationDto {
    /// Long-run cost of the policy in the real closed loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Smallest `lambda_bar` the policy meets in the real closed loop (infinity norm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// `required_lambda_bar <= lambda_bar + 1e-9`.
    pub satisfied: bool,
    /// Whether cost (within 1e-7 relative) and level (within 1e-9) agree with the program's.
    /// Always true for the joint model; the paper model's decomposition can differ from the loop
    /// it describes.
    pub matches_program: bool,
    /// Why the policy could not be evaluated, when it could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<String>,
}

/// Effort of the solve.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SolverStatsDto {
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// LP and SDP solves.
    pub lp_solves: u64,
    /// Wall-clock time in milliseconds.
    pub elapsed_ms: f64,
}

/// Theorem 3 diagnostics of the `sdp` method.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SdpDto {
    /// Per rate `i`: is the symmetric part of `Q_i` positive semidefinite (Theorem 3's condition)?
    pub q_psd: IndexMap<String, bool>,
    /// Per rate `i`: smallest eigenvalue of the symmetric part of `Q_i`.
    pub q_min_eigenvalue: IndexMap<String, f64>,
    /// Whether the moment matrix is numerically rank one (second/first eigenvalue below 1e-6).
    pub moment_rank_one: bool,
    /// Second over first eigenvalue of the moment matrix.
    pub moment_eigenvalue_ratio: f64,
    /// Whether the point read off the moment matrix was feasible and is the answer.
    pub extracted: bool,
}

/// The co-design answer. Infeasible or limited solves are answers too: see `status`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CodesignResponse {
    /// How the solve ended.
    pub status: StatusDto,
    /// The model solved.
    pub model: ModelDto,
    /// The method used.
    pub method: MethodDto,
    /// The contraction level designed for.
    pub lambda_bar: f64,
    /// The interval `lambda_bar` was derived from, if it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// MATI bound at `lambda_bar`, when `L` and `zeta` are known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_s: Option<f64>,
    /// Long-run cost of the returned occupation measure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Its communication and control parts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_breakdown: Option<CostBreakdownDto>,
    /// Proven lower bound on the optimal cost of the method's program.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<f64>,
    /// `(cost - lower_bound) / cost`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    /// Smallest `lambda_bar` the returned occupation measure meets (infinity norm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// `pbar[from][to]` of the returned occupation measure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pbar: Option<IndexMap<String, IndexMap<String, f64>>>,
    /// The policies; paste into `/v1/stability` or `/v1/simulate` as-is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyDto>,
    /// Conditioning states with no occupation, whose policy rows are uniform, as `r/s` (or `s`
    /// for the paper model's control policy).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub uniform_rows: Vec<String>,
    /// The occupation measure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occupation: Option<OccupationDto>,
    /// The returned policy re-evaluated independently.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verification: Option<VerificationDto>,
    /// Effort.
    pub solver: SolverStatsDto,
    /// `sdp` diagnostics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sdp: Option<SdpDto>,
}

impl CodesignResponse {
    /// The response for `out`, solved on `input`.
    pub fn new(input: &CodesignInput, method: MethodDto, model: ModelDto, out: &Codesign) -> Self {
        let spec = &input.spec;
        let rates = spec.rate_names();
        let cost = out.cost.map(|(c, m)| c + m);
        Self {
            status: out.status.into(),
            model,
            method,
            lambda_bar: out.lambda_bar,
            interval_s: input.params.interval_s,
            mati_s: input.params.mati_at(out.lambda_bar),
            cost,
            cost_breakdown: out.cost.map(|(communication, control)| CostBreakdownDto {
                communication,
                control,
            }),
            lower_bound: out.lower_bound,
            gap: out.gap,
            required_lambda_bar: out.required_lambda_bar,
            pbar: out.pbar.as_ref().map(|p| pbar_table(spec, p)),
            policy: out.policy.as_ref().map(|p| policy_dto(spec, p)),
            uniform_rows: out
                .policy
                .as_ref()
                .map(|p| uniform_rows(spec, p))
                .unwrap_or_default(),
            occupation: out
                .occupation
                .as_ref()
                .map(|x| occupation_dto(spec, model, x)),
            verification: out.verification.as_ref().map(VerificationDto::from),
            solver: SolverStatsDto {
                nodes: out.nodes,
                lp_solves: out.lp_solves,
                elapsed_ms: out.elapsed.as_secs_f64() * 1e3,
            },
            sdp: out.sdp.as_ref().map(|d| SdpDto {
                q_psd: named(rates, d.q_psd.clone()),
                q_min_eigenvalue: named(rates, d.q_min_eigenvalue.clone()),
                moment_rank_one: d.rank_one,
                moment_eigenvalue_ratio: d.eigenvalue_ratio,
                extracted: d.extracted,
            }),
        }
    }
}

impl From<&Verification> for VerificationDto {
    fn from(v: &Verification) -> Self {
        match v {
            Verification::Evaluated {
                cost,
                required_lambda_bar,
                satisfied,
                matches_program,
            } => Self {
                cost: Some(*cost),
                required_lambda_bar: Some(*required_lambda_bar),
                satisfied: *satisfied,
                matches_program: *matches_program,
                problem: None,
            },
            Verification::Failed(e) => Self {
                cost: None,
                required_lambda_bar: None,
                satisfied: false,
                matches_program: false,
                problem: Some(e.to_string()),
            },
        }
    }
}

fn policy_dto(spec: &Spec, p: &SolvedPolicy) -> PolicyDto {
    let (rates, states, actions, powers) = spec.names();
    PolicyDto {
        joint: p
            .joint
            .as_ref()
            .map(|joint| table4(rates, states, actions, powers, joint)),
        control: Some(table2(states, actions, &p.control)),
        power: Some(table2(rates, powers, &p.power)),
        power_by_state: Some(table3(rates, states, powers, &p.power_by_state)),
    }
}

fn uniform_rows(spec: &Spec, p: &SolvedPolicy) -> Vec<String> {
    let states = spec.environment().states();
    p.uniform
        .iter()
        .map(|(r, s)| match r {
            Some(r) => format!("{}/{}", spec.rate_names().name(*r), states.name(*s)),
            None => states.name(*s).to_string(),
        })
        .collect()
}

fn occupation_dto(spec: &Spec, model: ModelDto, x: &[f64]) -> OccupationDto {
    let (rates, states, actions, powers) = spec.names();
    match model {
        ModelDto::Joint => OccupationDto {
            joint: Some(table4(rates, states, actions, powers, x)),
            channel: None,
            environment: None,
        },
        ModelDto::Paper => {
            let n_x = rates.len() * states.len() * powers.len();
            OccupationDto {
                joint: None,
                channel: Some(table3(rates, states, powers, &x[..n_x])),
                environment: Some(table2(states, actions, &x[n_x..])),
            }
        }
    }
}
