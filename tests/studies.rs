//! The planning studies over HTTP: `/v1/sweep`, `/v1/tradeoff`, `/v1/simulate/mati/sweep`, their
//! CSV and SVG forms, and their errors. Every point of a study must be the answer its own
//! request gets; the paper's figures are reproduced by one request each.

mod support;

use sdmc_codesign::analysis::mati;
use serde_json::{Value, json};
use support::{default_app, example, post_accept, post_json};

fn close(actual: f64, expected: f64, rel: f64) -> bool {
    (actual - expected).abs() <= rel * expected.abs().max(1.0)
}

async fn sweep(body: &Value) -> Value {
    let reply = post_json(default_app(), "/v1/sweep", body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    reply.body
}

/// The paper's Fig. 5: the fading sweep of `P(r1 | r1, s1, H)`, co-design against separation.
/// Every point is what `/v1/codesign` answers for that channel, co-design is never worse than
/// separation, and the last point is the certified optimum of the worked instance.
#[tokio::test]
async fn the_fading_sweep_is_its_points_codesigns() {
    let body = example("sweep-fading.json");
    let out = sweep(&body).await;
    assert_eq!(out["parameters"], json!(["/channel/r1/s1/H/r1"]));
    let names: Vec<&str> = out["series"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["exact", "separation"]);
    let points = out["points"].as_array().unwrap();
    assert_eq!(points.len(), 13);
    for (k, point) in points.iter().enumerate() {
        let p = point["values"][0].as_f64().unwrap();
        assert!(close(p, 0.05 * k as f64, 1e-12), "point {k}: {p}");
        let mut single = body.clone();
        single.as_object_mut().unwrap().remove("sweep");
        single["channel"]["r1"]["s1"]["H"] = json!({"r1": p, "r2": 1.0 - p});
        let results = point["results"].as_array().unwrap();
        for (result, method) in results.iter().zip(["exact", "separation"]) {
            single["method"] = json!(method);
            let alone = post_json(default_app(), "/v1/codesign", &single).await;
            assert_eq!(result["status"], alone.body["status"], "point {k} {method}");
            if let Some(cost) = alone.body["cost"].as_f64() {
                let swept = result["cost"].as_f64().unwrap();
                assert!(
                    close(swept, cost, 1e-12),
                    "point {k} {method}: {swept} vs {cost}"
                );
                assert_eq!(
                    result["required_lambda_bar"],
                    alone.body["required_lambda_bar"]
                );
            }
        }
        if let (Some(codesign), Some(separation)) =
            (results[0]["cost"].as_f64(), results[1]["cost"].as_f64())
        {
            assert!(codesign <= separation * (1.0 + 1e-6), "point {k}");
        }
        // Fig. 6: the key probabilities are distributions.
        let policy = &results[0]["policy"];
        for table in ["control", "power"] {
            for (row, entries) in policy[table].as_object().unwrap() {
                let sum: f64 = entries
                    .as_object()
                    .unwrap()
                    .values()
                    .map(|v| v.as_f64().unwrap())
                    .sum();
                assert!(close(sum, 1.0, 1e-9), "point {k} {table}.{row}: {sum}");
            }
        }
    }
    // Mathematics section 8: the joint exact optimum at P(r1 | r1, s1, H) = 0.6.
    let last = points[12]["results"][0]["cost"].as_f64().unwrap();
    assert!(close(last, 1.5023279, 1e-6), "{last}");
}

/// A grid is the product of its axes, the first outermost, each point its own request.
#[tokio::test]
async fn a_grid_sweeps_every_pair() {
    let mut body = support::worked_instance();
    body["method"] = json!("lp");
    body["sweep"] = json!({"parameters": [
        {"parameter": "lambda_bar", "values": [0.88, 0.9, 0.95]},
        {"parameter": "/channel/r1/s1/H/r1", "complement": "r2", "from": 0.3, "to": 0.6, "steps": 4},
    ]});
    let out = sweep(&body).await;
    let points = out["points"].as_array().unwrap();
    assert_eq!(points.len(), 12);
    for (k, point) in points.iter().enumerate() {
        let (lb, p) = (
            point["values"][0].as_f64().unwrap(),
            point["values"][1].as_f64().unwrap(),
        );
        assert_eq!(lb, [0.88, 0.9, 0.95][k / 4]);
        assert!(close(p, 0.3 + 0.1 * (k % 4) as f64, 1e-12));
        let mut single = support::worked_instance();
        single["method"] = json!("lp");
        single["stability"]["lambda_bar"] = json!(lb);
        single["channel"]["r1"]["s1"]["H"] = json!({"r1": p, "r2": 1.0 - p});
        let alone = post_json(default_app(), "/v1/codesign", &single).await;
        let result = &point["results"][0];
        assert_eq!(result["status"], alone.body["status"], "point {k}");
        assert_eq!(result["lambda_bar"], json!(lb));
        if let Some(cost) = alone.body["cost"].as_f64() {
            assert!(
                close(result["cost"].as_f64().unwrap(), cost, 1e-12),
                "point {k}"
            );
        }
    }
    // Mathematics section 8: the one-norm LP at lambda_bar 0.9 and P = 0.6.
    assert!(close(
        points[7]["results"][0]["cost"].as_f64().unwrap(),
        1.5816527,
        1e-6
    ));
}

async fn problem(path: &str, body: &Value) -> (String, String) {
    let reply = post_json(default_app(), path, body).await;
    assert_eq!(reply.status, 422, "{}", reply.body);
    assert_eq!(reply.headers["content-type"], "application/problem+json");
    (
        reply.body["field"].as_str().unwrap_or_default().to_string(),
        reply.body["detail"].as_str().unwrap().to_string(),
    )
}

fn with_sweep(sweep: Value) -> Value {
    let mut body = support::worked_instance();
    body["sweep"] = sweep;
    body
}

/// Bad sweeps are 422s naming the field: unknown pointer, non-numeric target, a value that
/// breaks a row, too many points, an empty range.
#[tokio::test]
async fn bad_sweeps_name_their_field() {
    let cases = [
        (
            json!({"parameter": "/channel/r9/s1/H/r1", "values": [0.5]}),
            "sweep.parameter",
            "sweep.parameter: unknown pointer: /channel/r9/s1/H/r1 does not exist in the request",
        ),
        (
            json!({"parameter": "/environment/states/0", "values": [0.5]}),
            "sweep.parameter",
            "sweep.parameter: /environment/states/0 is not a number (it is a string): a study \
             varies numbers",
        ),
        (
            json!({"parameter": "/channel/r1/s1/H/r1", "complement": "r2", "values": [0.2, 1.2]}),
            "sweep.values[1]",
            "sweep.values[1]: at /channel/r1/s1/H/r1 = 1.2 (series exact): the complement \"r2\" \
             would become -0.19999999999999996: the row cannot keep its sum",
        ),
        (
            json!({"parameter": "/channel/r1/s1/L/r1", "values": [0.9, 0.8]}),
            "sweep.values[1]",
            "sweep.values[1]: at /channel/r1/s1/L/r1 = 0.8 (series exact): channel.r1.s1.L: \
             probabilities must sum to 1 (within 1e-9), got 0.9",
        ),
        (
            json!({"parameters": [
                {"parameter": "lambda_bar", "from": 0.5, "to": 0.99, "steps": 200},
                {"parameter": "scale.control", "from": 0.0, "to": 2.0, "steps": 200},
            ]}),
            "sweep",
            "sweep: too many points: 40000 points x 1 series = 40000 solves, at most 10000",
        ),
        (
            json!({"parameter": "lambda_bar", "from": 0.5, "to": 0.9, "steps": 0}),
            "sweep.steps",
            "sweep.steps: the range is empty: give at least 1 step",
        ),
        (
            json!({"parameter": "lambda_bar", "values": []}),
            "sweep.values",
            "sweep.values: the list is empty: give at least one value",
        ),
        (
            json!({"parameter": "lambda_bar", "values": [0.9, 1.5]}),
            "sweep.values[1]",
            "sweep.values[1]: at lambda_bar = 1.5 (series exact): stability.lambda_bar: must \
             satisfy 0 < lambda_bar < 1, got 1.5",
        ),
        (
            json!({"parameter": "cost", "values": [1.0]}),
            "sweep.parameter",
            "sweep.parameter: unknown parameter \"cost\": give lambda_bar, interval_s, weight, \
             scale.communication, scale.control, scale.power.<name>, or a JSON Pointer such as \
             /channel/r1/s1/H/r1",
        ),
        (
            json!({"parameter": "lambda_bar", "values": [0.9], "certificates": ["mean_square"]}),
            "sweep.certificates[0]",
            "sweep.certificates[0]: mean_square certifies a policy but cannot be designed under: \
             give theorem1, theorem1_linear or almost_sure (every result reports its MATI anyway)",
        ),
        (
            json!({"values": [0.9]}),
            "sweep.parameter",
            "sweep.parameter: is required (or parameters, for a grid of two)",
        ),
    ];
    for (sweep, field, detail) in cases {
        let (f, d) = problem("/v1/sweep", &with_sweep(sweep.clone())).await;
        assert_eq!((f.as_str(), d.as_str()), (field, detail), "{sweep}");
    }
}

/// The trade-off of the batch reactor over the worked instance's channel: the almost-sure
/// series at 10, 20 and 30 ms and the curve's end are the reference values (mathematics section
/// 9); the curve passes through every almost-sure point; each weighted design minimises its
/// weighted cost among all of them.
#[tokio::test]
async fn the_tradeoff_curve_and_front() {
    let body = example("tradeoff-interval.json");
    let reply = post_json(default_app(), "/v1/tradeoff", &body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    let out = reply.body;
    let series: Vec<&str> = out["series"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(series, ["exact/theorem1_linear", "almost_sure"]);
    let vertices = out["breakpoints"]["vertices"].as_array().unwrap();
    assert_eq!(out["breakpoints"]["status"], "optimal");
    let end = vertices.last().unwrap()["interval_s"].as_f64().unwrap();
    assert!((end - 0.0329387).abs() <= 5e-8, "{end}");
    let on_curve = |t: f64| {
        let w = vertices
            .windows(2)
            .find(|w| t <= w[1]["interval_s"].as_f64().unwrap())
            .unwrap();
        let (ta, tb) = (
            w[0]["interval_s"].as_f64().unwrap(),
            w[1]["interval_s"].as_f64().unwrap(),
        );
        let (ca, cb) = (
            w[0]["cost"].as_f64().unwrap(),
            w[1]["cost"].as_f64().unwrap(),
        );
        ca + (t - ta) / (tb - ta) * (cb - ca)
    };
    for point in out["points"].as_array().unwrap() {
        let t = point["values"][0].as_f64().unwrap();
        let r = &point["results"][1];
        match r["cost"].as_f64() {
            Some(c) => assert!(
                close(c, on_curve(t), 1e-7),
                "T = {t}: {c} vs {}",
                on_curve(t)
            ),
            None => assert!(t > end, "T = {t} infeasible inside the curve"),
        }
        for (t_ref, c_ref) in [(0.01, 1.4048101), (0.02, 1.4719206), (0.03, 1.5694490)] {
            if (t - t_ref).abs() < 1e-12 {
                assert!(
                    (r["cost"].as_f64().unwrap() - c_ref).abs() <= 5e-8,
                    "T = {t}"
                );
            }
        }
        // Theorem 1 for the linear plant never certifies more cheaply than the exact
        // certificate.
        if let (Some(a), Some(b)) = (point["results"][0]["cost"].as_f64(), r["cost"].as_f64()) {
            assert!(b <= a * (1.0 + 1e-9), "T = {t}");
        }
    }
    let pareto = &out["pareto"];
    let pts: Vec<(f64, f64, f64)> = pareto["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["weight"].as_f64().unwrap(),
                p["communication"].as_f64().unwrap(),
                p["control"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(pts.len(), 9);
    for &(w, c, m) in &pts {
        let own = w * c + (1.0 - w) * m;
        for &(_, c2, m2) in &pts {
            assert!(own <= w * c2 + (1.0 - w) * m2 + 1e-9, "weight {w}");
        }
    }
    for pair in pareto["front"].as_array().unwrap().windows(2) {
        let (i, j) = (
            pair[0].as_u64().unwrap() as usize,
            pair[1].as_u64().unwrap() as usize,
        );
        assert!(pts[i].1 < pts[j].1 && pts[i].2 > pts[j].2, "{i} {j}");
    }
}

/// The paper's Fig. 4 over a Markov rate chain: at `P(r1 | r1) = P(r1 | r2) = 0.2` the chain is
/// the i.i.d. law of mathematics section 9, whose certificates are the reference values; Theorem
/// 1 is evaluated at each point's own required level, and the exact certificate is the most
/// generous sufficient one.
#[tokio::test]
async fn the_mati_sweep_sets_every_certificate_beside_the_empirical_mati() {
    let body = example("simulate-mati-sweep-fig4.json");
    let reply = post_json(default_app(), "/v1/simulate/mati/sweep", &body).await;
    assert_eq!(reply.status, 200, "{}", reply.body);
    let points = reply.body["points"].as_array().unwrap();
    assert_eq!(points.len(), 6);
    let first = &points[0]["sufficient_mati_s"];
    for (name, expected) in [
        ("almost_sure", 0.0620023),
        ("first_moment", 0.0512266),
        ("mean_square", 0.0387514),
    ] {
        let got = first[name].as_f64().unwrap();
        assert!((got - expected).abs() <= 5e-8, "{name}: {got}");
    }
    for p in points {
        let level = p["required_lambda_bar"].as_f64().unwrap();
        let t1 = p["sufficient_mati_s"]["theorem1"].as_f64().unwrap();
        assert!(close(t1, mati(level, 17.887, 26.5415), 1e-12));
        let s = &p["sufficient_mati_s"];
        let (a, f, m) = (
            s["almost_sure"].as_f64().unwrap(),
            s["first_moment"].as_f64().unwrap(),
            s["mean_square"].as_f64().unwrap(),
        );
        assert!(t1 <= m && m <= f && f <= a, "{s}");
        assert_eq!(p["search"]["status"], "bracketed");
    }
    // Worse channels, shorter intervals.
    let empirical: Vec<f64> = points
        .iter()
        .map(|p| p["search"]["empirical_mati_s"].as_f64().unwrap())
        .collect();
    assert!(empirical.windows(2).all(|w| w[1] <= w[0]), "{empirical:?}");
}

/// Content negotiation: JSON by default, CSV and SVG when asked for, 406 for anything else, and
/// a 422 on a plot or series the answer does not have.
#[tokio::test]
async fn answers_come_in_the_form_asked_for() {
    let mut body = example("sweep-fading.json");
    body["sweep"]["steps"] = json!(3);
    let csv = post_accept(default_app(), "/v1/sweep", &body, "text/csv").await;
    assert_eq!(csv.status, 200);
    assert_eq!(
        csv.headers["content-type"],
        "text/csv; charset=utf-8; header=present"
    );
    assert_eq!(csv.text.matches("\r\n").count(), 4, "{}", csv.text);
    assert!(
        csv.text
            .starts_with("/channel/r1/s1/H/r1,exact.status,exact.cost,")
    );
    let svg = post_accept(default_app(), "/v1/sweep", &body, "image/svg+xml").await;
    assert_eq!(svg.headers["content-type"], "image/svg+xml");
    assert!(svg.text.starts_with("<svg"));
    let html = post_accept(default_app(), "/v1/sweep", &body, "text/html").await;
    assert_eq!(html.status, 406);
    assert_eq!(
        html.body["detail"],
        "this route answers in application/json, text/csv and image/svg+xml; ask for one of \
         them in Accept"
    );
    let bad = post_accept(default_app(), "/v1/sweep?plot=pie", &body, "image/svg+xml").await;
    assert_eq!(bad.status, 422);
    assert_eq!(bad.body["field"], "plot");
    assert_eq!(
        bad.body["detail"],
        "plot: unknown plot \"pie\"; a sweep draws cost, policy or mati"
    );
    let bad = post_accept(
        default_app(),
        "/v1/sweep?plot=mati&series=sdp",
        &body,
        "image/svg+xml",
    )
    .await;
    assert_eq!(bad.status, 422);
    assert_eq!(
        bad.body["detail"],
        "series: unknown series \"sdp\"; this answer has exact, separation"
    );
    let json = post_accept(default_app(), "/v1/sweep", &body, "*/*").await;
    assert_eq!(json.headers["content-type"], "application/json");
}

/// The other bad studies: a weight out of [0, 1], a grid of three, a Pareto front of no weights,
/// a MATI sweep of too many searches or too much work, and charts or tables an answer does not
/// have.
#[tokio::test]
async fn bad_tradeoffs_and_mati_sweeps_name_their_field() {
    let weight = with_sweep(json!({"parameter": "weight", "values": [0.5, 1.5]}));
    let three = with_sweep(json!({"parameters": [
        {"parameter": "lambda_bar", "values": [0.9]},
        {"parameter": "weight", "values": [0.5]},
        {"parameter": "scale.control", "values": [1.0]},
    ]}));
    let mut pareto = example("tradeoff-interval.json");
    pareto["tradeoff"]["pareto"] = json!({"steps": 0});
    let mut many = example("simulate-mati-sweep-fig4.json");
    many["sweep"] = json!({"parameter": "/channel/r1/s/p/r1", "complement": "r2",
        "from": 0.1, "to": 0.7, "steps": 65});
    let mut work = example("simulate-mati-sweep-fig4.json");
    work["runs"] = json!(100000);
    let cases = [
        (
            "/v1/sweep",
            weight,
            "sweep.values[1]",
            "sweep.values[1]: at weight = 1.5 (series exact): a weight must be in [0, 1], got 1.5",
        ),
        (
            "/v1/sweep",
            three,
            "sweep.parameters",
            "sweep.parameters: a grid has exactly two parameters, got 3; use parameter for one",
        ),
        (
            "/v1/tradeoff",
            pareto,
            "tradeoff.pareto.steps",
            "tradeoff.pareto.steps: must be between 1 and 1000, got 0",
        ),
        (
            "/v1/simulate/mati/sweep",
            many,
            "sweep",
            "sweep: too many points: 65, at most 64 searches per sweep",
        ),
        (
            "/v1/simulate/mati/sweep",
            work,
            "sweep",
            "sweep: probes x runs x steps = 48 x 100000 x 250 exceeds this service's limit of \
             50000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, \
             shorten horizon_s or use fewer runs",
        ),
    ];
    for (path, body, field, detail) in cases {
        let (f, d) = problem(path, &body).await;
        assert_eq!((f.as_str(), d.as_str()), (field, detail), "{path}");
    }
    // A trade-off without a plant has no breakpoints; one without `pareto` no front.
    let mut plain = support::worked_instance();
    plain["tradeoff"] = json!({"against": "lambda_bar", "values": [0.9]});
    for (query, accept, detail) in [
        (
            "?plot=breakpoints",
            "text/csv",
            "plot: this answer has no breakpoints: they need a plant (the almost-sure certificate)",
        ),
        (
            "?plot=pareto",
            "image/svg+xml",
            "plot: this answer has no Pareto front: ask for one with tradeoff.pareto",
        ),
    ] {
        let path = format!("/v1/tradeoff{query}");
        let reply = post_accept(default_app(), &path, &plain, accept).await;
        assert_eq!(reply.status, 422, "{query}");
        assert_eq!(reply.body["field"], "plot");
        assert_eq!(reply.body["detail"], detail);
    }
}

/// A study's deadline holds: the points not solved by `time_limit_ms` end `time_limit` at once,
/// without building their programs. Before, each still ran a solve of at least a millisecond and
/// its answer, so a 2,500-point, four-method sweep took 86.6 s against its 60 s.
#[tokio::test]
async fn a_study_stops_at_its_deadline() {
    let mut body = support::worked_instance();
    body["sweep"] = json!({
        "parameters": [
            {"parameter": "lambda_bar", "from": 0.7, "to": 0.95, "steps": 20},
            {"parameter": "scale.power.H", "from": 0.5, "to": 2.0, "steps": 20}
        ],
        "methods": ["exact", "lp", "sdp", "separation"],
        "time_limit_ms": 200
    });
    let started = std::time::Instant::now();
    let out = sweep(&body).await;
    let wall = started.elapsed();
    let statuses: Vec<&str> = out["points"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["results"].as_array().unwrap())
        .map(|r| r["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses.len(), 1600);
    let cut = statuses.iter().filter(|s| **s == "time_limit").count();
    assert!(
        cut > 0,
        "every point was solved within 200 ms: the test needs more"
    );
    // Planning the 1,600 solves (run before the deadline starts counting down) and answering
    // the cut points take well under a second; solving them did not.
    assert!(
        wall < std::time::Duration::from_millis(200 + 1000),
        "{wall:?} for a 200 ms study ({cut} points cut)"
    );
}
