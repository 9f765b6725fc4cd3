//! The co-design entry point: run a method, then turn its occupation measure into the answer and
//! check the returned policy independently.

use std::time::Duration;

use thiserror::Error;

use super::almost_sure::{IntervalTarget, almost_sure, steer_unvisited};
use super::branch::{branch_and_bound, relative_gap};
use super::curve::{Curve, almost_sure_curve};
use super::lp::{Fallback, LpEngine};
use super::mdp::PolicyIteration;
use super::one_norm::solve_one_norm;
use super::options::SolveOptions;
use super::outcome::MethodResult;
use super::outcome::{SdpDiagnostics, Solver, Status};
use super::program::{Model, OccupationProgram};
use super::report::{SolvedPolicy, clean, policies};
use super::requirement::Requirement;
use super::sdp::{MAX_SDP_VARS, sdp};
use super::separation::separation;
use super::verification::{Verification, verify};
use crate::analysis::{BoxCertificates, RateTransitions, policy_certificates};
use crate::control::Control;
use crate::model::Spec;

/// Which method (mathematics section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Global optimum of the infinity-norm program by branch-and-bound, with a certified gap.
    Exact,
    /// The one-norm LP of Theorem 4.
    Lp,
    /// The Shor + RLT relaxation of Theorem 3 for two-rate channels.
    Sdp,
    /// Control first for its own cost, then power under stability (the paper's baseline).
    Separation,
}

/// A method that cannot run on this instance.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    /// `sdp` needs exactly two rates.
    #[error("the sdp method needs exactly two rates (Theorem 3), the instance has {0}")]
    SdpNeedsTwoRates(usize),
    /// `sdp` accepts at most [`MAX_SDP_VARS`] occupation variables.
    #[error(
        "the sdp method accepts at most {MAX_SDP_VARS} occupation variables, the instance has {0}"
    )]
    SdpTooLarge(usize),
}

/// The answer to a co-design request.
#[derive(Debug, Clone)]
pub struct Codesign {
    /// How the solve ended.
    pub status: Status,
    /// The model solved.
    pub model: Model,
    /// The contraction level the solve used (Theorem 1's condition); none for an almost-sure
    /// design.
    pub lambda_bar: Option<f64>,
    /// The interval an almost-sure design certifies: the one asked for, or the largest.
    pub interval_s: Option<f64>,
    /// The almost-sure certificates of the returned policy (almost-sure designs).
    pub almost_sure: Option<AlmostSureVerification>,
    /// Cleaned occupation measure of the answer, in the model's layout.
    pub occupation: Option<Vec<f64>>,
    /// Long-run (communication, control) cost of the occupation measure.
    pub cost: Option<(f64, f64)>,
    /// Proven lower bound on the optimal cost.
    pub lower_bound: Option<f64>,
    /// Relative gap between `cost` and `lower_bound`.
    pub gap: Option<f64>,
    /// `Pbar` of the occupation measure.
    pub pbar: Option<RateTransitions>,
    /// Smallest `lambda_bar` the occupation measure meets (infinity norm).
    pub required_lambda_bar: Option<f64>,
    /// The policies.
    pub policy: Option<SolvedPolicy>,
    /// The returned policy run through the evaluation engine of `/v1/stability`.
    pub verification: Option<Verification>,
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// LP (and SDP) solves.
    pub lp_solves: u64,
    /// Wall-clock time of the solve.
    pub elapsed: Duration,
    /// `sdp` diagnostics.
    pub sdp: Option<SdpDiagnostics>,
}

impl Codesign {
    /// The long-run total cost, communication plus control, when there is a policy.
    pub fn total_cost(&self) -> Option<f64> {
        self.cost.map(|(c, m)| c + m)
    }

    /// The answer of a solve never started: its control was cancelled or past its deadline
    /// before it began (a study's later points), so nothing was built or solved.
    pub fn unstarted(status: Status, model: Model, lambda_bar: Option<f64>) -> Self {
        Self {
            status,
            model,
            lambda_bar,
            interval_s: None,
            almost_sure: None,
            occupation: None,
            cost: None,
            lower_bound: None,
            gap: None,
            pbar: None,
            required_lambda_bar: None,
            policy: None,
            verification: None,
            nodes: 0,
            lp_solves: 0,
            elapsed: Duration::ZERO,
            sdp: None,
        }
    }
}

