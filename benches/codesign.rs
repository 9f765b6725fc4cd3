//! Co-design solve times. `cargo bench --bench codesign`; figures are quoted in the README.
//!
//! - the worked instance (mathematics section 8), `exact` on both models, with the service's engine (the
//!   warm-started boxed simplex) and with each fallback engine alone (microlp's simplex, clarabel's
//!   interior point), the other methods, and the almost-sure co-design LP;
//! - a random joint instance with 4 rates, 6 states, 3 actions and 4 powers (288 occupation
//!   variables), certified to 1e-6, with the service's engine and with microlp alone.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sdmc_codesign::control::Control;
use sdmc_codesign::model::Spec;
use sdmc_codesign::solve::{
    DefaultEngine, InteriorPoint, IntervalTarget, LpEngine, Method, Model, Simplex, SolveOptions,
    Status, codesign, codesign_almost_sure,
};

fn run(
    spec: &Spec,
    model: Model,
    method: Method,
    lambda_bar: f64,
    engine: &dyn LpEngine,
) -> Status {
    let control = Control::with_time_limit(Duration::from_secs(60));
    let out = codesign(
        spec,
        model,
        method,
        lambda_bar,
        (0, 0),
        &SolveOptions::default(),
        &control,
        engine,
    )
    .expect("supported method");
    black_box(out.status)
}

fn worked_instance(c: &mut Criterion) {
    let spec = support::instances::parse(&support::worked_instance());
    let mut group = c.benchmark_group("worked_instance");
    for (name, model) in [("joint", Model::Joint), ("paper", Model::Paper)] {
        group.bench_function(format!("exact_{name}"), |b| {
            b.iter(|| run(&spec, model, Method::Exact, 0.9, &DefaultEngine::default()))
        });
        group.bench_function(format!("exact_{name}_microlp_only"), |b| {
            b.iter(|| run(&spec, model, Method::Exact, 0.9, &Simplex))
        });
        group.bench_function(format!("exact_{name}_interior_point_only"), |b| {
            b.iter(|| run(&spec, model, Method::Exact, 0.9, &InteriorPoint))
        });
    }
    for (name, method) in [
        ("lp", Method::Lp),
        ("sdp", Method::Sdp),
        ("separation", Method::Separation),
    ] {
        group.bench_function(format!("{name}_joint"), |b| {
            b.iter(|| run(&spec, Model::Joint, method, 0.9, &DefaultEngine::default()))
        });
    }
    // The almost-sure co-design (mathematics section 9): one LP, then the policy's check on
    // every reachable closed class; at one interval and at the largest.
    for (name, target) in [
        ("almost_sure_joint_0.02", IntervalTarget::Interval(0.02)),
        ("almost_sure_joint_largest", IntervalTarget::Largest),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let control = Control::with_time_limit(Duration::from_secs(60));
                let out = codesign_almost_sure(
                    &spec,
                    Model::Joint,
                    17.887,
                    target,
                    (0, 0),
                    &control,
                    &DefaultEngine::default(),
                );
                black_box(out.status)
            })
        });
    }
    group.finish();
}

fn random_288(c: &mut Criterion) {
    // Instance 1 of seed 11 at lambda_bar 0.9: feasible, with the stability condition active.
    let mut rng = support::SplitMix(11);
    let _ = support::instances::random_instance(&mut rng, 4, 6, 3, 4);
    let (json, _) = support::instances::random_instance(&mut rng, 4, 6, 3, 4);
    let spec = support::instances::parse(&json);
    let mut group = c.benchmark_group("random_288");
    group.sample_size(10);
    let engines: [(&str, &dyn LpEngine); 2] = [
        ("exact_joint", &DefaultEngine::default()),
        ("exact_joint_microlp_only", &Simplex),
    ];
    for (name, engine) in engines {
        group.bench_function(name, |b| {
            b.iter(|| run(&spec, Model::Joint, Method::Exact, 0.9, engine))
        });
    }
    group.finish();
}

/// `sdp` at 64, 128 and 256 occupation variables (two rates; above 32 the lift is projected on
/// Lemma 1's forms), on random joint instances that are feasible at lambda_bar 0.9.
fn sdp_sizes(c: &mut Criterion) {
    let mut group = c.benchmark_group("sdp_size");
    group.sample_size(10);
    for (seed, ns, na, np) in [(2, 4, 2, 4), (2, 4, 4, 4), (1, 8, 4, 4)] {
        let mut rng = support::SplitMix(seed);
        let (json, _) = support::instances::random_instance(&mut rng, 2, ns, na, np);
        let spec = support::instances::parse(&json);
        let engine = DefaultEngine::default();
        group.bench_function(format!("sdp_joint_{}", 2 * ns * na * np), |b| {
            b.iter(|| run(&spec, Model::Joint, Method::Sdp, 0.9, &engine))
        });
    }
    group.finish();
}

criterion_group!(benches, worked_instance, random_288, sdp_sizes);
criterion_main!(benches);
