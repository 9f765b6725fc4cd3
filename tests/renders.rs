//! The CSV and SVG forms of the studies and simulations, against golden files. SVG must be
//! deterministic and is compared as text, byte for byte (the charts in `docs/figures`, shown in
//! the README); CSV is compared field by field, numbers at the golden suite's 1e-9.
//! To re-record on purpose: `SDMC_RECORD_GOLDEN=1 cargo test --test renders`, and say why in the
//! commit message.

mod support;

use std::path::PathBuf;

use serde_json::{Value, json};
use support::{default_app, example, post_accept};

/// Each golden render: file, route with query, request body.
fn cases() -> Vec<(&'static str, &'static str, Value)> {
    let fading = example("sweep-fading.json");
    let mut fig6 = fading.clone();
    fig6["sweep"]["methods"] = json!(["exact", "lp"]);
    let tradeoff = example("tradeoff-interval.json");
    let mut fig3 = example("simulate-batch-reactor.json");
    fig3["samples"] = json!(201);
    let fig4 = example("simulate-mati-sweep-fig4.json");
    let probes = example("simulate-mati-batch-reactor.json");
    let mut grid = support::worked_instance();
    grid["method"] = json!("lp");
    grid["sweep"] = json!({"parameters": [
        {"parameter": "lambda_bar", "from": 0.86, "to": 0.98, "steps": 7},
        {"parameter": "/channel/r1/s1/H/r1", "complement": "r2", "from": 0.0, "to": 0.6, "steps": 7},
    ]});
    vec![
        ("fig5-sweep-cost.svg", "/v1/sweep", fading.clone()),
        ("fig6-sweep-policy.svg", "/v1/sweep?plot=policy", fig6),
        ("sweep-fading.csv", "/v1/sweep", fading),
        ("sweep-grid-lp.svg", "/v1/sweep", grid),
        ("tradeoff-cost.svg", "/v1/tradeoff", tradeoff.clone()),
        (
            "tradeoff-pareto.svg",
            "/v1/tradeoff?plot=pareto",
            tradeoff.clone(),
        ),
        (
            "tradeoff-breakpoints.csv",
            "/v1/tradeoff?plot=breakpoints",
            tradeoff,
        ),
        ("fig3-simulate-envelope.svg", "/v1/simulate", fig3.clone()),
        ("simulate-envelope.csv", "/v1/simulate", fig3),
        (
            "fig4-mati-sweep.svg",
            "/v1/simulate/mati/sweep",
            fig4.clone(),
        ),
        ("mati-sweep.csv", "/v1/simulate/mati/sweep", fig4),
        ("simulate-mati-probes.svg", "/v1/simulate/mati", probes),
    ]
}

fn golden_path(name: &str) -> PathBuf {
    let dir = if name.ends_with(".svg") {
        "docs/figures"
    } else {
        "tests/golden/renders"
    };
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(dir)
        .join(name)
}

/// Whether two CSV texts have the same rows, text fields equal and numbers within 1e-9.
fn csv_differences(expected: &str, actual: &str) -> Vec<String> {
    let rows = |t: &str| -> Vec<Vec<String>> {
        t.split("\r\n")
            .filter(|l| !l.is_empty())
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let (e, a) = (rows(expected), rows(actual));
    if e.len() != a.len() {
        return vec![format!("{} rows recorded, {} now", e.len(), a.len())];
    }
    let mut out = Vec::new();
    for (i, (er, ar)) in e.iter().zip(&a).enumerate() {
        if er.len() != ar.len() {
            out.push(format!(
                "row {i}: {} fields recorded, {} now",
                er.len(),
                ar.len()
            ));
            continue;
        }
        for (j, (x, y)) in er.iter().zip(ar).enumerate() {
            let same = match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) => (p - q).abs() <= 1e-9 * p.abs().max(q.abs()) + 1e-15,
                _ => x == y,
            };
            if !same {
                out.push(format!("row {i} field {j}: {x} recorded, {y} now"));
            }
        }
    }
    out
}

