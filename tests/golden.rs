//! Replays every recorded request/response pair under `tests/golden/` against the in-process
//! router. To re-record on purpose: `SDMC_RECORD_GOLDEN=1 cargo test --test golden`, review the
//! diff, and say why in the commit message; `SDMC_RECORD_GOLDEN=new` records only the cases that
//! have no response yet (a new case is written as its request alone). Recording is refused when
//! `CI` is set.

mod support;

use support::golden::{
    EXACT, GoldenResponse, INTERIOR_POINT, Tolerance, diff, essence, load_cases, mask_volatile,
    tolerance,
};
use support::{default_app, send};

#[tokio::test]
async fn golden_cases_replay() {
    let mode = std::env::var("SDMC_RECORD_GOLDEN").unwrap_or_default();
    let record_all = mode == "1";
    let record_new = mode == "new";
    assert!(
        !((record_all || record_new) && std::env::var_os("CI").is_some()),
        "refusing to record golden files in CI"
    );
    let cases = load_cases();
    assert!(
        cases.len() >= 20,
        "expected the golden cases, found {}",
        cases.len()
    );
    let mut failures = Vec::new();
    for (path, mut case) in cases {
        let req = &case.request;
        let reply = send(
            default_app(),
            &req.method,
            &req.path,
            req.content_type().as_deref(),
            req.body_bytes(),
        )
        .await;
        let actual = GoldenResponse {
            status: reply.status.as_u16(),
            content_type: reply
                .headers
                .get("content-type")
                .map(|v| essence(v.to_str().unwrap()))
                .unwrap_or_default(),
            body: reply.body,
        };
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if record_all || (record_new && case.response.is_none()) {
            let mut actual = actual;
            mask_volatile(&mut actual.body);
            case.response = Some(actual);
            let text = serde_json::to_string_pretty(&case).unwrap() + "\n";
            std::fs::write(&path, text).unwrap();
            continue;
        }
        match &case.response {
            None => failures.push(format!("{name}: no recorded response")),
            Some(expected) => {
                for line in diff(expected, &actual) {
                    failures.push(format!("{name}: {line}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "golden mismatches:\n{}",
        failures.join("\n")
    );
}

/// The recorded response of one golden case.
fn recorded(name: &str) -> GoldenResponse {
    load_cases()
        .into_iter()
        .find(|(path, _)| path.file_name().is_some_and(|f| f == name))
        .and_then(|(_, case)| case.response)
        .unwrap_or_else(|| panic!("{name} is recorded"))
}

/// `response` with the number at `path` (dot-separated, below `body`) moved by `by(value)`.
fn perturbed(response: &GoldenResponse, path: &str, by: impl Fn(f64) -> f64) -> GoldenResponse {
    let mut out = response.clone();
    let pointer = format!("/{}", path.replace('.', "/"));
    let slot = out.body.pointer_mut(&pointer).expect("the field exists");
    let v = slot.as_f64().expect("a number");
    *slot = serde_json::json!(v + by(v));
    out
}

/// The tolerance rule fails a real change: every interior-point field moved by 10 times its
/// tolerance is reported, and passes when moved by half of it; an exactly computed field moved
/// by 10 times [`EXACT`] is reported too, in an sdp answer and elsewhere.
#[test]
fn tolerances_catch_a_change_ten_times_larger() {
    let sdp = recorded("codesign-paper-sdp.json");
    assert_eq!(sdp.body["method"], "sdp");
    let step = |tol: Tolerance, scale: f64| move |v: f64| scale * (tol.rel * v.abs() + tol.abs);
    for (field, tol) in INTERIOR_POINT {
        let far = diff(&sdp, &perturbed(&sdp, field, step(*tol, 10.0)));
        assert_eq!(far.len(), 1, "{field}: {far:?}");
        assert!(
            far[0].starts_with(&format!("body.{field}: expected")),
            "{far:?}"
        );
        let near = diff(&sdp, &perturbed(&sdp, field, step(*tol, 0.5)));
        assert!(near.is_empty(), "{field}: {near:?}");
    }
    for field in ["cost", "policy.power.r1.L", "sdp.q_min_eigenvalue.r1"] {
        let far = diff(&sdp, &perturbed(&sdp, field, step(EXACT, 10.0)));
        assert_eq!(far.len(), 1, "{field}: {far:?}");
    }
    // In an exact answer the lower bound is a simplex number, compared at EXACT.
    let exact = recorded("codesign-joint-exact.json");
    assert_eq!(tolerance(&exact.body, "lower_bound"), EXACT);
    let far = diff(&exact, &perturbed(&exact, "lower_bound", step(EXACT, 10.0)));
    assert_eq!(far.len(), 1, "{far:?}");
}
