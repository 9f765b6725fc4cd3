//! Property tests on every request body: arbitrary JSON and mutated valid requests never panic,
//! never answer 5xx, and always get a 200 or a documented 4xx problem document.

mod support;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, app, openapi};
use serde_json::{Map, Value, json};
use support::send;

/// A service with caps small enough that any accepted request finishes in well under a second.
fn small_app() -> axum::Router {
    app(AppState::new(Settings {
        max_sim_steps: 200_000,
        max_time_limit_ms: 2_000,
        ..Settings::default()
    }))
}

/// The POST paths of the document with their request examples.
fn endpoints() -> Vec<(String, Vec<Value>)> {
    let doc = serde_json::to_value(openapi()).unwrap();
    doc["paths"]
        .as_object()
        .unwrap()
        .iter()
        .filter_map(|(path, item)| {
            let schema = item.get("post")?["requestBody"]["content"]["application/json"]["schema"]
                ["$ref"]
                .as_str()?;
            let name = schema.rsplit('/').next()?;
            let examples = doc["components"]["schemas"][name]["examples"].as_array()?;
            Some((path.clone(), examples.clone()))
        })
        .collect()
}

/// Numbers a fuzzer would try: boundaries, degenerate and huge values, and plausible ones.
fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        prop::sample::select(vec![
            0.0, -1.0, 1e-320, 1e-300, 1e300, 1.7e308, 0.5, 1.0, 2.0, 1e6, 1e9, 17.887, 0.64, 0.9,
            0.01, 64.0,
        ])
        .prop_map(|v| json!(v)),
        prop::sample::select(vec![0u64, 1, 2, 3, 31, 64, 1_000_000, u64::MAX])
            .prop_map(|v| json!(v)),
        any::<f64>()
            .prop_filter("JSON numbers are finite", |v| v.is_finite())
            .prop_map(|v| json!(v)),
    ]
}

/// Keys from the requests' own vocabulary, so that random bodies reach past the first field.
fn key() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "L",
        "zeta",
        "lambda_bar",
        "interval_s",
        "rates",
        "pbar",
        "rate_law",
        "iid",
        "name",
        "lambda",
        "bits",
        "cost",
        "powers",
        "environment",
        "states",
        "actions",
        "transitions",
        "channel",
        "stability",
        "certificate",
        "plant",
        "A",
        "B",
        "K",
        "policy",
        "joint",
        "control",
        "power",
        "horizon_s",
        "runs",
        "lo_s",
        "hi_s",
        "r1",
        "r2",
        "s1",
        "s2",
        "L1",
        "x",
    ])
    .prop_map(String::from)
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        number(),
        "[a-z0-9_]{0,6}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::vec((key(), inner), 0..6)
                .prop_map(|kv| Value::Object(kv.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// Every place in a JSON tree, as a JSON pointer.
fn pointers(value: &Value, at: String, out: &mut Vec<String>) {
    out.push(at.clone());
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                pointers(
                    v,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                pointers(v, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
}

/// How to change a valid request at one place.
#[derive(Debug, Clone)]
enum Mutation {
    Replace(Value),
    Remove,
}

fn mutated(example: &Value, pick: usize, mutation: &Mutation) -> Value {
    let mut out = example.clone();
    let mut places = Vec::new();
    pointers(&out, String::new(), &mut places);
    let at = &places[pick % places.len()];
    match mutation {
        Mutation::Replace(v) => match out.pointer_mut(at) {
            Some(slot) => *slot = v.clone(),
            None => out = v.clone(),
        },
        Mutation::Remove => {
            if let Some((parent, last)) = at.rsplit_once('/') {
                match out.pointer_mut(parent) {
                    Some(Value::Object(map)) => {
                        map.shift_remove(&last.replace("~1", "/").replace("~0", "~"));
                    }
                    Some(Value::Array(items)) => {
                        if let Ok(i) = last.parse::<usize>() {
                            items.remove(i);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    out
}

/// What every answer must be: a 200, or a problem document with a documented 4xx status.
fn check_answer(path: &str, body: &Value, status: u16, reply: &Value, allowed: &[u16]) {
    assert!(
        allowed.contains(&status),
        "{path}: status {status} for {body}: {reply}"
    );
    if status != 200 {
        let kind = reply["type"].as_str().unwrap_or_default();
        assert!(
            kind.starts_with("urn:sdmc-codesign:problem:"),
            "{path}: {reply}"
        );
        assert_eq!(reply["status"], status, "{path}: {reply}");
        assert!(reply["detail"].as_str().is_some_and(|d| !d.is_empty()));
    }
}

/// POSTs `body` to `path` of a [`small_app`] and checks the answer against `allowed`.
/// What a valid-looking request may get: a 200, or a 422; a job (this service has no job
/// store) a 422 from its validation, or else the store's 503.
fn answers(path: &str) -> &'static [u16] {
    if path == "/v1/jobs" {
        &[422, 503]
    } else {
        &[200, 422]
    }
}

fn post_and_check(rt: &tokio::runtime::Runtime, path: &str, body: &Value, allowed: &[u16]) {
    let bytes = serde_json::to_vec(body).unwrap();
    let reply = rt.block_on(send(
        small_app(),
        "POST",
        path,
        Some("application/json"),
        bytes,
    ));
    check_answer(path, body, reply.status.as_u16(), &reply.body, allowed);
}

fn run_property<S: Strategy>(cases: u32, strategy: S, test: impl Fn(S::Value)) {
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&strategy, |value| {
            test(value);
            Ok(())
        })
        .unwrap();
}

#[test]
fn arbitrary_json_gets_a_documented_answer() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    for (path, _) in endpoints() {
        run_property(96, json_value(), |body| {
            post_and_check(&rt, &path, &body, &[200, 400, 422]);
        });
    }
}

#[test]
fn mutated_valid_requests_get_a_documented_answer() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let mutation = prop_oneof![
        3 => json_value().prop_map(Mutation::Replace),
        3 => number().prop_map(Mutation::Replace),
        1 => Just(Mutation::Remove),
    ];
    for (path, examples) in endpoints() {
        let strategy = (0..examples.len(), any::<usize>(), mutation.clone());
        run_property(64, strategy, |(which, pick, change)| {
            let body = mutated(&examples[which], pick, &change);
            post_and_check(&rt, &path, &body, answers(&path));
        });
    }
}
