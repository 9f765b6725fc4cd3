//! Invariants of the policy evaluation engine on random instances, checked against independent
//! computations (power iteration, direct sums).

mod support;

use sdmc_codesign::analysis::{evaluate, rate_state_chain};
use sdmc_codesign::api::policy::PolicyDto;
use serde_json::{Map, Value, json};
use support::SplitMix;
use support::instances::{parse, random_instance};

/// The same policy written in the joint form.
fn as_joint(spec: &Value, policy: &Value) -> Value {
    let mut joint = Map::new();
    for rn in spec["rates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
    {
        let mut by_state = Map::new();
        for (sn, control) in policy["control"].as_object().unwrap() {
            let mut by_action = Map::new();
            for (an, pa) in control.as_object().unwrap() {
                let powers = policy["power_by_state"][rn][sn].as_object().unwrap();
                let row: Map<_, _> = powers
                    .iter()
                    .map(|(pn, pp)| {
                        (
                            pn.clone(),
                            json!(pa.as_f64().unwrap() * pp.as_f64().unwrap()),
                        )
                    })
                    .collect();
                by_action.insert(an.clone(), Value::Object(row));
            }
            by_state.insert(sn.clone(), Value::Object(by_action));
        }
        joint.insert(rn.to_string(), Value::Object(by_state));
    }
    json!({"joint": joint})
}

#[test]
fn evaluation_agrees_with_independent_computations() {
    let mut rng = SplitMix(7);
    for trial in 0..60 {
        let dims = [(2, 2, 2, 2), (3, 2, 3, 2), (4, 3, 2, 3), (2, 5, 1, 4)][trial % 4];
        let (spec_json, policy_json) = random_instance(&mut rng, dims.0, dims.1, dims.2, dims.3);
        let spec = parse(&spec_json);
        let policy: PolicyDto = serde_json::from_value(policy_json.clone()).unwrap();
        let policy = policy.to_policy(&spec).unwrap();
        let eval = evaluate(&spec, &policy, (0, 0)).unwrap();

        // Stationary distribution: a fixed point of the chain, as power iteration finds it.
        let t = rate_state_chain(&spec, &policy).to_dense();
        let n = t.nrows();
        let mut pi = nalgebra::DVector::from_element(n, 1.0 / n as f64);
        for _ in 0..5000 {
            pi = t.transpose() * pi;
        }
        for i in 0..n {
            assert!((pi[i] - eval.stationary[i]).abs() < 1e-12, "trial {trial}");
        }

        // Costs and Pbar by direct sums over (r, s, a, p).
        let (m, ns, na, np) = dims;
        let (mut comm, mut ctrl) = (0.0, 0.0);
        let mut flow = vec![vec![0.0; m]; m];
        let mut mass = vec![0.0; m];
        for r in 0..m {
            for s in 0..ns {
                for a in 0..na {
                    for p in 0..np {
                        let w = eval.stationary[r * ns + s] * policy.prob(r, s, a, p);
                        comm += w * spec.comm_cost(r, s, p);
                        ctrl += w * spec.control_cost(s, a);
                        mass[r] += w;
                        for (to, pr) in spec.channel().next_rate(r, s, p).iter().enumerate() {
                            flow[r][to] += w * pr;
                        }
                    }
                }
            }
        }
        assert!((comm - eval.communication_cost).abs() < 1e-12);
        assert!((ctrl - eval.control_cost).abs() < 1e-12);
        let lambdas = spec.lambdas();
        let mut worst_row: f64 = 0.0;
        let mut worst_col: f64 = 0.0;
        for i in 0..m {
            let into: f64 = (0..m).map(|j| flow[j][i] / mass[j]).sum();
            worst_row = worst_row.max(lambdas[i] * lambdas[i] * into);
            let row = eval.pbar.row(i).unwrap();
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let out: f64 = (0..m)
                .map(|k| lambdas[k] * lambdas[k] * flow[i][k] / mass[i])
                .sum();
            worst_col = worst_col.max(out);
        }
        assert!((worst_row.sqrt() - eval.required_lambda_bar).abs() < 1e-12);
        assert!(((m as f64 * worst_col).sqrt() - eval.required_lambda_bar_one_norm).abs() < 1e-12);
        // Theorem 1 is never harder to meet than Theorem 4 (||A||_inf <= M ||A||_1).
        assert!(eval.required_lambda_bar <= eval.required_lambda_bar_one_norm + 1e-12);

        // The joint form of the same policy evaluates identically.
        let joint: PolicyDto = serde_json::from_value(as_joint(&spec_json, &policy_json)).unwrap();
        let joint_eval = evaluate(&spec, &joint.to_policy(&spec).unwrap(), (0, 0)).unwrap();
        assert!((joint_eval.required_lambda_bar - eval.required_lambda_bar).abs() < 1e-12);
        assert!((joint_eval.communication_cost - eval.communication_cost).abs() < 1e-12);
    }
}
