//! Monte Carlo validation (mathematics section 7): determinism, tracking, containment, agreement with the
//! evaluation engine, and the paper's batch-reactor claims.

mod support;

use std::time::Duration;

use sdmc_codesign::api::simulate::{SimulateMatiRequest, SimulateRequest, SimulateResponse};
use sdmc_codesign::control::Control;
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

/// The step cap bounds a request's whole work: a MATI search counts every probe, a larger
/// plant's transmissions count by their cost (`(n/4)^2`), and runs count in groups of 8 (the
/// kernel's lockstep lanes: a lone run takes as long as 8).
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
        "probes x runs x steps = 40 x 100 (counted as 104: runs go 8 at a time) x 500 exceeds this service's limit of 1000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs"
    );
    // One run of 200,000 transmissions costs what 8 do: 1,600,000, over the cap (it was let
    // through as 200,000, and a lone run at the cap took 8 times the time the cap allows).
    let refusal = |body: Value| {
        let req: SimulateRequest = serde_json::from_value(body).unwrap();
        let sim = req.to_simulation(&SizeLimits::default(), limits).unwrap();
        sim.run(0.01, &control).unwrap_err().message
    };
    assert_eq!(
        refusal(batch_reactor(0.01, 2000.0, 1, [0, 2])),
        "runs x steps = 1 (counted as 8: runs go 8 at a time) x 200000 exceeds this service's limit of 1000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs"
    );
    // A 16-dimensional plant: each transmission costs 16 of a 4-dimensional one.
    let eye = |n: usize, v: f64| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { v } else { 0.0 }).collect())
            .collect()
    };
    let mut big = batch_reactor(0.01, 5.0, 200, [0, 2]);
    big["plant"] = json!({"A": eye(16, 0.5), "B": eye(16, 1.0), "K": eye(16, -2.0)});
    assert_eq!(
        refusal(big),
        "runs x steps = 200 x 500, times 16 for a state of dimension 16 exceeds this service's limit of 1000000 simulated transmissions (SDMC_MAX_SIM_STEPS); lengthen the interval, shorten horizon_s or use fewer runs"
    );
}

/// A 2 x 2 unstable plant whose box shrinks faster than its state decays (i.i.d. rates with bits
/// (0, 2, 2) at half the almost-sure MATI): computed as `x` and `xhat` apart, the error between
/// them was lost to round-off and 180 of 200 converging runs were called diverged. In the error's
/// own coordinates every run converges and the box holds the state throughout.
fn shrinking_box(interval_s: f64, horizon_s: f64, runs: usize) -> Value {
    json!({
        "plant": {
            "A": [[2.4084, 0.4826], [1.3311, 1.1105]],
            "B": [[-1.2145], [0.5903]],
            "K": [[9.0982, 5.5406]]
        },
        "interval_s": interval_s, "horizon_s": horizon_s, "runs": runs, "seed": 12345,
        "samples": 11,
        "rates": [
            {"name": "r0", "lambda": 1.0, "bits": 0},
            {"name": "r2", "lambda": 0.25, "bits": 2},
            {"name": "r2b", "lambda": 0.25, "bits": 2}
        ],
        "rate_law": {"iid": {"r0": 0.2649, "r2": 0.2374, "r2b": 0.4977}}
    })
}

#[test]
fn a_box_that_shrinks_faster_than_the_state_decays_loses_no_run() {
    let body = shrinking_box(0.17625, 352.6, 200);
    let (report, l) = run(&body);
    let req: SimulateRequest = serde_json::from_value(body).unwrap();
    let sim = req
        .to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED)
        .unwrap();
    let setup = sim.at("interval_s", 0.17625).unwrap();
    // T_as = (0.2374 + 0.4977) ln 4 / ||A||_inf: the interval is half of it.
    let t_as = (0.2374 + 0.4977) * 4f64.ln() / l;
    assert!((0.17625 / t_as - 0.5).abs() < 1e-3, "T_as = {t_as}");
    assert_eq!(report.diverged_runs, 0);
    assert!(report.contained);
    assert_eq!(report.final_norms.len(), 200);
    assert!(
        report.final_norms.iter().all(|v| *v < 2e-8),
        "largest final norm {}",
        report.final_norms.last().unwrap()
    );
    // The box's exponent per transmission: -0.5091 measured and predicted alike.
    assert!(
        (report.box_exponent.mean + 0.5091).abs() < 0.01,
        "{:?}",
        report.box_exponent
    );
    assert!(
        (sim.predicted_box_exponent(&setup).unwrap() + 0.5091).abs() < 1e-3,
        "{:?}",
        sim.predicted_box_exponent(&setup)
    );
}

