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

/// Checks that `value` is finite and not negative.
pub fn non_negative(field: &str, value: f64) -> Result<f64, ValidationError> {
    if !value.is_finite() || value < 0.0 {
        return Err(ValidationError::new(
            field,
            format!("must be a finite number >= 0, got {value}"),
        ));
    }
    Ok(value)
}

/// Checks that `value` is finite and strictly positive.
pub fn positive(field: &str, value: f64) -> Result<f64, ValidationError> {
    if !value.is_finite() || value <= 0.0 {
        return Err(ValidationError::new(
            field,
            format!("must be a finite number > 0, got {value}"),
        ));
    }
    Ok(value)
}
