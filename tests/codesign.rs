//! The co-design solvers: mathematics section 8's reference optima, outcomes, and invariants across
//! random instances. Every solve is checked by `check`: the returned policy, fed back through the
//! evaluation engine, meets the condition and reproduces the claimed cost.

mod support;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use sdmc_codesign::analysis::evaluate;
use sdmc_codesign::control::{Control, Limit, Progress};
use sdmc_codesign::model::Spec;
use sdmc_codesign::solve::{
    BoxedSimplex, Codesign, DefaultEngine, InteriorPoint, LinearProgram, LpEngine, LpFailure,
    LpOutcome, Method, Model, Simplex, SolveError, SolveOptions, Status, Verification, codesign,
};
use support::SplitMix;
use support::instances::{parse, random_instance};

fn worked() -> Spec {
    parse(&support::worked_instance())
}

fn solve_with(
    spec: &Spec,
    model: Model,
    method: Method,
    lambda_bar: f64,
    options: &SolveOptions,
) -> Codesign {
    let control = Control::with_time_limit(options.time_limit);
    let out = codesign(
        spec,
        model,
        method,
        lambda_bar,
        (0, 0),
        options,
        &control,
        &DefaultEngine::default(),
    )
    .unwrap();
    check(spec, &out, options);
    out
}

fn solve(spec: &Spec, model: Model, method: Method, lambda_bar: f64) -> Codesign {
    solve_with(spec, model, method, lambda_bar, &SolveOptions::default())
}

fn total(out: &Codesign) -> f64 {
    out.cost.map(|(c, m)| c + m).expect("a cost")
}

fn assert_distributions(values: &[f64], width: usize, what: &str) {
    assert_eq!(values.len() % width, 0);
    for row in values.chunks(width) {
        assert!(
            row.iter().all(|p| (0.0..=1.0).contains(p)),
            "{what}: {row:?}"
        );
        assert!(
            (row.iter().sum::<f64>() - 1.0).abs() <= 1e-12,
            "{what}: {row:?}"
        );
    }
}

