//! The McCormick relaxation of the infinity-norm program over a box of rate marginals `m_j` and
//! rate transition entries `t_ij = Pbar[i][j] = w_ij / m_j`.

use super::lp::{LinearProgram, Sense};
use super::program::OccupationProgram;
use super::sensitivity::{Reduced, Sensitivity};

/// How much wider (relative to the root) a `t_ij` interval must be than its marginal's before
/// the split goes to `t_ij`: a marginal enters every envelope of its column, so splitting it pays
/// more. Chosen by node counts on the worked instance (16 and 32 need 61 nodes, 1 needs 141,
/// marginals only 341).
const SPLIT_MARGINAL_BIAS: f64 = 16.0;

/// A box of marginals `m_j` and of `t_ij` (stored `[j][i]`, like the flows).
#[derive(Debug, Clone, PartialEq)]
pub struct SearchBox {
    /// Lower ends of the marginals.
    pub m_lower: Vec<f64>,
    /// Upper ends of the marginals.
    pub m_upper: Vec<f64>,
    /// Lower ends of `t`, `[j][i]`.
    pub t_lower: Vec<Vec<f64>>,
    /// Upper ends of `t`, `[j][i]`.
    pub t_upper: Vec<Vec<f64>>,
}

/// Where to split a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Split {
    /// Marginal `j`.
    Marginal(usize),
    /// Entry `t[j][i]`.
    Transition(usize, usize),
}

impl SearchBox {
    /// The box of `program` with marginals in the given ranges and `t` in the channel's envelope.
    pub fn new(program: &OccupationProgram, m_lower: Vec<f64>, m_upper: Vec<f64>) -> Self {
        let t_lower = program
            .t_range
            .iter()
            .map(|row| row.iter().map(|r| r.0).collect())
            .collect();
        let t_upper = program
            .t_range
            .iter()
            .map(|row| row.iter().map(|r| r.1).collect())
            .collect();
        Self {
            m_lower,
            m_upper,
            t_lower,
            t_upper,
        }
    }

    /// Shrinks the intervals with `sum_j m_j = 1` and `sum_i t_ij = 1`; `None` when empty.
    pub fn tightened(mut self) -> Option<Self> {
        if !shrink_to_unit_sum(&mut self.m_lower, &mut self.m_upper) {
            return None;
        }
        for j in 0..self.m_lower.len() {
            if !shrink_to_unit_sum(&mut self.t_lower[j], &mut self.t_upper[j]) {
                return None;
            }
        }
        Some(self)
    }

    /// Shrinks the marginals' intervals with `sum_j m_j = 1` (`Some(j)`: the transitions of
    /// rate `j` with `sum_i t_ij = 1`); false when empty.
    pub fn shrink_to_unit_sum(&mut self, transitions_of: Option<usize>) -> bool {
        match transitions_of {
            None => shrink_to_unit_sum(&mut self.m_lower, &mut self.m_upper),
            Some(j) => shrink_to_unit_sum(&mut self.t_lower[j], &mut self.t_upper[j]),
        }
    }

    /// Whether `m_j = 0` lies in the box: then rate `j` may never occur, and its column of `t`
    /// must be allowed to vanish.
    pub fn may_vanish(&self, j: usize) -> bool {
        self.m_lower[j] <= 0.0
    }

    /// Where to split: the bilinear term `t_ij m_j` whose relaxed `t_ij` is furthest from the
    /// true `w_ij / m_j` at the relaxation's solution (weighted by `lambda_i^2`, as it enters the
    /// condition), in the factor that is wider relative to its range at the root. `None` when no
    /// term is both violated and wider than `min_width`.
    pub fn split(&self, root: &SearchBox, violation: &[Vec<f64>], min_width: f64) -> Option<Split> {
        let m = self.m_lower.len();
        let mut best: Option<(f64, Split)> = None;
        for j in 0..m {
            let dm = self.m_upper[j] - self.m_lower[j];
            let dm_rel = dm / (root.m_upper[j] - root.m_lower[j]).max(1e-300);
            for i in 0..m {
                let dt = self.t_upper[j][i] - self.t_lower[j][i];
                let dt_rel = dt / (root.t_upper[j][i] - root.t_lower[j][i]).max(1e-300);
                let split = if dm >= min_width
                    && (self.may_vanish(j)
                        || dm_rel * SPLIT_MARGINAL_BIAS >= dt_rel
                        || dt < min_width)
                {
                    Split::Marginal(j)
                } else if dt >= min_width {
                    Split::Transition(j, i)
                } else {
                    continue;
                };
                let score = violation[j][i] * dm.max(dt);
                if best.is_none_or(|(b, _)| score > b) {
                    best = Some((score, split));
                }
            }
        }
        best.filter(|(score, _)| *score > 0.0).map(|(_, s)| s)
    }

