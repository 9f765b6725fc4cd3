//! `POST /v1/floor/codesign` and `POST /v1/floor/stability`: many loops sharing one environment
//! (mathematics section 13).

use std::collections::HashSet;

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::certificates::ClassExponentDto;
use super::codesign::{OptionsDto, StatusDto};
use super::policy::power_by_state;
use super::spec::{CertificateDto, EnvironmentDto, GrowthDto, PlantDto, PowerDto, RateDto};
use super::spec::{check_box_rate_dtos, initial_indices, spec_from_parts};
use super::tables::{by_name, distribution, named, table2};
use crate::analysis::{BoxCertificates, LinearLoop};
use crate::model::{Distribution, Growth, SizeLimits, Spec, ValidationError};
use crate::solve::{
    Floor, FloorDesign, FloorLoop, FloorMethod, FloorPolicy, LargestInterval, LoopCheck,
    LoopDesign, MAX_EXACT_ACTIONS, SolveOptions, evaluated_cost,
};

/// Which method solves a floor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FloorMethodDto {
    /// The optimum over decentralised policies, certified by branch-and-bound.
    #[default]
    Exact,
    /// The LP bound (each loop may then see the action) and the design at its environment
    /// policy, with the gap between them.
    Lp,
}

/// One control loop of the floor: its radio, channel, plant and interval, as in a single
/// co-design.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FloorLoopDto {
    /// Unique name of the loop on the floor.
    pub name: String,
    /// Its channel's data rates. `bits` may be left out: `lambda` is then the factor its box
    /// quantizer shrinks by; when given, `lambda` must be at least `2^-bits`.
    #[schema(min_items = 1)]
    pub rates: Vec<RateDto>,
    /// Its radio's power levels.
    #[schema(min_items = 1)]
    pub powers: Vec<PowerDto>,
    /// `channel[from][state][power][to]`, over the floor's environment states.
    pub channel: indexmap::IndexMap<
        String,
        indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>,
    >,
    /// Extra communication cost `comm_cost[rate][state][power]` (absent entries 0).
    #[serde(default)]
    pub comm_cost: Option<
        indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>,
    >,
    /// The linear plant the loop controls (required: every loop is certified almost surely).
    #[serde(default)]
    pub plant: Option<PlantDto>,
    /// The loop's certificate: almost sure at `interval_s`.
    pub stability: LoopStabilityDto,
    /// Weight of its communication cost in the floor's objective, `> 0` (default 1).
    #[serde(default)]
    #[schema(exclusive_minimum = 0)]
    pub weight: Option<f64>,
    /// The rate it starts in (default the first).
    #[serde(default)]
    pub initial_rate: Option<String>,
}

/// A floor loop's certificate: almost-sure stability of its box-quantizer loop at an interval.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoopStabilityDto {
    /// `almost_sure`, the default and the one certificate a floor takes.
    #[serde(default)]
    pub certificate: Option<CertificateDto>,
    /// The interval the loop must be certified at, seconds, `>= 0` (with `L_b = 1` it is the
    /// log-contraction per transmission the loop needs). Required unless `maximize_interval`.
    #[serde(default)]
    #[schema(minimum = 0)]
    pub interval_s: Option<f64>,
    /// Co-design only, for one loop of the floor: design for the largest interval this loop can
    /// be certified at while every other loop keeps its own, and the cheapest design there
    /// (instead of `interval_s`).
    #[serde(default)]
    pub maximize_interval: Option<bool>,
    /// How the box grows (default `norm`).
    #[serde(default)]
    pub growth: Option<GrowthDto>,
}

/// A floor: loops that share one environment MDP.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::floor_codesign))]
pub struct FloorCodesignRequest {
    /// The environment every loop shares.
    pub environment: EnvironmentDto,
    /// The loops.
    #[schema(min_items = 1)]
    pub loops: Vec<FloorLoopDto>,
    /// `exact` (default; at most 6 environment actions) or `lp`.
    #[serde(default)]
    pub method: Option<FloorMethodDto>,
    /// Limits of the solve.
    #[serde(default)]
    pub options: Option<OptionsDto>,
    /// The state the environment starts in (default the first).
    #[serde(default)]
    pub initial_state: Option<String>,
}

/// A floor's policies: the environment's, and each loop's power policy.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FloorPolicyDto {
    /// `control[s][a]` = `pi(a | s)`.
    pub control: indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>,
    /// `power[loop][r][s][p]` = `mu_loop(p | r, s)`.
    pub power: IndexMap<
        String,
        indexmap::IndexMap<String, indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>,
    >,
}

