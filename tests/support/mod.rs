//! Helpers shared by the integration tests: the in-process app, request helpers, fixtures and a
//! small deterministic random generator.

#![allow(dead_code)]

pub mod golden;
pub mod instances;

use axum::Router;
use axum::body::Body;
use axum::http::{HeaderMap, Request, StatusCode};
use http_body_util::BodyExt;
use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, app};
use serde_json::Value;
use tower::ServiceExt;

/// Takes one of `state`'s computation slots until the returned sender is dropped.
pub async fn hold_slot(state: &AppState) -> std::sync::mpsc::Sender<()> {
    let (release, hold) = std::sync::mpsc::channel::<()>();
    let (started, is_started) = tokio::sync::oneshot::channel();
    let slots = state.slots.clone();
    tokio::spawn(async move {
        slots
            .run(std::time::Duration::ZERO, move || {
                let _ = started.send(());
                let _ = hold.recv();
            })
            .await
    });
    is_started.await.expect("a slot was free");
    release
}

/// Waits until `ready` holds, looking every millisecond for at most 10 s: a handshake with
/// the service's own state instead of a sleep that hopes it is long enough.
pub async fn until(what: &str, ready: impl Fn() -> bool) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !ready() {
        assert!(
            std::time::Instant::now() < deadline,
            "{what} did not happen within 10 s"
        );
        tokio::time::sleep(std::time::Duration::from_millis(1)).await;
    }
}

/// The app with default settings.
pub fn default_app() -> Router {
    app(AppState::new(Settings::default()))
}

/// A response as the tests see it.
pub struct Reply {
    pub status: StatusCode,
    pub headers: HeaderMap,
    pub body: Value,
    pub text: String,
    /// The body as sent (compressed answers are not text).
    pub bytes: Vec<u8>,
}

/// Sends one request in-process.
pub async fn send(
    app: Router,
    method: &str,
    path: &str,
    content_type: Option<&str>,
    body: Vec<u8>,
) -> Reply {
    let headers: Vec<(&str, &str)> = content_type
        .map(|ct| ("content-type", ct))
        .into_iter()
        .collect();
    send_with(app, method, path, &headers, body).await
}

/// Sends one request in-process with these headers.
pub async fn send_with(
    app: Router,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Vec<u8>,
) -> Reply {
    let mut req = Request::builder().method(method).uri(path);
    for (name, value) in headers {
        req = req.header(*name, *value);
    }
    let response = app
        .oneshot(req.body(Body::from(body)).unwrap())
        .await
        .unwrap();
    reply(response).await
}

/// A response read whole.
pub async fn reply(response: axum::response::Response) -> Reply {
    let status = response.status();
    let headers = response.headers().clone();
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let body = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    Reply {
        status,
        headers,
        body,
        text,
        bytes: bytes.to_vec(),
    }
}

/// POSTs a JSON body in-process.
pub async fn post_json(app: Router, path: &str, body: &Value) -> Reply {
    send(
        app,
        "POST",
        path,
        Some("application/json"),
        serde_json::to_vec(body).unwrap(),
    )
    .await
}

/// POSTs a JSON body in-process, asking for `accept`.
pub async fn post_accept(app: Router, path: &str, body: &Value, accept: &str) -> Reply {
    send_with(
        app,
        "POST",
        path,
        &[("content-type", "application/json"), ("accept", accept)],
        serde_json::to_vec(body).unwrap(),
    )
    .await
}