    /// The two halves of the box split at `at` (clamped inside the interval).
    pub fn children(&self, split: Split, at: f64) -> [SearchBox; 2] {
        let (mut left, mut right) = (self.clone(), self.clone());
        match split {
            Split::Marginal(j) => {
                left.m_upper[j] = at;
                right.m_lower[j] = at;
            }
            Split::Transition(j, i) => {
                left.t_upper[j][i] = at;
                right.t_lower[j][i] = at;
            }
        }
        [left, right]
    }

    /// The interval that `split` refers to.
    pub fn interval(&self, split: Split) -> (f64, f64) {
        match split {
            Split::Marginal(j) => (self.m_lower[j], self.m_upper[j]),
            Split::Transition(j, i) => (self.t_lower[j][i], self.t_upper[j][i]),
        }
    }
}

/// What a relaxation's reduced costs say about its box, kept small so that an open node can
/// carry it: the columns of `t` and of the marginals.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxCertificate {
    bound: f64,
    /// `t[j][i]`.
    t: Vec<Vec<Reduced>>,
    /// `m_j`.
    m: Vec<Reduced>,
}

impl BoxCertificate {
    /// The part of `sensitivity` (of `relaxation`'s LP) that concerns the box.
    pub fn new(relaxation: &Relaxation, sensitivity: &Sensitivity) -> Self {
        let t = relaxation
            .t
            .iter()
            .map(|row| row.iter().map(|v| sensitivity.variables[*v]).collect())
            .collect();
        Self {
            bound: sensitivity.bound,
            t,
            m: relaxation
                .marginal
                .iter()
                .map(|v| sensitivity.variables[*v])
                .collect(),
        }
    }
}

impl SearchBox {
    /// The box cut down to where points costing at most `cutoff` can lie, by the relaxation's
    /// reduced costs (range reduction), then by the unit sums; `None` when nothing is left.
    /// Every point of the program in the box is a point of the relaxation, so none costing at
    /// most `cutoff` is lost.
    pub fn reduced(mut self, certificate: &BoxCertificate, cutoff: f64) -> Option<Self> {
        let m = self.m_lower.len();
        for j in 0..m {
            let (lo, hi) = certificate.m[j].range(certificate.bound, cutoff);
            self.m_lower[j] = self.m_lower[j].max(lo);
            self.m_upper[j] = self.m_upper[j].min(hi);
            for i in 0..m {
                let (lo, hi) = certificate.t[j][i].range(certificate.bound, cutoff);
                self.t_lower[j][i] = self.t_lower[j][i].max(lo);
                self.t_upper[j][i] = self.t_upper[j][i].min(hi);
            }
        }
        let empty = (0..m).any(|j| {
            self.m_lower[j] > self.m_upper[j]
                || (0..m).any(|i| self.t_lower[j][i] > self.t_upper[j][i])
        });
        if empty { None } else { self.tightened() }
    }
}

/// Shrinks `[lower_k, upper_k]` so that values summing to 1 can lie in every interval; false when
/// they cannot.
fn shrink_to_unit_sum(lower: &mut [f64], upper: &mut [f64]) -> bool {
    let (sum_lo, sum_hi): (f64, f64) = (lower.iter().sum(), upper.iter().sum());
    for k in 0..lower.len() {
        let lo = lower[k].max(1.0 - (sum_hi - upper[k])).max(0.0);
        let hi = upper[k].min(1.0 - (sum_lo - lower[k])).min(1.0);
        if lo > hi + 1e-12 {
            return false;
        }
        lower[k] = snap(lo);
        upper[k] = snap(hi.max(lo));
    }
    true
}