/// A floor and its policies, to evaluate.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::floor_stability))]
pub struct FloorStabilityRequest {
    /// The environment every loop shares.
    pub environment: EnvironmentDto,
    /// The loops.
    #[schema(min_items = 1)]
    pub loops: Vec<FloorLoopDto>,
    /// The policies to evaluate.
    pub policy: FloorPolicyDto,
    /// Accepted from a pasted `/v1/floor/codesign` request; not used.
    #[serde(default)]
    pub method: Option<FloorMethodDto>,
    /// Accepted from a pasted `/v1/floor/codesign` request; not used.
    #[serde(default)]
    pub options: Option<OptionsDto>,
    /// The state the environment starts in (default the first).
    #[serde(default)]
    pub initial_state: Option<String>,
}

/// Whether a loop may ask for the largest interval (a co-design) or must give its own (an
/// evaluation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intervals {
    /// One loop may maximise its interval.
    MayMaximize,
    /// Every loop gives `interval_s`.
    Given,
}

/// Validates the floor: each loop as `loops[i]`, the environment once.
pub fn floor_from_parts(
    limits: &SizeLimits,
    environment: &EnvironmentDto,
    loops: &[FloorLoopDto],
    initial_state: Option<&str>,
    intervals: Intervals,
) -> Result<Floor, ValidationError> {
    if loops.is_empty() {
        return Err(ValidationError::new(
            "loops",
            "is empty: a floor needs at least one loop",
        ));
    }
    let mut names = HashSet::new();
    for (i, l) in loops.iter().enumerate() {
        if !names.insert(l.name.as_str()) {
            return Err(ValidationError::new(
                format!("loops[{i}].name"),
                format!(
                    "{:?} names an earlier loop too: loop names must be unique",
                    l.name
                ),
            ));
        }
    }
    let mut maximized = None;
    for (i, l) in loops.iter().enumerate() {
        if l.stability.maximize_interval != Some(true) {
            continue;
        }
        let field = format!("loops[{i}].stability.maximize_interval");
        if intervals == Intervals::Given {
            return Err(ValidationError::new(
                field,
                "is for /v1/floor/codesign: an evaluation certifies each loop at its interval_s",
            ));
        }
        if let Some(j) = maximized {
            return Err(ValidationError::new(
                field,
                format!(
                    "loops[{j}] maximizes its interval already: one loop of a floor may, the \
                     others give interval_s"
                ),
            ));
        }
        maximized = Some(i);
    }
    let mut parsed = Vec::with_capacity(loops.len());
    let mut variables = 0usize;
    for (i, l) in loops.iter().enumerate() {
        let at = |e: ValidationError| {
            if e.field.starts_with("environment") {
                e
            } else {
                ValidationError::new(format!("loops[{i}].{}", e.field), e.message)
            }
        };
        let spec = spec_from_parts(
            limits,
            &l.rates,
            &l.powers,
            environment,
            &l.channel,
            l.comm_cost.as_ref(),
        )
        .map_err(at)?;
        let floor_loop = loop_from_parts(i, l, spec)?;
        let (m, s, a, p) = floor_loop.spec.dims();
        variables += m * s * a * p;
        parsed.push(floor_loop);
    }
    let env = parsed[0].spec.environment();
    variables += env.n_states() * env.n_actions();
    if variables > limits.max_occupation {
        return Err(ValidationError::new(
            "loops",
            format!(
                "the floor's program has {variables} occupation variables, more than the \
                 service's limit of {}",
                limits.max_occupation
            ),
        ));
    }
    let (_, initial_state) = initial_indices(&parsed[0].spec, None, initial_state)?;
    Ok(Floor {
        loops: parsed,
        initial_state,
        maximized,
    })
}

