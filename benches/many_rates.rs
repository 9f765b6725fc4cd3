//! How `exact` fares on many-rate channels: 20 random joint instances, ten with 6 rates and ten
//! with 8 (4 states, 3 actions, 3 powers: 216 and 288 occupation variables), each at a level
//! where stability binds. The level is 0.95 times what the unconstrained optimum needs, so that
//! optimum violates it; instances where that level cannot be met are passed over (seeds from 1
//! on, in order, until ten of each are feasible). One solve each, with a 60 s limit, its status,
//! nodes, gap and time, and a check that the stability engine confirms the answer. Runs under
//! `cargo bench --bench many_rates` (`SDMC_MR_RATES=6` or `8`: that size only); does nothing
//! under `cargo test`, which passes no `--bench`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use sdmc_codesign::control::Control;
use sdmc_codesign::model::Spec;
use sdmc_codesign::solve::{
    Codesign, DefaultEngine, Method, Model, SolveOptions, Status, Verification, codesign,
};

const PER_RATE_COUNT: usize = 10;

fn solve(spec: &Spec, lambda_bar: f64, limit: Duration) -> (Codesign, f64) {
    let control = Control::with_time_limit(limit);
    let started = Instant::now();
    let out = codesign(
        spec,
        Model::Joint,
        Method::Exact,
        lambda_bar,
        (0, 0),
        &SolveOptions::default(),
        &control,
        &DefaultEngine::default(),
    )
    .expect("a supported method");
    (out, started.elapsed().as_secs_f64())
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let mut times = Vec::new();
    println!("rates seed variables lambda_bar status nodes gap seconds verified");
    let only: Option<usize> = std::env::var("SDMC_MR_RATES")
        .ok()
        .and_then(|v| v.parse().ok());
    for rates in [6, 8] {
        if only.is_some_and(|o| o != rates) {
            continue;
        }
        let mut found = 0;
        for seed in 1.. {
            if found == PER_RATE_COUNT {
                break;
            }
            let mut rng = support::SplitMix(seed);
            let (json, _) = support::instances::random_instance(&mut rng, rates, 4, 3, 3);
            let spec = support::instances::parse(&json);
            // The unconstrained optimum: no level it must meet.
            let (free, _) = solve(&spec, 1e12, Duration::from_secs(60));
            let Some(needed) = free.required_lambda_bar else {
                continue;
            };
            let lambda_bar = 0.95 * needed;
            let (out, seconds) = solve(&spec, lambda_bar, Duration::from_secs(60));
            if out.status == Status::Infeasible {
                continue;
            }
            found += 1;
            let verified = matches!(
                out.verification,
                Some(Verification::Evaluated {
                    satisfied: true,
                    matches_program: true,
                    ..
                })
            );
            times.push(seconds);
            println!(
                "{rates} {seed} {} {lambda_bar:.6} {:?} {} {:.1e} {seconds:.3} {verified}",
                spec.dims().0 * spec.dims().1 * spec.dims().2 * spec.dims().3,
                out.status,
                out.nodes,
                out.gap.unwrap_or(f64::NAN),
            );
        }
    }
    support::print_spread(&mut times, 10.0);
}
