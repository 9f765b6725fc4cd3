//! A floor: loops that share one environment MDP, each with its own radio, channel, plant and
//! interval (mathematics section 13).

use crate::model::{Environment, Spec};

/// One control loop of a floor.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorLoop {
    /// Its name, unique on the floor.
    pub name: String,
    /// Its rates, powers, channel and communication costs, on the floor's environment.
    pub spec: Spec,
    /// The weight of its communication cost in the floor's objective, `> 0`.
    pub weight: f64,
    /// `L_b`, the growth rate of its quantizer's box, per second.
    pub growth_rate: f64,
    /// The interval its almost-sure certificate must cover, seconds (`>= 0`).
    pub interval_s: f64,
    /// The rate it starts in.
    pub initial_rate: usize,
}

impl FloorLoop {
    /// `ln(1 / lambda_r)` of each rate: what a transmission at it takes off the box's log.
    pub fn log_contraction(&self) -> Vec<f64> {
        self.spec.lambdas().iter().map(|l| -l.ln()).collect()
    }
}

/// The loops of one floor and the state its environment starts in. Every loop's spec holds the
/// same environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// The loops, at least one.
    pub loops: Vec<FloorLoop>,
    /// The environment's initial state.
    pub initial_state: usize,
    /// The loop whose interval is maximised (its `interval_s` ignored): the design is the
    /// cheapest at the largest interval it can be certified at while every other loop keeps
    /// its own.
    pub maximized: Option<usize>,
}

impl Floor {
    /// The shared environment.
    pub fn environment(&self) -> &Environment {
        self.loops[0].spec.environment()
    }

    /// Occupation variables of the program without its decentralisation rows: `Y(s, a)` and
    /// every loop's `Z_i(r, s, a, p)`.
    pub fn n_vars(&self) -> usize {
        let env = self.environment();
        let pairs = env.n_states() * env.n_actions();
        pairs
            + self
                .loops
                .iter()
                .map(|l| l.spec.n_rates() * pairs * l.spec.n_powers())
                .sum::<usize>()
    }
}
