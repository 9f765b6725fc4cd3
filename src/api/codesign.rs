//! `POST /v1/codesign`: the co-design solvers.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::certificates::PlantSummaryDto;
use super::policy::PolicyDto;
use super::spec::{CertificateDto, check_box_rate_dtos, spec_request};
use super::stability::pbar_table;
use super::tables::{named, table2, table3, table4};
use crate::analysis::{BoxCertificates, Certificate};
use crate::model::{Spec, ValidationError};
use crate::solve::{
    AlmostSureVerification, Codesign, CodesignInput, Method, Model, Requirement, SolveOptions,
    SolvedPolicy, Status, Verification,
};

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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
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
    #[schema(minimum = 1e-9, exclusive_maximum = 1)]
    pub gap: Option<f64>,
    /// Time limit in milliseconds. Default 10000; at most the service's `SDMC_MAX_TIME_LIMIT_MS`
    /// (60000 unless configured otherwise).
    #[serde(default)]
    #[schema(minimum = 1, maximum = 60000)]
    pub time_limit_ms: Option<u64>,
    /// Most branch-and-bound nodes, at most 10^12. Default 1000000.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 1_000_000_000_000u64)]
    pub max_nodes: Option<u64>,
}

impl OptionsDto {
    /// The limits, defaults filled in, checked against the service's `max_time_limit`.
    pub fn to_options(
        &self,
        max_time_limit: std::time::Duration,
    ) -> Result<SolveOptions, ValidationError> {
        let defaults = SolveOptions::default();
        let options = SolveOptions {
            gap: self.gap.unwrap_or(defaults.gap),
            time_limit: self.time_limit_ms.map_or(
                defaults.time_limit.min(max_time_limit),
                std::time::Duration::from_millis,
            ),
            max_nodes: self.max_nodes.unwrap_or(defaults.max_nodes),
        };
        options.validate(max_time_limit)?;
        Ok(options)
    }
}

spec_request! {
    /// A co-design instance with the model, method and limits of the solve. `stability` must give
    /// `lambda_bar`, or `interval_s` with `L` and `zeta`.
    #[schema(examples(
        crate::api::examples::codesign,
        crate::api::examples::codesign_almost_sure
    ))]
    pub struct CodesignRequest {
        /// `joint` (default) or `paper`.
        #[serde(default)]
        pub model: ModelDto,
        /// `exact` (default), `lp`, `sdp` or `separation`; with certificate `almost_sure` the
        /// design is one LP, and `lp` is the only method.
        #[serde(default)]
        pub method: Option<MethodDto>,
        /// Limits of the solve.
        #[serde(default)]
        pub options: Option<OptionsDto>,
        /// What the answer must meet; when it does not, a 422 `requirement-not-met` with the
        /// answer inside.
        #[serde(default)]
        pub require: Option<super::require::CodesignRequireDto>,
        /// The channel's posterior (the counts `/v1/channels/estimate` returns) with a
        /// `credibility`: the cheapest almost-sure design whose policy certifies
        /// `stability.interval_s` in at least that share of the posterior's draws.
        #[serde(default)]
        pub channel_posterior: Option<super::posterior::ChannelPosteriorDto>,
    }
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
        if params.linear.is_some() && params.certificate != Certificate::Theorem1 {
            check_box_rate_dtos(&self.rates, spec.rates())?;
        }
        let initial = self.initial(&spec)?;
        let requirement = Requirement::from_params(&params, initial)?;
        let method = match (requirement, self.method) {
            (Requirement::AlmostSure { .. }, None | Some(MethodDto::Lp)) => MethodDto::Lp,
            (Requirement::AlmostSure { .. }, Some(other)) => {
                return Err(ValidationError::new(
                    "method",
                    format!(
                        "certificate almost_sure makes the co-design one LP: leave method out or \
                         give lp, got {}",
                        serde_json::to_value(other).unwrap_or_default()
                    ),
                ));
            }
            (Requirement::Level { .. }, method) => method.unwrap_or_default(),
        };
        let options = self
            .options
            .clone()
            .unwrap_or_default()
            .to_options(max_time_limit)?;
        Ok(CodesignInput {
            spec,
            params,
            requirement,
            initial,
            model: match self.model {
                ModelDto::Joint => Model::Joint,
                ModelDto::Paper => Model::Paper,
            },
            method: match method {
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
    /// Certificate `almost_sure`: the returned policy's certificates on every closed class its
    /// chain reaches from the initial rate and state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub almost_sure: Option<AlmostSureCheckDto>,
}

/// An almost-sure design's policy, checked on the closed classes it reaches.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct AlmostSureCheckDto {
    /// The least almost-sure MATI over the reachable closed classes, seconds: what the policy
    /// certifies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_s: Option<f64>,
    /// Whether every reachable closed class is certified at the interval designed for. False
    /// when the policy meets the condition only on the LP's support.
    pub all_classes_certified: bool,
    /// Every closed class reachable from the initial rate and state.
    pub classes: Vec<ClassDto>,
    /// States `r/s` that had no occupation and were steered into the certified class (their
    /// `policy.joint` row picks the action and power that lead there soonest).
    pub steered_rows: Vec<String>,
}

/// A closed class of the (rate, state) chain under a policy.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ClassDto {
    /// Its states, as `rate/state`.
    pub states: Vec<String>,
    /// Long-run share of transmissions at each rate within the class.
    pub rate_frequency: IndexMap<String, f64>,
    /// Its almost-sure MATI `sum_r pi(r) ln(1/lambda_r) / L_b`, seconds.
    pub mati_s: f64,
}

