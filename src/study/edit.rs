//! What a study parameter names in a request document, and how a value is written into a copy.
//!
//! Parameters:
//! - `lambda_bar`, `interval_s`: the stability level or interval (the other is removed, and
//!   `maximize_interval` with them);
//! - `weight`: `w` in `[0, 1]` weighs communication against control, their costs times `w` and
//!   `1 - w` (the Pareto front of the two by weighting);
//! - `scale.communication`: a factor on every communication cost (rates', powers' and
//!   `comm_cost`); `scale.control`: on every control cost; `scale.power.<name>`: on one power's;
//! - a JSON Pointer (RFC 6901) to any number of the request, such as `/channel/r1/s1/H/r1`. An
//!   absent entry of an existing object counts as 0 (the tables' convention). With `complement`,
//!   another entry of the same object absorbs the change, so that a distribution's row keeps
//!   its sum.

use serde_json::{Map, Value};
use thiserror::Error;

use crate::model::ValidationError;

/// A change a study makes to its request.
#[derive(Debug, Clone, PartialEq)]
pub enum Edit {
    /// `stability.lambda_bar`.
    LambdaBar,
    /// `stability.interval_s`.
    IntervalS,
    /// Communication costs times `w`, control costs times `1 - w`.
    Weight,
    /// A factor on every communication cost.
    ScaleCommunication,
    /// A factor on every control cost.
    ScaleControl,
    /// A factor on the cost of the power at this index.
    ScalePower(usize),
    /// The number at a JSON Pointer.
    Pointer {
        /// The pointer's tokens, unescaped.
        path: Vec<String>,
        /// The entry of the same object that absorbs the change.
        complement: Option<String>,
    },
}

/// Why a value cannot be written.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EditError {
    /// The value breaks what the request needs (a scale below 0, a row the complement cannot
    /// absorb).
    #[error("{0}")]
    Invalid(String),
}

/// The study's own members, which a parameter may not point into.
const STUDY_KEYS: [&str; 2] = ["sweep", "tradeoff"];

impl Edit {
    /// The edit named `parameter` (under `field`), checked against the request `doc`;
    /// `complement` is only for pointers.
    pub fn parse(
        field: &str,
        parameter: &str,
        complement: Option<&str>,
        doc: &Value,
    ) -> Result<Self, ValidationError> {
        let err = |message: String| ValidationError::new(field, message);
        let edit = match parameter {
            "lambda_bar" => Edit::LambdaBar,
            "interval_s" => Edit::IntervalS,
            "weight" => Edit::Weight,
            "scale.communication" => Edit::ScaleCommunication,
            "scale.control" => Edit::ScaleControl,
            p if p.starts_with("scale.power.") => {
                let name = &p["scale.power.".len()..];
                let powers = doc.get("powers").and_then(Value::as_array);
                let index = powers.and_then(|ps| {
                    ps.iter()
                        .position(|q| q.get("name").and_then(Value::as_str) == Some(name))
                });
                Edit::ScalePower(index.ok_or_else(|| err(format!("unknown power {name:?}")))?)
            }
            p if p.starts_with('/') => {
                let path: Vec<String> = p[1..]
                    .split('/')
                    .map(|t| t.replace("~1", "/").replace("~0", "~"))
                    .collect();
                check_pointer(field, p, &path, complement, doc)?;
                Edit::Pointer {
                    path,
                    complement: complement.map(str::to_string),
                }
            }
            other => {
                return Err(err(format!(
                    "unknown parameter {other:?}: give lambda_bar, interval_s, \
                     weight, scale.communication, scale.control, scale.power.<name>, or a JSON Pointer \
                     such as /channel/r1/s1/H/r1"
                )));
            }
        };
        if complement.is_some() && !matches!(edit, Edit::Pointer { .. }) {
            return Err(ValidationError::new(
                field.replace(".parameter", ".complement"),
                "complement applies to a JSON Pointer parameter only",
            ));
        }
        Ok(edit)
    }

