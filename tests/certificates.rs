//! The exact certificates for linear plants (mathematics section 9): the almost-sure co-design LP
//! on the worked instance against the reference values, and invariants on random instances.

mod support;

use std::time::Duration;

use sdmc_codesign::analysis::{evaluate, mati, policy_certificates, theorem1_linear_mati};
use sdmc_codesign::api::simulate::{SimulateRequest, SimulateResponse};
use sdmc_codesign::control::Control;
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::sim::SimLimits;
use sdmc_codesign::solve::{
    Codesign, Curve, DefaultEngine, IntervalTarget, Model, Status, almost_sure_tradeoff,
    codesign_almost_sure,
};
use serde_json::json;
use support::SplitMix;
use support::instances::{parse, random_instance};

/// `||A||_inf` of the paper's batch reactor.
const L_INF: f64 = 17.887;

fn design(spec: &serde_json::Value, model: Model, target: IntervalTarget) -> Codesign {
    let control = Control::with_time_limit(Duration::from_secs(10));
    codesign_almost_sure(
        &parse(spec),
        model,
        L_INF,
        target,
        (0, 0),
        &control,
        &DefaultEngine::default(),
    )
}

fn total(out: &Codesign) -> f64 {
    out.cost.map(|(c, m)| c + m).expect("a cost")
}

/// The reference values are printed to 7 decimals: equal within half a unit of the last.
fn assert_close(actual: f64, expected: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= 5e-8,
        "{what}: {actual} vs {expected}"
    );
}

#[test]
fn worked_instance_reference_costs() {
    let worked = support::worked_instance();
    for (t, expected) in [(0.01, 1.4048101), (0.02, 1.4719206), (0.03, 1.5694490)] {
        let out = design(&worked, Model::Joint, IntervalTarget::Interval(t));
        assert_eq!(out.status, Status::Optimal, "T = {t}");
        assert_close(total(&out), expected, &format!("T = {t}"));
        let check = out.almost_sure.as_ref().unwrap();
        assert!(check.all_classes_certified, "T = {t}: {check:?}");
    }
    let beyond = design(&worked, Model::Joint, IntervalTarget::Interval(0.0330));
    assert_eq!(beyond.status, Status::Infeasible);
    let largest = design(&worked, Model::Joint, IntervalTarget::Largest);
    assert_eq!(largest.status, Status::Optimal);
    assert_close(largest.interval_s.unwrap(), 0.0329387, "largest interval");

    // lambda = 2^-bits = (1, 0.25): the box's own factors.
    let mut exact_box = worked.clone();
    exact_box["rates"][1]["lambda"] = json!(0.25);
    for (t, expected) in [(0.01, 1.3873913), (0.02, 1.4048101), (0.03, 1.4319256)] {
        let out = design(&exact_box, Model::Joint, IntervalTarget::Interval(t));
        assert_close(total(&out), expected, &format!("T = {t}, lambda 0.25"));
    }
}

fn curve(spec: &serde_json::Value, model: Model) -> Curve {
    let control = Control::with_time_limit(Duration::from_secs(10));
    almost_sure_tradeoff(
        &parse(spec),
        model,
        L_INF,
        &control,
        &DefaultEngine::default(),
    )
}

/// The cost the curve's vertices give at `t`, by linear interpolation.
fn on_curve(c: &Curve, t: f64) -> f64 {
    let total = |k: usize| c.vertices[k].cost.0 + c.vertices[k].cost.1;
    let k = c
        .vertices
        .windows(2)
        .position(|w| t <= w[1].interval_s)
        .expect("t within the curve");
    let (a, b) = (&c.vertices[k], &c.vertices[k + 1]);
    let f = (t - a.interval_s) / (b.interval_s - a.interval_s);
    total(k) + f * (total(k + 1) - total(k))
}