/// Invariants of every answer.
fn check(spec: &Spec, out: &Codesign, options: &SolveOptions) {
    let (m, ns, na, np) = spec.dims();
    if let (Some(lb), Some(_)) = (out.lower_bound, out.cost) {
        assert!(
            lb <= total(out) * (1.0 + 1e-8),
            "bound {lb} above cost {}",
            total(out)
        );
    }
    if out.status == Status::Optimal {
        assert!(out.gap.unwrap() <= options.gap, "gap {:?}", out.gap);
    }
    let Some(policy) = &out.policy else {
        assert!(out.occupation.is_none());
        return;
    };
    let x = out.occupation.as_ref().unwrap();
    assert!(x.iter().all(|v| *v >= 0.0));
    assert_distributions(&policy.power, np, "power");
    assert_distributions(&policy.power_by_state, np, "power_by_state");
    assert_distributions(&policy.control, na, "control");
    match out.model {
        Model::Joint => {
            assert_distributions(policy.joint.as_ref().unwrap(), na * np, "joint");
            assert!((x.iter().sum::<f64>() - 1.0).abs() <= 1e-12);
        }
        Model::Paper => {
            let n_x = m * ns * np;
            assert!((x[..n_x].iter().sum::<f64>() - 1.0).abs() <= 1e-12);
            assert!((x[n_x..].iter().sum::<f64>() - 1.0).abs() <= 1e-12);
        }
    }
    let level = out.required_lambda_bar.unwrap();
    let lambda_bar = out.lambda_bar.expect("a design at a level");
    assert!(level <= lambda_bar + 1e-9, "{level} > {lambda_bar}");
    // Re-evaluated here, independently of the answer's own verification.
    let policy = &out
        .policy
        .as_ref()
        .expect("a policy with the occupation")
        .policy;
    let eval = evaluate(spec, policy, (0, 0)).expect("evaluable policy");
    let Some(Verification::Evaluated {
        cost,
        required_lambda_bar,
        matches_program,
        ..
    }) = out.verification
    else {
        panic!("the answer verifies its policy: {:?}", out.verification);
    };
    assert!((cost - eval.total_cost()).abs() <= 1e-12 * cost.abs().max(1.0));
    assert!((required_lambda_bar - eval.required_lambda_bar).abs() <= 1e-12);
    if out.model == Model::Joint {
        assert!(matches_program);
        // The joint model is exact: the policy in the real loop is what the program says.
        assert!(
            eval.required_lambda_bar <= lambda_bar + 1e-9,
            "{}",
            eval.required_lambda_bar
        );
        // 1e-7, relative once costs exceed 1.
        let cost = eval.communication_cost + eval.control_cost;
        assert!(
            (cost - total(out)).abs() <= 1e-7 * total(out).abs().max(1.0),
            "{cost} vs {}",
            total(out)
        );
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn reference_optima_of_the_worked_instance() {
    let spec = worked();
    for (model, method, expected) in [
        (Model::Paper, Method::Exact, 1.4922440),
        (Model::Paper, Method::Lp, 1.5782815),
        (Model::Joint, Method::Exact, 1.5023279),
        (Model::Joint, Method::Lp, 1.5816527),
    ] {
        let out = solve(&spec, model, method, 0.9);
        assert_eq!(out.status, Status::Optimal, "{model:?} {method:?}");
        assert!(
            rel(total(&out), expected) < 1e-5,
            "{model:?} {method:?}: {}",
            total(&out)
        );
    }
}

#[test]
fn one_norm_is_infeasible_at_0_64_while_exact_is_not() {
    let spec = worked();
    for model in [Model::Paper, Model::Joint] {
        assert_eq!(
            solve(&spec, model, Method::Lp, 0.64).status,
            Status::Infeasible
        );
        let exact = solve(&spec, model, Method::Exact, 0.64);
        assert_eq!(exact.status, Status::Optimal);
        assert!(exact.required_lambda_bar.unwrap() <= 0.64 + 1e-9);
    }
    // The one-norm LP needs lambda_bar >= 0.851469 here (HiGHS agrees; SPEC section 8 and
    // mathematics section 8 give the same), not the 0.806 it would need if the vehicle could be
    // kept in s2 for ever: it cannot, since either action leaves s2 for s1 with probability 0.1
    // at least.
    for model in [Model::Paper, Model::Joint] {
        assert_eq!(
            solve(&spec, model, Method::Lp, 0.8514).status,
            Status::Infeasible
        );
        assert_eq!(
            solve(&spec, model, Method::Lp, 0.8515).status,
            Status::Optimal
        );
    }
}

#[test]
fn sdp_bounds_the_exact_optimum_and_reports_theorem_3() {
    let spec = worked();
    for model in [Model::Paper, Model::Joint] {
        let exact = solve(&spec, model, Method::Exact, 0.9);
        let sdp = solve(&spec, model, Method::Sdp, 0.9);
        let bound = sdp.lower_bound.unwrap();
        assert!(
            bound <= total(&exact) + 1e-7,
            "{model:?}: {bound} > {}",
            total(&exact)
        );
        assert!(bound > 1.4, "a useful bound, got {bound}");
        let diag = sdp.sdp.as_ref().unwrap();
        // mathematics section 5: on the paper instance Q1, Q2 are not PSD.
        assert_eq!(diag.q_psd, vec![false, false]);
        // Its rounded policy is feasible but not proven optimal (the golden answers agree).
        assert_eq!(sdp.status, Status::Feasible, "{model:?}");
    }
}

/// Above 32 occupation variables `sdp` lifts only the forms Lemma 1 involves: still a lower
/// bound on every size up to the cap of 256, and 288 is refused.
#[test]
fn the_projected_sdp_bounds_the_exact_optimum_up_to_256_variables() {
    let mut certified = 0;
    for (ns, na, np) in [(4, 3, 2), (4, 4, 4), (8, 4, 4)] {
        for seed in 1..=2 {
            let mut rng = SplitMix(seed);
            let (json, _) = random_instance(&mut rng, 2, ns, na, np);
            let spec = parse(&json);
            for lambda_bar in [0.8, 0.9] {
                let exact = solve(&spec, Model::Joint, Method::Exact, lambda_bar);
                let sdp = solve(&spec, Model::Joint, Method::Sdp, lambda_bar);
                let what = format!("{ns}x{na}x{np} seed {seed} at {lambda_bar}");
                // A method's bound never lies above its own answer's cost.
                for out in [&exact, &sdp] {
                    if let (Some(bound), Some(_)) = (out.lower_bound, out.cost) {
                        assert!(bound <= total(out), "{what}: {bound} > {}", total(out));
                        assert!(out.gap.unwrap() >= 0.0, "{what}");
                    }
                }
                match exact.status {
                    Status::Optimal => {
                        let optimum = total(&exact);
                        let bound = sdp.lower_bound.expect("a bound");
                        // Interior-point accuracy: clarabel may stop at its reduced tolerances.
                        assert!(
                            bound <= optimum + 1e-4 * optimum,
                            "{what}: {bound} > {optimum}"
                        );
                        assert!(bound > 0.5 * optimum, "{what}: a useful bound, got {bound}");
                        if sdp.status == Status::Optimal {
                            assert!((total(&sdp) - optimum).abs() <= 1e-4 * optimum, "{what}");
                        }
                        certified += 1;
                    }
                    Status::Infeasible => assert!(
                        matches!(sdp.status, Status::BoundOnly | Status::Infeasible),
                        "{what}: {:?}",
                        sdp.status
                    ),
                    other => panic!("{what}: exact ended {other:?}"),
                }
            }
        }
    }
    assert!(
        certified >= 6,
        "only {certified} instances had an optimum to compare with"
    );
    assert_eq!(sdp_refusal(1, (2, 9, 4, 4)), SolveError::SdpTooLarge(288));
}

/// Why `sdp` refuses the random instance of `seed` with dimensions `(m, ns, na, np)`.
fn sdp_refusal(seed: u64, (m, ns, na, np): (usize, usize, usize, usize)) -> SolveError {
    let mut rng = SplitMix(seed);
    let (json, _) = random_instance(&mut rng, m, ns, na, np);
    let control = Control::with_time_limit(Duration::from_secs(1));
    codesign(
        &parse(&json),
        Model::Joint,
        Method::Sdp,
        0.9,
        (0, 0),
        &SolveOptions::default(),
        &control,
        &Simplex,
    )
    .unwrap_err()
}

#[test]
fn sdp_needs_two_rates() {
    assert_eq!(
        sdp_refusal(3, (3, 2, 2, 2)),
        SolveError::SdpNeedsTwoRates(3)
    );
}

#[test]
fn separation_follows_the_fading_sweep() {
    // At P(r1 | r1, s1, H) = 0.6 (Table 2) the cheap-control policy parks the vehicle in the
    // shadow, where no power policy stabilises the loop; with a clear channel (0) it can.
    let spec = worked();
    assert_eq!(
        solve(&spec, Model::Joint, Method::Separation, 0.9).status,
        Status::Infeasible
    );
    let mut clear = support::worked_instance();
    clear["channel"]["r1"]["s1"]["H"] = serde_json::json!({"r1": 0.0, "r2": 1.0});
    let clear = parse(&clear);
    let separated = solve(&clear, Model::Joint, Method::Separation, 0.9);
    let joint = solve(&clear, Model::Joint, Method::Exact, 0.9);
    assert_eq!(separated.status, Status::Optimal);
    assert!(joint.lower_bound.unwrap() <= total(&separated) + 1e-9);
    // The separated control policy is the cheapest one: always towards s1.
    let control = &separated.policy.as_ref().unwrap().control;
    // `stay` sends the vehicle to s1 from either state: [stay, go] in s1, then in s2.
    assert_eq!(control, &vec![1.0, 0.0, 1.0, 0.0]);
}

/// Where stability binds on a many-rate channel, the marginals of the root's relaxation admit no
/// stable policy (the search used to find its first incumbent only after dozens of nodes); the
/// local search at the root finds one, and here it is already the certified optimum: a solve
/// stopped after the root answers with the optimum's cost.
#[test]
fn the_roots_local_search_finds_the_optimum_of_a_many_rate_instance() {
    // Instance 2 of the `many_rates` bench: 6 rates, 216 variables.
    let (json, _) = random_instance(&mut SplitMix(2), 6, 4, 3, 3);
    let spec = parse(&json);
    let free = solve(&spec, Model::Joint, Method::Exact, 1e12);
    let needed = free.required_lambda_bar.unwrap();
    let lambda_bar = 0.95 * needed;
    let certified = solve(&spec, Model::Joint, Method::Exact, lambda_bar);
    assert_eq!(certified.status, Status::Optimal);
    assert!(
        total(&certified) > total(&free) * (1.0 + 1e-3),
        "stability binds"
    );
    let options = SolveOptions {
        max_nodes: 1,
        ..SolveOptions::default()
    };
    let root = solve_with(&spec, Model::Joint, Method::Exact, lambda_bar, &options);
    assert_eq!(root.status, Status::NodeLimit);
    assert!(root.required_lambda_bar.unwrap() <= lambda_bar * (1.0 + 1e-9));
    let (optimum, found) = (total(&certified), total(&root));
    assert!(
        found <= optimum * (1.0 + 1e-6),
        "the root's incumbent costs {found}, the optimum {optimum}"
    );
}

#[test]
fn limits_and_cancellation_are_outcomes() {
    let spec = worked();
    let options = SolveOptions {
        max_nodes: 1,
        ..SolveOptions::default()
    };
    let out = solve_with(&spec, Model::Joint, Method::Exact, 0.9, &options);
    assert_eq!(out.status, Status::NodeLimit);
    assert!(out.lower_bound.unwrap() <= total(&out));

    let cancel = Arc::new(AtomicBool::new(true));
    let control = Control::new(cancel, Duration::from_secs(10));
    let out = support::exact_joint(&spec, &control, &Simplex);
    assert_eq!(out.status, Status::Cancelled);

    // 288 variables with stability binding: a certified solve takes about 0.2 s of hundreds of
    // LPs with hundreds of rows (benches/codesign.rs), far more than 2 ms allow.
    let mut rng = SplitMix(11);
    let (json, _) = random_instance(&mut rng, 4, 6, 3, 4);
    let big = parse(&json);
    let unlimited = solve(&big, Model::Joint, Method::Exact, 0.75);
    assert_eq!(unlimited.status, Status::Optimal);
    assert!(unlimited.nodes > 1, "{} nodes", unlimited.nodes);
    let options = SolveOptions {
        time_limit: Duration::from_millis(2),
        gap: 1e-9,
        ..SolveOptions::default()
    };
    let out = solve_with(&big, Model::Joint, Method::Exact, 0.75, &options);
    assert_eq!(out.status, Status::TimeLimit);
    assert!(out.elapsed < Duration::from_secs(1), "{:?}", out.elapsed);
    if let Some(bound) = out.lower_bound {
        assert!(bound <= total(&unlimited) * (1.0 + 1e-9));
    }
}

/// An engine that never answers.
struct Failing;

impl LpEngine for Failing {
    fn solve(&self, _: &LinearProgram, _: &Limit) -> LpOutcome {
        LpOutcome::Failed(LpFailure::Numerical("always"))
    }

    fn name(&self) -> &'static str {
        "failing"
    }
}

/// When no LP can be solved, no method claims optimality or infeasibility.
#[test]
fn engine_failures_are_numerical_errors() {
    let spec = worked();
    let control = Control::with_time_limit(Duration::from_secs(10));
    for (model, method) in [
        (Model::Joint, Method::Exact),
        (Model::Paper, Method::Exact),
        (Model::Joint, Method::Lp),
        (Model::Joint, Method::Separation),
    ] {
        let out = codesign(
            &spec,
            model,
            method,
            0.9,
            (0, 0),
            &SolveOptions::default(),
            &control,
            &Failing,
        )
        .unwrap();
        assert_eq!(out.status, Status::NumericalError, "{model:?} {method:?}");
        assert!(out.policy.is_none(), "{model:?} {method:?}");
    }
}

#[test]
fn progress_is_reported() {
    let spec = worked();
    let seen = Arc::new(AtomicU64::new(0));
    let counter = seen.clone();
    let last = Arc::new(std::sync::Mutex::new(None));
    let last_incumbent = last.clone();
    let control =
        Control::with_time_limit(Duration::from_secs(10)).with_progress(Arc::new(move |p| {
            let Progress::Search {
                nodes,
                incumbent,
                bound,
                gap,
                ..
            } = *p
            else {
                panic!("a search reports search progress: {p:?}");
            };
            assert!(bound.is_none_or(|b| incumbent.is_none_or(|u| b <= u + 1e-9)));
            assert_eq!(gap.is_some(), bound.is_some() && incumbent.is_some());
            counter.fetch_max(nodes, Ordering::Relaxed);
            *last_incumbent.lock().unwrap() = incumbent;
        }));
    let out = support::exact_joint(&spec, &control, &Simplex);
    assert_eq!(seen.load(Ordering::Relaxed), out.nodes);
    // The incumbent is reported on the scale of the answer's cost (before, the program's: 0.8346
    // against a cost of 1.5023).
    let incumbent = last.lock().unwrap().expect("an incumbent was reported");
    assert!(
        rel(incumbent, total(&out)) < 1e-9,
        "{incumbent} vs {}",
        total(&out)
    );
}

#[test]
fn both_lp_engines_agree() {
    let spec = worked();
    for engine in [&BoxedSimplex as &dyn LpEngine, &Simplex, &InteriorPoint] {
        let control = Control::with_time_limit(Duration::from_secs(10));
        let out = support::exact_joint(&spec, &control, engine);
        check(&spec, &out, &SolveOptions::default());
        assert!(rel(total(&out), 1.5023279) < 1e-5, "{}", engine.name());
    }
}

/// The exact method against an independent search: a grid of fixed-marginal LPs (which
/// approaches the optimum from above, without any relaxation or bound tightening) must never
/// beat the certified lower bound, nor the returned cost by more than the gap. Whether the
/// instance was feasible.
fn check_against_grid(spec: &Spec, lambda_bar: f64, grid: &[Vec<f64>]) -> bool {
    let exact = solve(spec, Model::Joint, Method::Exact, lambda_bar);
    let lp = solve(spec, Model::Joint, Method::Lp, lambda_bar);
    let best = grid
        .iter()
        .filter_map(|marginals| fixed_cost(spec, lambda_bar, marginals))
        .fold(f64::INFINITY, f64::min);
    match exact.status {
        Status::Optimal => {
            assert!(
                exact.lower_bound.unwrap() <= best + 1e-9,
                "{:?} vs grid {best}",
                exact.lower_bound
            );
            assert!(total(&exact) <= best * (1.0 + 1e-6) + 1e-12);
            true
        }
        Status::Infeasible => {
            assert!(best.is_infinite());
            assert_eq!(lp.status, Status::Infeasible);
            false
        }
        other => panic!("{other:?}"),
    }
}

/// For two rates the marginal is one number.
#[test]
fn exact_matches_a_grid_search_on_two_rate_instances() {
    let grid: Vec<Vec<f64>> = (1..400)
        .map(|k| vec![k as f64 / 400.0, 1.0 - k as f64 / 400.0])
        .collect();
    let mut rng = SplitMix(21);
    let feasible = (0..8)
        .filter(|_| {
            check_against_grid(
                &parse(&random_instance(&mut rng, 2, 2, 2, 2).0),
                0.85,
                &grid,
            )
        })
        .count();
    assert!(feasible >= 4, "{feasible}");
}

/// Three rates: a triangular grid of marginals.
#[test]
fn exact_matches_a_grid_search_on_three_rate_instances() {
    let steps = 40;
    let mut grid = Vec::new();
    for a in 1..steps {
        for b in 1..steps - a {
            let (m0, m1) = (a as f64 / steps as f64, b as f64 / steps as f64);
            grid.push(vec![m0, m1, 1.0 - m0 - m1]);
        }
    }
    let mut rng = SplitMix(23);
    let feasible = (0..6)
        .filter(|_| {
            check_against_grid(&parse(&random_instance(&mut rng, 3, 2, 2, 2).0), 0.9, &grid)
        })
        .count();
    assert!(feasible >= 3, "{feasible}");
}

/// The fixed-marginal LP at `marginals` (all positive), solved by microlp: an upper bound.
fn fixed_cost(spec: &Spec, lambda_bar: f64, marginals: &[f64]) -> Option<f64> {
    use sdmc_codesign::solve::{LpOutcome, OccupationProgram, Sense};
    let program = OccupationProgram::new(spec, Model::Joint);
    let mut lp = program.base.clone();
    for (j, m) in marginals.iter().enumerate() {
        lp.add_row(program.marginal[j].clone(), Sense::Eq, *m);
    }
    for i in 0..marginals.len() {
        let mut terms = Vec::new();
        for (j, m) in marginals.iter().enumerate() {
            terms.extend(
                program.flow[j][i]
                    .iter()
                    .map(|(v, c)| (*v, program.lambda_sq[i] * c / m)),
            );
        }
        lp.add_row(terms, Sense::Le, lambda_bar * lambda_bar);
    }
    match Simplex.solve(&lp, &Limit::after(Duration::from_secs(5))) {
        LpOutcome::Optimal { objective, .. } => Some(objective * program.cost_scale),
        _ => None,
    }
}

#[test]
fn invariants_across_random_instances() {
    let mut rng = SplitMix(2024);
    let mut feasible = 0;
    for trial in 0..200 {
        let dims = [(2, 2, 2, 2), (2, 3, 2, 2), (3, 2, 2, 2), (3, 2, 1, 3)][trial % 4];
        let (json, _) = random_instance(&mut rng, dims.0, dims.1, dims.2, dims.3);
        let spec = parse(&json);
        let lb = 0.6 + 0.35 * rng.uniform();
        let joint = solve(&spec, Model::Joint, Method::Exact, lb);
        let paper = solve(&spec, Model::Paper, Method::Exact, lb);
        let lp = solve(&spec, Model::Joint, Method::Lp, lb);
        let separation = solve(&spec, Model::Joint, Method::Separation, lb);
        let tighter = solve(&spec, Model::Joint, Method::Exact, lb * 0.97);
        assert!(
            matches!(joint.status, Status::Optimal | Status::Infeasible),
            "{:?}",
            joint.status
        );
        if joint.status == Status::Optimal {
            feasible += 1;
            // paper relaxes joint.
            assert_eq!(paper.status, Status::Optimal, "trial {trial}");
            assert!(
                paper.lower_bound.unwrap() <= total(&joint) + 1e-9,
                "trial {trial}"
            );
            // The one-norm condition and the separated design restrict the same program.
            if lp.status == Status::Optimal {
                assert!(joint.lower_bound.unwrap() <= total(&lp) + 1e-9);
            }
            if separation.status == Status::Optimal {
                assert!(joint.lower_bound.unwrap() <= total(&separation) + 1e-9);
            }
            // A stricter level never costs less.
            if tighter.status == Status::Optimal {
                assert!(
                    tighter.lower_bound.unwrap()
                        >= joint.lower_bound.unwrap() - 1e-6 * total(&joint)
                );
                assert!(total(&tighter) >= joint.lower_bound.unwrap() - 1e-9);
            }
            if dims.0 == 2 {
                let sdp = solve(&spec, Model::Joint, Method::Sdp, lb);
                assert!(
                    sdp.lower_bound.unwrap() <= total(&joint) + 1e-6,
                    "trial {trial}"
                );
            }
        } else {
            assert_eq!(
                lp.status,
                Status::Infeasible,
                "lp feasible implies exact feasible"
            );
            assert_eq!(separation.status, Status::Infeasible);
            assert_eq!(tighter.status, Status::Infeasible);
        }
    }
    assert!(
        feasible > 50,
        "only {feasible} feasible instances: the sample says little"
    );
}

/// Costs near the ends of f64's range, and costs of very different sizes. Scaling every cost
/// changes neither feasibility nor the policy's cost, up to the scale; each solve still passes
/// `check` (the policy reproduces the cost).
#[test]
fn extreme_costs_are_outcomes() {
    let spec_with = |scale: f64, spread: f64| {
        let mut json = support::worked_instance();
        json["rates"][0]["cost"] = serde_json::json!(0.6 * scale * spread);
        json["rates"][1]["cost"] = serde_json::json!(0.4 * scale);
        json["powers"][0]["cost"] = serde_json::json!(0.4 * scale);
        json["powers"][1]["cost"] = serde_json::json!(0.6 * scale / spread);
        for by_action in json["environment"]["cost"]
            .as_object_mut()
            .unwrap()
            .values_mut()
        {
            for cost in by_action.as_object_mut().unwrap().values_mut() {
                *cost = serde_json::json!(cost.as_f64().unwrap() * scale);
            }
        }
        parse(&json)
    };
    let base = spec_with(1.0, 1.0);
    for model in [Model::Joint, Model::Paper] {
        for method in [Method::Exact, Method::Lp, Method::Separation] {
            let reference = solve(&base, model, method, 0.9);
            let cost = |out: &Codesign| out.cost.map(|c| c.0 + c.1);
            for scale in [1e150, 1e-150] {
                let out = solve(&spec_with(scale, 1.0), model, method, 0.9);
                let what = format!("{scale} {model:?} {method:?}");
                assert_eq!(out.status, reference.status, "{what}");
                if let (Some(c), Some(r)) = (cost(&out), cost(&reference)) {
                    assert!(rel(c / scale, r) < 1e-5, "{what}: {c} vs {r}");
                }
            }
            // Costs twelve orders of magnitude apart change no status: separation's cheap
            // control still parks the vehicle in the shadow (as in the base instance).
            let out = solve(&spec_with(1.0, 1e12), model, method, 0.9);
            assert_eq!(out.status, reference.status, "{model:?} {method:?}");
        }
    }
}

/// A cancellation reaches inside a running LP: a 16 x 16 x 4 x 4 exact co-design (4,096
/// occupation variables, whose LPs run for seconds) stops soon after its flag is set,
/// `cancelled`. Before, the flag was read between LPs only, and such a solve ran on for 17.8 s
/// on the release build. The 100 ms the README promises is checked on the release build, over
/// HTTP, by `tests/jobs/fault.py cancel`; this debug build is held to a bound its answer's
/// verification (LU on 256 states, unoptimised) leaves room for.
#[test]
fn a_cancellation_stops_a_large_solve_inside_its_lp() {
    let mut rng = SplitMix(16);
    let (json, _) = random_instance(&mut rng, 16, 16, 4, 4);
    let spec = parse(&json);
    let cancel = Arc::new(AtomicBool::new(false));
    let control = Control::new(cancel.clone(), Duration::from_secs(600));
    let solving = std::thread::spawn(move || {
        let out = codesign(
            &spec,
            Model::Joint,
            Method::Exact,
            0.75,
            (0, 0),
            &SolveOptions::default(),
            &control,
            &DefaultEngine::default(),
        )
        .unwrap();
        (out, std::time::Instant::now())
    });
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        !solving.is_finished(),
        "the solve ended before it could be cancelled"
    );
    let asked = std::time::Instant::now();
    cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let (out, ended) = solving.join().unwrap();
    let latency = ended.duration_since(asked);
    assert_eq!(out.status, Status::Cancelled);
    assert!(
        latency < Duration::from_secs(2),
        "stopped {latency:?} after the cancel"
    );
}