/// Solves the co-design problem of `spec` under `requirement`: at a level with `method`, or
/// almost surely by one LP. A control already cancelled or past its deadline answers at once,
/// `cancelled` or `time_limit`, without building the program.
pub fn design(
    spec: &Spec,
    model: Model,
    method: Method,
    requirement: Requirement,
    options: &SolveOptions,
    control: &Control,
    engine: &dyn LpEngine,
) -> Result<Codesign, SolveError> {
    let stopped = if control.is_cancelled() {
        Some(Status::Cancelled)
    } else if control.is_expired() {
        Some(Status::TimeLimit)
    } else {
        None
    };
    if let Some(status) = stopped {
        let lambda_bar = match requirement {
            Requirement::Level { lambda_bar, .. } => Some(lambda_bar),
            Requirement::AlmostSure { .. } => None,
        };
        return Ok(Codesign::unstarted(status, model, lambda_bar));
    }
    match requirement {
        Requirement::Level {
            lambda_bar,
            initial,
        } => codesign(
            spec, model, method, lambda_bar, initial, options, control, engine,
        ),
        Requirement::AlmostSure {
            growth_rate,
            target,
            initial,
        } => Ok(codesign_almost_sure(
            spec,
            model,
            growth_rate,
            target,
            initial,
            control,
            engine,
        )),
    }
}

/// Solves the co-design problem of `spec` at `lambda_bar` with `method` on `model`; the answer's
/// policy is verified for a loop starting in `initial = (rate, state)`.
#[allow(clippy::too_many_arguments)]
pub fn codesign(
    spec: &Spec,
    model: Model,
    method: Method,
    lambda_bar: f64,
    initial: (usize, usize),
    options: &SolveOptions,
    control: &Control,
    engine: &dyn LpEngine,
) -> Result<Codesign, SolveError> {
    let program = OccupationProgram::new(spec, model);
    if method == Method::Sdp {
        if spec.n_rates() != 2 {
            return Err(SolveError::SdpNeedsTwoRates(spec.n_rates()));
        }
        if program.n_vars() > MAX_SDP_VARS {
            return Err(SolveError::SdpTooLarge(program.n_vars()));
        }
    }
    let mut solver = Solver::new(engine, control);
    let result = match method {
        Method::Exact => branch_and_bound(&program, lambda_bar, options, &mut solver),
        Method::Lp => {
            let structured = floor_engine(spec, model, engine);
            let engine: &dyn LpEngine = match &structured {
                Some(structured) => structured,
                None => engine,
            };
            solve_one_norm(&program, lambda_bar, &mut Solver::new(engine, control))
        }
        Method::Sdp => sdp(&program, lambda_bar, options, &mut solver),
        Method::Separation => separation(spec, model, lambda_bar, options, &mut solver),
    };
    let mut out = answer(spec, &program, result, control);
    out.verification = verify_answer(spec, &out, Some(lambda_bar), initial);
    out.lambda_bar = Some(lambda_bar);
    Ok(out)
}

/// Chains of this many (rate, state) pairs or more have their single LP (almost-sure, or the
/// one-norm program of `lp`) solved by policy iteration first (mathematics section 12): on a
/// 4 x 4 floor (48 pairs) it is as fast as the boxed simplex, on a 6 x 6 floor (108) 1.3 times
/// and on a 20 x 20 floor 24 times faster. Smaller chains keep the simplex, and the vertex it
/// picks among equal optima.
pub const POLICY_ITERATION_FROM: usize = 100;

/// Policy iteration falling back to `engine`, for the joint model's LPs on chains of
/// [`POLICY_ITERATION_FROM`] pairs or more; `None` (use `engine`) otherwise.
fn floor_engine<'a>(
    spec: &'a Spec,
    model: Model,
    engine: &'a dyn LpEngine,
) -> Option<Fallback<PolicyIteration<'a>, &'a dyn LpEngine>> {
    let large = spec.n_rates() * spec.n_states() >= POLICY_ITERATION_FROM;
    (model == Model::Joint && large).then(|| Fallback(PolicyIteration::new(spec), engine))
}

