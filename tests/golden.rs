//! Replays every recorded request/response pair under `tests/golden/` against the in-process
//! router. To re-record on purpose: `SDMC_RECORD_GOLDEN=1 cargo test --test golden`, review the
//! diff, and say why in the commit message. Recording is refused when `CI` is set.

mod support;

use support::golden::{GoldenResponse, diff, essence, load_cases, mask_volatile};
use support::{default_app, send};

#[tokio::test]
async fn golden_cases_replay() {
    let record = std::env::var("SDMC_RECORD_GOLDEN").is_ok_and(|v| v == "1");
    assert!(
        !(record && std::env::var_os("CI").is_some()),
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
        if record {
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