    /// Writes `value` into `doc`.
    pub fn apply(&self, doc: &mut Value, value: f64) -> Result<(), EditError> {
        match self {
            Edit::LambdaBar => set_stability(doc, "lambda_bar", "interval_s", value),
            Edit::IntervalS => set_stability(doc, "interval_s", "lambda_bar", value),
            Edit::Weight => {
                if !(0.0..=1.0).contains(&value) {
                    return Err(EditError::Invalid(format!(
                        "a weight must be in [0, 1], got {value}"
                    )));
                }
                Edit::ScaleCommunication.apply(doc, value)?;
                Edit::ScaleControl.apply(doc, 1.0 - value)
            }
            Edit::ScaleCommunication => {
                check_scale(value)?;
                for list in ["rates", "powers"] {
                    if let Some(items) = doc.get_mut(list).and_then(Value::as_array_mut) {
                        items
                            .iter_mut()
                            .for_each(|i| scale(i.get_mut("cost"), value));
                    }
                }
                scale_all(doc.get_mut("comm_cost"), value);
                Ok(())
            }
            Edit::ScaleControl => {
                check_scale(value)?;
                scale_all(doc.pointer_mut("/environment/cost"), value);
                Ok(())
            }
            Edit::ScalePower(p) => {
                check_scale(value)?;
                scale(doc.pointer_mut(&format!("/powers/{p}/cost")), value);
                Ok(())
            }
            Edit::Pointer { path, complement } => {
                let (last, parent) = path.split_last().expect("a pointer has a token");
                let parent = resolve_mut(doc, parent).expect("checked at parse");
                match parent {
                    Value::Object(map) => {
                        let old = map.get(last).and_then(Value::as_f64).unwrap_or(0.0);
                        if let Some(c) = complement {
                            let rest = map.get(c).and_then(Value::as_f64).unwrap_or(0.0);
                            let absorbed = rest + old - value;
                            if absorbed < -1e-12 {
                                return Err(EditError::Invalid(format!(
                                    "the complement {c:?} would become {absorbed}: the row \
                                     cannot keep its sum"
                                )));
                            }
                            map.insert(c.clone(), number(absorbed.max(0.0)));
                        }
                        map.insert(last.clone(), number(value));
                    }
                    Value::Array(items) => {
                        let i: usize = last.parse().expect("checked at parse");
                        items[i] = number(value);
                    }
                    _ => unreachable!("checked at parse"),
                }
                Ok(())
            }
        }
    }
}

fn number(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

fn check_scale(value: f64) -> Result<(), EditError> {
    if value >= 0.0 {
        Ok(())
    } else {
        Err(EditError::Invalid(format!(
            "a cost scale must be at least 0, got {value}"
        )))
    }
}

fn scale(cost: Option<&mut Value>, factor: f64) {
    if let Some(c) = cost
        && let Some(v) = c.as_f64()
    {
        *c = number(v * factor);
    }
}

fn scale_all(table: Option<&mut Value>, factor: f64) {
    match table {
        Some(Value::Object(map)) => map.values_mut().for_each(|v| scale_all(Some(v), factor)),
        Some(v) if v.is_number() => scale(Some(v), factor),
        _ => {}
    }
}

fn set_stability(doc: &mut Value, key: &str, other: &str, value: f64) -> Result<(), EditError> {
    let Value::Object(root) = doc else {
        return Err(EditError::Invalid("the request is not an object".into()));
    };
    let stability = root
        .entry("stability")
        .or_insert_with(|| Value::Object(Map::new()));
    if !stability.is_object() {
        *stability = Value::Object(Map::new());
    }
    let s = stability.as_object_mut().expect("an object");
    s.remove(other);
    s.remove("maximize_interval");
    s.insert(key.to_string(), number(value));
    Ok(())
}

fn resolve_mut<'a>(doc: &'a mut Value, path: &[String]) -> Option<&'a mut Value> {
    path.iter().try_fold(doc, |v, token| match v {
        Value::Object(map) => map.get_mut(token),
        Value::Array(items) => token.parse::<usize>().ok().and_then(|i| items.get_mut(i)),
        _ => None,
    })
}

fn resolve<'a>(doc: &'a Value, path: &[String]) -> Option<&'a Value> {
    path.iter().try_fold(doc, |v, token| match v {
        Value::Object(map) => map.get(token),
        Value::Array(items) => token.parse::<usize>().ok().and_then(|i| items.get(i)),
        _ => None,
    })
}

