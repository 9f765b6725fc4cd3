//! How the floor's `exact` method fares on random floors of 8 loops, 6 states, 3 actions, 3 rates
//! and 3 powers each (1,314 occupation variables; mathematics section 13): 20 floors from seeds
//! 1 to 20 (`benches/support/random_floor.rs`, the instances `scripts/floor-vs-scip` gives SCIP),
//! each loop needing up to half the log-contraction of its fastest rate. One solve each, with a
//! 60 s limit: status, nodes, LP solves, gap, seconds, whether every loop's check passed and
//! the cost, then the median and the slowest, and criterion's estimate (ten solves) for the
//! floor at the median and the slowest. Runs under `cargo bench --bench floor_loops`; does nothing
//! under `cargo test`, which passes no `--bench`. `SDMC_FLOOR_COUNT=N` stops at seed `N`,
//! `SDMC_FLOOR_FIRST=K` starts at seed `K` (both 15: the slowest floor alone).

#[path = "support/random_floor.rs"]
mod random_floor;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode};
use sdmc_codesign::api::floor::{FloorCodesignRequest, FloorCodesignResponse};
use sdmc_codesign::control::Control;
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::solve::{DefaultEngine, floor_codesign};

/// The floor of `seed`, solved once by `exact` under a 60 s limit: its variables and the answer.
fn solve(seed: u64) -> (usize, FloorCodesignResponse) {
    let body = random_floor::random_floor(random_floor::EIGHT_LOOPS, seed, 0.5);
    let req: FloorCodesignRequest = serde_json::from_value(body).expect("a floor");
    let (floor, method, mut options) = req
        .to_input(&SizeLimits::default(), Duration::from_secs(60))
        .expect("a valid floor");
    options.time_limit = Duration::from_secs(60);
    let control = Control::with_time_limit(options.time_limit);
    let design = floor_codesign(
        &floor,
        method,
        &options,
        &control,
        &DefaultEngine::default(),
    );
    (floor.n_vars(), FloorCodesignResponse::new(&floor, &design))
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let seed_from = |name: &str, default: u64| -> u64 {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (first, count) = (
        seed_from("SDMC_FLOOR_FIRST", 1),
        seed_from("SDMC_FLOOR_COUNT", 20),
    );
    println!("seed variables status nodes lp_solves gap seconds verified cost");
    let mut times = Vec::new();
    for seed in first..=count {
        let started = Instant::now();
        let (variables, out) = solve(seed);
        let seconds = started.elapsed().as_secs_f64();
        times.push((seconds, seed));
        println!(
            "{seed} {variables} {:?} {} {} {:.1e} {seconds:.3} {} {:.9}",
            out.status,
            out.nodes,
            out.lp_solves,
            out.gap.unwrap_or(f64::NAN),
            out.verified == Some(true),
            out.cost.unwrap_or(f64::NAN)
        );
    }
    if times.is_empty() {
        return;
    }
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    let median = if times.len() % 2 == 1 {
        times[times.len() / 2].0
    } else {
        0.5 * (times[times.len() / 2 - 1].0 + times[times.len() / 2].0)
    };
    let (slowest, slowest_seed) = times[times.len() - 1];
    println!(
        "median {median:.3} s, slowest {slowest:.3} s over {} floors",
        times.len()
    );
    // Criterion's estimate, ten solves each, for the floor at the median and the slowest, each
    // given the time its ten solves take at the speed the table found.
    let mut floors = vec![times[(times.len() - 1) / 2], (slowest, slowest_seed)];
    floors.dedup_by_key(|(_, seed)| *seed);
    let mut criterion = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .configure_from_args();
    let mut group = criterion.benchmark_group("floor_loops");
    group.sampling_mode(SamplingMode::Flat);
    for (seconds, seed) in floors {
        group.measurement_time(Duration::from_secs_f64((15.0 * seconds).max(1.0)));
        group.bench_function(format!("seed_{seed}"), |b| {
            b.iter(|| black_box(solve(seed).1.cost))
        });
    }
    group.finish();
    criterion.final_summary();
}
