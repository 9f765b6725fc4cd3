//! Judging an answer against the request's `require`. Each requirement reads one field of the
//! answer as it is sent (so `got` is what the caller would read there) and compares it within
//! [`REQUIREMENT_TOLERANCE`].

use serde::Serialize;
use serde_json::{Value, json};

use crate::api::ApiError;
use crate::api::codesign::StatusDto;
use crate::api::require::{
    CodesignRequireDto, PointsDto, SimulateMatiRequireDto, SimulateRequireDto, StabilityRequireDto,
    StudyRequireDto, UnmetDto,
};

/// A number meets a bound when it is within this much of it, relative to the bound (absolute
/// below 1): the accuracy of the closed forms, LU solves and proven simplex vertices that compute
/// what a requirement bounds, so that the worked optimum's `required_lambda_bar`
/// (0.9000000000000002) meets `max_required_lambda_bar` 0.9.
pub const REQUIREMENT_TOLERANCE: f64 = 1e-9;

/// A `require` block: the requirements the answer misses.
pub trait Require {
    /// What `answer` (as sent) misses.
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto>;
}

/// The requirements of one answer, read off it by JSON Pointer.
struct Checks<'a> {
    answer: &'a Value,
    prefix: String,
    unmet: Vec<UnmetDto>,
}

impl<'a> Checks<'a> {
    fn new(answer: &'a Value, prefix: String) -> Self {
        Self {
            answer,
            prefix,
            unmet: Vec::new(),
        }
    }

    fn got(&self, pointer: &str) -> Value {
        self.answer.pointer(pointer).cloned().unwrap_or(Value::Null)
    }

    fn miss(&mut self, name: &str, wanted: Value, got: Value) {
        self.unmet.push(UnmetDto {
            requirement: format!("{}{name}", self.prefix),
            wanted,
            got,
        });
    }

    /// The number at `pointer` is at most `wanted`, within the tolerance.
    fn at_most(&mut self, name: &str, wanted: Option<f64>, pointer: &str) {
        let Some(w) = wanted else { return };
        let got = self.got(pointer);
        let slack = REQUIREMENT_TOLERANCE * w.abs().max(1.0);
        if !got.as_f64().is_some_and(|g| g <= w + slack) {
            self.miss(name, json!(w), got);
        }
    }

    /// The number at `pointer` is at least `wanted`, within the tolerance.
    fn at_least(&mut self, name: &str, wanted: Option<f64>, pointer: &str) {
        let Some(w) = wanted else { return };
        let got = self.got(pointer);
        let slack = REQUIREMENT_TOLERANCE * w.abs().max(1.0);
        if !got.as_f64().is_some_and(|g| g >= w - slack) {
            self.miss(name, json!(w), got);
        }
    }

    /// The whole number at `pointer` is at most `wanted`.
    fn count_at_most(&mut self, name: &str, wanted: Option<u64>, pointer: &str) {
        let Some(w) = wanted else { return };
        let got = self.got(pointer);
        if got.as_u64().is_none_or(|g| g > w) {
            self.miss(name, json!(w), got);
        }
    }

    /// `got` (a verdict computed from the answer) is `wanted`.
    fn flag(&mut self, name: &str, wanted: Option<bool>, got: bool) {
        if let Some(w) = wanted
            && w != got
        {
            self.miss(name, json!(w), json!(got));
        }
    }

    /// The value at `pointer` is one of `wanted`.
    fn one_of(&mut self, name: &str, wanted: Option<&[StatusDto]>, pointer: &str) {
        let Some(w) = wanted else { return };
        let got = self.got(pointer);
        let wanted = json!(w);
        let listed = wanted.as_array().is_some_and(|list| list.contains(&got));
        if !listed {
            self.miss(name, wanted, got);
        }
    }
}

/// The requirements a co-design answer and a study's result share, read where both keep them.
struct DesignBounds<'a> {
    status: Option<&'a [StatusDto]>,
    max_cost: Option<f64>,
    max_gap: Option<f64>,
    min_mati_s: Option<f64>,
    max_required_lambda_bar: Option<f64>,
}