/// Loop `i`'s plant, certificate and weight.
fn loop_from_parts(i: usize, l: &FloorLoopDto, spec: Spec) -> Result<FloorLoop, ValidationError> {
    let field = |f: &str| format!("loops[{i}].{f}");
    let stability = &l.stability;
    if stability
        .certificate
        .is_some_and(|c| c != CertificateDto::AlmostSure)
    {
        return Err(ValidationError::new(
            field("stability.certificate"),
            "a floor certifies each loop almost surely: give almost_sure (the default)",
        ));
    }
    let maximize = stability.maximize_interval == Some(true);
    let interval_s = match (stability.interval_s, maximize) {
        (Some(_), true) => {
            return Err(ValidationError::new(
                field("stability.interval_s"),
                "give interval_s or maximize_interval, not both",
            ));
        }
        (Some(t), false) => t,
        (None, true) => 0.0,
        (None, false) => {
            return Err(ValidationError::new(
                field("stability.interval_s"),
                "is required (or maximize_interval, in a co-design)",
            ));
        }
    };
    if !interval_s.is_finite() || interval_s < 0.0 {
        return Err(ValidationError::new(
            field("stability.interval_s"),
            format!("must be finite and at least 0, got {interval_s}"),
        ));
    }
    let plant = l.plant.as_ref().ok_or_else(|| {
        ValidationError::new(
            field("plant"),
            "is required: each loop of a floor is certified almost surely, which needs its \
             linear plant",
        )
    })?;
    let at = |e: ValidationError| ValidationError::new(field(&e.field), e.message);
    let plant = plant
        .to_plant()
        .map_err(|e| ValidationError::new(field(&format!("plant.{}", e.field)), e.message))?;
    let growth: Growth = stability.growth.unwrap_or_default().into();
    let linear = LinearLoop::new(&plant, growth, "stability.growth").map_err(at)?;
    if l.rates.iter().all(|r| r.bits.is_some()) {
        check_box_rate_dtos(&l.rates, spec.rates()).map_err(at)?;
    }
    let weight = l.weight.unwrap_or(1.0);
    if !(weight.is_finite() && weight > 0.0 && weight <= 1e300) {
        return Err(ValidationError::new(
            field("weight"),
            format!("must be positive and finite, got {weight}"),
        ));
    }
    let (initial_rate, _) = initial_indices(&spec, l.initial_rate.as_deref(), None).map_err(at)?;
    Ok(FloorLoop {
        name: l.name.clone(),
        spec,
        weight,
        growth_rate: linear.growth_rate,
        interval_s,
        initial_rate,
    })
}

impl FloorCodesignRequest {
    /// The floor, the method and the limits, validated.
    pub fn to_input(
        &self,
        limits: &SizeLimits,
        max_time_limit: std::time::Duration,
    ) -> Result<(Floor, FloorMethod, SolveOptions), ValidationError> {
        let floor = floor_from_parts(
            limits,
            &self.environment,
            &self.loops,
            self.initial_state.as_deref(),
            Intervals::MayMaximize,
        )?;
        let options = self
            .options
            .clone()
            .unwrap_or_default()
            .to_options(max_time_limit)
            .map_err(|e| ValidationError::new(format!("options.{}", e.field), e.message))?;
        let method = match self.method.unwrap_or_default() {
            FloorMethodDto::Exact => FloorMethod::Exact,
            FloorMethodDto::Lp => FloorMethod::Lp,
        };
        let actions = floor.environment().n_actions();
        if method == FloorMethod::Exact && actions > MAX_EXACT_ACTIONS {
            return Err(ValidationError::new(
                "method",
                format!(
                    "exact takes floors of at most {MAX_EXACT_ACTIONS} environment actions (its \
                     boxes of policies have up to 2^(A-1) A vertices), this one has {actions}: \
                     give lp for the LP bound and the design at its policy"
                ),
            ));
        }
        Ok((floor, method, options))
    }
}

impl FloorStabilityRequest {
    /// The floor and its policies, validated.
    pub fn to_input(&self, limits: &SizeLimits) -> Result<(Floor, FloorPolicy), ValidationError> {
        let floor = floor_from_parts(
            limits,
            &self.environment,
            &self.loops,
            self.initial_state.as_deref(),
            Intervals::Given,
        )?;
        let env = floor.environment();
        let (states, actions) = (env.states(), env.actions());
        let control = by_name("policy.control", &self.policy.control, states, "state")?
            .into_iter()
            .enumerate()
            .map(|(s, row)| {
                let field = format!("policy.control.{}", states.name(s));
                distribution(&field, row, actions, "action")
            })
            .collect::<Result<Vec<_>, _>>()?;
        for name in self.policy.power.keys() {
            if !floor.loops.iter().any(|l| &l.name == name) {
                return Err(ValidationError::new(
                    format!("policy.power.{name}"),
                    format!("unknown loop {name:?}"),
                ));
            }
        }
        let mut power = Vec::new();
        for l in &floor.loops {
            let field = format!("policy.power.{}", l.name);
            let table = self.policy.power.get(&l.name).ok_or_else(|| {
                ValidationError::new(&field, "missing: give the loop's power policy")
            })?;
            let rows = power_by_state(&field, table, &l.spec)?;
            power.push(rows);
        }
        Ok((
            floor,
            FloorPolicy {
                environment: control,
                power,
            },
        ))
    }
}

