//! Monte Carlo validation (mathematics section 7): determinism, tracking, containment, agreement with the
//! evaluation engine, and the paper's batch-reactor claims.

mod support;

use std::time::Duration;

use sdmc_codesign::control::Control;
use sdmc_codesign::http::dto::simulate::{SimulateMatiRequest, SimulateRequest, SimulateResponse};
use sdmc_codesign::model::SizeLimits;
use sdmc_codesign::sim::SimLimits;
use sdmc_codesign::sim::{SearchStatus, SimReport};
use serde_json::{Value, json};

fn batch_reactor(interval_s: f64, horizon_s: f64, runs: usize, bits: [u32; 2]) -> Value {
    json!({
        "plant": {
            "A": [[1.38, -0.2077, 6.715, -5.676], [-0.5814, -4.29, 0, 0.675], [1.067, 4.273, -6.654, 5.893], [0.048, 4.273, 1.343, -2.104]],
            "B": [[0, 0], [5.679, 0], [1.136, -3.146], [1.136, 0]],
            "K": [[0.6961, 0.8133, 0.5639, -1.8492], [2.6908, 1.1764, -1.2762, 0.9968]]
        },
        "interval_s": interval_s, "horizon_s": horizon_s, "runs": runs, "samples": 11,
        "rates": [{"name": "r1", "lambda": 1.0, "bits": bits[0]}, {"name": "r2", "lambda": 0.5, "bits": bits[1]}],
        "rate_law": {"iid": {"r1": 0.2, "r2": 0.8}}
    })
}

fn run(body: &Value) -> (SimReport, f64) {
    let req: SimulateRequest = serde_json::from_value(body.clone()).unwrap();
    let sim = req
        .to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED)
        .unwrap();
    let control = Control::with_time_limit(Duration::from_secs(600));
    let (_, report) = sim.run(req.interval_s, &control).unwrap();
    assert!(report.contained, "the quantizer box lost the state");
    (report, sim.l())
}

#[test]
fn same_seed_same_output_whatever_the_threads() {
    // 61 runs: batches of 8 and a partial one, spread differently over 1, 3 and all threads.
    let body = batch_reactor(0.01, 2.0, 61, [0, 2]);
    let (many, _) = run(&body);
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (other, _) = pool.install(|| run(&body));
        assert_eq!(many, other, "{threads} threads");
    }
    let mut other = body.clone();
    other["seed"] = json!(1);
    assert_ne!(run(&other).0.envelope, many.envelope);
}

#[test]
fn many_bits_track_the_nominal_closed_loop() {
    let body = batch_reactor(0.001, 2.0, 4, [20, 20]);
    let (report, _) = run(&body);
    // Nominal: x' = (A + BK) x from x0 = ones.
    let req: SimulateRequest = serde_json::from_value(body).unwrap();
    let a = nalgebra::DMatrix::from_fn(4, 4, |i, j| req.plant.a[i][j]);
    let b = nalgebra::DMatrix::from_fn(4, 2, |i, j| req.plant.b[i][j]);
    let k = nalgebra::DMatrix::from_fn(2, 4, |i, j| req.plant.k[i][j]);
    let closed = &a + &b * &k;
    for (sample, t) in (0..11).map(|s| (s, s as f64 * 0.2)) {
        let x = (&closed * t).exp() * nalgebra::DVector::from_element(4, 1.0);
        for i in 0..4 {
            let hi = report.envelope.component_max[i][sample];
            let lo = report.envelope.component_min[i][sample];
            assert!(
                (hi - x[i]).abs() < 1e-4 && (lo - x[i]).abs() < 1e-4,
                "t={t} i={i}: {lo}..{hi} vs {}",
                x[i]
            );
        }
    }
}

#[test]
fn a_long_horizon_at_1_ms_stays_finite() {
    let (report, _) = run(&batch_reactor(0.001, 10.0, 8, [0, 2]));
    assert_eq!(report.diverged_runs, 0);
    assert!(report.envelope.max.iter().all(|v| v.is_finite()));
    assert!(
        report
            .final_norms
            .iter()
            .all(|v| v.is_finite() && *v < 1e-3)
    );
}

#[test]
fn batch_reactor_converges_at_10_ms() {
    // The paper's Fig. 3: T = 0.01 s, i.i.d. rates with P(r1) = 0.2, bits (0, 2).
    let (report, l) = run(&batch_reactor(0.01, 10.0, 1000, [0, 2]));
    assert_eq!(report.runs, 1000);
    assert_eq!(report.diverged_runs, 0);
    assert!(
        report.final_norms.last().unwrap() < &1e-3,
        "{:?}",
        report.final_norms.last()
    );
    assert!((l - 17.887).abs() < 1e-9, "L is ||A||_inf");
    let r1 = report.rate_frequency[0];
    assert!((r1.mean - 0.2).abs() < 4.0 * r1.standard_error, "{r1:?}");
}

#[test]
fn empirical_mati_is_4_to_8_times_the_sufficient_bound() {
    let body = batch_reactor(0.01, 5.0, 100, [0, 2]);
    let search = support::empirical_mati(body, (0.01, 0.2), 0.0, 10);
    assert_eq!(search.status, SearchStatus::Bracketed);
    let empirical = search.stable.unwrap();
    let ratio = empirical / 0.00985085;
    assert!(
        (4.0..=8.0).contains(&ratio),
        "empirical {empirical} s, ratio {ratio}"
    );
    assert!(
        search.unstable.unwrap() > 0.05 && empirical < 0.07,
        "mathematics section 7: instability between 0.05 and 0.07 s"
    );
}

