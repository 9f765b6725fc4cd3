use super::{Distribution, Names};

/// The environment MDP: states, actions, transitions `q(s' | s, a)` and control cost `c_m(s, a)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    states: Names,
    actions: Names,
    /// `q(. | s, a)` at index `s * n_actions + a`.
    transitions: Vec<Distribution>,
    /// `c_m(s, a)` at index `s * n_actions + a`, each finite and `>= 0`.
    cost: Vec<f64>,
}

impl Environment {
    /// Assembles the MDP from validated parts, indexed `s * actions.len() + a`.
    ///
    /// # Panics
    /// When the parts disagree on their dimensions.
    pub fn new(
        states: Names,
        actions: Names,
        transitions: Vec<Distribution>,
        cost: Vec<f64>,
    ) -> Self {
        let pairs = states.len() * actions.len();
        assert_eq!(transitions.len(), pairs, "environment transitions");
        assert!(transitions.iter().all(|d| d.len() == states.len()));
        assert_eq!(cost.len(), pairs, "environment costs");
        Self {
            states,
            actions,
            transitions,
            cost,
        }
    }

    /// The states' names.
    pub fn states(&self) -> &Names {
        &self.states
    }
    /// The actions' names.
    pub fn actions(&self) -> &Names {
        &self.actions
    }
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }
    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.actions.len()
    }
    /// `q(. | s, a)` over the next state.
    pub fn transition(&self, s: usize, a: usize) -> &Distribution {
        &self.transitions[s * self.n_actions() + a]
    }
    /// The states `q(. | s, a)` can lead to, with their probabilities, by state.
    pub fn successors(&self, s: usize, a: usize) -> &[(usize, f64)] {
        self.transition(s, a).support()
    }
    /// The move from `s` under the randomised action `pi` (`pi[a]`): `sum_a pi(a) q(. | s, a)`,
    /// its positive entries by state.
    pub fn mixed_successors(&self, s: usize, pi: &[f64]) -> Vec<(usize, f64)> {
        let mut terms: Vec<(usize, f64)> = pi
            .iter()
            .enumerate()
            .filter(|(_, pa)| **pa > 0.0)
            .flat_map(|(a, pa)| {
                self.successors(s, a)
                    .iter()
                    .map(move |&(s2, q)| (s2, pa * q))
            })
            .collect();
        terms.sort_by_key(|t| t.0);
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(terms.len());
        for (s2, q) in terms {
            match out.last_mut() {
                Some((last, sum)) if *last == s2 => *sum += q,
                _ => out.push((s2, q)),
            }
        }
        out.retain(|(_, q)| *q > 0.0);
        out
    }

    /// Control cost `c_m(s, a)`.
    pub fn cost(&self, s: usize, a: usize) -> f64 {
        self.cost[s * self.n_actions() + a]
    }
}