impl DesignBounds<'_> {
    /// Checks them on `c`'s answer, whose MATI is at `mati_pointer`.
    fn check(&self, c: &mut Checks, mati_pointer: &str) {
        c.one_of("status", self.status, "/status");
        c.at_most("max_cost", self.max_cost, "/cost");
        c.at_most("max_gap", self.max_gap, "/gap");
        c.at_least("min_mati_s", self.min_mati_s, mati_pointer);
        c.at_most(
            "max_required_lambda_bar",
            self.max_required_lambda_bar,
            "/required_lambda_bar",
        );
    }
}

impl Require for CodesignRequireDto {
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto> {
        let mut c = Checks::new(answer, String::new());
        DesignBounds {
            status: self.status.as_deref(),
            max_cost: self.max_cost,
            max_gap: self.max_gap,
            min_mati_s: self.min_mati_s,
            max_required_lambda_bar: self.max_required_lambda_bar,
        }
        .check(&mut c, "/mati_s");
        let satisfied = c.got("/verification/satisfied") == json!(true);
        let classes = match c.got("/verification/almost_sure/all_classes_certified") {
            Value::Null => true,
            v => v == json!(true),
        };
        c.flag("certified", self.certified, satisfied && classes);
        c.unmet
    }
}

impl Require for StabilityRequireDto {
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto> {
        let mut c = Checks::new(answer, String::new());
        let satisfied = c.got("/satisfied") == json!(true);
        c.flag("certified", self.certified, satisfied);
        c.at_most("max_cost", self.max_cost, "/cost/total");
        c.at_most(
            "max_required_lambda_bar",
            self.max_required_lambda_bar,
            "/required_lambda_bar",
        );
        c.at_least("min_mati_s", self.min_mati_s, "/mati_at_required_s");
        c.unmet
    }
}

impl StudyRequireDto {
    fn result_unmet(&self, result: &Value, certificate: &Value, prefix: String) -> Vec<UnmetDto> {
        let mut c = Checks::new(result, prefix);
        let mati = format!("/mati_s/{}", certificate.as_str().unwrap_or_default());
        DesignBounds {
            status: self.status.as_deref(),
            max_cost: self.max_cost,
            max_gap: self.max_gap,
            min_mati_s: self.min_mati_s,
            max_required_lambda_bar: self.max_required_lambda_bar,
        }
        .check(&mut c, &mati);
        c.unmet
    }
}

impl Require for StudyRequireDto {
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto> {
        let empty = Vec::new();
        let series = answer["series"].as_array().unwrap_or(&empty);
        let points = answer["points"].as_array().unwrap_or(&empty);
        let mut unmet = Vec::new();
        let mut any_met = false;
        for (i, point) in points.iter().enumerate() {
            let results = point["results"].as_array().unwrap_or(&empty);
            for (j, result) in results.iter().enumerate() {
                let certificate = series.get(j).map_or(&Value::Null, |s| &s["certificate"]);
                let missed =
                    self.result_unmet(result, certificate, format!("points[{i}].results[{j}]."));
                any_met |= missed.is_empty();
                unmet.extend(missed);
            }
        }
        match self.points {
            PointsDto::All => unmet,
            PointsDto::Any if any_met => Vec::new(),
            PointsDto::Any => {
                let mut first = vec![UnmetDto {
                    requirement: "points".into(),
                    wanted: json!("any"),
                    got: json!("none"),
                }];
                first.extend(unmet);
                first
            }
        }
    }
}

impl Require for SimulateRequireDto {
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto> {
        let mut c = Checks::new(answer, String::new());
        c.count_at_most(
            "max_diverged_runs",
            self.max_diverged_runs,
            "/diverged_runs",
        );
        let contained = c.got("/box_contained_state") == json!(true);
        c.flag("box_contained", self.box_contained, contained);
        c.unmet
    }
}

impl Require for SimulateMatiRequireDto {
    fn unmet(&self, answer: &Value) -> Vec<UnmetDto> {
        let mut c = Checks::new(answer, String::new());
        c.at_least(
            "min_empirical_mati_s",
            self.min_empirical_mati_s,
            "/empirical_mati_s",
        );
        c.unmet
    }
}

