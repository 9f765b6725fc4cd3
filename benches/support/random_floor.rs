//! Random floors of the shape mathematics section 13 measures: loops sharing an environment of
//! `states` states and `actions` actions, each loop with `rates` rates and `powers` powers,
//! every plant the scalar `x' = x + u`, `u = -2 xhat` (so `L_b = 1` and a loop's interval is the
//! log-contraction it needs). Entries are uniform and rows normalised, from a seeded generator,
//! so that the bench, the tests and the SCIP script see the same instances.

use serde_json::{Map, Value, json};

/// The sizes of a random floor.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    pub loops: usize,
    pub states: usize,
    pub actions: usize,
    pub rates: usize,
    pub powers: usize,
}

/// The 8-loop shape of mathematics section 13 (1,314 occupation variables).
pub const EIGHT_LOOPS: Shape = Shape {
    loops: 8,
    states: 6,
    actions: 3,
    rates: 3,
    powers: 3,
};

/// splitmix64: small, seeded, the same everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A row of `n` uniform entries, normalised.
    fn row(&mut self, names: &[String]) -> Value {
        let raw: Vec<f64> = (0..names.len()).map(|_| self.next() + 1e-3).collect();
        let sum: f64 = raw.iter().sum();
        let mut map = Map::new();
        for (name, v) in names.iter().zip(raw) {
            map.insert(name.clone(), json!(v / sum));
        }
        Value::Object(map)
    }
}

fn names(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{prefix}{k}")).collect()
}

/// The floor of `shape` drawn from `seed`, as a `/v1/floor/codesign` body. Each loop needs the
/// fraction `need` (in `[0, 1)`) of the log-contraction its fastest rate alone would give.
pub fn random_floor(shape: Shape, seed: u64, need: f64) -> Value {
    let mut rng = Rng(seed);
    let (states, actions) = (names("s", shape.states), names("a", shape.actions));
    let mut transitions = Map::new();
    let mut cost = Map::new();
    for s in &states {
        let mut by_action = Map::new();
        let mut cost_row = Map::new();
        for a in &actions {
            by_action.insert(a.clone(), rng.row(&states));
            cost_row.insert(a.clone(), json!(rng.next()));
        }
        transitions.insert(s.clone(), Value::Object(by_action));
        cost.insert(s.clone(), Value::Object(cost_row));
    }
    let (rates, powers) = (names("r", shape.rates), names("p", shape.powers));
    let loops: Vec<Value> = (1..=shape.loops)
        .map(|i| {
            // lambda falls from 1 at the slowest rate.
            let mut lambdas = vec![1.0];
            for _ in 1..shape.rates {
                let last: f64 = *lambdas.last().expect("one rate");
                lambdas.push(last * (0.4 + 0.5 * rng.next()));
            }
            let rate_list: Vec<Value> = rates
                .iter()
                .zip(&lambdas)
                .map(|(r, l)| json!({"name": r, "lambda": l}))
                .collect();
            let mut channel = Map::new();
            let mut comm = Map::new();
            for r in &rates {
                let (mut by_state, mut comm_state) = (Map::new(), Map::new());
                for s in &states {
                    let (mut by_power, mut comm_power) = (Map::new(), Map::new());
                    for p in &powers {
                        by_power.insert(p.clone(), rng.row(&rates));
                        comm_power.insert(p.clone(), json!(rng.next()));
                    }
                    by_state.insert(s.clone(), Value::Object(by_power));
                    comm_state.insert(s.clone(), Value::Object(comm_power));
                }
                channel.insert(r.clone(), Value::Object(by_state));
                comm.insert(r.clone(), Value::Object(comm_state));
            }
            let fastest = -lambdas.last().expect("one rate").ln();
            json!({
                "name": format!("loop{i}"),
                "rates": rate_list,
                "powers": powers.iter().map(|p| json!({"name": p})).collect::<Vec<_>>(),
                "channel": channel,
                "comm_cost": comm,
                "plant": {"A": [[1.0]], "B": [[1.0]], "K": [[-2.0]]},
                "stability": {"certificate": "almost_sure", "interval_s": need * fastest * rng.next()},
            })
        })
        .collect();
    json!({
        "environment": {
            "states": states,
            "actions": actions,
            "transitions": transitions,
            "cost": cost,
        },
        "loops": loops,
    })
}
