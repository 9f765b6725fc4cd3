//! Reduced costs of a solved LP, for range reduction: how far each variable can move from the
//! bound it sits at before the LP's own bound rules out every point under a cutoff.

/// The reduced cost of one variable and the bounds it had in the LP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduced {
    /// Reduced cost.
    pub cost: f64,
    /// Lower bound in the LP.
    pub lower: f64,
    /// Upper bound in the LP.
    pub upper: f64,
}

/// A Lagrangian certificate of an LP: every feasible point `x` costs at least
/// `bound + sum_j (cost_j x_j - min(cost_j lower_j, cost_j upper_j))`, and every term of that
/// sum is nonnegative.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// A proven lower bound on the LP's optimum.
    pub bound: f64,
    /// One entry per variable.
    pub variables: Vec<Reduced>,
}

/// Round-off allowed on a cutoff, relative to `max(1, |cutoff|)`, so that a range is never cut
/// by the last bits of the bound.
const SAFETY: f64 = 1e-9;

impl Reduced {
    /// The range of this variable among feasible points costing at most `cutoff`, for an LP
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
        let (lo, hi) = at_lower.range(1.0, 1.5);
        assert!(lo == 0.0 && (hi - 0.25).abs() < 1e-8, "{lo} {hi}");
        let (lo, hi) = at_upper.range(1.0, 1.5);
        assert!((lo - 0.875).abs() < 1e-8 && hi == 1.0, "{lo} {hi}");
        // A cutoff below the bound leaves nothing.
        let (lo, hi) = at_lower.range(1.0, 0.5);
        assert!(lo > hi);
    }
}