/// The classes of `certificates` in names of `spec`.
pub fn class_dtos(spec: &Spec, certificates: &BoxCertificates) -> Vec<ClassDto> {
    let (rates, states) = (spec.rate_names(), spec.environment().states());
    let ns = states.len();
    certificates
        .classes
        .iter()
        .map(|c| ClassDto {
            states: c
                .states
                .iter()
                .map(|y| format!("{}/{}", rates.name(y / ns), states.name(y % ns)))
                .collect(),
            rate_frequency: named(rates, c.rate_frequency.clone()),
            mati_s: c.mati_s(certificates.growth_rate),
        })
        .collect()
}

impl AlmostSureCheckDto {
    fn new(spec: &Spec, check: &AlmostSureVerification) -> Self {
        let states = spec.environment().states();
        Self {
            mati_s: check.certificates.as_ref().map(|c| c.almost_sure_mati_s),
            all_classes_certified: check.all_classes_certified,
            classes: check
                .certificates
                .as_ref()
                .map(|c| class_dtos(spec, c))
                .unwrap_or_default(),
            steered_rows: check
                .steered
                .iter()
                .map(|(r, s)| format!("{}/{}", spec.rate_names().name(*r), states.name(*s)))
                .collect(),
        }
    }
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
    /// The certificate designed for.
    pub certificate: CertificateDto,
    /// The contraction level designed for (certificates `theorem1`, `theorem1_linear`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_bar: Option<f64>,
    /// The interval `lambda_bar` was derived from, if it was; for `almost_sure`, the interval
    /// designed for (the largest certified one with `maximize_interval`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// The MATI the certificate gives the answer, seconds: at `lambda_bar` for `theorem1` (when
    /// `L` and `zeta` are known) and `theorem1_linear`; the returned policy's almost-sure MATI
    /// on its reachable closed classes for `almost_sure`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_s: Option<f64>,
    /// With a `plant`: what the service derives from it (`L_inf`, the log-norm, the growth rate
    /// `L_b` the certificate used, the closed loop's spectral abscissa).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant: Option<PlantSummaryDto>,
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
    /// With `channel_posterior`: the design interval the credibility needed, and the
    /// credibility reached on fresh posterior draws.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub credible: Option<super::posterior::CredibleDto>,
}

impl CodesignResponse {
    /// The response for `out`, solved on `input`, whose policy the request's certificate
    /// gives `mati_s`.
    pub fn new(input: &CodesignInput, out: &Codesign, mati_s: Option<f64>) -> Self {
        let spec = &input.spec;
        let rates = spec.rate_names();
        let cost = out.total_cost();
        let model = match input.model {
            Model::Joint => ModelDto::Joint,
            Model::Paper => ModelDto::Paper,
        };
        let mut verification = out.verification.as_ref().map(VerificationDto::from);
        if let (Some(v), Some(check)) = (verification.as_mut(), out.almost_sure.as_ref()) {
            v.almost_sure = Some(AlmostSureCheckDto::new(spec, check));
        }
        Self {
            status: out.status.into(),
            model,
            method: match input.method {
                Method::Exact => MethodDto::Exact,
                Method::Lp => MethodDto::Lp,
                Method::Sdp => MethodDto::Sdp,
                Method::Separation => MethodDto::Separation,
            },
            certificate: input.params.certificate.into(),
            lambda_bar: out.lambda_bar,
            interval_s: out.interval_s.or(input.params.interval_s),
            mati_s,
            plant: input.params.linear.map(PlantSummaryDto::from),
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
            verification,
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
            credible: None,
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
                almost_sure: None,
            },
            Verification::Failed(e) => Self {
                cost: None,
                required_lambda_bar: None,
                satisfied: false,
                matches_program: false,
                problem: Some(e.to_string()),
                almost_sure: None,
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