/// A loop's almost-sure certificates under the floor's policies.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct LoopCertificatesDto {
    /// The least almost-sure MATI over the closed classes reachable from the loop's start.
    pub almost_sure_mati_s: f64,
    /// Decay of the box's mean, `T_1`.
    pub first_moment_mati_s: f64,
    /// Decay of the box's mean square, `T_2`.
    pub mean_square_mati_s: f64,
    /// The interval the loop must be certified at.
    pub interval_s: f64,
    /// Whether every reachable closed class certifies `interval_s`.
    pub all_classes_certified: bool,
    /// The closed classes reachable from the loop's start.
    pub classes: Vec<ClassExponentDto>,
}

impl LoopCertificatesDto {
    fn new(l: &FloorLoop, c: &BoxCertificates, all_classes_certified: bool) -> Self {
        let (rates, states, _, _) = l.spec.names();
        let ns = states.len();
        Self {
            almost_sure_mati_s: c.almost_sure_mati_s,
            first_moment_mati_s: c.first_moment_mati_s,
            mean_square_mati_s: c.mean_square_mati_s,
            interval_s: l.interval_s,
            all_classes_certified,
            classes: c
                .classes
                .iter()
                .map(|class| ClassExponentDto {
                    states: class
                        .states
                        .iter()
                        .map(|y| format!("{}/{}", rates.name(y / ns), states.name(y % ns)))
                        .collect(),
                    rate_frequency: named(rates, class.rate_frequency.clone()),
                    mati_s: class.mati_s(l.growth_rate),
                    lyapunov_exponent: Some(class.exponent(l.growth_rate, l.interval_s)),
                })
                .collect(),
        }
    }
}

/// One loop evaluated under the floor's policies.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct LoopEvaluationDto {
    /// The loop's name.
    pub name: String,
    /// Its long-run communication cost per transmission (unweighted); absent when its chain
    /// has several closed classes (see `error`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub communication_cost: Option<f64>,
    /// The environment's long-run control cost seen from this loop's chain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_cost: Option<f64>,
    /// Why the costs are absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Its certificates; absent when a closed class could not be solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificates: Option<LoopCertificatesDto>,
}

impl LoopEvaluationDto {
    fn new(l: &FloorLoop, check: &LoopCheck) -> Self {
        let (communication_cost, control_cost, error) = match &check.costs {
            Ok((c, m)) => (Some(*c), Some(*m), None),
            Err(e) => (None, None, Some(e.to_string())),
        };
        Self {
            name: l.name.clone(),
            communication_cost,
            control_cost,
            error,
            certificates: check
                .certificates
                .as_ref()
                .map(|c| LoopCertificatesDto::new(l, c, check.all_classes_certified)),
        }
    }
}

/// Every loop of a floor under the given policies.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorStabilityResponse {
    /// The floor's long-run cost: control plus every loop's weighted communication; absent
    /// when a loop has no single long run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Whether every loop is certified at its interval on every closed class it reaches.
    pub all_loops_certified: bool,
    /// Each loop, in the request's order.
    pub loops: Vec<LoopEvaluationDto>,
}

impl FloorStabilityResponse {
    /// The answer for `checks`, one per loop of `floor`.
    pub fn new(floor: &Floor, checks: &[LoopCheck]) -> Self {
        let cost = evaluated_cost(floor, checks);
        Self {
            cost,
            all_loops_certified: checks.iter().all(|c| c.all_classes_certified),
            loops: floor
                .loops
                .iter()
                .zip(checks)
                .map(|(l, c)| LoopEvaluationDto::new(l, c))
                .collect(),
        }
    }
}

/// What the design gives one loop.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct LoopDesignDto {
    /// The loop's name.
    pub name: String,
    /// Its weight in the objective.
    pub weight: f64,
    /// Its long-run communication cost per transmission (unweighted).
    pub communication_cost: f64,
    /// `weight * communication_cost`: its share of the floor's cost.
    pub weighted_cost: f64,
    /// Long-run share of its transmissions at each rate.
    pub rate_frequency: IndexMap<String, f64>,
    /// The almost-sure MATI of those frequencies, `sum_r m_r ln(1/lambda_r) / L_b`, seconds.
    pub mati_s: f64,
    /// The interval designed for, seconds: the one asked for, or with `maximize_interval` the
    /// largest found.
    pub interval_s: f64,
    /// With `maximize_interval`: no decentralised design certifies this loop at more than this,
    /// seconds (the search's bound; `interval_s` itself is certified).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub largest_interval_bound_s: Option<f64>,
    /// `(rate, state)` rows without mass, steered toward the visited ones, as `rate/state`.
    pub steered: Vec<String>,
    /// The loop re-evaluated from the returned policies: its costs and the certificates of
    /// every closed class its chain reaches.
    pub verification: LoopVerificationDto,
}

