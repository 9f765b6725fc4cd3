//! Link-log estimation throughput. `cargo bench --bench estimate`; the figure is quoted in the
//! README.
//!
//! A CSV log of 10^6 slots (four traces of the worked instance's link under a uniform logging
//! policy, actions logged, about 25 MB) fed in 64 KiB chunks, as the route reads a stream: line
//! splitting, parsing, counting, then every row's posterior and order check. After the runs the
//! bench prints the process's peak resident memory, which includes the 25 MB of CSV it holds.

#[path = "../tests/support/mod.rs"]
mod support;

use std::fmt::Write;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sdmc_codesign::api::link_log::LineSplitter;
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::ops::estimate::CsvEstimate;

const QUERY: &str = "rates=r1,r2&powers=L,H&states=s1,s2&actions=stay,go";

/// The worked instance's channel and environment, as the generator draws them.
fn next(rate: usize, state: usize, power: usize, u: f64) -> usize {
    // P(r1 | r, s, p), rows (r, s, p) in that order (SPEC section 8).
    const TO_R1: [f64; 8] = [0.9, 0.6, 0.4, 0.1, 0.8, 0.6, 0.5, 0.1];
    usize::from(u >= TO_R1[(rate * 2 + state) * 2 + power])
}

fn log_of(slots: usize) -> Vec<u8> {
    let mut seed = 1u64;
    let mut uniform = || {
        seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut text = String::from("trace,state,action,power,rate\n");
    for trace in 0..4 {
        let (mut r, mut s) = (0usize, 0usize);
        for _ in 0..slots / 4 {
            let a = usize::from(uniform() < 0.5);
            let p = usize::from(uniform() < 0.5);
            let _ = writeln!(
                text,
                "agv-{trace},s{},{},{},r{}",
                s + 1,
                ["stay", "go"][a],
                ["L", "H"][p],
                r + 1
            );
            r = next(r, s, p, uniform());
            // stay -> s1 with 0.9, go -> s2 with 0.9.
            s = usize::from(uniform() < if a == 0 { 0.1 } else { 0.9 });
        }
    }
    text.into_bytes()
}

fn estimate(log: &[u8]) -> u64 {
    let mut estimate = CsvEstimate::new(QUERY, &SizeLimits::default()).unwrap();
    let mut lines = LineSplitter::default();
    for chunk in log.chunks(64 * 1024) {
        lines.push(chunk, |line| estimate.line(line)).unwrap();
    }
    lines.finish(|line| estimate.line(line)).unwrap();
    estimate.finish().unwrap().logged_slots
}

fn link_log(c: &mut Criterion) {
    let log = log_of(1_000_000);
    assert_eq!(estimate(&log), 1_000_000);
    let mut group = c.benchmark_group("estimate");
    group.sample_size(10);
    group.bench_function("csv_1e6_slots", |b| b.iter(|| black_box(estimate(&log))));
    group.finish();
    if let Some(mib) = support::peak_resident_mib() {
        println!(
            "estimate/csv_1e6_slots: peak resident memory {mib:.0} MiB (the CSV held: {:.0} MiB)",
            log.len() as f64 / (1024.0 * 1024.0)
        );
    }
}

criterion_group!(benches, link_log);
criterion_main!(benches);
