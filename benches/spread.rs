//! How `exact` fares across random joint instances of the 288-variable size (4 rates, 6 states,
//! 3 actions, 4 powers) at lambda_bar 0.9: one solve each, with its status, nodes and time, to
//! show the spread behind the single instance that `benches/codesign.rs` times. Runs under
//! `cargo bench --bench spread`; does nothing under `cargo test`, which passes no `--bench`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use sdmc_codesign::control::Control;
use sdmc_codesign::solve::{DefaultEngine, Method, Model, SolveOptions, codesign};

/// Instances: three from each of these seeds.
const SEEDS: std::ops::RangeInclusive<u64> = 1..=10;

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let mut times = Vec::new();
    println!("seed instance status nodes lp_solves seconds");
    for seed in SEEDS {
        let mut rng = support::SplitMix(seed);
        for instance in 0..3 {
            let (json, _) = support::instances::random_instance(&mut rng, 4, 6, 3, 4);
            let spec = support::instances::parse(&json);
            let control = Control::with_time_limit(Duration::from_secs(60));
            let started = Instant::now();
            let out = codesign(
                &spec,
                Model::Joint,
                Method::Exact,
                0.9,
                (0, 0),
                &SolveOptions::default(),
                &control,
                &DefaultEngine::default(),
            )
            .expect("supported method");
            let seconds = started.elapsed().as_secs_f64();
            times.push(seconds);
            println!(
                "{seed} {instance} {:?} {} {} {seconds:.3}",
                out.status, out.nodes, out.lp_solves
            );
        }
    }
    support::print_spread(&mut times, 2.0);
}