/// A request body from `examples/requests`.
pub fn example(name: &str) -> Value {
    let path = format!("{}/examples/requests/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The paper's worked instance (mathematics section 8) as a request body.
pub fn worked_instance() -> Value {
    let text = include_str!("../fixtures/worked-instance.json");
    serde_json::from_str(text).unwrap()
}

/// SplitMix64: a tiny reproducible generator for random test instances.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A random distribution over `n` outcomes, each entry at least `floor / n`.
    pub fn distribution(&mut self, n: usize, floor: f64) -> Vec<f64> {
        let raw: Vec<f64> = (0..n).map(|_| floor / n as f64 + self.uniform()).collect();
        let sum: f64 = raw.iter().sum();
        raw.iter().map(|v| v / sum).collect()
    }
}

/// The exact joint co-design at `lambda_bar` 0.9 (the worked instance's level) under `control`.
pub fn exact_joint(
    spec: &sdmc_codesign::model::Spec,
    control: &sdmc_codesign::control::Control,
    engine: &dyn sdmc_codesign::solve::LpEngine,
) -> sdmc_codesign::solve::Codesign {
    use sdmc_codesign::solve::{Method, Model, SolveOptions, codesign};
    codesign(
        spec,
        Model::Joint,
        Method::Exact,
        0.9,
        (0, 0),
        &SolveOptions::default(),
        control,
        engine,
    )
    .expect("exact supports every instance")
}

/// `simulation` (a `/v1/simulate` body with a `rate_law`) turned into a simulation of the worked
/// instance under its optimal joint policy (exact method, `lambda_bar` 0.9), as a client would
/// paste it from a `/v1/codesign` answer.
pub fn under_worked_optimal_policy(mut simulation: Value) -> Value {
    use sdmc_codesign::api::codesign::CodesignResponse;
    use sdmc_codesign::solve::CodesignInput;
    use sdmc_codesign::solve::{DefaultEngine, Method, Model, Requirement, SolveOptions, Status};
    let worked = worked_instance();
    let spec = instances::parse(&worked);
    let control =
        sdmc_codesign::control::Control::with_time_limit(std::time::Duration::from_secs(10));
    let solved = exact_joint(&spec, &control, &DefaultEngine::default());
    assert_eq!(solved.status, Status::Optimal);
    let input = CodesignInput {
        spec,
        params: Default::default(),
        requirement: Requirement::Level {
            lambda_bar: 0.9,
            initial: (0, 0),
        },
        initial: (0, 0),
        model: Model::Joint,
        method: Method::Exact,
        options: SolveOptions::default(),
    };
    let policy = CodesignResponse::new(&input, &solved, None).policy.unwrap();
    let obj = simulation.as_object_mut().unwrap();
    obj.remove("rate_law");
    for key in ["rates", "powers", "environment", "channel"] {
        obj.insert(key.into(), worked[key].clone());
    }
    obj.insert("policy".into(), serde_json::to_value(policy).unwrap());
    simulation
}

/// The empirical MATI search of `simulation` (a `/v1/simulate` body, whose `interval_s` is
/// dropped) over `[lo_s, hi_s]`, run through the `/v1/simulate/mati` request type.
pub fn empirical_mati(
    mut simulation: Value,
    (lo_s, hi_s): (f64, f64),
    tolerance: f64,
    probes: usize,
) -> sdmc_codesign::sim::MatiSearch {
    use sdmc_codesign::api::simulate::SimulateMatiRequest;
    let obj = simulation.as_object_mut().unwrap();
    obj.remove("interval_s");
    obj.insert("lo_s".into(), serde_json::json!(lo_s));
    obj.insert("hi_s".into(), serde_json::json!(hi_s));
    let req: SimulateMatiRequest = serde_json::from_value(simulation).unwrap();
    let sim = req
        .to_simulation(
            &sdmc_codesign::model::SizeLimits::default(),
            sdmc_codesign::sim::SimLimits::UNLIMITED,
        )
        .unwrap();
    let control =
        sdmc_codesign::control::Control::with_time_limit(std::time::Duration::from_secs(600));
    sim.empirical_mati((lo_s, hi_s), Some(tolerance), Some(probes), &control)
        .unwrap()
}

/// The last line of a spread bench: median (the upper middle), slowest, and how many of the
/// `times` (seconds) are under `limit_s`; says so when there are none.
pub fn print_spread(times: &mut [f64], limit_s: f64) {
    if times.is_empty() {
        println!("no instances solved");
        return;
    }
    times.sort_by(f64::total_cmp);
    let under = times.iter().filter(|t| **t < limit_s).count();
    println!(
        "median {:.3} s, slowest {:.3} s, {under} of {} under {limit_s} s",
        times[times.len() / 2],
        times[times.len() - 1],
        times.len()
    );
}

/// The process's peak resident memory (`VmHWM`), MiB; `None` off Linux.
pub fn peak_resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
