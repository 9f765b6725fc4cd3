//! Plant floors at full size (mathematics section 12). `cargo bench --bench floors`; figures are
//! quoted in the README.
//!
//! The floors of `examples/requests/floor-{20x20,40x40}.json.gz` (`scripts/floor`): the whole
//! almost-sure co-design (the LP, the steering of empty cells, the check of every reachable
//! closed class), the LP alone by policy iteration and, at 20 x 20, by the boxed simplex the
//! service used before, and the evaluation `/v1/stability` gives the returned 40 x 40 policy.
//! After the runs the bench prints the process's peak resident memory.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::io::Read;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use flate2::read::GzDecoder;
use sdmc_codesign::analysis::{evaluate, policy_certificates};
use sdmc_codesign::api::codesign::CodesignRequest;
use sdmc_codesign::control::{Control, Limit};
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::solve::{
    BoxedSimplex, CodesignInput, LpEngine, LpOutcome, Model, OccupationProgram, PolicyIteration,
    Requirement, almost_sure_lp,
};

fn floor(w: usize) -> CodesignInput {
    let bytes = std::fs::read(format!("examples/requests/floor-{w}x{w}.json.gz")).unwrap();
    let mut text = String::new();
    GzDecoder::new(bytes.as_slice())
        .read_to_string(&mut text)
        .unwrap();
    let request: CodesignRequest = serde_json::from_str(&text).unwrap();
    request
        .to_input(&SizeLimits::default(), Duration::from_secs(600))
        .unwrap()
}

fn control() -> Control {
    Control::with_time_limit(Duration::from_secs(600))
}

fn lp_objective(engine: &dyn LpEngine, input: &CodesignInput) -> f64 {
    let Requirement::AlmostSure { growth_rate, .. } = input.requirement else {
        panic!("an almost-sure floor");
    };
    let program = OccupationProgram::new(&input.spec, Model::Joint);
    let lp = almost_sure_lp(&program, growth_rate, 0.035);
    match engine.solve(&lp, &Limit::after(Duration::from_secs(600))) {
        LpOutcome::Optimal { objective, .. } => objective,
        other => panic!("{}: {other:?}", engine.name()),
    }
}

fn floors(c: &mut Criterion) {
    let mut group = c.benchmark_group("floors");
    group.sample_size(10);
    for w in [20, 40] {
        let input = floor(w);
        group.bench_function(format!("codesign_{w}x{w}"), |b| {
            b.iter(|| black_box(input.solve(&control()).unwrap().status))
        });
        group.bench_function(format!("lp_{w}x{w}_policy_iteration"), |b| {
            b.iter(|| black_box(lp_objective(&PolicyIteration::new(&input.spec), &input)))
        });
    }
    let input = floor(20);
    group.bench_function("lp_20x20_boxed_simplex", |b| {
        b.iter(|| black_box(lp_objective(&BoxedSimplex, &input)))
    });
    let input = floor(40);
    let policy = input.solve(&control()).unwrap().policy.unwrap().policy;
    group.bench_function("stability_40x40", |b| {
        b.iter(|| {
            let eval = evaluate(&input.spec, &policy, input.initial).unwrap();
            let certificates =
                policy_certificates(&input.spec, &policy, input.initial, 17.887).unwrap();
            black_box((eval.communication_cost, certificates.almost_sure_mati_s))
        })
    });
    group.finish();
    if let Some(mib) = support::peak_resident_mib() {
        println!("floors: peak resident memory {mib:.0} MiB");
    }
}

criterion_group!(benches, floors);
criterion_main!(benches);
