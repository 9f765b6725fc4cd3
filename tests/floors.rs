//! Plant floors at full size (mathematics section 12): the committed examples are what
//! `scripts/floor` writes, and the 20 x 20 floor, sent gzip-compressed under the default caps,
//! is co-designed to the optimum HiGHS finds for the same LP (`scripts/lp-vs-highs`).

mod support;

use std::io::Read;
use std::process::Command;

use flate2::read::GzDecoder;
use serde_json::Value;
use support::{default_app, send_with};

fn example(w: usize) -> Vec<u8> {
    let path = format!("examples/requests/floor-{w}x{w}.json.gz");
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn inflate(bytes: &[u8]) -> Value {
    let mut text = String::new();
    GzDecoder::new(bytes).read_to_string(&mut text).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_examples_are_what_scripts_floor_writes() {
    for w in [20, 40] {
        let out = Command::new("python3")
            .args(["scripts/floor", &w.to_string()])
            .output()
            .expect("python3 runs scripts/floor");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let written: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(inflate(&example(w)), written, "{w} x {w}");
    }
}

#[tokio::test]
async fn a_20_by_20_floor_is_co_designed_to_the_highs_optimum() {
    let reply = send_with(
        default_app(),
        "POST",
        "/v1/codesign",
        &[
            ("content-type", "application/json"),
            ("content-encoding", "gzip"),
        ],
        example(20),
    )
    .await;
    assert_eq!(reply.status, 200, "{}", reply.text);
    let answer = &reply.body;
    assert_eq!(answer["status"], "optimal");
    // HiGHS 1.16 on the same LP: 0.177001995447785 (scripts/lp-vs-highs).
    let cost = answer["cost"].as_f64().unwrap();
    assert!((cost - 0.177001995447785).abs() <= 1e-9 * cost, "{cost}");
    assert_eq!(answer["verification"]["satisfied"], true);
    assert_eq!(
        answer["verification"]["almost_sure"]["all_classes_certified"],
        true
    );
    // The almost-sure row binds: the cheapest policy alone certifies less than 0.035 s, so the
    // optimum mixes two policies and certifies exactly the interval.
    let mati = answer["mati_s"].as_f64().unwrap();
    assert!((mati - 0.035).abs() <= 1e-9 * 0.035, "{mati}");
    // One closed class: the dispatches tie every cell to the stations.
    let classes = answer["verification"]["almost_sure"]["classes"]
        .as_array()
        .unwrap();
    assert_eq!(classes.len(), 1);
}
