//! What a co-design must certify, resolved from the request's stability parameters.

use super::almost_sure::IntervalTarget;
use crate::analysis::{Certificate, StabilityParams};
use crate::model::ValidationError;

/// The condition a co-design's policy must meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Requirement {
    /// Theorem 1's infinity-norm condition at this level (certificates `theorem1` and
    /// `theorem1_linear`), by one of the methods.
    Level {
        /// The contraction level.
        lambda_bar: f64,
        /// The `(rate, state)` the loop starts in, where the returned policy is verified from.
        initial: (usize, usize),
    },
    /// Almost-sure stability of the box-quantizer loop (certificate `almost_sure`): one LP.
    AlmostSure {
        /// The box's growth rate `L_b`, per second.
        growth_rate: f64,
        /// The interval to certify, or the largest.
        target: IntervalTarget,
        /// The `(rate, state)` the loop starts in.
        initial: (usize, usize),
    },
}

impl Requirement {
    /// The requirement of `params` for a loop starting at `initial`.
    pub fn from_params(
        params: &StabilityParams,
        initial: (usize, usize),
    ) -> Result<Self, ValidationError> {
        match params.certificate {
            Certificate::Theorem1 | Certificate::Theorem1Linear => {
                let lambda_bar = params.lambda_bar.ok_or_else(|| {
                    ValidationError::new(
                        "stability.lambda_bar",
                        match params.certificate {
                            Certificate::Theorem1 => {
                                "is required: give lambda_bar, or interval_s with L and zeta"
                            }
                            _ => "is required: give lambda_bar or interval_s",
                        },
                    )
                })?;
                Ok(Requirement::Level {
                    lambda_bar,
                    initial,
                })
            }
            Certificate::AlmostSure => {
                let linear = params
                    .linear
                    .expect("the almost-sure certificate is resolved with a plant");
                let target = match (params.interval_s, params.maximize_interval) {
                    (Some(t), false) => IntervalTarget::Interval(t),
                    (None, true) => IntervalTarget::Largest,
                    _ => {
                        return Err(ValidationError::new(
                            "stability.interval_s",
                            "is required with certificate almost_sure, unless maximize_interval \
                             is true",
                        ));
                    }
                };
                Ok(Requirement::AlmostSure {
                    growth_rate: linear.growth_rate,
                    target,
                    initial,
                })
            }
            Certificate::FirstMoment | Certificate::MeanSquare => Err(ValidationError::new(
                "stability.certificate",
                format!(
                    "{} evaluates a given policy (/v1/stability); a co-design takes theorem1, \
                     theorem1_linear or almost_sure",
                    params.certificate.name()
                ),
            )),
        }
    }
}
