//! Reduced costs of a solved LP, for range reduction: how far each variable or row activity can
//! move from the bound it sits at before the LP's own bound rules out every point under a cutoff.

/// The reduced cost of one column (a variable, or a row's activity `a_k x`) and the bounds it
/// had in the LP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduced {
    /// Reduced cost.
    pub cost: f64,
    /// Lower bound in the LP.
    pub lower: f64,
    /// Upper bound in the LP.
    pub upper: f64,
}

/// A Lagrangian certificate of an LP: every feasible point costs at least
/// `bound + sum_c (cost_c v_c - min(cost_c lower_c, cost_c upper_c))` over its columns `c`
/// (variables, then row activities), and every term of that sum is nonnegative.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// A proven lower bound on the LP's optimum.
    pub bound: f64,
    /// The variables' columns, then the rows'.
    pub columns: Vec<Reduced>,
    /// Number of variables.
    pub n_vars: usize,
}

/// Round-off allowed on a cutoff, relative to `max(1, |cutoff|)`, so that a range is never cut
/// by the last bits of the bound.
const SAFETY: f64 = 1e-9;

impl Sensitivity {
    /// The range of variable `j` among feasible points costing at most `cutoff`; empty
    /// (`lower > upper`) when no point does.
    pub fn variable_range(&self, j: usize, cutoff: f64) -> (f64, f64) {
        self.columns[j].range(self.bound, cutoff)
    }

    /// The range of row `k`'s activity among feasible points costing at most `cutoff`.
    pub fn row_range(&self, k: usize, cutoff: f64) -> (f64, f64) {
        self.columns[self.n_vars + k].range(self.bound, cutoff)
    }
}

impl Reduced {
    /// The range of this column among feasible points costing at most `cutoff`, for an LP
    /// whose certificate has this `bound`; empty (`lower > upper`) when no point does.
    pub fn range(&self, bound: f64, cutoff: f64) -> (f64, f64) {
        let slack = cutoff - bound + SAFETY * cutoff.abs().max(1.0);
        if slack < 0.0 {
            return (1.0, 0.0);
        }
        let Reduced { cost, lower, upper } = *self;
        if cost > 0.0 {
            (lower, upper.min(lower + slack / cost))
        } else if cost < 0.0 {
            (lower.max(upper - slack / -cost), upper)
        } else {
            (lower, upper)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_shrink_with_the_slack_under_the_cutoff() {
        let at_lower = Reduced {
            cost: 2.0,
            lower: 0.0,
            upper: 1.0,
        };
        let at_upper = Reduced {
            cost: -4.0,
            lower: 0.0,
            upper: 1.0,
        };
        let s = Sensitivity {
            bound: 1.0,
            columns: vec![at_lower, at_upper],
            n_vars: 1,
        };
        let (lo, hi) = s.variable_range(0, 1.5);
        assert!(lo == 0.0 && (hi - 0.25).abs() < 1e-8, "{lo} {hi}");
        let (lo, hi) = s.row_range(0, 1.5);
        assert!((lo - 0.875).abs() < 1e-8 && hi == 1.0, "{lo} {hi}");
        // A cutoff below the bound leaves nothing.
        let (lo, hi) = s.variable_range(0, 0.5);
        assert!(lo > hi);
    }
}