/// The cheapest policy whose loop is almost surely stable at the interval `target` asks for
/// (mathematics section 9), one LP on `model`; `growth_rate` is the box's `L_b` and `initial` the
/// `(rate, state)` the loop starts in. The policy's zero-mass states are steered into the
/// certified class (joint model), and its certificates are checked on every closed class the
/// chain reaches from `initial`.
pub fn codesign_almost_sure(
    spec: &Spec,
    model: Model,
    growth_rate: f64,
    target: IntervalTarget,
    initial: (usize, usize),
    control: &Control,
    engine: &dyn LpEngine,
) -> Codesign {
    let program = OccupationProgram::new(spec, model);
    let structured = Fallback(PolicyIteration::new(spec), engine);
    let engine: &dyn LpEngine =
        if model == Model::Joint && spec.n_rates() * spec.n_states() >= POLICY_ITERATION_FROM {
            &structured
        } else {
            engine
        };
    let mut solver = Solver::new(engine, control);
    let (result, interval_s) = almost_sure(&program, growth_rate, target, &mut solver);
    let mut out = answer(spec, &program, result, control);
    out.interval_s = interval_s;
    let steered = out
        .policy
        .as_mut()
        .map(|p| steer_unvisited(spec, p))
        .unwrap_or_default();
    out.verification = verify_answer(spec, &out, None, initial);
    out.almost_sure = out.policy.as_ref().zip(interval_s).map(|(p, t)| {
        let certificates = policy_certificates(spec, &p.policy, initial, growth_rate).ok();
        let all_classes_certified = certificates.as_ref().is_some_and(|c| {
            c.classes
                .iter()
                .all(|class| class.mati_s(growth_rate) >= t * (1.0 - INTERVAL_TOLERANCE))
        });
        AlmostSureVerification {
            growth_rate,
            certificates,
            all_classes_certified,
            steered,
        }
    });
    if let (Some(Verification::Evaluated { satisfied, .. }), Some(check)) =
        (out.verification.as_mut(), out.almost_sure.as_ref())
    {
        *satisfied = check.all_classes_certified;
    }
    out
}

/// The almost-sure design's cost at every interval from 0 to the largest certified one, by its
/// exact breakpoints ([`super::curve`]), on `model` for a box growing at `growth_rate`.
pub fn almost_sure_tradeoff(
    spec: &Spec,
    model: Model,
    growth_rate: f64,
    control: &Control,
    engine: &dyn LpEngine,
) -> Curve {
    let program = OccupationProgram::new(spec, model);
    let mut solver = Solver::new(engine, control);
    almost_sure_curve(&program, growth_rate, &mut solver)
}

/// Relative slack on `T <= T_as` when a returned policy's classes are checked: the LP meets its
/// row to its feasibility tolerance.
pub const INTERVAL_TOLERANCE: f64 = 1e-9;

/// What an almost-sure design's policy certifies on the closed classes it reaches.
#[derive(Debug, Clone, PartialEq)]
pub struct AlmostSureVerification {
    /// The box growth rate `L_b` used.
    pub growth_rate: f64,
    /// The certificates of every reachable closed class; none when the chain could not be
    /// solved.
    pub certificates: Option<BoxCertificates>,
    /// Whether every reachable closed class is certified at the interval designed for.
    pub all_classes_certified: bool,
    /// The zero-mass `(rate, state)` rows steered into the certified class.
    pub steered: Vec<(usize, usize)>,
}

/// The answer for `result` of a method on `program`, before it is verified.
fn answer(
    spec: &Spec,
    program: &OccupationProgram,
    result: MethodResult,
    control: &Control,
) -> Codesign {
    let occupation = result.x.as_ref().map(|x| clean(program, spec, x));
    let cost = occupation.as_ref().map(|x| program.cost_breakdown(x));
    let policy = occupation.as_ref().map(|x| policies(program, spec, x));
    let total = cost.map(|(c, m)| c + m);
    // The answer's cost is that of the cleaned occupation measure, which can sit a round-off
    // below the point a bound was clamped to; a bound above the answer's own cost says nothing
    // the cost does not, so it is the cost (still a valid lower bound).
    let lower_bound = match (result.lower_bound, total) {
        (Some(lb), Some(c)) => Some(lb.min(c)),
        (lb, _) => lb,
    };
    Codesign {
        status: result.status,
        model: program.model,
        lambda_bar: None,
        interval_s: None,
        almost_sure: None,
        // In the program's cost unit, where the gap's floor of 1e-12 is meaningful.
        gap: total
            .zip(lower_bound)
            .map(|(c, lb)| relative_gap(c / program.cost_scale, lb / program.cost_scale)),
        lower_bound,
        cost,
        pbar: occupation.as_ref().map(|x| program.pbar(x)),
        required_lambda_bar: occupation.as_ref().map(|x| program.required_lambda_bar(x)),
        verification: None,
        occupation,
        policy,
        nodes: result.nodes,
        lp_solves: result.lp_solves,
        elapsed: control.elapsed(),
        sdp: result.sdp,
    }
}

/// The returned policy re-evaluated from `initial`, against `lambda_bar` when the design had one.
fn verify_answer(
    spec: &Spec,
    out: &Codesign,
    lambda_bar: Option<f64>,
    initial: (usize, usize),
) -> Option<Verification> {
    let total = out.cost.map(|(c, m)| c + m);
    out.policy
        .as_ref()
        .zip(total.zip(out.required_lambda_bar))
        .map(|(p, (c, level))| verify(spec, &p.policy, initial, lambda_bar, c, level))
}