/// The curve's breakpoints are exact: between and at them, the LP at that interval costs what
/// the interpolation of the vertices says, the curve is convex, and it ends at the largest
/// certified interval.
#[test]
fn the_trade_off_curve_interpolates_the_lp_exactly() {
    let worked = support::worked_instance();
    let c = curve(&worked, Model::Joint);
    assert_eq!(c.status, Status::Optimal);
    assert_eq!(c.vertices[0].interval_s, 0.0);
    assert_close(c.vertices.last().unwrap().interval_s, 0.0329387, "end");
    for (t, expected) in [(0.01, 1.4048101), (0.02, 1.4719206), (0.03, 1.5694490)] {
        assert_close(on_curve(&c, t), expected, &format!("T = {t}"));
    }
    let mut rng = SplitMix(11);
    for case in 0..20 {
        let (m, ns, na, np) = (2 + case % 3, 1 + case % 3, 1 + case % 2, 1 + case % 3);
        let (spec, _) = random_instance(&mut rng, m, ns, na, np);
        for model in [Model::Joint, Model::Paper] {
            let c = curve(&spec, model);
            if c.status == Status::Infeasible {
                let largest = design(&spec, model, IntervalTarget::Largest);
                assert_eq!(largest.status, Status::Infeasible, "case {case}");
                assert_eq!(largest.interval_s, None, "case {case}");
                continue;
            }
            assert_eq!(c.status, Status::Optimal, "case {case}");
            let slopes: Vec<f64> = c
                .vertices
                .windows(2)
                .map(|w| {
                    let d = |v: &sdmc_codesign::solve::Vertex| v.cost.0 + v.cost.1;
                    (d(&w[1]) - d(&w[0])) / (w[1].interval_s - w[0].interval_s)
                })
                .collect();
            assert!(
                slopes
                    .windows(2)
                    .all(|s| s[1] >= s[0] - 1e-6 * s[0].abs().max(1.0)),
                "case {case}: not convex: {slopes:?}"
            );
            // The start is the cheapest policy's cost, as a co-design at any interval on the
            // flat part returns it (it sat up to 1e-9 above before).
            let start = c.vertices[0].cost.0 + c.vertices[0].cost.1;
            let cheapest = total(&design(&spec, model, IntervalTarget::Interval(0.0)));
            assert!(
                (start - cheapest).abs() <= 1e-12 * cheapest.abs().max(1.0),
                "case {case} {model:?}: starts at {start}, cheapest {cheapest}: {:?}",
                c.vertices
            );
            let t_max = c.vertices.last().unwrap().interval_s;
            for k in 0..=6 {
                let t = t_max * k as f64 / 6.0 * (1.0 - 1e-6);
                let lp = design(&spec, model, IntervalTarget::Interval(t));
                let expected = total(&lp);
                assert!(
                    (on_curve(&c, t) - expected).abs() <= 1e-7 * expected.abs().max(1.0),
                    "case {case} {model:?}, T = {t}: {} vs {expected}",
                    on_curve(&c, t)
                );
            }
        }
    }
}

/// When no rate shrinks the box (every `lambda = 1`), no positive interval is certified: the
/// largest-interval design and the curve both say `infeasible` (the design said `optimal` at
/// interval 0 before).
#[test]
fn no_shrinking_rate_certifies_no_interval() {
    let mut worked = support::worked_instance();
    for rate in worked["rates"].as_array_mut().unwrap() {
        rate["lambda"] = serde_json::json!(1.0);
    }
    let largest = design(&worked, Model::Joint, IntervalTarget::Largest);
    assert_eq!(largest.status, Status::Infeasible);
    assert_eq!(largest.interval_s, None);
    assert!(largest.policy.is_none());
    assert_eq!(curve(&worked, Model::Joint).status, Status::Infeasible);
}

