use thiserror::Error;

/// Input that does not describe a valid model. `field` is the path of the offending value in the
/// request (`channel.r1.s1.L`, `rates[0].lambda`); `message` says what is wrong with it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field}: {message}")]
pub struct ValidationError {
    /// Dotted path of the offending field in the request body.
    pub field: String,
    /// What is wrong, with the offending value.
    pub message: String,
}

impl ValidationError {
    /// An error at `field` with the given message.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// `value` as an error message shows it: in exponent form when plain digits would run long.
pub fn shown(value: f64) -> String {
    let magnitude = value.abs();
    if value.is_finite() && magnitude != 0.0 && !(1e-6..1e16).contains(&magnitude) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// Checks that `value` is finite and not negative.
pub fn non_negative(field: &str, value: f64) -> Result<f64, ValidationError> {
    if !value.is_finite() || value < 0.0 {
        return Err(ValidationError::new(
            field,
            format!("must be a finite number >= 0, got {}", shown(value)),
        ));
    }
    Ok(value)
}

/// The largest cost accepted: sums of a rate's, a power's and a per-state cost, and the
/// occupation-weighted totals, must stay finite.
pub const MAX_COST: f64 = 1e300;

/// Checks that a cost is finite, `>= 0` and at most [`MAX_COST`].
pub fn cost(field: &str, value: f64) -> Result<f64, ValidationError> {
    if !value.is_finite() || !(0.0..=MAX_COST).contains(&value) {
        return Err(ValidationError::new(
            field,
            format!(
                "must be a finite cost between 0 and {MAX_COST:e}, got {}",
                shown(value)
            ),
        ));
    }
    Ok(value)
}

/// Checks that `value` is finite and strictly positive.
pub fn positive(field: &str, value: f64) -> Result<f64, ValidationError> {
    if !value.is_finite() || value <= 0.0 {
        return Err(ValidationError::new(
            field,
            format!("must be a finite number > 0, got {}", shown(value)),
        ));
    }
    // A subnormal constant is degenerate: its reciprocal overflows, and a bound computed from it
    // would be infinite.
    if value < f64::MIN_POSITIVE {
        return Err(ValidationError::new(
            field,
            format!(
                "must be at least {:e}, the smallest normal number, got {}",
                f64::MIN_POSITIVE,
                shown(value)
            ),
        ));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_shown_short() {
        assert_eq!(shown(-1.0), "-1");
        assert_eq!(shown(0.9), "0.9");
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(2.5e-9), "2.5e-9");
        assert_eq!(shown(f64::INFINITY), "inf");
        let err = cost("rates[0].cost", 1e301).unwrap_err();
        assert_eq!(
            err.to_string(),
            "rates[0].cost: must be a finite cost between 0 and 1e300, got 1e301"
        );
    }
}