#[test]
fn the_optimal_policy_behaves_as_predicted() {
    let mut body = support::under_worked_optimal_policy(batch_reactor(0.01, 50.0, 200, [0, 2]));
    body["seed"] = json!(3);
    let control = Control::with_time_limit(Duration::from_secs(10));
    let req: SimulateRequest = serde_json::from_value(body).unwrap();
    let sim = req
        .to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED)
        .unwrap();
    assert_eq!(sim.runs(), 200);
    let (setup, report) = sim.run(0.01, &control).unwrap();
    let http = SimulateResponse::new(&sim, &setup, &report);
    let predicted = http.predicted.unwrap();
    let se = &http.empirical.standard_error;
    for (name, p) in &predicted.rate_frequency {
        let e = http.empirical.rate_frequency[name];
        assert!(
            (e - p).abs() < 4.0 * se.rate_frequency[name],
            "rate {name}: {e} vs {p}"
        );
    }
    for (name, p) in &predicted.state_frequency {
        let e = http.empirical.state_frequency.as_ref().unwrap()[name];
        assert!(
            (e - p).abs() < 4.0 * se.state_frequency.as_ref().unwrap()[name],
            "state {name}: {e} vs {p}"
        );
    }
    let cost = http.empirical.average_cost.unwrap();
    assert!(
        (cost - predicted.average_cost).abs() < 4.0 * se.average_cost.unwrap(),
        "{cost} vs {}",
        predicted.average_cost
    );
    assert!((predicted.average_cost - 1.5023279).abs() < 1e-5);
}

/// The loop is linear and the quantizer scale-invariant, so a start `2^-1000` times smaller gives
/// exactly `2^-1000` times the envelope: the simulation keeps its arithmetic away from subnormal
/// numbers (some 30 times slower, and imprecise) and from the box's floor against underflow,
/// which otherwise held a tiny state near 1e-308 where it should have kept converging.
#[test]
fn a_tiny_start_scales_exactly() {
    let scale = 2f64.powi(-1000);
    let reference = batch_reactor(0.01, 20.0, 4, [0, 2]);
    let mut tiny = reference.clone();
    tiny["x0"] = json!([scale, scale, scale, scale]);
    let ((big, _), (small, _)) = (run(&reference), run(&tiny));
    assert_eq!(big.diverged_runs, small.diverged_runs);
    let (expected, actual) = (&big.envelope.max, &small.envelope.max);
    let mut compared = 0;
    for (e, a) in expected.iter().zip(actual) {
        let e = e * scale;
        assert!(
            (a - e).abs() <= 1e-12 * e.abs() + 2f64.powi(-1073),
            "{a:e} vs {e:e}"
        );
        compared += usize::from(e > f64::MIN_POSITIVE);
    }
    assert!(compared > 3, "{compared} samples in the normal range");
    assert!(
        expected.last().unwrap() * scale < f64::MIN_POSITIVE,
        "the run decays that far"
    );
}

/// Runs are capped by themselves: memory grows with them, not with steps.
#[test]
fn runs_are_capped() {
    let mut body = batch_reactor(0.01, 0.01, 50_000_000, [0, 2]);
    body["samples"] = json!(2);
    let req: SimulateRequest = serde_json::from_value(body).unwrap();
    let limits = sdmc_codesign::config::Settings::default().sim_limits();
    let err = req
        .to_simulation(&SizeLimits::default(), limits)
        .unwrap_err();
    assert_eq!(err.field, "runs");
    assert_eq!(
        err.message,
        "50000000 exceeds this service's limit of 1000000 runs (SDMC_MAX_RUNS)"
    );
}

/// The step cap bounds a request's whole work: a MATI search counts every probe, and a larger
/// plant's transmissions count by their cost (`(n/4)^2`).
#[test]
fn the_step_cap_counts_probes_and_plant_size() {
    let limits = SimLimits {
        max_steps: 1_000_000,
        max_runs: usize::MAX,
        steps_setting: "SDMC_MAX_SIM_STEPS",
    };
    // 100 runs x 500 steps = 50,000 a probe; 12 probes fit, 40 do not.
    let mut body = batch_reactor(0.01, 5.0, 100, [0, 2]);
    body.as_object_mut().unwrap().remove("interval_s");
    body["lo_s"] = json!(0.01);
    body["hi_s"] = json!(0.2);
    let req: SimulateMatiRequest = serde_json::from_value(body).unwrap();
    let sim = req.to_simulation(&SizeLimits::default(), limits).unwrap();
    let control = Control::with_time_limit(Duration::from_secs(600));
    let err = sim
        .empirical_mati((0.01, 0.2), None, Some(40), &control)
        .unwrap_err();
    assert_eq!(err.field, "lo_s");
    assert_eq!(
        err.message,
        "probes x runs x steps = 40 x 100 x 500 exceeds this service's limit of 1000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs"
    );
    // A 16-dimensional plant: each transmission costs 16 of a 4-dimensional one.
    let eye = |n: usize, v: f64| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { v } else { 0.0 }).collect())
            .collect()
    };
    let mut big = batch_reactor(0.01, 5.0, 200, [0, 2]);
    big["plant"] = json!({"A": eye(16, 0.5), "B": eye(16, 1.0), "K": eye(16, -2.0)});
    let req: SimulateRequest = serde_json::from_value(big).unwrap();
    let sim = req.to_simulation(&SizeLimits::default(), limits).unwrap();
    let err = sim.run(0.01, &control).unwrap_err();
    assert_eq!(
        err.message,
        "runs x steps = 200 x 500, times 16 for a state of dimension 16 exceeds this service's limit of 1000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs"
    );
}
