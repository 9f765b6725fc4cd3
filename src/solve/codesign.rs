//! The co-design entry point: run a method, then turn its occupation measure into the answer and
//! check the returned policy independently.

use std::time::Duration;

use thiserror::Error;

use super::branch::{branch_and_bound, relative_gap};
use super::lp::LpEngine;
use super::one_norm::solve_one_norm;
use super::options::SolveOptions;
use super::outcome::{SdpDiagnostics, Solver, Status};
use super::program::{Model, OccupationProgram};
use super::report::{SolvedPolicy, clean, policies};
use super::sdp::{MAX_SDP_VARS, sdp};
use super::separation::separation;
use super::verification::{Verification, verify};
use crate::analysis::RateTransitions;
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
    /// `sdp` lifts to an `(n + 1) x (n + 1)` moment matrix; `n` is capped.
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
    /// The contraction level the solve used.
    pub lambda_bar: f64,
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

/// Solves the co-design problem of `spec` at `lambda_bar` with `method` on `model`.
pub fn codesign(
    spec: &Spec,
    model: Model,
    method: Method,
    lambda_bar: f64,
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
        Method::Lp => solve_one_norm(&program, lambda_bar, &mut solver),
        Method::Sdp => sdp(&program, lambda_bar, options, &mut solver),
        Method::Separation => separation(spec, model, lambda_bar, options, &mut solver),
    };
    let occupation = result.x.as_ref().map(|x| clean(&program, spec, x));
    let cost = occupation.as_ref().map(|x| program.cost_breakdown(x));
    let policy = occupation.as_ref().map(|x| policies(&program, spec, x));
    let total = cost.map(|(c, m)| c + m);
    let required_lambda_bar = occupation.as_ref().map(|x| program.required_lambda_bar(x));
    let verification = policy
        .as_ref()
        .zip(total.zip(required_lambda_bar))
        .map(|(p, (c, level))| verify(spec, &p.policy, lambda_bar, c, level));
    Ok(Codesign {
        status: result.status,
        model,
        lambda_bar,
        // In the program's cost unit, where the gap's floor of 1e-12 is meaningful.
        gap: total
            .zip(result.lower_bound)
            .map(|(c, lb)| relative_gap(c / program.cost_scale, lb / program.cost_scale)),
        lower_bound: result.lower_bound,
        cost,
        pbar: occupation.as_ref().map(|x| program.pbar(x)),
        required_lambda_bar,
        verification,
        occupation,
        policy,
        nodes: result.nodes,
        lp_solves: result.lp_solves,
        elapsed: control.elapsed(),
        sdp: result.sdp,
    })
}