/// What `answer` misses of `require`, as the error that answers the request instead: `Ok` when
/// there is no `require` or every requirement holds.
pub fn gate<R: Require, T: Serialize>(require: Option<&R>, answer: &T) -> Result<(), ApiError> {
    let Some(require) = require else {
        return Ok(());
    };
    let answer = serde_json::to_value(answer)
        .map_err(|e| ApiError::Internal(format!("answer to JSON: {e}")))?;
    gate_value(require, answer)
}

/// [`gate`] on an answer already in JSON.
pub fn gate_value<R: Require>(require: &R, answer: Value) -> Result<(), ApiError> {
    let unmet = require.unmet(&answer);
    if unmet.is_empty() {
        Ok(())
    } else {
        Err(ApiError::RequirementNotMet {
            unmet,
            answer: Box::new(answer),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codesign(require: Value) -> CodesignRequireDto {
        serde_json::from_value(require).unwrap()
    }

    #[test]
    fn a_bound_is_met_within_the_tolerance_and_missed_beyond_it() {
        let answer = json!({"status": "optimal", "cost": 1.5023280, "required_lambda_bar": 0.9000000000000002,
            "verification": {"satisfied": true}});
        let met = codesign(json!({"max_cost": 1.51, "max_required_lambda_bar": 0.9,
            "status": ["optimal"], "certified": true}));
        assert_eq!(met.unmet(&answer), vec![]);
        let missed = codesign(json!({"max_cost": 1.50, "status": ["infeasible", "time_limit"]}));
        assert_eq!(
            missed.unmet(&answer),
            vec![
                UnmetDto {
                    requirement: "status".into(),
                    wanted: json!(["infeasible", "time_limit"]),
                    got: json!("optimal"),
                },
                UnmetDto {
                    requirement: "max_cost".into(),
                    wanted: json!(1.5),
                    got: json!(1.502328),
                },
            ]
        );
    }

    #[test]
    fn a_missing_number_misses_its_bound() {
        let answer = json!({"status": "infeasible", "verification": null});
        let req = codesign(json!({"max_cost": 10.0, "certified": true}));
        let unmet = req.unmet(&answer);
        assert_eq!(unmet[0].got, Value::Null);
        assert_eq!(unmet[1].requirement, "certified");
        assert_eq!(unmet[1].got, json!(false));
    }

    #[test]
    fn an_uncertified_class_fails_certified() {
        let answer = json!({"verification": {"satisfied": true,
            "almost_sure": {"all_classes_certified": false}}});
        let req = codesign(json!({"certified": true}));
        assert_eq!(req.unmet(&answer).len(), 1);
    }

    #[test]
    fn a_study_needs_every_point_or_any() {
        let answer = json!({
            "series": [{"certificate": "theorem1"}],
            "points": [
                {"results": [{"status": "optimal", "cost": 1.0, "mati_s": {"theorem1": 0.02}}]},
                {"results": [{"status": "infeasible", "mati_s": {}}]},
            ]
        });
        let all: StudyRequireDto =
            serde_json::from_value(json!({"status": ["optimal"], "min_mati_s": 0.01})).unwrap();
        let unmet = all.unmet(&answer);
        assert_eq!(
            unmet
                .iter()
                .map(|u| u.requirement.as_str())
                .collect::<Vec<_>>(),
            [
                "points[1].results[0].status",
                "points[1].results[0].min_mati_s"
            ]
        );
        let any: StudyRequireDto =
            serde_json::from_value(json!({"points": "any", "status": ["optimal"]})).unwrap();
        assert!(any.unmet(&answer).is_empty());
        let none: StudyRequireDto =
            serde_json::from_value(json!({"points": "any", "max_cost": 0.5})).unwrap();
        let unmet = none.unmet(&answer);
        assert_eq!(unmet[0].requirement, "points");
        assert_eq!(unmet.len(), 3);
    }

    #[test]
    fn a_simulation_counts_its_diverged_runs() {
        let answer = json!({"diverged_runs": 3, "box_contained_state": true});
        let req: SimulateRequireDto =
            serde_json::from_value(json!({"max_diverged_runs": 2, "box_contained": true})).unwrap();
        assert_eq!(
            req.unmet(&answer),
            vec![UnmetDto {
                requirement: "max_diverged_runs".into(),
                wanted: json!(2),
                got: json!(3),
            }]
        );
    }
}