#[tokio::test]
async fn renders_match_their_golden_files() {
    let record = std::env::var("SDMC_RECORD_GOLDEN").is_ok_and(|v| v == "1");
    assert!(
        !(record && std::env::var_os("CI").is_some()),
        "refusing to record golden files in CI"
    );
    let mut failures = Vec::new();
    for (name, path, body) in cases() {
        let accept = if name.ends_with(".svg") {
            "image/svg+xml"
        } else {
            "text/csv"
        };
        let reply = post_accept(default_app(), path, &body, accept).await;
        assert_eq!(reply.status, 200, "{name}: {}", reply.text);
        let file = golden_path(name);
        if record {
            std::fs::write(&file, &reply.text).unwrap();
            continue;
        }
        let expected = std::fs::read_to_string(&file)
            .unwrap_or_else(|e| panic!("{name}: {e}; record with SDMC_RECORD_GOLDEN=1"));
        if name.ends_with(".svg") {
            if expected != reply.text {
                failures.push(format!("{name}: the SVG differs from {}", file.display()));
            }
        } else {
            failures.extend(
                csv_differences(&expected, &reply.text)
                    .into_iter()
                    .map(|d| format!("{name}: {d}")),
            );
        }
        // The same request gives the same bytes.
        let again = post_accept(default_app(), path, &body, accept).await;
        assert_eq!(again.text, reply.text, "{name}: not deterministic");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn csv_comparison_takes_numbers_at_their_accuracy() {
    let a = "x,y\r\n1.0,ok\r\n";
    assert!(csv_differences(a, "x,y\r\n1.0000000000001,ok\r\n").is_empty());
    assert_eq!(csv_differences(a, "x,y\r\n1.001,ok\r\n").len(), 1);
    assert_eq!(csv_differences(a, "x,y\r\n1.0,no\r\n").len(), 1);
    assert_eq!(csv_differences(a, "x,y\r\n").len(), 1);
}

/// `/v1/simulate/mati`'s CSV lists the probes by interval, each with its place in the search:
/// the JSON answer's probes, every one once.
#[tokio::test]
async fn the_mati_search_csv_lists_its_probes_by_interval() {
    let body = example("simulate-mati-batch-reactor.json");
    let json = post_accept(
        default_app(),
        "/v1/simulate/mati",
        &body,
        "application/json",
    )
    .await;
    assert_eq!(json.status, 200, "{}", json.text);
    let answer: Value = serde_json::from_str(&json.text).expect("JSON");
    let probes = answer["probes"].as_array().expect("probes");
    let csv = post_accept(default_app(), "/v1/simulate/mati", &body, "text/csv").await;
    assert_eq!(csv.status, 200, "{}", csv.text);
    let mut lines = csv.text.split("\r\n").filter(|l| !l.is_empty());
    assert_eq!(lines.next(), Some("interval_s,diverged_fraction,probe"));
    let rows: Vec<(f64, f64, usize)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 3, "{l}");
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(rows.len(), probes.len());
    assert!(
        rows.windows(2).all(|w| w[0].0 <= w[1].0),
        "not by interval: {rows:?}"
    );
    let order: Vec<usize> = rows.iter().map(|r| r.2).collect();
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (1..=probes.len()).collect::<Vec<_>>());
    // A bisection probes out of order, so the case tests the sort.
    assert_ne!(order, sorted, "the search probed in increasing order");
    for (interval, fraction, probe) in &rows {
        let p = &probes[probe - 1];
        assert_eq!(p["interval_s"].as_f64(), Some(*interval), "probe {probe}");
        assert_eq!(
            p["diverged_fraction"].as_f64(),
            Some(*fraction),
            "probe {probe}"
        );
    }
}

/// The fields of a CSV answer, row by row (the studies' fields hold no commas or quotes).
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.split("\r\n")
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

/// `layout=long` holds exactly the wide table's values, one row per (point, series, quantity),
/// in the wide table's order; the wide table has no all-empty column, and both series list
/// their quantities in one order.
#[tokio::test]
async fn a_sweep_table_in_the_long_layout_holds_the_wide_tables_values() {
    let body = example("sweep-fading.json");
    let wide = post_accept(default_app(), "/v1/sweep", &body, "text/csv").await;
    assert_eq!(wide.status, 200, "{}", wide.text);
    let long = post_accept(default_app(), "/v1/sweep?layout=long", &body, "text/csv").await;
    assert_eq!(long.status, 200, "{}", long.text);
    let wide = csv_rows(&wide.text);
    let long = csv_rows(&long.text);
    let parameter = "/channel/r1/s1/H/r1";
    assert_eq!(
        long[0],
        ["point", parameter, "series", "quantity", "value"].map(String::from)
    );
    let header = &wide[0];
    assert_eq!(header[0], parameter);
    for c in 1..header.len() {
        assert!(
            wide[1..].iter().any(|row| !row[c].is_empty()),
            "column {} is empty everywhere",
            header[c]
        );
    }
    let quantities = |series: &str| -> Vec<String> {
        header[1..]
            .iter()
            .filter_map(|h| h.strip_prefix(&format!("{series}.")).map(String::from))
            .collect()
    };
    assert_eq!(quantities("exact"), quantities("separation"));
    assert_eq!(
        quantities("exact")[..2],
        ["status", "cost"].map(String::from)
    );

    let mut expected = Vec::new();
    for (i, row) in wide[1..].iter().enumerate() {
        for (c, value) in row.iter().enumerate().skip(1) {
            if value.is_empty() {
                continue;
            }
            let (series, quantity) = header[c].split_once('.').expect("series.quantity");
            expected.push(
                [&(i + 1).to_string(), &row[0], series, quantity, value].map(|s| s.to_string()),
            );
        }
    }
    assert_eq!(long.len() - 1, expected.len());
    for (got, want) in long[1..].iter().zip(&expected) {
        assert_eq!(got[..], want[..]);
    }
    // 13 points, two series, each with a status at every point.
    assert_eq!(wide.len() - 1, 13);
    let statuses = long[1..].iter().filter(|r| r[3] == "status").count();
    assert_eq!(statuses, 26);
}

/// A layout the service does not know, and `long` for a table that has no series: 422 on
/// `layout`.
#[tokio::test]
async fn an_unknown_or_unoffered_layout_is_a_422_on_layout() {
    let sweep = example("sweep-fading.json");
    let reply = post_accept(default_app(), "/v1/sweep?layout=tall", &sweep, "text/csv").await;
    assert_eq!(reply.status, 422, "{}", reply.text);
    let problem: Value = serde_json::from_str(&reply.text).expect("problem");
    assert_eq!(problem["type"], "urn:sdmc-codesign:problem:invalid-field");
    assert_eq!(problem["field"], "layout", "{problem}");
    assert_eq!(
        problem["detail"],
        "layout: unknown layout \"tall\"; a table is wide or long"
    );
    let mut simulate = example("simulate-batch-reactor.json");
    simulate["samples"] = json!(21);
    let reply = post_accept(
        default_app(),
        "/v1/simulate?layout=long",
        &simulate,
        "text/csv",
    )
    .await;
    assert_eq!(reply.status, 422, "{}", reply.text);
    let problem: Value = serde_json::from_str(&reply.text).expect("problem");
    assert_eq!(problem["field"], "layout", "{problem}");
}
