//! Compressed bodies: gzip requests are read as the JSON they inflate to, within the body limit
//! counted after inflating; answers are compressed as `Accept-Encoding` asks.

mod support;

use std::io::{Read, Write};

use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, app};
use serde_json::{Value, json};
use support::{default_app, send_with};

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = GzEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(bytes).unwrap();
    encoder.finish().unwrap()
}

fn mati_body() -> Vec<u8> {
    serde_json::to_vec(&json!({"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64})).unwrap()
}

#[tokio::test]
async fn a_gzip_body_is_answered_as_the_json_it_inflates_to() {
    let plain = send_with(
        default_app(),
        "POST",
        "/v1/mati",
        &[("content-type", "application/json")],
        mati_body(),
    )
    .await;
    assert_eq!(plain.status, 200);
    for spelling in ["gzip", "GZip", "x-gzip"] {
        let zipped = send_with(
            default_app(),
            "POST",
            "/v1/mati",
            &[
                ("content-type", "application/json"),
                ("content-encoding", spelling),
            ],
            gzip(&mati_body()),
        )
        .await;
        assert_eq!(zipped.status, 200, "{spelling}: {}", zipped.text);
        assert_eq!(zipped.body, plain.body);
    }
    assert_eq!(plain.body["mati_s"], json!(0.009850849335218017));
}

#[tokio::test]
async fn another_encoding_is_a_415_problem_naming_it() {
    let reply = send_with(
        default_app(),
        "POST",
        "/v1/mati",
        &[
            ("content-type", "application/json"),
            ("content-encoding", "br"),
        ],
        mati_body(),
    )
    .await;
    assert_eq!(reply.status, 415);
    assert_eq!(reply.headers["content-type"], "application/problem+json");
    assert_eq!(
        reply.body["detail"],
        "send the body uncompressed or gzip-compressed (Content-Encoding gzip), got \
         Content-Encoding br"
    );
}

#[tokio::test]
async fn the_limit_counts_the_inflated_bytes() {
    let settings = Settings {
        body_limit_bytes: 1024,
        ..Settings::default()
    };
    // 4 kB of JSON that compresses to a few dozen bytes.
    let big = json!({"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64, "pad": " ".repeat(4000)});
    let zipped = gzip(&serde_json::to_vec(&big).unwrap());
    assert!(zipped.len() < 200, "{}", zipped.len());
    let reply = send_with(
        app(AppState::new(settings)),
        "POST",
        "/v1/mati",
        &[
            ("content-type", "application/json"),
            ("content-encoding", "gzip"),
        ],
        zipped,
    )
    .await;
    assert_eq!(reply.status, 413);
    assert_eq!(
        reply.body["detail"],
        "the request body exceeds this service's limit of 1024 bytes"
    );
}

#[tokio::test]
async fn a_body_that_is_not_gzip_is_a_400_problem() {
    let reply = send_with(
        default_app(),
        "POST",
        "/v1/mati",
        &[
            ("content-type", "application/json"),
            ("content-encoding", "gzip"),
        ],
        mati_body(),
    )
    .await;
    assert_eq!(reply.status, 400, "{}", reply.text);
    assert_eq!(reply.headers["content-type"], "application/problem+json");
    assert_eq!(
        reply.body["detail"],
        "the body could not be read: Failed to buffer the request body: Invalid gzip header"
    );
}

#[tokio::test]
async fn answers_are_compressed_as_accept_encoding_asks() {
    let spec = std::fs::read("tests/fixtures/worked-instance.json").unwrap();
    let plain = send_with(
        default_app(),
        "POST",
        "/v1/codesign",
        &[("content-type", "application/json")],
        spec.clone(),
    )
    .await;
    assert_eq!(plain.status, 200);
    assert!(plain.headers.get("content-encoding").is_none());
    let zipped = send_with(
        default_app(),
        "POST",
        "/v1/codesign",
        &[
            ("content-type", "application/json"),
            ("accept-encoding", "gzip"),
        ],
        spec.clone(),
    )
    .await;
    assert_eq!(zipped.headers["content-encoding"], "gzip");
    let mut inflated = String::new();
    GzDecoder::new(zipped.bytes.as_slice())
        .read_to_string(&mut inflated)
        .unwrap();
    let inflated: Value = serde_json::from_str(&inflated).unwrap();
    assert_eq!(inflated["cost"], plain.body["cost"]);
    let brotli = send_with(
        default_app(),
        "POST",
        "/v1/codesign",
        &[
            ("content-type", "application/json"),
            ("accept-encoding", "br"),
        ],
        spec,
    )
    .await;
    assert_eq!(brotli.headers["content-encoding"], "br");
}
