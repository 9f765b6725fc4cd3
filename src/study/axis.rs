//! The values a study parameter takes: listed, or `steps` evenly spaced from `from` to `to`.

use crate::model::ValidationError;

/// Most values one axis may list or generate.
pub const MAX_STEPS: usize = 10_000;

/// A parameter's values, checked finite and non-empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    values: Vec<f64>,
}

impl Axis {
    /// The axis given under `field` by `values`, or by `from`, `to` and `steps` (both ends
    /// included; one step is `from` alone).
    pub fn parse(
        field: &str,
        values: Option<&[f64]>,
        from: Option<f64>,
        to: Option<f64>,
        steps: Option<usize>,
    ) -> Result<Self, ValidationError> {
        let values = match (values, from, to, steps) {
            (Some(v), None, None, None) => {
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(ValidationError::new(
                        format!("{field}.values[{i}]"),
                        "must be a finite number",
                    ));
                }
                v.to_vec()
            }
            (None, Some(from), Some(to), Some(steps)) => {
                for (name, x) in [("from", from), ("to", to)] {
                    if !x.is_finite() {
                        return Err(ValidationError::new(
                            format!("{field}.{name}"),
                            "must be a finite number",
                        ));
                    }
                }
                if steps == 0 {
                    return Err(ValidationError::new(
                        format!("{field}.steps"),
                        "the range is empty: give at least 1 step",
                    ));
                }
                if steps > MAX_STEPS {
                    return Err(too_many(&format!("{field}.steps"), steps));
                }
                if steps == 1 {
                    vec![from]
                } else {
                    let last = (steps - 1) as f64;
                    (0..steps)
                        .map(|k| {
                            let t = k as f64 / last;
                            if k + 1 == steps {
                                to
                            } else {
                                round12(from + t * (to - from))
                            }
                        })
                        .collect()
                }
            }
            (Some(_), _, _, _) => {
                return Err(ValidationError::new(
                    field,
                    "give values, or from, to and steps, not both",
                ));
            }
            _ => {
                return Err(ValidationError::new(
                    field,
                    "give values, or all of from, to and steps",
                ));
            }
        };
        if values.is_empty() {
            return Err(ValidationError::new(
                format!("{field}.values"),
                "the list is empty: give at least one value",
            ));
        }
        if values.len() > MAX_STEPS {
            return Err(too_many(&format!("{field}.values"), values.len()));
        }
        Ok(Self { values })
    }

    /// The values, in the order given.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Never: an axis has at least one value.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// `v` to 12 significant digits, so that a range from 0 to 0.6 in 13 steps gives 0.05 rather
/// than 0.049999999999999996.
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

fn too_many(field: &str, n: usize) -> ValidationError {
    ValidationError::new(
        field,
        format!("at most {MAX_STEPS} values per parameter, got {n}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_include_both_ends() {
        let a = Axis::parse("s", None, Some(0.0), Some(0.6), Some(13)).unwrap();
        assert_eq!(a.values().len(), 13);
        assert_eq!(a.values()[0], 0.0);
        assert_eq!(a.values()[12], 0.6);
        // Rounded to 12 digits: 0.05, not 0.049999999999999996.
        assert_eq!(a.values()[1], 0.05);
        assert_eq!(a.values()[6], 0.3);
        let one = Axis::parse("s", None, Some(0.2), Some(0.6), Some(1)).unwrap();
        assert_eq!(one.values(), &[0.2]);
    }

    #[test]
    fn bad_axes_name_their_field() {
        let err = |r: Result<Axis, ValidationError>| r.unwrap_err().field;
        assert_eq!(
            err(Axis::parse("s", Some(&[]), None, None, None)),
            "s.values"
        );
        assert_eq!(
            err(Axis::parse("s", None, Some(0.0), Some(1.0), Some(0))),
            "s.steps"
        );
        assert_eq!(
            err(Axis::parse("s", None, Some(0.0), Some(1.0), Some(10_001))),
            "s.steps"
        );
        assert_eq!(err(Axis::parse("s", None, Some(0.0), None, Some(3))), "s");
        assert_eq!(
            err(Axis::parse("s", Some(&[1.0]), Some(0.0), None, None)),
            "s"
        );
    }
}