/// On random instances: the LP's cost does not fall as the interval grows, the paper model
/// relaxes the joint one, and every returned joint policy is certified on every closed class it
/// reaches.
#[test]
fn invariants_on_random_instances() {
    let mut rng = SplitMix(5);
    for case in 0..25 {
        let (m, ns, na, np) = (2 + case % 3, 1 + case % 3, 1 + case % 2, 1 + case % 3);
        let (spec, _) = random_instance(&mut rng, m, ns, na, np);
        let largest = design(&spec, Model::Joint, IntervalTarget::Largest);
        let Some(t_max) = largest.interval_s.filter(|t| *t > 0.0) else {
            continue;
        };
        let mut last = f64::NEG_INFINITY;
        for k in 1..=5 {
            let t = t_max * k as f64 / 5.0;
            let joint = design(&spec, Model::Joint, IntervalTarget::Interval(t));
            assert_eq!(joint.status, Status::Optimal, "case {case}, T = {t}");
            let cost = total(&joint);
            assert!(
                cost >= last - 1e-9 * cost.abs().max(1.0),
                "case {case}: not monotone"
            );
            last = cost;
            let paper = design(&spec, Model::Paper, IntervalTarget::Interval(t));
            assert!(
                total(&paper) <= cost + 1e-9 * cost.abs().max(1.0),
                "case {case}"
            );
            let check = joint.almost_sure.as_ref().unwrap();
            assert!(
                check.all_classes_certified,
                "case {case}, T = {t}: {check:?}"
            );
        }
    }
}

/// The batch reactor with the i.i.d. law `P(r1) = 0.2`, bits (0, 2), as a simulation body.
fn iid_simulation() -> serde_json::Value {
    let text = include_str!("../examples/requests/simulate-batch-reactor.json");
    serde_json::from_str(text).unwrap()
}

fn simulate(body: &serde_json::Value) -> SimulateResponse {
    let req: SimulateRequest = serde_json::from_value(body.clone()).unwrap();
    let sim = req
        .to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED)
        .unwrap();
    let control = Control::with_time_limit(Duration::from_secs(600));
    let (setup, report) = sim.run(req.interval_s, &control).unwrap();
    SimulateResponse::new(&sim, &setup, &report)
}

/// The box's empirical Lyapunov exponent agrees with the chain's prediction within 4 standard
/// errors, at three intervals on both sides of the almost-sure MATI, for the i.i.d. law and for
/// the worked instance's optimal joint policy.
#[test]
fn monte_carlo_exponent_matches_the_prediction() {
    let joint = support::under_worked_optimal_policy(iid_simulation());
    for (name, mut body) in [("iid", iid_simulation()), ("joint policy", joint)] {
        for t in [0.02, 0.05, 0.07] {
            body["interval_s"] = json!(t);
            body["horizon_s"] = json!(20.0);
            body["runs"] = json!(300);
            let e = simulate(&body).box_exponent;
            let predicted = e.predicted.expect("a unique long run");
            assert!(
                (e.empirical - predicted).abs() <= 4.0 * e.standard_error,
                "{name} at T = {t}: {} vs {predicted} (se {})",
                e.empirical,
                e.standard_error
            );
        }
    }
}

/// With half the runs allowed to diverge, over a 30 s horizon, the empirical MATI of the i.i.d.
/// loop lies within 5% of the almost-sure MATI 0.0620023 s, as the certificate is sharp.
#[test]
fn empirical_mati_meets_the_almost_sure_mati() {
    let mut body = iid_simulation();
    body["horizon_s"] = json!(30.0);
    body["runs"] = json!(400);
    let search = support::empirical_mati(body, (0.03, 0.1), 0.5, 16);
    let empirical = search.stable.unwrap();
    let ratio = empirical / 0.0620023;
    assert!(
        (0.95..=1.05).contains(&ratio),
        "{empirical} s, ratio {ratio}"
    );
}

