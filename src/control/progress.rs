//! What long work reports while it runs.

use std::time::Duration;

/// A snapshot of work in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// A branch-and-bound search (`exact`, `separation`).
    Search {
        /// Nodes processed so far.
        nodes: u64,
        /// LP solves so far.
        lp_solves: u64,
        /// Cost of the best feasible solution so far.
        incumbent: Option<f64>,
        /// Best proven lower bound so far.
        bound: Option<f64>,
        /// `(incumbent - bound) / incumbent`, when both are known.
        gap: Option<f64>,
        /// Time since the work started.
        elapsed: Duration,
    },
    /// Monte Carlo runs.
    Runs {
        /// Runs finished so far.
        done: u64,
        /// Runs asked for.
        total: u64,
        /// Time since the work started.
        elapsed: Duration,
    },
}
