use super::{Distribution, Spec};

/// How a decentralised policy picks the power.
#[derive(Debug, Clone, PartialEq)]
pub enum PowerRule {
    /// `P(p | r)`: one distribution over powers per rate (the paper's eq. power-policy).
    ByRate(Vec<Distribution>),
    /// `P(p | r, s)`: one distribution over powers per (rate, state), index `r * S + s`.
    ByRateAndState(Vec<Distribution>),
}

/// A stationary randomised policy `P(a, p | r, s)` over environment actions and powers, given the
/// current rate and environment state. Every form a client may send (joint or decentralised) is
/// turned into this one.
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    n_states: usize,
    n_actions: usize,
    n_powers: usize,
    /// `P(a, p | r, s)` at `((r * S + s) * A + a) * P + p`.
    probs: Vec<f64>,
}

impl Policy {
    /// A joint policy: `rows[r * S + s]` is the distribution over `a * P + p`.
    ///
    /// # Panics
    /// When the rows do not match the spec's dimensions.
    pub fn joint(spec: &Spec, rows: Vec<Distribution>) -> Self {
        let (m, s, a, p) = spec.dims();
        assert_eq!(rows.len(), m * s, "joint policy rows");
        assert!(
            rows.iter().all(|d| d.len() == a * p),
            "joint policy row length"
        );
        let probs = rows.iter().flat_map(Distribution::to_dense).collect();
        Self {
            n_states: s,
            n_actions: a,
            n_powers: p,
            probs,
        }
    }

    /// A decentralised policy: the control policy `control[s]` over actions, independent of the
    /// rate, and a power rule; `P(a, p | r, s) = P(a | s) P(p | r[, s])`.
    ///
    /// # Panics
    /// When the parts do not match the spec's dimensions.
    pub fn decentralised(spec: &Spec, control: &[Distribution], power: &PowerRule) -> Self {
        let (m, ns, na, np) = spec.dims();
        assert_eq!(control.len(), ns, "control policy rows");
        let mut probs = Vec::with_capacity(m * ns * na * np);
        for r in 0..m {
            for s in 0..ns {
                let power_row = match power {
                    PowerRule::ByRate(rows) => rows[r].to_dense(),
                    PowerRule::ByRateAndState(rows) => rows[r * ns + s].to_dense(),
                };
                assert_eq!(power_row.len(), np, "power policy row length");
                for pa in control[s].to_dense() {
                    probs.extend(power_row.iter().map(|pp| pa * pp));
                }
            }
        }
        Self {
            n_states: ns,
            n_actions: na,
            n_powers: np,
            probs,
        }
    }

    /// `P(a, p | r, s)`.
    pub fn prob(&self, r: usize, s: usize, a: usize, p: usize) -> f64 {
        self.probs[((r * self.n_states + s) * self.n_actions + a) * self.n_powers + p]
    }

    /// `P(a, p | r, s)` for every `(a, p)`, at index `a * P + p`.
    pub fn row(&self, r: usize, s: usize) -> &[f64] {
        let width = self.n_actions * self.n_powers;
        let start = (r * self.n_states + s) * width;
        &self.probs[start..start + width]
    }
}
