//! Monte Carlo throughput. `cargo bench --bench simulate`; figures are quoted in the README.
//!
//! 1000 runs x 10,000 steps of the batch reactor (T = 1 ms, 10 s), i.i.d. rates P(r1) = 0.2,
//! bits (0, 2), on all cores (rayon) and on one.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sdmc_codesign::api::simulate::SimulateRequest;
use sdmc_codesign::control::Control;
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::sim::SimLimits;
use sdmc_codesign::sim::{SimConfig, simulate};

fn batch_reactor(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/requests/simulate-batch-reactor.json"
    ))
    .unwrap();
    let mut body: serde_json::Value = serde_json::from_str(&text).unwrap();
    body["interval_s"] = serde_json::json!(0.001);
    let req: SimulateRequest = serde_json::from_value(body).unwrap();
    let sim = req
        .to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED)
        .unwrap();
    let setup = sim.at("interval_s", 0.001).unwrap();
    assert_eq!(setup.steps, 10_000);
    let control = Control::with_time_limit(Duration::from_secs(600));
    let config = SimConfig {
        runs: 1000,
        seed: 0,
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    group.bench_function("batch_reactor_1000x10000_all_cores", |b| {
        b.iter(|| black_box(simulate(&setup, config, &control).diverged_runs))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    group.bench_function("batch_reactor_1000x10000_one_core", |b| {
        b.iter(|| one.install(|| black_box(simulate(&setup, config, &control).diverged_runs)))
    });
    group.finish();
}

criterion_group!(benches, batch_reactor);
criterion_main!(benches);
