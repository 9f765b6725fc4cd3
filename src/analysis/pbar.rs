use crate::model::Spec;

/// The rate transition matrix `Pbar` of a policy (mathematics section 1), stored from -> to:
/// `from_to(j)[i] = Pbar[i][j] = sum_{s,p} P(r_i | r_j, s, p) P(s, p | r_j)`.
///
/// A rate that never occurs has no row (`None`) and is left out of the stability conditions: its
/// column of `Pbar` never multiplies anything in the mean-square recursion. From a joint
/// distribution that is a rate with no mass; for a rate chain given row by row, a rate the chain
/// never reaches from its start ([`RateTransitions::from_start`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RateTransitions {
    rows: Vec<Option<Vec<f64>>>,
}

impl RateTransitions {
    /// `Pbar` of the joint distribution `x[(r * S + s) * P + p]` of (rate, state, power), e.g. an
    /// occupation measure. Uses the corrected Bayes identity `P(s, p | r_j) = X(r_j, s, p) / X(r_j)`.
    pub fn from_joint(spec: &Spec, x: &[f64]) -> Self {
        let (m, ns, np) = (spec.n_rates(), spec.n_states(), spec.n_powers());
        let channel = spec.channel();
        let rows = (0..m)
            .map(|j| {
                let block = &x[j * ns * np..(j + 1) * ns * np];
                let mass: f64 = block.iter().sum();
                if mass <= 0.0 {
                    return None;
                }
                let mut row = vec![0.0; m];
                for s in 0..ns {
                    for p in 0..np {
                        let weight = block[s * np + p] / mass;
                        for (to, prob) in channel.next_rate(j, s, p).iter().enumerate() {
                            row[to] += prob * weight;
                        }
                    }
                }
                let sum: f64 = row.iter().sum();
                row.iter_mut().for_each(|v| *v /= sum);
                Some(row)
            })
            .collect();
        Self { rows }
    }

    /// Rows given directly, from -> to (`None` for a rate that never occurs).
    pub fn from_rows(rows: Vec<Option<Vec<f64>>>) -> Self {
        Self { rows }
    }

    /// The rows of the rates a chain started in `initial` can reach (itself included); the rest
    /// are dropped, since those rates never occur.
    pub fn from_start(mut self, initial: usize) -> Self {
        let m = self.rows.len();
        let t = super::Chain::from_rows(
            m,
            self.rows.iter().map(|row| {
                row.iter()
                    .flatten()
                    .copied()
                    .enumerate()
                    .collect::<Vec<_>>()
            }),
        );
        let seen = super::reachable_from(&t, initial);
        for (row, seen) in self.rows.iter_mut().zip(seen) {
            if !seen {
                *row = None;
            }
        }
        self
    }

    /// `P(R_{k+1} = . | R_k = from)` over the next rate, if `from` occurs.
    pub fn row(&self, from: usize) -> Option<&[f64]> {
        self.rows[from].as_deref()
    }

    /// Number of rates.
    pub fn n_rates(&self) -> usize {
        self.rows.len()
    }
}
