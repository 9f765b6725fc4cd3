//! The committed OpenAPI document must match the one generated from the handlers.

use sdmc_codesign::http::openapi;

#[test]
fn committed_openapi_is_current() {
    let generated = openapi().to_pretty_json().unwrap() + "\n";
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == generated,
        "openapi/openapi.json is stale; regenerate it with\n  cargo run --quiet -- openapi > openapi/openapi.json"
    );
}

#[test]
fn every_endpoint_documents_its_problem_responses() {
    let doc = serde_json::to_value(openapi()).unwrap();
    // The endpoints that take a computation slot can be busy (503); the microsecond ones never
    // are.
    for (path, can_be_busy) in [
        ("/v1/mati", false),
        ("/v1/channels/rayleigh", false),
        ("/v1/stability", true),
        ("/v1/codesign", true),
        ("/v1/simulate", true),
        ("/v1/simulate/mati", true),
    ] {
        let responses = &doc["paths"][path]["post"]["responses"];
        for status in ["200", "400", "413", "415", "422"] {
            assert!(responses.get(status).is_some(), "{path} lacks {status}");
        }
        assert_eq!(responses.get("503").is_some(), can_be_busy, "{path}");
        let problem = &responses["422"]["content"]["application/problem+json"]["schema"]["$ref"];
        assert_eq!(problem, "#/components/schemas/Problem");
    }
}
