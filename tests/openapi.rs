//! The committed OpenAPI document must match the one generated from the handlers.

use sdmc_codesign::http::openapi;
use serde_json::json;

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
    // are. `/v1/mati` takes one for a question over a chain's posterior draws.
    for (path, can_be_busy) in [
        ("/v1/mati", true),
        ("/v1/channels/rayleigh", false),
        ("/v1/channels/estimate", true),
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

/// Every object a request body may hold, at every depth, refuses fields it does not name: the
/// document says `additionalProperties: false` wherever the schema lists `properties` (serde's
/// `deny_unknown_fields`), so that generated clients and the server agree that a typo is an error.
#[test]
fn every_request_object_refuses_unknown_fields() {
    let doc = serde_json::to_value(openapi()).unwrap();
    let schemas = &doc["components"]["schemas"];
    let mut seen = std::collections::BTreeSet::new();
    let mut todo: Vec<(String, serde_json::Value)> = Vec::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            if let Some(schema) = op.pointer("/requestBody/content/application~1json/schema") {
                todo.push((format!("{method} {path}"), schema.clone()));
            }
        }
    }
    assert!(todo.len() >= 10, "request bodies found: {}", todo.len());
    let mut strict = 0;
    while let Some((at, schema)) = todo.pop() {
        match &schema {
            serde_json::Value::Object(map) => {
                if let Some(r) = map.get("$ref").and_then(|r| r.as_str()) {
                    let name = r.trim_start_matches("#/components/schemas/").to_string();
                    if seen.insert(name.clone()) {
                        todo.push((name.clone(), schemas[&name].clone()));
                    }
                    continue;
                }
                if map.contains_key("properties") {
                    assert_eq!(
                        map.get("additionalProperties"),
                        Some(&serde_json::Value::Bool(false)),
                        "{at} takes unknown fields"
                    );
                    strict += 1;
                }
                for (key, value) in map {
                    todo.push((format!("{at}.{key}"), value.clone()));
                }
            }
            serde_json::Value::Array(items) => {
                for (i, value) in items.iter().enumerate() {
                    todo.push((format!("{at}[{i}]"), value.clone()));
                }
            }
            _ => {}
        }
    }
    assert!(strict >= 20, "strict objects found: {strict}");
}

/// A job's submission is one schema per kind, told apart by `kind`: each kind of job the service
/// runs has one, and its `request` is the request schema of that kind's own route.
#[test]
fn a_job_submission_is_typed_by_its_kind() {
    let doc = serde_json::to_value(openapi()).unwrap();
    let schemas = &doc["components"]["schemas"];
    let submit = &schemas["SubmitJobRequest"];
    assert_eq!(submit["discriminator"]["propertyName"], "kind");
    let mapping = submit["discriminator"]["mapping"].as_object().unwrap();
    let kinds: Vec<&str> = sdmc_codesign::ops::OPERATIONS
        .into_iter()
        .filter(|o| o.is_job_kind())
        .map(|o| o.name())
        .collect();
    let mut mapped: Vec<&str> = mapping.keys().map(String::as_str).collect();
    let mut expected = kinds.clone();
    mapped.sort_unstable();
    expected.sort_unstable();
    assert_eq!(mapped, expected);
    assert_eq!(submit["oneOf"].as_array().unwrap().len(), kinds.len());
    for operation in sdmc_codesign::ops::OPERATIONS
        .into_iter()
        .filter(|o| o.is_job_kind())
    {
        let reference = mapping[operation.name()].as_str().unwrap();
        let variant = &schemas[reference.trim_start_matches("#/components/schemas/")];
        assert_eq!(
            variant["properties"]["kind"]["enum"],
            serde_json::json!([operation.name()])
        );
        let route = &doc["paths"][operation.path()]["post"]["requestBody"]["content"]["application/json"]
            ["schema"]["$ref"];
        assert_eq!(
            variant["properties"]["request"]["$ref"],
            *route,
            "{}",
            operation.name()
        );
        assert_eq!(variant["additionalProperties"], false);
    }
}

/// A job is one schema per kind too: what every job has, and `result` the answer schema of that
/// kind's route.
#[test]
fn a_job_answer_is_typed_by_its_kind() {
    let doc = serde_json::to_value(openapi()).unwrap();
    let schemas = &doc["components"]["schemas"];
    let job = &schemas["JobDto"];
    assert_eq!(job["discriminator"]["propertyName"], "kind");
    let mapping = job["discriminator"]["mapping"].as_object().unwrap();
    let operations: Vec<_> = sdmc_codesign::ops::OPERATIONS
        .into_iter()
        .filter(|o| o.is_job_kind())
        .collect();
    assert_eq!(mapping.len(), operations.len());
    for operation in operations {
        let reference = mapping[operation.name()].as_str().unwrap();
        let variant = &schemas[reference.trim_start_matches("#/components/schemas/")];
        assert_eq!(
            variant["allOf"][0]["$ref"],
            "#/components/schemas/JobFieldsDto"
        );
        let own = &variant["allOf"][1]["properties"];
        assert_eq!(own["kind"]["enum"], serde_json::json!([operation.name()]));
        let answer = &doc["paths"][operation.path()]["post"]["responses"]["200"]["content"]["application/json"]
            ["schema"]["$ref"];
        assert_eq!(
            own["result"]["oneOf"][1]["$ref"],
            *answer,
            "{}",
            operation.name()
        );
    }
}

