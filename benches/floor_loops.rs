//! How the floor's `exact` method fares on random floors of 8 loops, 6 states, 3 actions, 3 rates
//! and 3 powers each (1,314 occupation variables; mathematics section 13): 20 floors from seeds
//! 1 to 20 (`benches/support/random_floor.rs`, the instances `scripts/floor-vs-scip` gives SCIP),
//! each loop needing up to half the log-contraction of its fastest rate. One solve each, with a
//! 60 s limit: status, nodes, LP solves, gap, seconds and whether every loop's check passed,
//! then the median and the slowest. Runs under `cargo bench --bench floor_loops`; does nothing
//! under `cargo test`, which passes no `--bench`. `SDMC_FLOOR_COUNT=N` stops at seed `N`,
//! `SDMC_FLOOR_FIRST=K` starts at seed `K` (both 15: the slowest floor alone).

#[path = "support/random_floor.rs"]
mod random_floor;

use std::time::{Duration, Instant};

use sdmc_codesign::api::floor::{FloorCodesignRequest, FloorCodesignResponse};
use sdmc_codesign::control::Control;
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::solve::{DefaultEngine, floor_codesign};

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
    println!("seed variables status nodes lp_solves gap seconds verified");
    let mut times = Vec::new();
    for seed in first..=count {
        let body = random_floor::random_floor(random_floor::EIGHT_LOOPS, seed, 0.5);
        let req: FloorCodesignRequest = serde_json::from_value(body).expect("a floor");
        let (floor, method, mut options) = req
            .to_input(&SizeLimits::default(), Duration::from_secs(60))
            .expect("a valid floor");
        options.time_limit = Duration::from_secs(60);
        let started = Instant::now();
        let control = Control::with_time_limit(options.time_limit);
        let design = floor_codesign(
            &floor,
            method,
            &options,
            &control,
            &DefaultEngine::default(),
        );
        let seconds = started.elapsed().as_secs_f64();
        let out = FloorCodesignResponse::new(&floor, &design);
        times.push(seconds);
        println!(
            "{seed} {} {:?} {} {} {:.1e} {seconds:.3} {}",
            floor.n_vars(),
            out.status,
            out.nodes,
            out.lp_solves,
            out.gap.unwrap_or(f64::NAN),
            out.verified == Some(true)
        );
    }
    times.sort_by(f64::total_cmp);
    let median = if times.len() % 2 == 1 {
        times[times.len() / 2]
    } else {
        0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2])
    };
    println!(
        "median {median:.3} s, slowest {:.3} s over {} floors",
        times.last().copied().unwrap_or(f64::NAN),
        times.len()
    );
}
