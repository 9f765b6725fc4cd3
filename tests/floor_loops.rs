//! Many loops on one floor (mathematics section 13): the check instance's three numbers, one loop
//! against an independent formulation (the single-loop joint model on the environment a fixed
//! policy leaves, minimised over that policy by a grid and a local search), the floor's policies
//! re-evaluated by `/v1/floor/stability`, and the bad inputs' exact problems.

mod support;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use sdmc_codesign::api::floor::FloorCodesignRequest;
use sdmc_codesign::control::Control;
use sdmc_codesign::model::{SizeLimits, Spec};
use sdmc_codesign::solve::{
    DefaultEngine, IntervalTarget, Model, Status, codesign_almost_sure, floor_codesign,
};
use serde_json::{Map, Value, json};
use support::instances::{parse, random_instance};
use support::{SplitMix, default_app, post_json};

fn three_loops() -> Value {
    let text = std::fs::read_to_string("examples/requests/floor-three-loops.json").unwrap();
    serde_json::from_str(&text).unwrap()
}

async fn floor(body: &Value) -> Value {
    let reply = post_json(default_app(), "/v1/floor/codesign", body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    reply.body
}

fn number(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

/// Every loop's check passed: costs as the program's, every reachable closed class certified.
fn assert_verified(answer: &Value) {
    assert_eq!(answer["verified"], true, "{answer}");
    for l in answer["loops"].as_array().unwrap() {
        let check = &l["verification"];
        assert_eq!(check["matches_program"], true, "{l}");
        assert_eq!(check["certificates"]["all_classes_certified"], true, "{l}");
        let mati = number(&check["certificates"], "almost_sure_mati_s");
        assert!(mati >= number(l, "interval_s") * (1.0 - 1e-9), "{l}");
    }
}

#[tokio::test]
async fn the_check_floor_meets_its_three_numbers() {
    // Mathematics section 13: exact 1.3288169 (SCIP, gap 1e-7), LP bound 1.3242293, fixed-pi
    // policy 1.3308333. The exact answer is certified to its default gap of 1e-6.
    let exact = floor(&three_loops()).await;
    assert_eq!(exact["status"], "optimal", "{exact}");
    let (cost, bound) = (number(&exact, "cost"), number(&exact, "lower_bound"));
    assert!(
        bound <= cost && (cost - bound) <= 1e-6 * cost,
        "{cost} {bound}"
    );
    assert!(
        bound <= 1.3288169 + 1e-7 && cost >= 1.3288169 - 1e-7,
        "{cost} {bound}"
    );
    assert!(cost <= 1.3288169 * (1.0 + 1e-6), "{cost}");
    assert_verified(&exact);
    // The loops' shares add up to the cost.
    let shares: f64 = exact["loops"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| number(l, "weighted_cost"))
        .sum();
    assert!((number(&exact, "control_cost") + shares - cost).abs() <= 1e-12);

    let mut body = three_loops();
    body["method"] = json!("lp");
    let lp = floor(&body).await;
    assert_eq!(lp["status"], "feasible", "{lp}");
    assert!(
        (number(&lp, "lower_bound") - 1.3242293).abs() <= 1e-7,
        "{lp}"
    );
    assert!((number(&lp, "cost") - 1.3308333).abs() <= 1e-7, "{lp}");
    assert_eq!(lp["nodes"], 1);
    assert_verified(&lp);

    // A tighter gap closes on the reference optimum itself.
    let mut body = three_loops();
    body["options"] = json!({"gap": 1e-9});
    let tight = floor(&body).await;
    assert!(
        (number(&tight, "cost") - 1.3288169).abs() <= 5e-8,
        "{tight}"
    );
}

#[tokio::test]
async fn the_floor_policies_evaluate_to_the_designs_numbers() {
    let exact = floor(&three_loops()).await;
    let mut body = three_loops();
    body.as_object_mut().unwrap().remove("method");
    body["policy"] = exact["policy"].clone();
    let reply = post_json(default_app(), "/v1/floor/stability", &body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    let eval = reply.body;
    assert_eq!(eval["all_loops_certified"], true);
    assert!(
        (number(&eval, "cost") - number(&exact, "cost")).abs() <= 1e-9,
        "{eval}"
    );
    for (e, d) in eval["loops"]
        .as_array()
        .unwrap()
        .iter()
        .zip(exact["loops"].as_array().unwrap())
    {
        let c = number(e, "communication_cost");
        assert!(
            (c - number(d, "communication_cost")).abs() <= 1e-9,
            "{e} {d}"
        );
    }
    // A policy row that does not sum to 1 is the usual problem, at its place.
    body["policy"]["power"]["loop2"]["r1"]["s3"] = json!({"p1": 0.5, "p2": 0.4});
    let reply = post_json(default_app(), "/v1/floor/stability", &body).await;
    assert_eq!(reply.status, 422);
    assert_eq!(
        reply.body["field"], "policy.power.loop2.r1.s3",
        "{}",
        reply.body
    );
}

/// The loop's problem at a fixed environment policy `pi` (`pi[s][a]`), independently of the
/// floor's code: the single-loop joint model on an environment of one action whose moves and
/// cost are `pi`'s mixture. Its cost, or `None` when no power policy certifies `interval_s`.
fn at_policy(spec_json: &Value, pi: &[Vec<f64>], interval_s: f64) -> Option<f64> {
    let env = &spec_json["environment"];
    let states: Vec<String> = serde_json::from_value(env["states"].clone()).unwrap();
    let actions: Vec<String> = serde_json::from_value(env["actions"].clone()).unwrap();
    let mut transitions = Map::new();
    let mut cost = Map::new();
    for (s, name) in states.iter().enumerate() {
        let mut row = Map::new();
        for to in &states {
            let p: f64 = actions
                .iter()
                .enumerate()
                .map(|(a, an)| pi[s][a] * env["transitions"][name][an][to].as_f64().unwrap())
                .sum();
            row.insert(to.clone(), json!(p));
        }
        transitions.insert(name.clone(), json!({"pi": row}));
        let c: f64 = actions
            .iter()
            .enumerate()
            .map(|(a, an)| pi[s][a] * env["cost"][name][an].as_f64().unwrap())
            .sum();
        cost.insert(name.clone(), json!({"pi": c}));
    }
    let mut fixed = spec_json.clone();
    fixed["environment"] = json!({
        "states": states, "actions": ["pi"], "transitions": transitions, "cost": cost,
    });
    let spec: Spec = parse(&fixed);
    let control = Control::with_time_limit(Duration::from_secs(10));
    let design = codesign_almost_sure(
        &spec,
        Model::Joint,
        1.0,
        IntervalTarget::Interval(interval_s),
        (0, 0),
        &control,
        &DefaultEngine::default(),
    );
    design.total_cost()
}

/// The least cost over two states' policies of two actions: a 21 x 21 grid, then a pattern
/// search from its three best points down to steps of 1e-8.
fn least_over_policies(spec_json: &Value, interval_s: f64) -> Option<f64> {
    let cost =
        |x: f64, y: f64| at_policy(spec_json, &[vec![x, 1.0 - x], vec![y, 1.0 - y]], interval_s);
    let mut grid = Vec::new();
    for i in 0..=20 {
        for j in 0..=20 {
            let (x, y) = (f64::from(i) / 20.0, f64::from(j) / 20.0);
            if let Some(c) = cost(x, y) {
                grid.push((c, x, y));
            }
        }
    }
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = grid.first()?.0;
    for &(mut c, mut x, mut y) in grid.iter().take(3) {
        let mut step = 0.025;
        while step > 1e-8 {
            let mut moved = false;
            for (dx, dy) in [(step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)] {
                let (nx, ny) = ((x + dx).clamp(0.0, 1.0), (y + dy).clamp(0.0, 1.0));
                if let Some(nc) = cost(nx, ny).filter(|nc| *nc < c) {
                    (c, x, y, moved) = (nc, nx, ny, true);
                    break;
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        best = best.min(c);
    }
    Some(best)
}

#[tokio::test]
async fn one_loop_is_the_joint_model_restricted_to_decentralised_policies() {
    let mut rng = SplitMix(27);
    let mut optimal = 0;
    for case in 0..8 {
        let (spec_json, _) = random_instance(&mut rng, 2, 2, 2, 2);
        let lambdas: Vec<f64> = spec_json["rates"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["lambda"].as_f64().unwrap())
            .collect();
        let fastest = lambdas.iter().map(|l| -l.ln()).fold(0.0, f64::max);
        let interval_s = 0.5 * fastest * rng.uniform();
        let mut the_loop = Map::new();
        for key in ["rates", "powers", "channel"] {
            the_loop.insert(key.into(), spec_json[key].clone());
        }
        the_loop.insert("name".into(), json!("only"));
        the_loop.insert(
            "plant".into(),
            json!({"A": [[1.0]], "B": [[1.0]], "K": [[-2.0]]}),
        );
        the_loop.insert(
            "stability".into(),
            json!({"certificate": "almost_sure", "interval_s": interval_s}),
        );
        let body = json!({
            "environment": spec_json["environment"],
            "loops": [the_loop],
            "options": {"gap": 1e-9},
        });
        let answer = floor(&body).await;
        let reference = least_over_policies(&spec_json, interval_s);
        match answer["status"].as_str().unwrap() {
            "optimal" => {
                optimal += 1;
                let cost = number(&answer, "cost");
                let reference = reference.unwrap_or_else(|| panic!("case {case}: {answer}"));
                // No policy the search finds is cheaper than the certified optimum, and the
                // search comes within its own step of it.
                assert!(
                    cost <= reference * (1.0 + 1e-9),
                    "case {case}: {cost} {reference}"
                );
                assert!(
                    cost >= reference * (1.0 - 1e-6),
                    "case {case}: {cost} {reference}"
                );
                // The floor's own policy, run through the independent formulation, costs what
                // the floor says.
                let pi: Vec<Vec<f64>> = ["s0", "s1"]
                    .iter()
                    .map(|s| {
                        ["a0", "a1"]
                            .iter()
                            .map(|a| answer["policy"]["control"][s][a].as_f64().unwrap())
                            .collect()
                    })
                    .collect();
                let again = at_policy(&spec_json, &pi, interval_s).unwrap();
                assert!(
                    (again - cost).abs() <= 1e-7 * cost.max(1.0),
                    "case {case}: {again}"
                );
                assert_verified(&answer);
            }
            "infeasible" => assert_eq!(reference, None, "case {case}"),
            other => panic!("case {case}: {other}"),
        }
    }
    assert!(optimal >= 6, "only {optimal} of 8 cases feasible");
}

async fn problem(body: &Value) -> (String, String) {
    let reply = post_json(default_app(), "/v1/floor/codesign", body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    (
        reply.body["field"].as_str().unwrap().to_string(),
        reply.body["detail"].as_str().unwrap().to_string(),
    )
}

#[tokio::test]
async fn bad_floors_name_the_loop_and_field() {
    let mut body = three_loops();
    body["loops"][1]["channel"]["r1"]["s9"] = body["loops"][1]["channel"]["r1"]["s1"].clone();
    let (field, detail) = problem(&body).await;
    assert_eq!(field, "loops[1].channel.r1.s9");
    assert!(
        detail.contains("unknown state \"s9\"; the states are s1, s2, s3"),
        "{detail}"
    );

    let mut body = three_loops();
    body["loops"][2]["name"] = json!("loop1");
    let (field, detail) = problem(&body).await;
    assert_eq!(field, "loops[2].name");
    assert!(
        detail.contains("\"loop1\" names an earlier loop too"),
        "{detail}"
    );

    let mut body = three_loops();
    body["loops"] = json!([]);
    assert_eq!(problem(&body).await.0, "loops");

    let mut body = three_loops();
    body["loops"][0].as_object_mut().unwrap().remove("plant");
    let (field, detail) = problem(&body).await;
    assert_eq!(field, "loops[0].plant");
    assert!(detail.contains("certified almost surely"), "{detail}");

    let mut body = three_loops();
    body["loops"][1]["stability"] = json!({"certificate": "theorem1", "interval_s": 0.01});
    assert_eq!(problem(&body).await.0, "loops[1].stability.certificate");

    // A level is not a floor's: the field is refused by name.
    let mut body = three_loops();
    body["loops"][1]["stability"]["lambda_bar"] = json!(0.8);
    let (field, detail) = problem(&body).await;
    assert!(field.starts_with("loops[1].stability"), "{field}");
    assert!(detail.contains("lambda_bar"), "{detail}");

    let mut body = three_loops();
    body["loops"][0]["stability"]["interval_s"] = json!(-0.5);
    assert_eq!(problem(&body).await.0, "loops[0].stability.interval_s");

    let mut body = three_loops();
    body["loops"][2]["weight"] = json!(0.0);
    assert_eq!(problem(&body).await.0, "loops[2].weight");

    // Seven actions are too many for the exact method's boxes; lp takes them.
    let mut body = three_loops();
    let actions: Vec<String> = (1..=7).map(|a| format!("a{a}")).collect();
    for s in ["s1", "s2", "s3"] {
        let row = body["environment"]["transitions"][s]["a1"].clone();
        for a in &actions[2..] {
            body["environment"]["transitions"][s][a] = row.clone();
        }
    }
    body["environment"]["actions"] = json!(actions);
    let (field, detail) = problem(&body).await;
    assert_eq!(field, "method");
    assert!(detail.contains("at most 6 environment actions"), "{detail}");
    body["method"] = json!("lp");
    let answer = floor(&body).await;
    assert!(
        ["feasible", "optimal"].contains(&answer["status"].as_str().unwrap()),
        "{answer}"
    );
    assert_verified(&answer);
}

#[tokio::test]
async fn an_unreachable_interval_is_infeasible_and_limits_are_outcomes() {
    // loop1's fastest rate takes ln(1/0.671) = 0.399 off the box's log per transmission: no
    // policy certifies an exponent of 1.
    let mut body = three_loops();
    body["loops"][0]["stability"]["interval_s"] = json!(1.0);
    for method in ["exact", "lp"] {
        body["method"] = json!(method);
        let answer = floor(&body).await;
        assert_eq!(answer["status"], "infeasible", "{method}: {answer}");
        assert!(answer.get("policy").is_none() && answer.get("cost").is_none());
        assert_eq!(answer["loops"], json!([]));
    }

    // One node: the root's bound and its design, the gap between them left open.
    let mut body = three_loops();
    body["options"] = json!({"max_nodes": 1});
    let answer = floor(&body).await;
    assert_eq!(answer["status"], "node_limit", "{answer}");
    assert!(
        (number(&answer, "lower_bound") - 1.3242293).abs() <= 1e-7,
        "{answer}"
    );
    assert!(
        (number(&answer, "cost") - 1.3308333).abs() <= 1e-7,
        "{answer}"
    );
    assert_verified(&answer);

    // A deadline already past: the search stops at its first check, time_limit, and what it
    // reports (the root's bound and design, if the root's LP beat the engine's last
    // millisecond) is still valid.
    let req: FloorCodesignRequest = serde_json::from_value(three_loops()).unwrap();
    let (floor, method, options) = req
        .to_input(&SizeLimits::default(), Duration::from_secs(60))
        .unwrap();
    let engine = DefaultEngine::default();
    let control = Control::with_time_limit(Duration::ZERO);
    let design = floor_codesign(&floor, method, &options, &control, &engine);
    assert_eq!(design.status, Status::TimeLimit);
    if let (Some(cost), Some(bound)) = (design.cost, design.lower_bound) {
        assert!(
            bound <= 1.3288169 + 1e-7 && cost >= 1.3288169 - 1e-7,
            "{cost} {bound}"
        );
    }
    // A cancelled solve claims nothing.
    let control = Control::new(Arc::new(AtomicBool::new(true)), Duration::from_secs(60));
    let design = floor_codesign(&floor, method, &options, &control, &engine);
    assert_eq!(design.status, Status::Cancelled);
    assert!(design.cost.is_none() && design.lower_bound.is_none());
}

async fn floor_sweep(body: &Value) -> Value {
    let reply = post_json(default_app(), "/v1/floor/sweep", body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    reply.body
}

/// A floor's sweep of loop1's interval: every point is what `/v1/floor/codesign` answers at
/// that value, the exact cost rises with the interval until no policy certifies it, and the
/// LP bound stays below the exact optimum.
#[tokio::test]
async fn a_floor_sweep_is_its_points_floor_codesigns() {
    let body = support::example("floor-sweep.json");
    let out = floor_sweep(&body).await;
    assert_eq!(out["parameters"], json!(["/loops/0/stability/interval_s"]));
    assert_eq!(out["loops"], json!(["loop1", "loop2", "loop3"]));
    assert_eq!(
        out["series"],
        json!([{"name": "exact", "method": "exact"}, {"name": "lp", "method": "lp"}])
    );
    let points = out["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    let mut previous = 0.0;
    for (k, point) in points.iter().enumerate() {
        let t = point["values"][0].as_f64().unwrap();
        assert_eq!(t, [0.17, 0.175, 0.18, 0.185][k]);
        let mut single = body.clone();
        single.as_object_mut().unwrap().remove("sweep");
        single["loops"][0]["stability"]["interval_s"] = json!(t);
        for (result, method) in point["results"]
            .as_array()
            .unwrap()
            .iter()
            .zip(["exact", "lp"])
        {
            single["method"] = json!(method);
            let alone = floor(&single).await;
            assert_eq!(result["status"], alone["status"], "{t} {method}");
            for key in ["cost", "control_cost", "lower_bound", "gap"] {
                assert_eq!(result[key], alone[key], "{t} {method} {key}");
            }
            assert_eq!(result["verified"], alone["verified"], "{t} {method}");
            assert_eq!(
                result["control"], alone["policy"]["control"],
                "{t} {method}"
            );
            let loops = result["loops"].as_array().unwrap();
            assert_eq!(loops.len(), alone["loops"].as_array().unwrap().len());
            for (l, a) in loops.iter().zip(alone["loops"].as_array().unwrap()) {
                for key in [
                    "name",
                    "communication_cost",
                    "weighted_cost",
                    "mati_s",
                    "interval_s",
                ] {
                    assert_eq!(l[key], a[key], "{t} {method} {key}");
                }
            }
        }
        let (exact, lp) = (&point["results"][0], &point["results"][1]);
        if k < 3 {
            let cost = number(exact, "cost");
            assert_eq!(exact["status"], "optimal");
            assert!(number(exact, "gap") <= 1e-6);
            assert!(number(lp, "lower_bound") <= cost * (1.0 + 1e-9), "{t}");
            assert!(
                cost >= previous * (1.0 - 1e-9),
                "{t}: {cost} after {previous}"
            );
            // Each loop's design meets its interval.
            assert!(
                number(&exact["loops"][0], "mati_s") >= t * (1.0 - 1e-9),
                "{t}"
            );
            previous = cost;
        } else {
            assert_eq!(exact["status"], "infeasible");
            assert_eq!(lp["status"], "infeasible");
        }
    }
    // Mathematics section 13's check optimum, loop1's own MATI (0.1747 s) above 0.17; and the
    // optimum at 0.18, which SCIP 10.0 puts at 1.362061788: certified within the 1e-6 gap.
    assert!((number(&points[0]["results"][0], "cost") - 1.3288169).abs() <= 1e-6);
    let at = &points[2]["results"][0];
    assert!(
        (number(at, "cost") - 1.362061788).abs() <= 1e-6 * 1.362061788,
        "{at}"
    );
    assert!(number(at, "lower_bound") <= 1.362061788 + 1e-9, "{at}");
}

#[tokio::test]
async fn a_floor_sweep_answers_as_a_table_and_a_chart() {
    let body = support::example("floor-sweep.json");
    let csv = support::post_accept(default_app(), "/v1/floor/sweep", &body, "text/csv").await;
    assert_eq!(csv.status, 200, "{}", csv.text);
    let lines: Vec<&str> = csv.text.split("\r\n").filter(|l| !l.is_empty()).collect();
    assert_eq!(lines.len(), 5, "{}", csv.text);
    assert!(
        lines[0].starts_with(
            "/loops/0/stability/interval_s,exact.status,exact.cost,exact.control_cost,\
             exact.lower_bound,exact.gap,exact.verified,exact.nodes,\
             exact.loop1.communication_cost,exact.loop1.weighted_cost,exact.loop1.mati_s,\
             exact.loop1.interval_s,exact.loop2.communication_cost,"
        ),
        "{}",
        lines[0]
    );
    let header: Vec<&str> = lines[0].split(',').collect();
    for row in &lines[1..] {
        assert_eq!(row.split(',').count(), header.len(), "{row}");
    }
    assert!(lines[4].starts_with("0.185,infeasible,,"), "{}", lines[4]);
    assert!(header.contains(&"lp.policy.control.s1.a1"), "{}", lines[0]);
    for plot in ["cost", "mati", "policy"] {
        let path = format!("/v1/floor/sweep?plot={plot}&series=lp");
        let svg = support::post_accept(default_app(), &path, &body, "image/svg+xml").await;
        assert_eq!(svg.status, 200, "{plot}: {}", svg.text);
        assert!(svg.text.starts_with("<svg"), "{plot}");
    }
    let bad = support::post_accept(
        default_app(),
        "/v1/floor/sweep?plot=pie",
        &body,
        "image/svg+xml",
    )
    .await;
    assert_eq!(bad.status, 422);
    assert_eq!(
        bad.body["detail"],
        "plot: unknown plot \"pie\"; a floor's sweep draws cost, mati or policy"
    );
}

#[tokio::test]
async fn bad_floor_sweeps_name_their_field() {
    async fn refused(sweep: Value) -> (String, String) {
        let mut body = three_loops();
        body["sweep"] = sweep;
        let reply = post_json(default_app(), "/v1/floor/sweep", &body).await;
        assert_eq!(reply.status, 422, "{}", reply.body);
        (
            reply.body["field"].as_str().unwrap().to_string(),
            reply.body["detail"].as_str().unwrap().to_string(),
        )
    }
    assert_eq!(
        refused(json!({"parameter": "interval_s", "values": [0.1]})).await,
        (
            "sweep.parameter".into(),
            "sweep.parameter: \"interval_s\" names a single loop's parameter: a floor's sweep \
             takes a JSON Pointer such as /loops/0/stability/interval_s"
                .into()
        )
    );
    let (field, detail) = refused(json!({"parameter": "/loops/3/weight", "values": [1.0]})).await;
    assert_eq!(field, "sweep.parameter");
    assert!(
        detail.contains("unknown pointer: /loops/3/weight"),
        "{detail}"
    );
    // A channel entry moved without a complement: the row no longer sums to 1 at the second
    // value, named with the loop's own field.
    let (field, detail) = refused(json!({
        "parameter": "/loops/1/channel/r1/s1/a1/r1",
        "values": [0.9]
    }))
    .await;
    assert_eq!(field, "sweep.parameter", "{detail}");
    let row = three_loops()["loops"][1]["channel"]["r1"]["s1"].clone();
    let power = row.as_object().unwrap().keys().next().unwrap().clone();
    let first = row[&power]["r1"].as_f64().unwrap();
    let (field, detail) = refused(json!({
        "parameter": format!("/loops/1/channel/r1/s1/{power}/r1"),
        "values": [first, first + 0.05]
    }))
    .await;
    assert_eq!(field, "sweep.values[1]");
    assert!(
        detail.starts_with(&format!(
            "sweep.values[1]: at /loops/1/channel/r1/s1/{power}/r1 = {} (series exact): \
             loops[1].channel.r1.s1.{power}: probabilities must sum to 1",
            first + 0.05
        )),
        "{detail}"
    );
    assert_eq!(
        refused(json!({"parameter": "/loops/0/weight", "values": [1.0], "methods": ["lp", "lp"]}))
            .await,
        (
            "sweep.methods[1]".into(),
            "sweep.methods[1]: lp is given twice: each method is one series".into()
        )
    );
    let (field, _) = refused(json!({"parameter": "/loops/0/weight", "values": [-1.0]})).await;
    assert_eq!(field, "sweep.values[0]");
}

/// `maximize_interval` on loop1: the largest interval it is certified at while the others keep
/// theirs, and the cheapest design there. SCIP 10.0 on the fixed-interval floor: optimal
/// 1.390470744 at 0.1838880502 s, infeasible at 0.18389 s.
#[tokio::test]
async fn a_loop_maximizes_its_interval_and_the_floor_is_cheapest_there() {
    for method in ["exact", "lp"] {
        let mut body = three_loops();
        body["method"] = json!(method);
        body["loops"][0]["stability"] = json!({"maximize_interval": true});
        let answer = floor(&body).await;
        assert_eq!(answer["status"], "optimal", "{method}: {answer}");
        assert_verified(&answer);
        let loop1 = &answer["loops"][0];
        let t = number(loop1, "interval_s");
        assert!((0.1838880502..0.18389).contains(&t), "{method}: {t}");
        let bound = number(loop1, "largest_interval_bound_s");
        assert!(
            bound >= t && bound <= t * (1.0 + 1e-6),
            "{method}: {t} {bound}"
        );
        // The design certifies what it says, on every closed class.
        let certified = number(&loop1["verification"]["certificates"], "almost_sure_mati_s");
        assert!(
            certified >= t * (1.0 - 1e-12),
            "{method}: {certified} < {t}"
        );
        assert!(
            (number(&answer, "cost") - 1.390470744).abs() <= 1e-6 * 1.390470744,
            "{method}: {answer}"
        );
        for other in &answer["loops"].as_array().unwrap()[1..] {
            assert_eq!(other["interval_s"], json!(-0.0));
            assert!(other.get("largest_interval_bound_s").is_none());
        }
    }

    // The others keep their intervals: loop3 at 0.25 s costs the floor more at loop1's largest
    // (SCIP 10.0: 1.404037705 with loop1 at 0.1838880502 s).
    let mut body = three_loops();
    body["loops"][0]["stability"] = json!({"maximize_interval": true});
    body["loops"][2]["stability"]["interval_s"] = json!(0.25);
    let answer = floor(&body).await;
    assert_eq!(answer["status"], "optimal", "{answer}");
    assert_verified(&answer);
    let t = number(&answer["loops"][0], "interval_s");
    assert!((0.1838880502..0.18389).contains(&t), "{t}");
    let loop3 = &answer["loops"][2]["verification"]["certificates"];
    assert!(
        number(loop3, "almost_sure_mati_s") >= 0.25 * (1.0 - 1e-12),
        "{loop3}"
    );
    assert!(
        (number(&answer, "cost") - 1.404037705).abs() <= 1e-6 * 1.404037705,
        "{answer}"
    );

    // No design certifies loop1 when another loop cannot be: infeasible, as a fixed interval.
    body["loops"][1]["stability"]["interval_s"] = json!(1.0);
    let answer = floor(&body).await;
    assert_eq!(answer["status"], "infeasible", "{answer}");
}

#[tokio::test]
async fn maximize_interval_is_one_loop_of_a_codesign() {
    let mut body = three_loops();
    body["loops"][0]["stability"] = json!({"maximize_interval": true});
    body["loops"][2]["stability"] = json!({"maximize_interval": true});
    assert_eq!(
        problem(&body).await,
        (
            "loops[2].stability.maximize_interval".into(),
            "loops[2].stability.maximize_interval: loops[0] maximizes its interval already: one \
             loop of a floor may, the others give interval_s"
                .into()
        )
    );
    let mut body = three_loops();
    body["loops"][1]["stability"]["maximize_interval"] = json!(true);
    assert_eq!(
        problem(&body).await,
        (
            "loops[1].stability.interval_s".into(),
            "loops[1].stability.interval_s: give interval_s or maximize_interval, not both".into()
        )
    );
    let mut body = three_loops();
    body["loops"][1]["stability"] = json!({"certificate": "almost_sure"});
    assert_eq!(
        problem(&body).await,
        (
            "loops[1].stability.interval_s".into(),
            "loops[1].stability.interval_s: is required (or maximize_interval, in a co-design)"
                .into()
        )
    );
    let mut body = support::example("floor-stability.json");
    body["loops"][0]["stability"] = json!({"maximize_interval": true});
    let reply = post_json(default_app(), "/v1/floor/stability", &body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.body["field"], "loops[0].stability.maximize_interval");
    assert_eq!(
        reply.body["detail"],
        "loops[0].stability.maximize_interval: is for /v1/floor/codesign: an evaluation \
         certifies each loop at its interval_s"
    );
}
