//! The independent check of every co-design answer: its policy run through the evaluation
//! engine of `/v1/stability`, compared with what the program said.

use crate::analysis::{EvaluationError, LEVEL_TOLERANCE, evaluate, meets_level};
use crate::model::{Policy, Spec};

/// Relative slack on the cost when the evaluated policy is compared with the program's answer:
/// the program's cost is a simplex optimum proven to 1e-9, the evaluation's a stationary solve;
/// 1e-7 leaves room for the policy's rounding of near-zero masses.
pub const COST_TOLERANCE: f64 = 1e-7;

/// What the evaluation engine says of a returned policy.
#[derive(Debug, Clone, PartialEq)]
pub enum Verification {
    /// The policy was evaluated.
    Evaluated {
        /// Long-run cost of the policy in the closed loop.
        cost: f64,
        /// Smallest `lambda_bar` the policy meets in the closed loop (infinity norm).
        required_lambda_bar: f64,
        /// Whether it meets the level designed for, within [`LEVEL_TOLERANCE`]; for a design
        /// without a level (almost sure), whether every reachable closed class is certified.
        satisfied: bool,
        /// Whether its cost (within [`COST_TOLERANCE`] relative) and level (within
        /// [`LEVEL_TOLERANCE`]) are the program's. Always true for the joint model; the paper
        /// model's decomposition can differ from the loop it describes.
        matches_program: bool,
    },
    /// The policy has no single long-run behaviour to evaluate.
    Failed(EvaluationError),
}

/// Evaluates `policy` on `spec` for a loop starting in `initial` and compares it with the
/// program's `cost` and `required_lambda_bar`, and with the level `lambda_bar` designed for, if
/// any.
pub fn verify(
    spec: &Spec,
    policy: &Policy,
    initial: (usize, usize),
    lambda_bar: Option<f64>,
    cost: f64,
    required_lambda_bar: f64,
) -> Verification {
    match evaluate(spec, policy, initial) {
        Ok(eval) => {
            let eval_cost = eval.total_cost();
            let level_close =
                (required_lambda_bar - eval.required_lambda_bar).abs() <= LEVEL_TOLERANCE;
            let cost_close = (cost - eval_cost).abs() <= COST_TOLERANCE * cost.abs().max(1.0);
            Verification::Evaluated {
                cost: eval_cost,
                required_lambda_bar: eval.required_lambda_bar,
                satisfied: lambda_bar.is_some_and(|lb| meets_level(eval.required_lambda_bar, lb)),
                matches_program: level_close && cost_close,
            }
        }
        Err(e) => Verification::Failed(e),
    }
}