/// The loop written out plainly in the coordinates `(x, e)`, `e = x - xhat`, with the rates of
/// run `run` drawn as the service draws them: whether it diverges (`||x||_inf` past `factor`
/// times its start) and its final `||x||_inf`.
fn error_coordinates_reference(
    a: &nalgebra::DMatrix<f64>,
    bk: &nalgebra::DMatrix<f64>,
    (interval_s, steps): (f64, usize),
    (bits, probs): (&[u32], &[f64]),
    (seed, run): (u64, u64),
) -> (bool, f64) {
    use nalgebra::{DMatrix, DVector};
    let n = a.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(&(a + bk));
    m.view_mut((0, n), (n, n)).copy_from(&(-bk));
    m.view_mut((n, n), (n, n)).copy_from(a);
    let phi = (m * interval_s).exp();
    let growth = (a.row_iter().map(|r| r.abs().sum()).fold(0.0, f64::max) * interval_s).exp();
    let mut z = DVector::from_element(2 * n, 1.0);
    z.rows_mut(n, n).fill(1.0); // x0 = 1, xhat0 = 0
    let (mut xi, threshold) = (1.0_f64, 1e6);
    let mut rng = sdmc_codesign::sim::Xoshiro::for_run(seed, run);
    let mut rate = 0;
    for _ in 0..steps {
        let cells = f64::from(1u32 << bits[rate]);
        for j in n..2 * n {
            let cell = ((z[j] + xi) / (2.0 * xi / cells))
                .floor()
                .clamp(0.0, cells - 1.0);
            z[j] = z[j] + xi - (cell + 0.5) * (2.0 * xi / cells);
        }
        xi /= cells;
        rate = rng.pick(probs);
        z = &phi * z;
        xi *= growth;
        if z.amax().max(xi) < 1e-250 {
            return (false, 0.0); // converged, before the reference would meet subnormals
        }
        if z.rows(0, n).amax() > threshold {
            return (true, f64::INFINITY);
        }
    }
    (false, z.rows(0, n).amax())
}

/// Random stable loops at 0.2 to 0.9 of their almost-sure MATI, where every run converges
/// almost surely: no run is called diverged, and an independent simulation in error
/// coordinates, with the same rate draws, agrees run by run.
#[test]
fn below_the_almost_sure_mati_no_run_is_called_diverged() {
    use nalgebra::DMatrix;
    let mut rng = support::SplitMix(2027);
    let trials = 24;
    for trial in 0..trials {
        // Even trials: the plant of the test above, each entry moved by up to 10%. Odd ones:
        // A + BK = F, stable and slow; A = F - BK, unstable or not.
        let (a, b, k) = if trial % 2 == 0 {
            let mut moved = |v: f64| v * (0.9 + 0.2 * rng.uniform());
            let a = DMatrix::from_row_slice(
                2,
                2,
                &[moved(2.4084), moved(0.4826), moved(1.3311), moved(1.1105)],
            );
            let b = DMatrix::from_row_slice(2, 1, &[moved(-1.2145), moved(0.5903)]);
            let k = DMatrix::from_row_slice(1, 2, &[moved(9.0982), moved(5.5406)]);
            (a, b, k)
        } else {
            let f = DMatrix::from_row_slice(
                2,
                2,
                &[
                    -0.05 - rng.uniform(),
                    2.0 * rng.uniform() - 1.0,
                    0.0,
                    -0.05 - rng.uniform(),
                ],
            );
            let b =
                DMatrix::from_row_slice(2, 1, &[rng.uniform() + 0.5, 2.0 * rng.uniform() - 1.0]);
            let k =
                DMatrix::from_row_slice(1, 2, &[12.0 * rng.uniform() - 6.0, 8.0 * rng.uniform()]);
            (&f - &b * &k, b, k)
        };
        if !(&a + &b * &k)
            .complex_eigenvalues()
            .iter()
            .all(|l| l.re < 0.0)
        {
            continue; // a moved gain that no longer stabilises
        }
        let bits = [0u32, 1, 3];
        let probs = [0.3, 0.3, 0.4];
        let l_inf = a.row_iter().map(|r| r.abs().sum()).fold(0.0, f64::max);
        let t_as = (0.3 * 2f64.ln() + 0.4 * 8f64.ln()) / l_inf;
        let fraction = 0.2 + 0.7 * (trial as f64 / (trials - 1) as f64);
        let interval_s = fraction * t_as;
        let steps = 2000;
        let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            m.row_iter().map(|r| r.iter().copied().collect()).collect()
        };
        let body = json!({
            "plant": {"A": rows(&a), "B": rows(&b), "K": rows(&k)},
            "interval_s": interval_s, "horizon_s": interval_s * steps as f64, "runs": 16,
            "seed": 7, "samples": 2, "x0": [1.0, 1.0],
            "rates": [
                {"name": "r0", "lambda": 1.0, "bits": 0},
                {"name": "r1", "lambda": 0.5, "bits": 1},
                {"name": "r3", "lambda": 0.125, "bits": 3}
            ],
            "rate_law": {"iid": {"r0": 0.3, "r1": 0.3, "r3": 0.4}}
        });
        let req: SimulateRequest = serde_json::from_value(body).unwrap();
        let Ok(sim) = req.to_simulation(&SizeLimits::default(), SimLimits::UNLIMITED) else {
            continue; // a closed loop too fast to discretise at this interval
        };
        let control = Control::with_time_limit(Duration::from_secs(600));
        let (_, report) = sim.run(interval_s, &control).unwrap();
        let bk = &b * &k;
        let reference: Vec<(bool, f64)> = (0..16)
            .map(|i| {
                error_coordinates_reference(&a, &bk, (interval_s, steps), (&bits, &probs), (7, i))
            })
            .collect();
        let reference_diverged = reference.iter().filter(|r| r.0).count();
        assert_eq!(
            report.diverged_runs, reference_diverged,
            "trial {trial} at {fraction:.2} T_as: the service and the reference disagree"
        );
        assert_eq!(
            report.diverged_runs, 0,
            "trial {trial} at {fraction:.2} T_as"
        );
        assert!(report.contained, "trial {trial}");
    }
}
