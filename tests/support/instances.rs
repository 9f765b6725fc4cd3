//! Random co-design instances for invariant tests.

use sdmc_codesign::api::codesign::CodesignRequest;
use sdmc_codesign::model::{SizeLimits, Spec};
use serde_json::{Map, Value, json};

use super::SplitMix;

pub fn table(names: &[String], probs: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(probs)
            .map(|(n, p)| (n.clone(), json!(p)))
            .collect::<Map<_, _>>(),
    )
}

pub fn names(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{prefix}{i}")).collect()
}

/// A random instance with every probability positive, and a random decentralised policy.
pub fn random_instance(
    rng: &mut SplitMix,
    m: usize,
    ns: usize,
    na: usize,
    np: usize,
) -> (Value, Value) {
    let (r, s, a, p) = (
        names("r", m),
        names("s", ns),
        names("a", na),
        names("p", np),
    );
    let mut channel = Map::new();
    for rn in &r {
        let mut by_state = Map::new();
        for sn in &s {
            let mut by_power = Map::new();
            for pn in &p {
                by_power.insert(pn.clone(), table(&r, &rng.distribution(m, 0.1)));
            }
            by_state.insert(sn.clone(), Value::Object(by_power));
        }
        channel.insert(rn.clone(), Value::Object(by_state));
    }
    let mut transitions = Map::new();
    let mut cost = Map::new();
    for sn in &s {
        let mut by_action = Map::new();
        let mut costs = Map::new();
        for an in &a {
            by_action.insert(an.clone(), table(&s, &rng.distribution(ns, 0.1)));
            costs.insert(an.clone(), json!(rng.uniform()));
        }
        transitions.insert(sn.clone(), Value::Object(by_action));
        cost.insert(sn.clone(), Value::Object(costs));
    }
    let spec = json!({
        "rates": r.iter().map(|n| json!({"name": n, "lambda": 0.2 + rng.uniform(), "cost": rng.uniform()})).collect::<Vec<_>>(),
        "powers": p.iter().map(|n| json!({"name": n, "cost": rng.uniform()})).collect::<Vec<_>>(),
        "environment": {"states": s, "actions": a, "transitions": transitions, "cost": cost},
        "channel": channel,
    });
    let control: Map<_, _> = s
        .iter()
        .map(|sn| (sn.clone(), table(&a, &rng.distribution(na, 0.0))))
        .collect();
    let power_by_state: Map<_, _> = r
        .iter()
        .map(|rn| {
            let by_state: Map<_, _> = s
                .iter()
                .map(|sn| (sn.clone(), table(&p, &rng.distribution(np, 0.0))))
                .collect();
            (rn.clone(), Value::Object(by_state))
        })
        .collect();
    (
        spec,
        json!({"control": control, "power_by_state": power_by_state}),
    )
}

/// The instance of a co-design request body (its `model`, `method` and `options` aside).
pub fn parse(spec: &Value) -> Spec {
    let dto: CodesignRequest = serde_json::from_value(spec.clone()).unwrap();
    dto.to_spec(&SizeLimits::default()).unwrap()
}
