//! Planning studies through the service's router, in process: what a client waits for, JSON
//! parsing, validation of every point, the parallel solves (rayon, both cores) and the answer's
//! serialisation. `cargo bench --bench studies`; figures are quoted in the README.
//!
//! - one worked-instance co-design request, to set the studies against a single solve;
//! - a 21-point fading sweep of the worked instance (mathematics section 8), `exact`, joint;
//! - a 100 x 100 grid (`lambda_bar` against the fading level) of the one-norm LP;
//! - the batch reactor's trade-off over the worked channel: 17 intervals, two certificates,
//!   the almost-sure curve's breakpoints and a 9-weight Pareto front.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::Duration;

use axum::body::Body;
use axum::http::Request;
use criterion::{Criterion, criterion_group, criterion_main};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

/// One request through `app`, the answer's bytes read but not parsed (as a client's socket
/// would receive them).
fn post(rt: &tokio::runtime::Runtime, app: &axum::Router, path: &str, body: &Value) -> usize {
    let bytes = serde_json::to_vec(body).unwrap();
    rt.block_on(async {
        let req = Request::post(path)
            .header("content-type", "application/json")
            .body(Body::from(bytes))
            .unwrap();
        let response = app.clone().oneshot(req).await.unwrap();
        assert_eq!(response.status(), 200);
        black_box(
            response
                .into_body()
                .collect()
                .await
                .unwrap()
                .to_bytes()
                .len(),
        )
    })
}

fn studies(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let mut sweep = support::worked_instance();
    sweep["sweep"] = json!({
        "parameter": "/channel/r1/s1/H/r1", "complement": "r2",
        "from": 0.0, "to": 0.6, "steps": 21, "methods": ["exact"],
    });
    let mut grid = support::worked_instance();
    grid["method"] = json!("lp");
    grid["sweep"] = json!({"parameters": [
        {"parameter": "lambda_bar", "from": 0.86, "to": 0.99, "steps": 100},
        {"parameter": "/channel/r1/s1/H/r1", "complement": "r2", "from": 0.0, "to": 0.6, "steps": 100},
    ]});
    let tradeoff = support::example("tradeoff-interval.json");
    let app = support::default_app();
    let worked = support::worked_instance();
    let mut group = c.benchmark_group("studies");
    group.bench_function("codesign_worked_request", |b| {
        b.iter(|| post(&rt, &app, "/v1/codesign", &worked))
    });
    group.bench_function("sweep_21_exact_joint", |b| {
        b.iter(|| post(&rt, &app, "/v1/sweep", &sweep))
    });
    group.bench_function("tradeoff_batch_reactor", |b| {
        b.iter(|| post(&rt, &app, "/v1/tradeoff", &tradeoff))
    });
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("grid_100x100_lp", |b| {
        b.iter(|| post(&rt, &app, "/v1/sweep", &grid))
    });
    group.finish();
}

criterion_group!(benches, studies);
criterion_main!(benches);