/// Round-off next to 0 or 1 put back on it.
fn snap(v: f64) -> f64 {
    if v.abs() < 1e-12 {
        0.0
    } else if (v - 1.0).abs() < 1e-12 {
        1.0
    } else {
        v
    }
}

/// Base program, `m(x)` and `t` in the box, `lambda_i^2 sum_j t_ij <= lambda_bar^2`,
/// `sum_i t_ij = 1`, and the four McCormick envelopes of `w_ij = t_ij m_j` on the box. Variables:
/// the occupation measure, then `t` at `n + j * M + i`, then the marginals `m_j` at
/// `n + M^2 + j` (tied to `m_j(x)` by a row, so that the envelopes stay short and the box is
/// bounds, not rows).
///
/// Where the box allows `m_j = 0`, the lower end of `t_ij` is relaxed to 0 and its column sum to
/// `<= 1`: a rate that never occurs drops out of the condition, and the relaxation must contain
/// that point too.
pub fn relaxation(program: &OccupationProgram, lambda_bar: f64, bx: &SearchBox) -> Relaxation {
    let mut lp = program.base.clone();
    let m = program.n_rates();
    let mut t = vec![vec![0; m]; m];
    for j in 0..m {
        for i in 0..m {
            let lo = if bx.may_vanish(j) {
                0.0
            } else {
                bx.t_lower[j][i]
            };
            t[j][i] = lp.add_var(0.0, lo, bx.t_upper[j][i]);
        }
    }
    let marginal: Vec<usize> = (0..m)
        .map(|j| lp.add_var(0.0, bx.m_lower[j], bx.m_upper[j]))
        .collect();
    for j in 0..m {
        let mut definition = program.marginal[j].clone();
        definition.push((marginal[j], -1.0));
        lp.add_row(definition, Sense::Eq, 0.0);
        let column: Vec<(usize, f64)> = (0..m).map(|i| (t[j][i], 1.0)).collect();
        let sense = if bx.may_vanish(j) {
            Sense::Le
        } else {
            Sense::Eq
        };
        lp.add_row(column, sense, 1.0);
    }
    for i in 0..m {
        let row = (0..m).map(|j| (t[j][i], program.lambda_sq[i])).collect();
        lp.add_row(row, Sense::Le, lambda_bar * lambda_bar);
    }
    for j in 0..m {
        let (m_lo, m_hi) = (bx.m_lower[j], bx.m_upper[j]);
        for i in 0..m {
            let (t_lo, t_hi) = (lp.lower[t[j][i]], lp.upper[t[j][i]]);
            let w = &program.flow[j][i];
            // w - a m - b t (sense) -a b, for the four corners (a, b) of the box.
            let envelope = |a: f64, b: f64| -> Vec<(usize, f64)> {
                let mut terms = w.clone();
                terms.push((marginal[j], -a));
                terms.push((t[j][i], -b));
                terms
            };
            lp.add_row(envelope(t_lo, m_lo), Sense::Ge, -t_lo * m_lo);
            lp.add_row(envelope(t_hi, m_hi), Sense::Ge, -t_hi * m_hi);
            lp.add_row(envelope(t_hi, m_lo), Sense::Le, -t_hi * m_lo);
            lp.add_row(envelope(t_lo, m_hi), Sense::Le, -t_lo * m_hi);
        }
    }
    Relaxation { lp, t, marginal }
}

/// The relaxation's LP and where the box's quantities sit in it.
#[derive(Debug, Clone)]
pub struct Relaxation {
    /// The LP.
    pub lp: LinearProgram,
    /// The variable of `t[j][i]`.
    pub t: Vec<Vec<usize>>,
    /// The variable of `m_j`.
    pub marginal: Vec<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tightening_uses_the_unit_sum() {
        let (mut lo, mut hi) = (vec![0.0, 0.7], vec![1.0, 1.0]);
        assert!(shrink_to_unit_sum(&mut lo, &mut hi));
        assert!((hi[0] - 0.3).abs() < 1e-15);
        let (mut lo, mut hi) = (vec![0.6, 0.6], vec![1.0, 1.0]);
        assert!(!shrink_to_unit_sum(&mut lo, &mut hi));
    }
}