/// On random instances and policies: `T_2 <= T_1 <= T_as`, and Theorem 1 with any `zeta` never
/// certifies more than its linear limit.
#[test]
fn certificate_order_on_random_policies() {
    let mut rng = SplitMix(17);
    let mut checked = 0;
    for case in 0..40 {
        let (m, ns) = (2 + case % 3, 1 + case % 3);
        let (spec_json, policy_json) = random_instance(&mut rng, m, ns, 2, 2);
        let spec = parse(&spec_json);
        let policy: sdmc_codesign::api::policy::PolicyDto =
            serde_json::from_value(policy_json).unwrap();
        let policy = policy.to_policy(&spec).unwrap();
        let growth_rate = 1.0 + 20.0 * rng.uniform();
        let c = policy_certificates(&spec, &policy, (0, 0), growth_rate).unwrap();
        assert!(
            c.mean_square_mati_s <= c.first_moment_mati_s * (1.0 + 1e-12),
            "{c:?}"
        );
        assert!(
            c.first_moment_mati_s <= c.almost_sure_mati_s * (1.0 + 1e-12),
            "{c:?}"
        );
        let required = evaluate(&spec, &policy, (0, 0))
            .unwrap()
            .required_lambda_bar;
        if required < 1.0 {
            let zeta = 50.0 * rng.uniform() + 1e-3;
            let linear = theorem1_linear_mati(required, growth_rate);
            assert!(mati(required, growth_rate, zeta) <= linear * (1.0 + 1e-12));
            checked += 1;
        }
    }
    assert!(checked > 5, "only {checked} policies had a level below 1");
}

/// A `w x w` plant floor as `scripts/floor` writes it (an AGV whose cell shadows a radio; moves
/// N/S/E/W/stay that slip with 0.1; 3 rates, 3 powers) but without its dispatches, with the
/// almost-sure certificate at `interval_s`: the AGV may park for good, so most cells get no
/// occupation and the design steers them.
fn floor(w: usize, interval_s: f64) -> serde_json::Value {
    let cell = |r: usize, c: usize| format!("c{r}_{c}");
    let moves: [(&str, (i64, i64)); 5] = [
        ("stay", (0, 0)),
        ("N", (-1, 0)),
        ("S", (1, 0)),
        ("E", (0, 1)),
        ("W", (0, -1)),
    ];
    let (aisle_row, aisle_col) = (w / 2, w / 3);
    let shadowed = |r: usize, c: usize| {
        (r.abs_diff(aisle_row) <= (w / 8).max(1) && c < w / 2)
            || (c.abs_diff(aisle_col) <= w / 10 && r > w / 2)
    };
    let clear = json!({"L": {"r0": 0.3, "r1": 0.4, "r2": 0.3}, "M": {"r0": 0.2, "r1": 0.3, "r2": 0.5},
        "H": {"r0": 0.1, "r1": 0.2, "r2": 0.7}});
    let shadow = json!({"L": {"r0": 0.8, "r1": 0.15, "r2": 0.05}, "M": {"r0": 0.6, "r1": 0.3, "r2": 0.1},
        "H": {"r0": 0.4, "r1": 0.35, "r2": 0.25}});
    let (mut transitions, mut cost, mut by_state) = (
        serde_json::Map::new(),
        serde_json::Map::new(),
        serde_json::Map::new(),
    );
    for r in 0..w {
        for c in 0..w {
            let (mut t, mut k) = (serde_json::Map::new(), serde_json::Map::new());
            for (name, (dr, dc)) in moves {
                let (r2, c2) = (r as i64 + dr, c as i64 + dc);
                let inside = (0..w as i64).contains(&r2) && (0..w as i64).contains(&c2);
                t.insert(
                    name.into(),
                    if !inside || name == "stay" {
                        json!({cell(r, c): 1.0})
                    } else {
                        json!({cell(r2 as usize, c2 as usize): 0.9, cell(r, c): 0.1})
                    },
                );
                let aisle = if r == aisle_row || c == aisle_col {
                    1.0
                } else {
                    0.0
                };
                k.insert(
                    name.into(),
                    json!(if name == "stay" { 0.0 } else { 0.1 } + aisle),
                );
            }
            transitions.insert(cell(r, c), t.into());
            cost.insert(cell(r, c), k.into());
            by_state.insert(
                cell(r, c),
                if shadowed(r, c) {
                    shadow.clone()
                } else {
                    clear.clone()
                },
            );
        }
    }
    let states: Vec<String> = (0..w * w).map(|i| cell(i / w, i % w)).collect();
    json!({
        "rates": [{"name": "r0", "lambda": 1.0, "bits": 0, "cost": 0.0},
                  {"name": "r1", "lambda": 0.5, "bits": 1, "cost": 0.05},
                  {"name": "r2", "lambda": 0.25, "bits": 2, "cost": 0.1}],
        "powers": [{"name": "L", "cost": 0.1}, {"name": "M", "cost": 0.3}, {"name": "H", "cost": 0.6}],
        "environment": {"states": states, "actions": ["stay", "N", "S", "E", "W"],
            "transitions": transitions, "cost": cost},
        "channel": {"r0": by_state.clone(), "r1": by_state.clone(), "r2": by_state},
        "stability": {"certificate": "almost_sure", "interval_s": interval_s},
    })
}

