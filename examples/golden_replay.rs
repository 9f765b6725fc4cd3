//! Replays the golden cases with curl against a running service (used by `.ci/run`).
//!
//! `golden_replay prepare DIR` writes each case's request as `DIR/NAME.{method,path,ctype,body}`;
//! the shell sends them with curl and writes `DIR/NAME.out` (body) and `DIR/NAME.res` (status and
//! content type, one per line); `golden_replay check DIR` compares those with the recordings and
//! exits non-zero on any difference.

#[path = "../tests/support/golden.rs"]
mod golden;

use std::path::Path;
use std::process::ExitCode;

use golden::{GoldenResponse, diff, essence, load_cases};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(mode), Some(dir)) = (args.first(), args.get(1)) else {
        eprintln!("usage: golden_replay prepare|check DIR");
        return ExitCode::from(2);
    };
    let dir = Path::new(dir);
    let cases = load_cases();
    match mode.as_str() {
        "prepare" => {
            std::fs::create_dir_all(dir).expect("create the replay folder");
            for (path, case) in &cases {
                let stem = path.file_stem().unwrap().to_string_lossy();
                let file = |ext: &str| dir.join(format!("{stem}.{ext}"));
                let req = &case.request;
                std::fs::write(file("method"), &req.method).unwrap();
                std::fs::write(file("path"), &req.path).unwrap();
                if let Some(ct) = req.content_type() {
                    std::fs::write(file("ctype"), ct).unwrap();
                    std::fs::write(file("body"), req.body_bytes()).unwrap();
                }
            }
            println!(
                "prepared {} golden requests in {}",
                cases.len(),
                dir.display()
            );
            ExitCode::SUCCESS
        }
        "check" => {
            let mut failed = 0;
            for (path, case) in &cases {
                let stem = path.file_stem().unwrap().to_string_lossy();
                // Names are appended to, not replaced: a case's own name may hold dots
                // (`codesign-almost-sure-0.01`).
                let file = |ext: &str| dir.join(format!("{stem}.{ext}"));
                let res = std::fs::read_to_string(file("res")).unwrap_or_default();
                let mut lines = res.lines();
                let status = lines
                    .next()
                    .and_then(|s| s.trim().parse().ok())
                    .unwrap_or(0);
                let content_type = essence(lines.next().unwrap_or(""));
                let body = std::fs::read(file("out")).unwrap_or_default();
                let actual = GoldenResponse {
                    status,
                    content_type,
                    body: serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null),
                };
                let Some(expected) = &case.response else {
                    println!("FAIL {stem}: no recorded response");
                    failed += 1;
                    continue;
                };
                let problems = diff(expected, &actual);
                if problems.is_empty() {
                    println!("ok   {stem}");
                } else {
                    failed += 1;
                    for p in problems {
                        println!("FAIL {stem}: {p}");
                    }
                }
            }
            println!("replay: {} passed, {failed} failed", cases.len() - failed);
            if failed == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        _ => {
            eprintln!("usage: golden_replay prepare|check DIR");
            ExitCode::from(2)
        }
    }
}
