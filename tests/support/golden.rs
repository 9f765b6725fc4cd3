//! Golden request/response pairs under `tests/golden/`: the file format, and the comparison of a
//! response with its recording, each number at the accuracy it is computed to ([`tolerance`]).
//! Shared by the in-process replay test and the curl replay of `.ci/run`
//! (`examples/golden_replay.rs`).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// How closely a recorded number must be matched: `|expected - actual| <= rel * max(|expected|,
/// |actual|) + abs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative part.
    pub rel: f64,
    /// Absolute part.
    pub abs: f64,
}

impl Tolerance {
    /// Whether `actual` matches `expected`.
    pub fn accepts(self, expected: f64, actual: f64) -> bool {
        (expected - actual).abs() <= self.rel * expected.abs().max(actual.abs()) + self.abs
    }
}

/// Every number not named in [`INTERIOR_POINT`]: closed forms, LU solves of stationary equations,
/// simplex vertices proven against the data to 1e-9, and the deterministic Monte Carlo. These do
/// not depend on the CPU's BLAS kernel; 1e-9 leaves room for the order of floating-point sums.
pub const EXACT: Tolerance = Tolerance {
    rel: 1e-9,
    abs: 1e-15,
};

/// The numbers of a co-design answer with `method: sdp` that clarabel's interior point computes,
/// by field path below `body`. Its BLAS and LAPACK kernels differ from CPU to CPU
/// (`OPENBLAS_CORETYPE`), and so do these numbers, within the solver's accuracy:
/// - `lower_bound` is the relaxation's optimal value: clarabel stops at a relative duality gap of
///   1e-8 (measured across 15 kernels: 4e-12 apart);
/// - `gap` is `(cost - lower_bound) / cost`, so it inherits that error as an absolute one;
/// - `sdp.moment_eigenvalue_ratio` is read off the solver's point, which lies on the optimal face
///   only to about the square root of the gap, 1e-4 (measured: 4e-6 apart).
///
/// The incumbent (`cost`, `policy`, ...) is a simplex answer at the relaxation's marginals and is
/// compared at [`EXACT`] (measured: equal to 1e-15 across the kernels).
pub const INTERIOR_POINT: &[(&str, Tolerance)] = &[
    (
        "lower_bound",
        Tolerance {
            rel: 1e-8,
            abs: 0.0,
        },
    ),
    (
        "gap",
        Tolerance {
            rel: 0.0,
            abs: 1e-8,
        },
    ),
    (
        "sdp.moment_eigenvalue_ratio",
        Tolerance {
            rel: 1e-4,
            abs: 1e-8,
        },
    ),
];

/// The tolerance of the number at `path` (below `body`, e.g. `sdp.moment_eigenvalue_ratio`) in a
/// recorded `body`: the one place that decides how closely each number is compared.
pub fn tolerance(body: &Value, path: &str) -> Tolerance {
    let interior_point = body.get("method").and_then(Value::as_str) == Some("sdp");
    INTERIOR_POINT
        .iter()
        .find(|(field, _)| interior_point && *field == path)
        .map_or(EXACT, |(_, tol)| *tol)
}

/// A recorded value that matches anything: timings, which differ on every run.
pub const ANY: &str = "{{any}}";

/// Fields recorded as [`ANY`].
const VOLATILE: &[&str] = &["elapsed_ms"];

/// Replaces the volatile fields of a recorded body by [`ANY`].
pub fn mask_volatile(value: &mut Value) {
    match value {
        Value::Object(map) => {
            for (k, v) in map.iter_mut() {
                if VOLATILE.contains(&k.as_str()) {
                    *v = Value::String(ANY.into());
                } else {
                    mask_volatile(v);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(mask_volatile),
        _ => {}
    }
}

/// One recorded exchange.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Case {
    /// What the case shows.
    pub description: String,
    /// The request.
    pub request: GoldenRequest,
    /// The recorded response (absent until recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<GoldenResponse>,
}

/// A request: method, path, content type and a JSON body or a raw text body.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GoldenRequest {
    pub method: String,
    pub path: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub content_type: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<Value>,
    /// A raw body, for malformed JSON.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_text: Option<String>,
}

/// A response: status, content type and JSON body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoldenResponse {
    pub status: u16,
    pub content_type: String,
    pub body: Value,
}

impl GoldenRequest {
    /// The body bytes to send.
    pub fn body_bytes(&self) -> Vec<u8> {
        match (&self.body, &self.body_text) {
            (_, Some(text)) => text.clone().into_bytes(),
            (Some(v), None) => serde_json::to_vec(v).expect("serialisable body"),
            (None, None) => Vec::new(),
        }
    }

    /// The content type to send, `application/json` when a body is given and none is named.
    pub fn content_type(&self) -> Option<String> {
        self.content_type.clone().or_else(|| {
            (self.body.is_some() || self.body_text.is_some()).then(|| "application/json".into())
        })
    }
}

/// The golden directory of the crate.
pub fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Every case, sorted by file name.
pub fn load_cases() -> Vec<(PathBuf, Case)> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(golden_dir())
        .expect("tests/golden exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("readable case");
            let case = serde_json::from_str(&text)
                .unwrap_or_else(|e| panic!("{}: not a golden case: {e}", p.display()));
            (p, case)
        })
        .collect()
}

/// Differences between a recorded and an actual response, one line each; empty when they agree.
pub fn diff(expected: &GoldenResponse, actual: &GoldenResponse) -> Vec<String> {
    let mut out = Vec::new();
    if expected.status != actual.status {
        out.push(format!(
            "status: expected {}, got {}",
            expected.status, actual.status
        ));
    }
    if expected.content_type != actual.content_type {
        out.push(format!(
            "content-type: expected {}, got {}",
            expected.content_type, actual.content_type
        ));
    }
    let body = &expected.body;
    let tol = |path: &str| tolerance(body, path);
    diff_values("", body, &actual.body, &tol, &mut out);
    out
}

fn diff_values(
    path: &str,
    expected: &Value,
    actual: &Value,
    tol: &dyn Fn(&str) -> Tolerance,
    out: &mut Vec<String>,
) {
    let shown = if path.is_empty() {
        "body".to_string()
    } else {
        format!("body.{path}")
    };
    let child = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    match (expected, actual) {
        (Value::String(s), _) if s == ANY => {}
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (
                e.as_f64().unwrap_or(f64::NAN),
                a.as_f64().unwrap_or(f64::NAN),
            );
            if !tol(path).accepts(e, a) {
                out.push(format!("{shown}: expected {e}, got {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, ev) in e {
                match a.get(k) {
                    Some(av) => diff_values(&child(k), ev, av, tol, out),
                    None => out.push(format!("{shown}.{k}: missing")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k)) {
                out.push(format!("{shown}.{k}: unexpected field"));
            }
        }
        (Value::Array(e), Value::Array(a)) if e.len() == a.len() => {
            for (i, (ev, av)) in e.iter().zip(a).enumerate() {
                diff_values(&format!("{path}[{i}]"), ev, av, tol, out);
            }
        }
        _ if expected == actual => {}
        _ => out.push(format!("{shown}: expected {expected}, got {actual}")),
    }
}

/// The content type without parameters.
pub fn essence(content_type: &str) -> String {
    content_type
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_string()
}
