//! What a method returns before its answer is turned into policies.

use std::time::Duration;

use super::lp::{Basis, LinearProgram, LpEngine, LpOutcome, Recost, Solved};
use crate::control::{Control, Limit};

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Optimal within the requested gap.
    Optimal,
    /// A feasible solution with a proven bound whose gap the method cannot close (`sdp`).
    Feasible,
    /// Only a lower bound: the method found no feasible solution (`sdp`).
    BoundOnly,
    /// No policy meets the constraints.
    Infeasible,
    /// The time limit stopped the search; the best solution and bound so far are reported.
    TimeLimit,
    /// The node limit stopped the search.
    NodeLimit,
    /// The LP or SDP engine failed.
    NumericalError,
    /// The solve was cancelled (its client went away).
    Cancelled,
}

impl Status {
    /// The snake_case name used in responses.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::Feasible => "feasible",
            Status::BoundOnly => "bound_only",
            Status::Infeasible => "infeasible",
            Status::TimeLimit => "time_limit",
            Status::NodeLimit => "node_limit",
            Status::NumericalError => "numerical_error",
            Status::Cancelled => "cancelled",
        }
    }
}

/// Theorem 3 diagnostics of the `sdp` method.
#[derive(Debug, Clone, PartialEq)]
pub struct SdpDiagnostics {
    /// Whether the symmetric part of `Q_i` is positive semidefinite, per rate `i` (Theorem 3's
    /// condition for the quadratic constraints to be convex).
    pub q_psd: Vec<bool>,
    /// Smallest eigenvalue of the symmetric part of each `Q_i`.
    pub q_min_eigenvalue: Vec<f64>,
    /// Whether the moment matrix is numerically rank one (the relaxation is then exact).
    pub rank_one: bool,
    /// Ratio of the second to the first eigenvalue of the moment matrix.
    pub eigenvalue_ratio: f64,
    /// Whether the point read off the moment matrix was feasible and became the answer.
    pub extracted: bool,
}

/// A method's answer: the occupation measure of its best solution, its bound and its effort.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodResult {
    /// How it ended.
    pub status: Status,
    /// Occupation measure of the best feasible solution, if any.
    pub x: Option<Vec<f64>>,
    /// Proven lower bound on the optimal cost, if any, in the spec's cost unit.
    pub lower_bound: Option<f64>,
    /// Branch-and-bound nodes processed.
    pub nodes: u64,
    /// LP solves.
    pub lp_solves: u64,
    /// Diagnostics of the `sdp` method.
    pub sdp: Option<SdpDiagnostics>,
}

impl MethodResult {
    /// A result with only a status.
    pub fn bare(status: Status) -> Self {
        Self {
            status,
            x: None,
            lower_bound: None,
            nodes: 0,
            lp_solves: 0,
            sdp: None,
        }
    }
}

/// An engine that counts its solves and respects the solve's deadline.
pub struct Solver<'a> {
    engine: &'a dyn LpEngine,
    /// The solve's control.
    pub control: &'a Control,
    /// LP solves so far.
    pub solves: u64,
}

impl<'a> Solver<'a> {
    /// Wraps `engine` under `control`.
    pub fn new(engine: &'a dyn LpEngine, control: &'a Control) -> Self {
        Self {
            engine,
            control,
            solves: 0,
        }
    }

    /// A solver of its own with the same engine and control, for work beside this one's; its
    /// solves are counted apart.
    pub fn fork(&self) -> Solver<'a> {
        Solver::new(self.engine, self.control)
    }

    /// Solves `lp` with the time left (at least a millisecond, so that the engine answers).
    pub fn solve(&mut self, lp: &LinearProgram) -> LpOutcome {
        self.solve_from(lp, None).outcome
    }

    /// Solves `lp` from `start`, the basis of an LP of the same shape, where the engine can.
    pub fn solve_from(&mut self, lp: &LinearProgram, start: Option<&Basis>) -> Solved {
        if self.control.is_cancelled() {
            return Self::cut_short();
        }
        self.solves += 1;
        self.engine.solve_from(lp, &self.limit(), start)
    }

    /// The answer of an LP not started because the work was cancelled: the engine would only
    /// build its first basis (milliseconds for thousands of variables) to stop at once.
    fn cut_short() -> Solved {
        LpOutcome::Failed(super::lp::LpFailure::TimeLimit).into()
    }

    /// A run of LPs with the rows and bounds of `lp` under changing costs, from `start`; each
    /// goes through [`Self::solve_recost`].
    pub fn recost(&self, lp: &LinearProgram, start: Option<&Basis>) -> Box<dyn Recost + 'a> {
        self.engine.recost(lp, start)
    }

    /// Solves `lp` (another cost) in `run`.
    pub fn solve_recost(&mut self, run: &mut dyn Recost, lp: &LinearProgram) -> Solved {
        if self.control.is_cancelled() {
            return Self::cut_short();
        }
        self.solves += 1;
        run.solve(lp, &self.limit())
    }

    /// The status of work an LP cut short: `cancelled` when the control was cancelled, else
    /// `time_limit`.
    pub fn stopped(&self) -> Status {
        if self.control.is_cancelled() {
            Status::Cancelled
        } else {
            Status::TimeLimit
        }
    }

    /// The control's deadline, at least a millisecond away so that the engine answers, and its
    /// cancellation, which stops an LP between two iterations.
    fn limit(&self) -> Limit {
        self.control.limit(Duration::from_millis(1))
    }
}
