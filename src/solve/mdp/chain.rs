//! The joint model's occupation LP read as an average-cost MDP: states `y = r * S + s`, choices
//! `u = a * P + p`, variable `y * (A P) + u` (the joint index), and a deterministic policy's
//! evaluation by one sparse LU (mathematics section 12).

use crate::linalg::{Sparse, SparseLu, fill_reducing_order, stationary_system};
use crate::model::Spec;

/// The transitions of every (state, choice) pair, sparse: `P(r', s' | r, s, a, p) =
/// P(r' | r, s, p) q(s' | s, a)`.
pub(super) struct JointMdp {
    /// States `M S`.
    pub n: usize,
    /// Choices per state `A P`.
    pub width: usize,
    /// Row `y * width + u`: the next states and their probabilities.
    rows: Sparse,
    /// A fill-reducing order of the states for the evaluations' LU, from the union of every
    /// choice's pattern, and the state it numbers last.
    order: Option<(Vec<usize>, usize)>,
}

/// A deterministic policy's long run: its stationary distribution and its bias and gain under a
/// cost, from one factorisation.
pub(super) struct Evaluated {
    /// Stationary probability of each state.
    pub stationary: Vec<f64>,
    /// Bias `h` (0 at the factorisation's last state).
    pub bias: Vec<f64>,
    /// Gain: the long-run cost per step.
    pub gain: f64,
}

impl JointMdp {
    pub fn new(spec: &Spec) -> Self {
        let (m, ns, na, np) = spec.dims();
        let (channel, env) = (spec.channel(), spec.environment());
        let mut rows = Sparse::with_capacity(m * ns * na * np, 0);
        for r in 0..m {
            for s in 0..ns {
                for a in 0..na {
                    for p in 0..np {
                        for (r2, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                            if *pr > 0.0 {
                                for &(s2, ps) in env.successors(s, a) {
                                    rows.push(r2 * ns + s2, pr * ps);
                                }
                            }
                        }
                        rows.end_line();
                    }
                }
            }
        }
        Self {
            n: m * ns,
            width: na * np,
            rows,
            order: None,
        }
    }

    /// The next states of state `y` under choice `u`.
    pub fn next(&self, y: usize, u: usize) -> &[(usize, f64)] {
        self.rows.entries(y * self.width + u)
    }

    /// Evaluates the policy `choice` under the per-variable `cost`; `None` when its chain has
    /// more than one closed class (or is too ill-conditioned to solve), which average-cost
    /// policy iteration does not handle.
    pub fn evaluate(&mut self, choice: &[usize], cost: &[f64]) -> Option<Evaluated> {
        let last = match &self.order {
            Some((_, last)) => *last,
            None => self.recurrent_guess(choice),
        };
        match self.factor(choice, last) {
            Some(lu) => Some(self.solve(&lu, choice, cost, last)),
            None => {
                // The state numbered last may be transient under this policy: renumber with
                // one of its closed class's states last.
                let classes = self.closed_classes(choice);
                let [class] = classes.as_slice() else {
                    return None;
                };
                let last = class[0];
                self.order = None;
                let lu = self.factor(choice, last)?;
                Some(self.solve(&lu, choice, cost, last))
            }
        }
    }

    fn solve(&self, lu: &SparseLu, choice: &[usize], cost: &[f64], last: usize) -> Evaluated {
        let n = self.n;
        let mut e_last = vec![0.0; n];
        e_last[last] = 1.0;
        let stationary: Vec<f64> = lu.solve(&e_last).iter().map(|p| p.max(0.0)).collect();
        let c: Vec<f64> = (0..n).map(|y| cost[y * self.width + choice[y]]).collect();
        let mut bias = lu.solve_transposed(&c);
        let gain = std::mem::take(&mut bias[last]);
        Evaluated {
            stationary,
            bias,
            gain,
        }
    }

    /// The stationary system of `P_pi` ([`stationary_system`]) with `last` last, factored.
    fn factor(&mut self, choice: &[usize], last: usize) -> Option<SparseLu> {
        let n = self.n;
        let columns = stationary_system(n, |y| self.next(y, choice[y]), last);
        if self.order.as_ref().is_none_or(|(_, l)| *l != last) {
            let order = fill_reducing_order(
                n,
                |y| {
                    let mut out: Vec<usize> = (0..self.width)
                        .flat_map(|u| self.next(y, u).iter().map(|e| e.0))
                        .collect();
                    out.sort_unstable();
                    out.dedup();
                    out
                },
                Some(last),
            );
            self.order = Some((order, last));
        }
        let order = self.order.as_ref().map(|(o, _)| o.clone())?;
        SparseLu::factor(&columns, order).ok()
    }

    /// The state with the most probability flowing in under `choice`: on a floor, a station
    /// every cell is dispatched to, recurrent under every policy.
    fn recurrent_guess(&self, choice: &[usize]) -> usize {
        let mut inflow = vec![0.0; self.n];
        for y in 0..self.n {
            for &(z, p) in self.next(y, choice[y]) {
                inflow[z] += p;
            }
        }
        (0..self.n)
            .max_by(|a, b| inflow[*a].total_cmp(&inflow[*b]))
            .unwrap_or(0)
    }

    fn closed_classes(&self, choice: &[usize]) -> Vec<Vec<usize>> {
        let chain = crate::analysis::Chain::from_rows(
            self.n,
            (0..self.n).map(|y| self.next(y, choice[y]).to_vec()),
        );
        crate::analysis::closed_classes(&chain)
    }
}
