//! Service behaviour around the handlers: limits, busy answers, CORS, request ids, docs.

mod support;

use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, app, openapi};
use serde_json::json;
use support::{default_app, post_json, send};

#[tokio::test]
async fn body_over_the_limit_is_413_problem() {
    let settings = Settings {
        body_limit_bytes: 1024,
        ..Settings::default()
    };
    let big = json!({"L": 1.0, "zeta": 2.0, "lambda_bar": 0.5, "pad": "x".repeat(2000)});
    let reply = post_json(app(AppState::new(settings)), "/v1/mati", &big).await;
    assert_eq!(reply.status, 413);
    assert_eq!(reply.headers["content-type"], "application/problem+json");
    assert_eq!(
        reply.body["detail"],
        "the request body exceeds this service's limit of 1024 bytes"
    );
}

#[tokio::test]
async fn default_limit_is_sixteen_mebibytes() {
    let pad = "x".repeat((16 << 20) + 1);
    let body = format!(r#"{{"L": 1.0, "zeta": 2.0, "lambda_bar": 0.5, "pad": "{pad}"}}"#);
    let reply = send(
        default_app(),
        "POST",
        "/v1/mati",
        Some("application/json"),
        body.into_bytes(),
    )
    .await;
    assert_eq!(reply.status, 413);
}

#[tokio::test]
async fn full_pool_answers_503_with_retry_after() {
    let state = AppState::new(Settings {
        max_concurrent: 1,
        queue_wait_ms: 50,
        ..Settings::default()
    });
    let held = support::hold_slot(&state).await;
    let worked = support::worked_instance();
    let reply = post_json(app(state.clone()), "/v1/codesign", &worked).await;
    assert_eq!(reply.status, 503);
    assert_eq!(reply.headers["retry-after"], "1");
    assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:busy");
    // Microsecond work needs no slot: it is answered while every slot is taken.
    let mati = json!({"L": 1.0, "zeta": 2.0, "lambda_bar": 0.5});
    let reply = post_json(app(state.clone()), "/v1/mati", &mati).await;
    assert_eq!(reply.status, 200);
    // A MATI question over a chain's posterior draws is work: it waits for a slot like any.
    let text = include_str!("../examples/requests/mati-posterior.json");
    let posterior: serde_json::Value = serde_json::from_str(text).unwrap();
    let reply = post_json(app(state.clone()), "/v1/mati", &posterior).await;
    assert_eq!(reply.status, 503);
    assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:busy");
    let text = include_str!("../examples/requests/rayleigh.json");
    let rayleigh: serde_json::Value = serde_json::from_str(text).unwrap();
    let reply = post_json(app(state.clone()), "/v1/channels/rayleigh", &rayleigh).await;
    assert_eq!(reply.status, 200);
    drop(held);
    let reply = post_json(app(state), "/v1/codesign", &worked).await;
    assert_eq!(reply.status, 200);
}

/// A request that finds every slot taken waits for one, up to the queue wait, instead of being
/// shed at once.
#[tokio::test]
async fn a_full_pool_queues_briefly_before_the_503() {
    let state = AppState::new(Settings {
        max_concurrent: 1,
        queue_wait_ms: 10_000,
        ..Settings::default()
    });
    let held = support::hold_slot(&state).await;
    // The slot frees once the request waits for it: shed at once it would be a 503; queued, it
    // is served.
    let watched = state.clone();
    tokio::spawn(async move {
        support::until("the request queueing", || watched.slots.queued() == 1).await;
        drop(held);
    });
    let reply = post_json(app(state), "/v1/codesign", &support::worked_instance()).await;
    assert_eq!(reply.status, 200);
}

#[tokio::test]
async fn draining_service_is_not_ready() {
    let state = AppState::new(Settings::default());
    state.set_draining();
    let reply = send(app(state), "GET", "/readyz", None, Vec::new()).await;
    assert_eq!(reply.status, 503);
    assert_eq!(
        reply.body,
        json!({"status": "draining", "database": "none"})
    );
}

#[tokio::test]
async fn request_ids_are_propagated_or_generated() {
    let req = axum::http::Request::builder()
        .uri("/healthz")
        .header("x-request-id", "plant-7")
        .body(axum::body::Body::empty())
        .unwrap();
    let response = tower::ServiceExt::oneshot(default_app(), req)
        .await
        .unwrap();
    assert_eq!(response.headers()["x-request-id"], "plant-7");
    let reply = send(default_app(), "GET", "/healthz", None, Vec::new()).await;
    assert_eq!(
        reply.headers["x-request-id"].len(),
        36,
        "a UUID is generated"
    );
}

#[tokio::test]
async fn cors_allows_only_listed_origins() {
    let settings = Settings {
        cors_origins: vec!["http://dashboard.example".into()],
        ..Settings::default()
    };
    for (origin, allowed) in [
        ("http://dashboard.example", true),
        ("http://other.example", false),
    ] {
        let req = axum::http::Request::builder()
            .method("OPTIONS")
            .uri("/v1/mati")
            .header("origin", origin)
            .header("access-control-request-method", "POST")
            .body(axum::body::Body::empty())
            .unwrap();
        let response = tower::ServiceExt::oneshot(app(AppState::new(settings.clone())), req)
            .await
            .unwrap();
        let header = response.headers().get("access-control-allow-origin");
        assert_eq!(header.is_some(), allowed, "{origin}");
    }
    // No origins configured: no CORS headers at all.
    let req = axum::http::Request::builder()
        .uri("/healthz")
        .header("origin", "http://dashboard.example")
        .body(axum::body::Body::empty())
        .unwrap();
    let response = tower::ServiceExt::oneshot(default_app(), req)
        .await
        .unwrap();
    assert!(
        response
            .headers()
            .get("access-control-allow-origin")
            .is_none()
    );
}

#[tokio::test]
async fn served_openapi_is_the_generated_one() {
    let reply = send(default_app(), "GET", "/openapi.json", None, Vec::new()).await;
    assert_eq!(reply.status, 200);
    assert_eq!(reply.body, serde_json::to_value(openapi()).unwrap());
}

#[tokio::test]
async fn swagger_ui_is_served_with_embedded_assets() {
    // At `/docs` itself, not a redirect that `curl` without `-L` prints nothing of; its relative
    // links resolve against `/docs/`.
    for path in ["/docs", "/docs/"] {
        let reply = send(default_app(), "GET", path, None, Vec::new()).await;
        assert_eq!(reply.status, 200, "{path}");
        assert!(
            reply.text.contains("swagger-ui") && reply.text.contains("<base href=\"/docs/\">"),
            "{}",
            &reply.text[..reply.text.len().min(400)]
        );
    }
    let reply = send(
        default_app(),
        "GET",
        "/docs/swagger-initializer.js",
        None,
        Vec::new(),
    )
    .await;
    assert_eq!(reply.status, 200);
    assert!(reply.text.contains("/openapi.json"), "{}", reply.text);
    let reply = send(
        default_app(),
        "GET",
        "/docs/no-such-file.js",
        None,
        Vec::new(),
    )
    .await;
    assert_eq!(reply.status, 404);
    let reply = send(
        default_app(),
        "GET",
        "/docs/swagger-ui-bundle.js",
        None,
        Vec::new(),
    )
    .await;
    assert_eq!(reply.status, 200);
    assert!(
        reply.text.len() > 100_000,
        "the bundle is embedded, not fetched from a CDN"
    );
}

#[tokio::test]
async fn missing_content_type_is_415() {
    let reply = send(default_app(), "POST", "/v1/mati", None, b"{}".to_vec()).await;
    assert_eq!(reply.status, 415);
    assert_eq!(
        reply.body["detail"],
        "send the body as application/json, got content-type (none)"
    );
}

#[tokio::test]
async fn trailing_garbage_is_malformed() {
    let body = br#"{"L": 1.0, "zeta": 2.0, "lambda_bar": 0.5} x"#.to_vec();
    let reply = send(
        default_app(),
        "POST",
        "/v1/mati",
        Some("application/json"),
        body,
    )
    .await;
    assert_eq!(reply.status, 400);
    assert_eq!(
        reply.body["type"],
        "urn:sdmc-codesign:problem:malformed-json"
    );
}

#[tokio::test]
async fn non_finite_numbers_cannot_be_sent() {
    // JSON has no NaN or infinity; a literal beyond f64's range is valid JSON of a value the
    // field cannot hold: a 422 naming it.
    let body = br#"{"L": 1e999, "zeta": 2.0, "lambda_bar": 0.5}"#.to_vec();
    let reply = send(
        default_app(),
        "POST",
        "/v1/mati",
        Some("application/json"),
        body,
    )
    .await;
    assert_eq!(reply.status, 422, "{:?}", reply.body);
    assert_eq!(reply.headers["content-type"], "application/problem+json");
    assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:invalid-body");
    assert_eq!(reply.body["field"], "L");
    assert_eq!(
        reply.body["detail"],
        "L: number out of range (line 1 column 11)"
    );
}

/// Strict parsing: a body read by position, a repeated key and a degenerate constant are each a
/// 422 that names the field (all three were answered 200 before).
#[tokio::test]
async fn lenient_bodies_are_refused() {
    let reply = post_json(default_app(), "/v1/mati", &json!([17.887, 26.5415, 0.64])).await;
    assert_eq!(reply.status, 422);
    assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:invalid-body");
    assert_eq!(
        reply.body["detail"],
        "invalid type: sequence, expected struct MatiRequest at line 1 column 0"
    );

    let body = br#"{"L": 17.887, "zeta": 26.5415, "rates": [{"name": "r1", "lambda": 1.0}, {"name": "r2", "lambda": 0.5}], "pbar": {"r1": {"r1": 0.2, "r2": 0.8}, "r2": {"r1": 0.2, "r2": 0.8}, "r1": {"r1": 1.0}}}"#;
    let reply = send(
        default_app(),
        "POST",
        "/v1/mati",
        Some("application/json"),
        body.to_vec(),
    )
    .await;
    assert_eq!(reply.status, 422);
    assert_eq!(reply.body["field"], "pbar.r1");
    assert_eq!(
        reply.body["detail"],
        "pbar.r1: duplicate key `r1`: each key may appear once at line 1 column 177"
    );

    let reply = post_json(
        default_app(),
        "/v1/mati",
        &json!({"L": 1e-320, "zeta": 1e-320, "lambda_bar": 0.64}),
    )
    .await;
    assert_eq!(reply.status, 422);
    assert_eq!(reply.body["field"], "L");
    assert_eq!(
        reply.body["detail"],
        "L: must be at least 2.2250738585072014e-308, the smallest normal number, got 1e-320"
    );
}

/// The service with its jobs on a fresh SQLite file, once the store is open.
async fn with_a_job_store() -> axum::Router {
    let dir = std::env::temp_dir().join(format!(
        "sdmc-http-test-{}",
        sdmc_codesign::jobs::new_id().unwrap()
    ));
    let state = AppState::new(Settings {
        data_dir: dir.display().to_string(),
        ..Settings::default()
    });
    sdmc_codesign::http::start_jobs(&state).unwrap();
    let service = app(state);
    for _ in 0..500 {
        let ready = send(service.clone(), "GET", "/readyz", None, Vec::new()).await;
        if ready.body["database"] == "ok" {
            return service;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    panic!("the job store did not open");
}

/// Every request example the OpenAPI document shows is a valid request: it answers 200 (a
/// job, 202).
#[tokio::test]
async fn documented_examples_are_valid_requests() {
    let doc = serde_json::to_value(openapi()).unwrap();
    let mut checked = 0;
    for (path, item) in doc["paths"].as_object().unwrap() {
        let Some(post) = item.get("post") else {
            continue;
        };
        let schema = post["requestBody"]["content"]["application/json"]["schema"]["$ref"]
            .as_str()
            .unwrap();
        let name = schema.rsplit('/').next().unwrap();
        let examples = doc["components"]["schemas"][name]["examples"]
            .as_array()
            .unwrap_or_else(|| panic!("{name} has no examples"));
        for example in examples {
            // A job is accepted by a service with a job store.
            let (service, accepted) = if path == "/v1/jobs" {
                (with_a_job_store().await, 202)
            } else {
                (default_app(), 200)
            };
            let reply = post_json(service, path, example).await;
            assert_eq!(reply.status, accepted, "{path}: {}", reply.body);
            checked += 1;
        }
    }
    assert_eq!(checked, 16);
}

/// A number where a name is expected is valid JSON of the wrong shape: a 422 naming the field,
/// not a 400 (serde_json classes it as a syntax error; found by tests/properties.rs).
#[tokio::test]
async fn a_number_for_a_name_is_a_422() {
    let mut body = support::worked_instance();
    body["model"] = json!(7);
    let reply = post_json(default_app(), "/v1/codesign", &body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["field"], "model");
    assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:invalid-body");
}

/// A plant so fast that its transition matrix overflows is a 422 on the interval; before, the
/// matrix exponential's scaling and squaring of an infinite norm never ended (found by
/// tests/properties.rs).
#[tokio::test]
async fn an_overflowing_plant_is_a_422_not_a_hang() {
    let text = include_str!("../examples/requests/simulate-mati-batch-reactor.json");
    let mut body: serde_json::Value = serde_json::from_str(text).unwrap();
    body["plant"]["A"][0][0] = json!(1e300);
    let reply = post_json(default_app(), "/v1/simulate/mati", &body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["field"], "lo_s");
    let text = include_str!("../examples/requests/stability-certificates.json");
    let mut body: serde_json::Value = serde_json::from_str(text).unwrap();
    body["plant"]["K"][0][0] = json!(1e308);
    body["plant"]["B"][1][0] = json!(1e308);
    let reply = post_json(default_app(), "/v1/stability", &body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["field"], "plant.K");
}

fn with_tokens(rate_limit_per_s: u32) -> AppState {
    AppState::new(Settings {
        api_tokens: sdmc_codesign::http::access::Tokens::parse(
            "planner:s3cret,dashboard:d4sh",
            "test",
        )
        .unwrap(),
        rate_limit_per_s,
        rate_burst: rate_limit_per_s,
        ..Settings::default()
    })
}

async fn mati_with(state: AppState, authorization: Option<&str>) -> support::Reply {
    let mut req = axum::http::Request::builder()
        .method("POST")
        .uri("/v1/mati")
        .header("content-type", "application/json");
    if let Some(value) = authorization {
        req = req.header("authorization", value);
    }
    let body = br#"{"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64}"#.to_vec();
    support::reply(
        tower::ServiceExt::oneshot(app(state), req.body(axum::body::Body::from(body)).unwrap())
            .await
            .unwrap(),
    )
    .await
}

#[tokio::test]
async fn tokens_guard_the_api_but_not_the_probes() {
    let state = with_tokens(0);
    for authorization in [None, Some("Bearer wrong"), Some("s3cret")] {
        let reply = mati_with(state.clone(), authorization).await;
        assert_eq!(reply.status, 401, "{authorization:?}");
        assert_eq!(
            reply.headers["www-authenticate"],
            "Bearer realm=\"sdmc-codesign\""
        );
        assert_eq!(reply.body["type"], "urn:sdmc-codesign:problem:unauthorized");
    }
    for token in ["s3cret", "d4sh"] {
        let reply = mati_with(state.clone(), Some(&format!("Bearer {token}"))).await;
        assert_eq!(reply.status, 200);
    }
    for path in ["/healthz", "/readyz", "/openapi.json", "/docs/"] {
        let reply = send(app(state.clone()), "GET", path, None, Vec::new()).await;
        assert_eq!(reply.status, 200, "{path}");
    }
}

#[tokio::test]
async fn each_token_has_its_own_rate_limit() {
    let state = with_tokens(1);
    let first = mati_with(state.clone(), Some("Bearer s3cret")).await;
    assert_eq!(first.status, 200);
    let second = mati_with(state.clone(), Some("Bearer s3cret")).await;
    assert_eq!(second.status, 429);
    assert_eq!(second.headers["retry-after"], "1");
    assert_eq!(
        second.body["type"],
        "urn:sdmc-codesign:problem:rate-limited"
    );
    // Another token is not held back by the first one's use.
    let other = mati_with(state, Some("Bearer d4sh")).await;
    assert_eq!(other.status, 200);
}

/// With `SDMC_MAX_SOLVES_PER_CLIENT` 1, a client running a long sweep gets a 503 for a second
/// computation while another client is served at once (finding 3 of the hardening review: one
/// client's long solves must not starve everyone).
#[tokio::test]
async fn one_client_cannot_take_every_slot() {
    use sdmc_codesign::http::access::Tokens;
    let settings = Settings {
        api_tokens: Tokens::parse("a:token-a\nb:token-b", "test").unwrap(),
        max_solves_per_client: 1,
        max_concurrent: 2,
        queue_wait_ms: 0,
        ..Settings::default()
    };
    let state = AppState::new(settings);
    let app = app(state.clone());
    let post = |app: axum::Router,
                token: &'static str,
                path: &'static str,
                body: serde_json::Value| async move {
        support::send_with(
            app,
            "POST",
            path,
            &[
                ("content-type", "application/json"),
                ("authorization", token),
            ],
            serde_json::to_vec(&body).unwrap(),
        )
        .await
    };
    let mut long = support::worked_instance();
    long["sweep"] = json!({"parameter": "/channel/r1/s1/H/r1", "complement": "r2",
        "from": 0.0, "to": 0.6, "steps": 400});
    let running = tokio::spawn(post(app.clone(), "Bearer token-a", "/v1/sweep", long));
    support::until("the sweep taking a slot", || state.slots.busy() == 1).await;
    assert!(
        !running.is_finished(),
        "the long sweep ended too soon to test the cap"
    );
    let quick = support::worked_instance();
    let second = post(app.clone(), "Bearer token-a", "/v1/codesign", quick.clone()).await;
    assert_eq!(second.status, 503, "{}", second.body);
    assert_eq!(second.headers["retry-after"], "1");
    assert_eq!(
        second.body["detail"],
        "this client already runs 1 computation(s) at once, this service's cap per client \
         (SDMC_MAX_SOLVES_PER_CLIENT); retry after the number of seconds in Retry-After"
    );
    let other = post(app.clone(), "Bearer token-b", "/v1/codesign", quick).await;
    assert_eq!(other.status, 200, "{}", other.body);
    assert_eq!(running.await.unwrap().status, 200);
}

/// The dashboard is one page served without a token (its calls carry the token), locked down to
/// its own origin by its Content-Security-Policy.
#[tokio::test]
async fn the_dashboard_is_open_and_self_contained() {
    use sdmc_codesign::http::access::Tokens;
    let settings = Settings {
        api_tokens: Tokens::parse("a:token-a", "test").unwrap(),
        ..Settings::default()
    };
    let reply = send(app(AppState::new(settings)), "GET", "/", None, Vec::new()).await;
    assert_eq!(reply.status, 200);
    assert_eq!(reply.headers["content-type"], "text/html; charset=utf-8");
    let csp = reply.headers["content-security-policy"].to_str().unwrap();
    assert!(csp.starts_with("default-src 'none';"), "{csp}");
    assert!(csp.contains("connect-src 'self'"), "{csp}");
    assert!(reply.text.contains("<title>sdmc-codesign planner</title>"));
    assert!(
        !reply.text.contains("src=\"http"),
        "no external script or image"
    );
}

/// A body that is not UTF-8 is malformed JSON (400), whatever byte is bad: before, a bad byte
/// inside a name was a 422 on a field named `?`.
#[tokio::test]
async fn a_body_that_is_not_utf8_is_a_400() {
    for body in [&b"{\"L\xff\": 1}"[..], &b"{\"L\": \"\xc3\x28\"}"[..]] {
        let reply = send(
            default_app(),
            "POST",
            "/v1/mati",
            Some("application/json"),
            body.to_vec(),
        )
        .await;
        assert_eq!(reply.status, 400, "{:?}", reply.body);
        assert_eq!(
            reply.body["type"],
            "urn:sdmc-codesign:problem:malformed-json"
        );
        assert!(
            reply.body["detail"]
                .as_str()
                .unwrap()
                .starts_with("the body is not valid UTF-8: invalid utf-8 sequence"),
            "{}",
            reply.body
        );
    }
}

/// A one-state, one-action, one-power instance whose channel is the rate chain `rows` (from ->
/// to), with the policy that always takes them, as a `/v1/stability` body; and the same chain as
/// a `/v1/mati` body. Both start in `initial` and carry the batch reactor for the certificates.
fn one_chain_bodies(
    lambdas: &[f64],
    rows: &[Vec<f64>],
    initial: usize,
) -> (serde_json::Value, serde_json::Value) {
    let name = |i: usize| format!("r{}", i + 1);
    let rates: Vec<_> = lambdas
        .iter()
        .enumerate()
        .map(
            |(i, l)| json!({"name": name(i), "lambda": l, "bits": (1.0 / l).log2().round() as u32}),
        )
        .collect();
    let row = |r: &Vec<f64>| -> serde_json::Map<String, serde_json::Value> {
        r.iter()
            .enumerate()
            .map(|(i, p)| (name(i), json!(p)))
            .collect()
    };
    let pbar: serde_json::Map<_, _> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (name(i), json!(row(r))))
        .collect();
    let channel: serde_json::Map<_, _> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (name(i), json!({"s": {"p": row(r)}})))
        .collect();
    let joint: serde_json::Map<_, _> = (0..rows.len())
        .map(|i| (name(i), json!({"s": {"a": {"p": 1.0}}})))
        .collect();
    let plant = support::example("stability-certificates.json")["plant"].clone();
    let stability = json!({
        "rates": rates, "powers": [{"name": "p"}],
        "environment": {"states": ["s"], "actions": ["a"],
            "transitions": {"s": {"a": {"s": 1.0}}}, "cost": {"s": {"a": 0.0}}},
        "channel": channel, "stability": {"L": 17.887, "zeta": 26.5415},
        "plant": plant, "initial_rate": name(initial), "policy": {"joint": joint},
    });
    let mati = json!({"L": 17.887, "zeta": 26.5415, "rates": rates, "pbar": pbar,
        "plant": plant, "initial_rate": name(initial)});
    (stability, mati)
}

/// A rate the loop starts in and leaves for good counts in Theorem 1's level (its moments grow
/// meanwhile); a rate the chain never reaches does not. Before, `/v1/stability` left the
/// transient rate out and certified 0.0775 s where the first moment grows above 0.0059 s.
#[tokio::test]
async fn theorem1_counts_a_transient_start() {
    // r1 (no bits) stays with 0.9 and moves to r2 (2 bits) for good.
    let rows = [vec![0.9, 0.1], vec![0.0, 1.0]];
    let (stability, mati) = one_chain_bodies(&[1.0, 0.25], &rows, 0);
    let s = post_json(default_app(), "/v1/stability", &stability).await;
    assert_eq!(s.status, 200, "{}", s.body);
    assert_eq!(s.body["transient_rates"], json!(["r1"]));
    assert_eq!(s.body["unvisited_rates"], json!(["r1"]));
    let level = s.body["required_lambda_bar"].as_f64().unwrap();
    assert!((level - 0.9f64.sqrt()).abs() < 1e-12, "{level}");
    // rho(D_1 P) = 0.9 on the transient block: T_1 = ln(1/0.9)/L_b, and with D_2 the same 0.9,
    // T_2 = ln(1/0.9)/(2 L_b) = Theorem 1's linear MATI at sqrt(0.9).
    let mati_s = &s.body["certificates"]["mati_s"];
    let t1 = (1.0f64 / 0.9).ln() / 17.887;
    assert!(
        (mati_s["first_moment"].as_f64().unwrap() - t1).abs() < 1e-12,
        "{mati_s}"
    );
    let linear = mati_s["theorem1_linear"].as_f64().unwrap();
    assert!((linear - t1 / 2.0).abs() < 1e-12, "{mati_s}");
    let m = post_json(default_app(), "/v1/mati", &mati).await;
    assert_eq!(m.status, 200, "{}", m.body);
    assert_eq!(m.body["required_lambda_bar"], s.body["required_lambda_bar"]);
    // Started in r2, the chain never sees r1: only r2's row counts, on both routes.
    let (stability, mati) = one_chain_bodies(&[1.0, 0.25], &rows, 1);
    let s = post_json(default_app(), "/v1/stability", &stability).await;
    assert_eq!(s.status, 200, "{}", s.body);
    assert!(s.body.get("transient_rates").is_none(), "{}", s.body);
    assert!((s.body["required_lambda_bar"].as_f64().unwrap() - 0.25).abs() < 1e-15);
    let m = post_json(default_app(), "/v1/mati", &mati).await;
    assert!((m.body["required_lambda_bar"].as_f64().unwrap() - 0.25).abs() < 1e-15);
}

/// `/v1/mati` and `/v1/stability` count the same rates of the same chain (those reachable from
/// the start), so they give the same levels; before, they differed on 9 of 20 random chains.
/// Theorem 1's linear MATI never exceeds the first moment's where the chain is the rate chain.
#[tokio::test]
async fn mati_and_stability_agree_on_random_chains() {
    let mut rng = support::SplitMix(2026);
    let mut transient = 0;
    for case in 0..20 {
        let m = 3;
        // Every rate reaches the last one, so the chain has one closed class; the other entries
        // are zero half the time, which makes rates transient or unreachable.
        let rows: Vec<Vec<f64>> = (0..m)
            .map(|_| {
                let mut row: Vec<f64> = (0..m)
                    .map(|_| {
                        if rng.uniform() < 0.5 {
                            0.0
                        } else {
                            rng.uniform()
                        }
                    })
                    .collect();
                row[m - 1] += 0.05 + rng.uniform();
                let sum: f64 = row.iter().sum();
                row.iter().map(|p| p / sum).collect()
            })
            .collect();
        let lambdas = [1.0, 0.5, 0.25];
        let initial = case % m;
        let (stability, mati) = one_chain_bodies(&lambdas, &rows, initial);
        let s = post_json(default_app(), "/v1/stability", &stability).await;
        assert_eq!(s.status, 200, "{}", s.body);
        let r = post_json(default_app(), "/v1/mati", &mati).await;
        assert_eq!(r.status, 200, "{}", r.body);
        for key in ["required_lambda_bar", "required_lambda_bar_one_norm"] {
            let (a, b) = (s.body[key].as_f64().unwrap(), r.body[key].as_f64().unwrap());
            assert!(
                (a - b).abs() < 1e-12,
                "case {case} {key}: {a} vs {b} {rows:?}"
            );
        }
        let mati_s = &s.body["certificates"]["mati_s"];
        if let Some(linear) = mati_s["theorem1_linear"].as_f64() {
            let t1 = mati_s["first_moment"].as_f64().unwrap();
            assert!(
                linear <= t1 * (1.0 + 1e-12),
                "case {case}: {mati_s} {rows:?}"
            );
        }
        transient += usize::from(s.body.get("transient_rates").is_some());
    }
    assert!(
        transient >= 3,
        "only {transient} chains started in a transient rate"
    );
}

/// `initial_rate` is where a rate chain starts: without `rates` there is no chain, and the
/// request is a 422 naming the field rather than a silently ignored one.
#[tokio::test]
async fn mati_initial_rate_needs_a_rate_chain() {
    let body = json!({"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64, "initial_rate": "r1"});
    let reply = post_json(default_app(), "/v1/mati", &body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["field"], "initial_rate");
    assert_eq!(
        reply.body["detail"],
        "initial_rate: is used with rates and pbar (or rate_law, or pbar_posterior): it is where \
         the rate chain starts"
    );
    // An unknown one with a chain names it too.
    let (_, mut mati) = one_chain_bodies(&[1.0, 0.25], &[vec![0.5, 0.5], vec![0.5, 0.5]], 0);
    mati["initial_rate"] = json!("r9");
    let reply = post_json(default_app(), "/v1/mati", &mati).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["detail"], "initial_rate: unknown rate \"r9\"");
}
