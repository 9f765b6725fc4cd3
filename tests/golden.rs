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

/// The recorded answers that SPEC states a number for hold that number, computed
/// independently (SCIP and a reference branch-and-bound for the optima, HiGHS for the LPs, the
/// closed forms of sections 2 and 9 for the bounds and certificates), each at the digits SPEC
/// gives (1e-5 relative for the optima, SPEC's own tolerance). The replay holds the live answers to the
/// recorded ones, so this anchors both.
#[test]
fn recorded_answers_agree_with_the_specs_reference_numbers() {
    use serde_json::json;
    let anchors: [(&str, &str, serde_json::Value, f64); 19] = [
        // Section 8: the worked instance's optima at lambda_bar 0.9.
        ("codesign-paper-exact.json", "/cost", json!(1.4922440), 1e-5),
        ("codesign-paper-lp.json", "/cost", json!(1.5782815), 1e-5),
        ("codesign-joint-exact.json", "/cost", json!(1.5023279), 1e-5),
        ("codesign-joint-lp.json", "/cost", json!(1.5816527), 1e-5),
        // At 0.64 the one-norm LP is infeasible and exact is not.
        (
            "codesign-lp-infeasible-0.64.json",
            "/status",
            json!("infeasible"),
            0.0,
        ),
        ("codesign-exact-0.64.json", "/status", json!("optimal"), 0.0),
        // Section 9: the almost-sure LP with lambda = (1, 0.5), then with 2^-bits.
        (
            "codesign-almost-sure-0.01.json",
            "/cost",
            json!(1.4048101),
            1e-6,
        ),
        (
            "codesign-almost-sure-0.02.json",
            "/cost",
            json!(1.4719206),
            1e-6,
        ),
        (
            "codesign-almost-sure-0.03.json",
            "/cost",
            json!(1.5694490),
            1e-6,
        ),
        (
            "codesign-almost-sure-largest.json",
            "/interval_s",
            json!(0.0329387),
            1e-5,
        ),
        (
            "codesign-almost-sure-box-0.01.json",
            "/cost",
            json!(1.3873913),
            1e-6,
        ),
        (
            "codesign-almost-sure-box-0.02.json",
            "/cost",
            json!(1.4048101),
            1e-6,
        ),
        (
            "codesign-almost-sure-box-0.03.json",
            "/cost",
            json!(1.4319256),
            1e-6,
        ),
        // Section 9's i.i.d. check: P(r1) = 0.2, bits (0, 2), L_b = 17.887.
        (
            "mati-certificates-iid.json",
            "/certificates/mati_s/almost_sure",
            json!(0.0620023),
            1e-5,
        ),
        (
            "mati-certificates-iid.json",
            "/certificates/mati_s/first_moment",
            json!(0.0512266),
            1e-5,
        ),
        (
            "mati-certificates-iid.json",
            "/certificates/mati_s/mean_square",
            json!(0.0387514),
            1e-5,
        ),
        (
            "mati-certificates-iid-log-norm.json",
            "/certificates/mati_s/almost_sure",
            json!(0.0793375),
            1e-5,
        ),
        // Section 2's check values of Theorem 1 (L = 17.887, zeta = 26.5415).
        ("mati-lambda-bar.json", "/mati_s", json!(0.00985085), 1e-6),
        ("mati-interval.json", "/lambda_bar", json!(0.6325), 1e-4),
    ];
    let cases = load_cases();
    for (name, pointer, want, rel) in anchors {
        let case = cases
            .iter()
            .find(|(path, _)| path.file_name().is_some_and(|f| f == name))
            .unwrap_or_else(|| panic!("{name} is a golden case"));
        let body = &case.1.response.as_ref().expect("recorded").body;
        let got = body
            .pointer(pointer)
            .unwrap_or_else(|| panic!("{name}{pointer}"));
        match want.as_f64() {
            Some(w) => {
                let g = got.as_f64().unwrap();
                assert!(
                    (g - w).abs() <= rel * w.abs(),
                    "{name}{pointer}: {g}, SPEC {w}"
                );
            }
            None => assert_eq!(got, &want, "{name}{pointer}"),
        }
    }
}