/// A loop's independent check.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct LoopVerificationDto {
    /// The evaluation.
    #[serde(flatten)]
    pub evaluation: LoopEvaluationDto,
    /// Whether the evaluated communication and control costs are the program's (within
    /// 1e-7 relative).
    pub matches_program: bool,
}

/// The answer to a floor co-design.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorCodesignResponse {
    /// How the solve ended.
    pub status: StatusDto,
    /// The method used.
    pub method: FloorMethodDto,
    /// The design's long-run cost: control plus every loop's weighted communication.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Its control cost, `sum c_m(s, a) Y(s, a)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_cost: Option<f64>,
    /// A proven lower bound on every decentralised design's cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<f64>,
    /// `(cost - lower_bound) / cost`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    /// The environment's and every loop's policy; paste it into `/v1/floor/stability`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy: Option<FloorPolicyDto>,
    /// Per loop, in the request's order (with a policy).
    pub loops: Vec<LoopDesignDto>,
    /// Environment states without mass whose rows were steered toward the visited ones.
    pub steered_states: Vec<String>,
    /// Whether every loop's check passed: costs as the program's, every reachable closed
    /// class certified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verified: Option<bool>,
    /// Branch-and-bound nodes whose program was solved.
    pub nodes: u64,
    /// LP solves.
    pub lp_solves: u64,
    /// Wall-clock time of the solve, milliseconds.
    pub elapsed_ms: f64,
}

impl FloorCodesignResponse {
    /// The answer for `design` of `floor`.
    pub fn new(floor: &Floor, design: &FloorDesign) -> Self {
        let env = floor.environment();
        let (states, actions) = (env.states(), env.actions());
        let policy = design.policy.as_ref().map(|p| FloorPolicyDto {
            control: table2(
                states,
                actions,
                &p.environment
                    .iter()
                    .flat_map(Distribution::to_dense)
                    .collect::<Vec<_>>(),
            ),
            power: floor
                .loops
                .iter()
                .zip(&p.power)
                .map(|(l, rows)| {
                    let (rates, _, _, powers) = l.spec.names();
                    let ns = states.len();
                    let table = named(
                        rates,
                        (0..rates.len()).map(|r| {
                            named(
                                states,
                                (0..ns).map(|s| named(powers, rows[r * ns + s].to_dense())),
                            )
                        }),
                    );
                    (l.name.clone(), table)
                })
                .collect(),
        });
        let loops: Vec<LoopDesignDto> = floor
            .loops
            .iter()
            .zip(&design.loops)
            .enumerate()
            .map(|(i, (l, d))| {
                let largest = design.largest_interval.filter(|b| b.loop_index == i);
                loop_design(l, d, largest)
            })
            .collect();
        Self {
            status: design.status.into(),
            method: match design.method {
                FloorMethod::Exact => FloorMethodDto::Exact,
                FloorMethod::Lp => FloorMethodDto::Lp,
            },
            cost: design.cost,
            control_cost: design.control_cost,
            lower_bound: design.lower_bound,
            gap: design.gap,
            policy,
            loops,
            steered_states: design
                .steered_states
                .iter()
                .map(|s| states.name(*s).to_string())
                .collect(),
            verified: design.verified(),
            nodes: design.nodes,
            lp_solves: design.lp_solves,
            elapsed_ms: design.elapsed.as_secs_f64() * 1e3,
        }
    }
}

fn loop_design(l: &FloorLoop, d: &LoopDesign, largest: Option<LargestInterval>) -> LoopDesignDto {
    let (rates, states, _, _) = l.spec.names();
    LoopDesignDto {
        name: l.name.clone(),
        weight: l.weight,
        communication_cost: d.communication_cost,
        weighted_cost: l.weight * d.communication_cost,
        rate_frequency: named(rates, d.rate_frequency.clone()),
        mati_s: d.mati_s,
        interval_s: largest.map_or(l.interval_s, |b| b.interval_s),
        largest_interval_bound_s: largest.map(|b| b.bound_s),
        steered: d
            .steered
            .iter()
            .map(|(r, s)| format!("{}/{}", rates.name(*r), states.name(*s)))
            .collect(),
        verification: LoopVerificationDto {
            evaluation: LoopEvaluationDto::new(l, &d.check),
            matches_program: d.matches_program,
        },
    }
}
