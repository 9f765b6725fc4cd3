//! Golden request/response pairs under `tests/golden/`: the file format, and the comparison of a
//! response with its recording (floats at 1e-9 relative). Shared by the in-process replay test
//! and the curl replay of `.ci/run` (`examples/golden.rs`).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Relative tolerance for numbers.
pub const REL_TOL: f64 = 1e-9;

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
    diff_values("body", &expected.body, &actual.body, &mut out);
    out
}

fn diff_values(path: &str, expected: &Value, actual: &Value, out: &mut Vec<String>) {
    match (expected, actual) {
        (Value::String(s), _) if s == ANY => {}
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (
                e.as_f64().unwrap_or(f64::NAN),
                a.as_f64().unwrap_or(f64::NAN),
            );
            let close = (e - a).abs() <= REL_TOL * e.abs().max(a.abs()) + 1e-15;
            if !close {
                out.push(format!("{path}: expected {e}, got {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, ev) in e {
                match a.get(k) {
                    Some(av) => diff_values(&format!("{path}.{k}"), ev, av, out),
                    None => out.push(format!("{path}.{k}: missing")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k)) {
                out.push(format!("{path}.{k}: unexpected field"));
            }
        }
        (Value::Array(e), Value::Array(a)) if e.len() == a.len() => {
            for (i, (ev, av)) in e.iter().zip(a).enumerate() {
                diff_values(&format!("{path}[{i}]"), ev, av, out);
            }
        }
        _ if expected == actual => {}
        _ => out.push(format!("{path}: expected {expected}, got {actual}")),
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