fn check_pointer(
    field: &str,
    pointer: &str,
    path: &[String],
    complement: Option<&str>,
    doc: &Value,
) -> Result<(), ValidationError> {
    let err = |message: String| ValidationError::new(field, message);
    if path
        .first()
        .is_some_and(|t| STUDY_KEYS.contains(&t.as_str()))
    {
        return Err(err(format!("{pointer} points into the study itself")));
    }
    let (last, parent_path) = path.split_last().expect("split yields a token");
    let parent = resolve(doc, parent_path).ok_or_else(|| {
        err(format!(
            "unknown pointer: {pointer} does not exist in the request"
        ))
    })?;
    let target = match parent {
        Value::Object(map) => map.get(last),
        Value::Array(items) => {
            let item = last.parse::<usize>().ok().and_then(|i| items.get(i));
            Some(item.ok_or_else(|| {
                err(format!(
                    "unknown pointer: {pointer} does not exist in the request"
                ))
            })?)
        }
        _ => {
            return Err(err(format!(
                "unknown pointer: {pointer} does not exist in the request"
            )));
        }
    };
    if let Some(t) = target
        && !t.is_number()
    {
        return Err(err(format!(
            "{pointer} is not a number (it is {}): a study varies numbers",
            kind(t)
        )));
    }
    if let Some(c) = complement {
        let cfield = field.replace(".parameter", ".complement");
        let Value::Object(map) = parent else {
            return Err(ValidationError::new(
                cfield,
                "complement needs the pointer's target to be an entry of an object",
            ));
        };
        if c == last {
            return Err(ValidationError::new(
                cfield,
                "complement must be another entry of the row",
            ));
        }
        if let Some(v) = map.get(c)
            && !v.is_number()
        {
            return Err(ValidationError::new(
                cfield,
                format!("{c:?} is not a number (it is {})", kind(v)),
            ));
        }
    }
    Ok(())
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn doc() -> Value {
        json!({
            "powers": [{"name": "L", "cost": 0.4}, {"name": "H", "cost": 0.6}],
            "rates": [{"name": "r1", "cost": 0.6}],
            "channel": {"r1": {"s1": {"H": {"r1": 0.6, "r2": 0.4}}}},
            "environment": {"cost": {"s1": {"stay": 0.4}}},
            "stability": {"interval_s": 0.01, "L": 1.0},
        })
    }

    fn parse(p: &str, c: Option<&str>) -> Result<Edit, ValidationError> {
        Edit::parse("sweep.parameter", p, c, &doc())
    }

    #[test]
    fn a_complement_keeps_the_row_sum() {
        let edit = parse("/channel/r1/s1/H/r1", Some("r2")).unwrap();
        let mut d = doc();
        edit.apply(&mut d, 0.25).unwrap();
        assert_eq!(
            d["channel"]["r1"]["s1"]["H"],
            json!({"r1": 0.25, "r2": 0.75})
        );
        let mut d = doc();
        let e = edit.apply(&mut d, 1.2).unwrap_err();
        assert!(e.to_string().contains("\"r2\" would become"), "{e}");
    }

    #[test]
    fn levels_replace_intervals() {
        let mut d = doc();
        Edit::LambdaBar.apply(&mut d, 0.8).unwrap();
        assert_eq!(d["stability"], json!({"L": 1.0, "lambda_bar": 0.8}));
    }

    #[test]
    fn scales_multiply_their_costs() {
        let mut d = doc();
        parse("scale.communication", None)
            .unwrap()
            .apply(&mut d, 2.0)
            .unwrap();
        assert_eq!(d["powers"][1]["cost"], json!(1.2));
        assert_eq!(d["rates"][0]["cost"], json!(1.2));
        parse("scale.power.L", None)
            .unwrap()
            .apply(&mut d, 0.5)
            .unwrap();
        assert_eq!(d["powers"][0]["cost"], json!(0.4));
        parse("scale.control", None)
            .unwrap()
            .apply(&mut d, 0.0)
            .unwrap();
        assert_eq!(d["environment"]["cost"]["s1"]["stay"], json!(0.0));
        assert!(Edit::ScaleControl.apply(&mut d, -1.0).is_err());
        let mut d = doc();
        Edit::Weight.apply(&mut d, 0.25).unwrap();
        assert_eq!(d["powers"][1]["cost"], json!(0.15));
        assert_eq!(
            d["environment"]["cost"]["s1"]["stay"],
            json!(0.30000000000000004)
        );
        assert!(Edit::Weight.apply(&mut d, 1.5).is_err());
    }

    #[test]
    fn bad_parameters_say_why() {
        let msg = |p: &str, c: Option<&str>| parse(p, c).unwrap_err().to_string();
        assert!(msg("/channel/r9/s1/H/r1", None).contains("unknown pointer"));
        assert!(msg("/channel/r1/s1/H", None).contains("not a number (it is an object)"));
        assert!(msg("/powers/5/cost", None).contains("unknown pointer"));
        assert!(msg("/sweep/values/0", None).contains("the study itself"));
        assert!(msg("scale.power.X", None).contains("unknown power"));
        assert!(msg("cost", None).contains("unknown parameter"));
        let e = parse("lambda_bar", Some("r2")).unwrap_err();
        assert_eq!(e.field, "sweep.complement");
        // An absent entry of an existing row is a zero that can be varied.
        assert!(parse("/channel/r1/s1/H/r3", None).is_ok());
    }
}
