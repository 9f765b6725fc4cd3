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