/// Every header and status the job routes can answer is in the document: `Prefer` and its 202
/// (a job, with `Location` and `Preference-Applied`) on each route whose work can be a job,
/// `Location` on a submission, `Retry-After` on every 503 and 429.
#[test]
fn the_asynchronous_answers_and_their_headers_are_documented() {
    let doc = serde_json::to_value(openapi()).unwrap();
    for operation in sdmc_codesign::ops::OPERATIONS
        .into_iter()
        .filter(|o| o.is_job_kind())
    {
        let op = &doc["paths"][operation.path()]["post"];
        let headers: Vec<&str> = op["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["in"] == "header")
            .map(|p| p["name"].as_str().unwrap())
            .collect();
        assert_eq!(
            headers,
            ["Prefer", "Idempotency-Key"],
            "{}",
            operation.path()
        );
        let accepted = &op["responses"]["202"];
        assert_eq!(
            accepted["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/JobDto"
        );
        for header in ["Location", "Preference-Applied"] {
            assert!(
                accepted["headers"].get(header).is_some(),
                "{} {header}",
                operation.path()
            );
        }
    }
    let submit = &doc["paths"]["/v1/jobs"]["post"]["responses"];
    assert!(submit["202"]["headers"].get("Location").is_some());
    for (path, method) in [
        ("/v1/jobs", "post"),
        ("/v1/jobs/{id}", "get"),
        ("/v1/codesign", "post"),
    ] {
        let responses = &doc["paths"][path][method]["responses"];
        assert!(
            responses["503"]["headers"].get("Retry-After").is_some(),
            "{path} 503"
        );
    }
    let limited = &doc["paths"]["/v1/codesign"]["post"]["responses"]["429"];
    assert!(limited["headers"].get("Retry-After").is_some());
}

/// A `requirement-not-met` problem carries the refused answer: `Problem.answer` lists exactly
/// the answers of the routes whose request takes a `require`, so a typed client reads it.
#[test]
fn a_refused_answer_is_typed_as_the_answers_a_require_gates() {
    let doc = serde_json::to_value(openapi()).unwrap();
    let schemas = &doc["components"]["schemas"];
    let name = |r: &serde_json::Value| {
        r["$ref"]
            .as_str()
            .and_then(|r| r.strip_prefix("#/components/schemas/"))
            .map(str::to_owned)
    };
    let mut gated: Vec<String> = doc["paths"]
        .as_object()
        .unwrap()
        .values()
        .filter_map(|item| item.get("post"))
        .filter_map(|post| {
            let request = name(&post["requestBody"]["content"]["application/json"]["schema"])?;
            schemas[&request]["properties"].get("require")?;
            name(&post["responses"]["200"]["content"]["application/json"]["schema"])
        })
        .collect();
    gated.sort();
    gated.dedup();
    let mut answer: Vec<String> = schemas["Problem"]["properties"]["answer"]["anyOf"]
        .as_array()
        .expect("Problem.answer is an anyOf")
        .iter()
        .map(|r| name(r).unwrap())
        .collect();
    answer.sort();
    assert_eq!(answer, gated);
    assert_eq!(answer.len(), 6, "{answer:?}");
}

/// Every operation says whether it takes the bearer token: none for the page and the probes,
/// which stay open whatever the tokens, the `bearer` scheme (and its 401 and 429) for every
/// other; and the document is served relative to where it is read.
#[test]
fn every_operation_says_whether_it_takes_the_bearer_token() {
    let doc = serde_json::to_value(openapi()).unwrap();
    assert_eq!(doc["servers"][0]["url"], "/");
    let scheme = &doc["components"]["securitySchemes"]["bearer"];
    assert_eq!(
        (&scheme["type"], &scheme["scheme"]),
        (&json!("http"), &json!("bearer"))
    );
    let mut open = Vec::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, operation) in item.as_object().unwrap() {
            let security = &operation["security"];
            if security == &json!([]) {
                open.push(path.as_str());
            } else {
                assert_eq!(security, &json!([{"bearer": []}]), "{method} {path}");
                // With tokens configured, a missing or unknown one is a 401 and a token past
                // its rate a 429, whatever the route.
                for status in ["401", "429"] {
                    assert!(
                        operation["responses"].get(status).is_some(),
                        "{method} {path} lacks {status}"
                    );
                }
            }
        }
    }
    assert_eq!(open, ["/", "/healthz", "/readyz"]);
}