/// The steering of zero-mass states, as it was written first: each round rescans every
/// unsettled state and choice for the largest probability of entering the settled states.
/// Returns the states in the order they were settled, with their choices.
fn steer_by_rescan(
    spec: &sdmc_codesign::model::Spec,
    unsettled: &[(usize, usize)],
) -> Vec<((usize, usize), usize)> {
    let (_, ns, na, np) = spec.dims();
    let mut settled = vec![true; spec.n_rates() * ns];
    for &(r, s) in unsettled {
        settled[r * ns + s] = false;
    }
    let mut out = Vec::new();
    loop {
        let mut best: Option<(usize, usize, f64)> = None;
        for y in (0..settled.len()).filter(|&y| !settled[y]) {
            let (r, s) = (y / ns, y % ns);
            for a in 0..na {
                for p in 0..np {
                    let enter: f64 = spec
                        .channel()
                        .next_rate(r, s, p)
                        .iter()
                        .enumerate()
                        .flat_map(|(r2, pr)| {
                            let settled = &settled;
                            spec.environment()
                                .successors(s, a)
                                .iter()
                                .copied()
                                .filter(move |(s2, _)| settled[r2 * ns + s2])
                                .map(move |(_, ps)| pr * ps)
                        })
                        .sum();
                    if enter > 0.0 && best.is_none_or(|(_, _, b)| enter > b) {
                        best = Some((y, a * np + p, enter));
                    }
                }
            }
        }
        let Some((y, choice, _)) = best else {
            return out;
        };
        settled[y] = true;
        out.push(((y / ns, y % ns), choice));
    }
}

/// On floors, the design steers its zero-mass states exactly as a full rescan per round does
/// (the same states, in the same order, with the same choices).
#[test]
fn floors_steer_their_empty_cells_as_a_rescan_does() {
    for (w, t) in [(3, 0.02), (4, 0.02), (5, 0.01), (6, 0.03)] {
        let body = floor(w, t);
        let spec = parse(&body);
        let out = design(&body, Model::Joint, IntervalTarget::Interval(t));
        assert_eq!(out.status, Status::Optimal, "{w} x {w}");
        let check = out.almost_sure.as_ref().unwrap();
        let solved = out.policy.as_ref().unwrap();
        let mut unsettled: Vec<(usize, usize)> = check.steered.clone();
        unsettled.extend(
            solved
                .uniform
                .iter()
                .filter_map(|(r, s)| r.map(|r| (r, *s))),
        );
        assert!(
            check.steered.len() > w,
            "{w} x {w}: only {} steered",
            check.steered.len()
        );
        let reference = steer_by_rescan(&spec, &unsettled);
        let (_, _, na, np) = spec.dims();
        let steered: Vec<((usize, usize), usize)> = check
            .steered
            .iter()
            .map(|&(r, s)| {
                let choice = (0..na * np)
                    .find(|&c| solved.policy.prob(r, s, c / np, c % np) == 1.0)
                    .expect("a steered row is deterministic");
                ((r, s), choice)
            })
            .collect();
        assert_eq!(steered, reference, "{w} x {w}");
    }
}
