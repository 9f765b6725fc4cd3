use std::time::Duration;

use crate::model::ValidationError;

/// Most branch-and-bound nodes a solve may ask for: more than any time limit lets it process.
pub const MAX_NODES: u64 = 1_000_000_000_000;

/// Limits and tolerances of a solve, checked like Clarabel's settings builder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Relative optimality gap at which `exact` stops, in `[1e-9, 1)`. Default `1e-6`.
    pub gap: f64,
    /// Wall-clock budget. Default 10 s.
    pub time_limit: Duration,
    /// Most branch-and-bound nodes. Default 1,000,000.
    pub max_nodes: u64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            gap: 1e-6,
            time_limit: Duration::from_secs(10),
            max_nodes: 1_000_000,
        }
    }
}

impl SolveOptions {
    /// Checks the options against the service's cap on the time limit.
    pub fn validate(&self, max_time_limit: Duration) -> Result<(), ValidationError> {
        if !(self.gap >= 1e-9 && self.gap < 1.0) {
            return Err(ValidationError::new(
                "options.gap",
                format!("must lie in [1e-9, 1), got {}", self.gap),
            ));
        }
        if self.time_limit.is_zero() || self.time_limit > max_time_limit {
            return Err(ValidationError::new(
                "options.time_limit_ms",
                format!(
                    "must lie in [1, {}], got {}",
                    max_time_limit.as_millis(),
                    self.time_limit.as_millis()
                ),
            ));
        }
        if !(1..=MAX_NODES).contains(&self.max_nodes) {
            return Err(ValidationError::new(
                "options.max_nodes",
                format!("must lie in [1, {MAX_NODES}], got {}", self.max_nodes),
            ));
        }
        Ok(())
    }
}
