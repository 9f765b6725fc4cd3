//! A small linear-program model shared by the methods, and the engines that solve it.

use crate::control::Limit;
use std::sync::Arc;

use super::sensitivity::Sensitivity;

/// How a row's left-hand side compares with its right-hand side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// `a'x = b`.
    Eq,
    /// `a'x <= b`.
    Le,
    /// `a'x >= b`.
    Ge,
}

/// One constraint `sum coef * x[var] (sense) rhs`, sparse.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// `(variable, coefficient)` pairs; a variable appears at most once.
    pub terms: Vec<(usize, f64)>,
    /// The comparison.
    pub sense: Sense,
    /// Right-hand side.
    pub rhs: f64,
}

/// `min cost'x` subject to `rows` and `lower <= x <= upper` (upper may be infinite).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinearProgram {
    /// Objective coefficients, one per variable.
    pub cost: Vec<f64>,
    /// Lower bound of each variable.
    pub lower: Vec<f64>,
    /// Upper bound of each variable (`f64::INFINITY` for none).
    pub upper: Vec<f64>,
    /// The constraints.
    pub rows: Vec<Row>,
}

impl LinearProgram {
    /// Adds a variable and returns its index.
    pub fn add_var(&mut self, cost: f64, lower: f64, upper: f64) -> usize {
        self.cost.push(cost);
        self.lower.push(lower);
        self.upper.push(upper);
        self.cost.len() - 1
    }

    /// Adds a constraint, merging repeated variables.
    pub fn add_row(&mut self, terms: Vec<(usize, f64)>, sense: Sense, rhs: f64) {
        self.rows.push(Row {
            terms: merge_terms(terms),
            sense,
            rhs,
        });
    }

    /// Number of variables.
    pub fn n_vars(&self) -> usize {
        self.cost.len()
    }

    /// `cost'x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        self.cost.iter().zip(x).map(|(c, v)| c * v).sum()
    }

    /// The largest violation of a row or bound by `x` (0 when feasible; infinite when `x` has
    /// a non-finite entry).
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        if x.iter().any(|v| !v.is_finite()) {
            return f64::INFINITY;
        }
        let mut worst: f64 = 0.0;
        for (i, v) in x.iter().enumerate() {
            worst = worst.max(self.lower[i] - v).max(v - self.upper[i]);
        }
        for row in &self.rows {
            let lhs: f64 = row.terms.iter().map(|(j, c)| c * x[*j]).sum();
            let excess = match row.sense {
                Sense::Eq => (lhs - row.rhs).abs(),
                Sense::Le => lhs - row.rhs,
                Sense::Ge => row.rhs - lhs,
            };
            worst = worst.max(excess);
        }
        worst
    }
}

impl LinearProgram {
    /// The Lagrangian lower bound of `duals` (one per row): `sum_k y_k b_k` plus the least of
    /// `(c - A'y)'x` over the bounds. Every feasible point costs at least this; `-inf` where a
    /// dual has the wrong sign for its row (`>= 0` on `>=` rows, `<= 0` on `<=` rows) or an
    /// unbounded variable has a reduced cost that could fall without end.
    pub fn dual_bound(&self, duals: &[f64]) -> f64 {
        if duals.len() != self.rows.len() {
            return f64::NEG_INFINITY;
        }
        let mut reduced = self.cost.clone();
        let mut bound = 0.0;
        for (row, &y) in self.rows.iter().zip(duals) {
            let signed = match row.sense {
                Sense::Eq => true,
                Sense::Ge => y >= 0.0,
                Sense::Le => y <= 0.0,
            };
            if !signed || !y.is_finite() {
                return f64::NEG_INFINITY;
            }
            bound += y * row.rhs;
            for &(j, a) in &row.terms {
                reduced[j] -= y * a;
            }
        }
        for (j, d) in reduced.iter().enumerate() {
            let least = if *d >= 0.0 {
                d * self.lower[j]
            } else {
                d * self.upper[j]
            };
            if *d != 0.0 {
                bound += least;
            }
        }
        if bound.is_nan() {
            f64::NEG_INFINITY
        } else {
            bound
        }
    }
}

/// Coefficients smaller than this fraction of a row's largest are round-off (a bound of `1e-16`
/// left by a subtraction, say); keeping them would spread a row over 15 orders of magnitude,
/// past what a simplex can pivot on.
const NEGLIGIBLE: f64 = 1e-12;

/// Sums the coefficients of repeated variables and drops zeros and round-off, sorted by variable.
pub fn merge_terms(mut terms: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    terms.sort_by_key(|(j, _)| *j);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(terms.len());
    for (j, c) in terms {
        match out.last_mut() {
            Some((last, sum)) if *last == j => *sum += c,
            _ => out.push((j, c)),
        }
    }
    let largest = out.iter().fold(0.0_f64, |m, (_, c)| m.max(c.abs()));
    out.retain(|(_, c)| c.abs() > NEGLIGIBLE * largest);
    out
}

/// What an LP solve found.
#[derive(Debug, Clone, PartialEq)]
pub enum LpOutcome {
    /// An optimal point and its objective.
    Optimal {
        /// The point.
        x: Vec<f64>,
        /// `cost'x`.
        objective: f64,
    },
    /// No point meets the constraints.
    Infeasible,
    /// The engine stopped without an answer.
    Failed(LpFailure),
}

/// Why an engine gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpFailure {
    /// The time limit ran out.
    TimeLimit,
    /// Numerical trouble: an iteration limit, an inaccurate basis, an answer the engine could not
    /// prove; the text says which.
    Numerical(&'static str),
    /// The engine does not take LPs of this form (too many rows, an unbounded variable); the text
    /// says which.
    Declined(&'static str),
}

/// A simplex basis, to start a solve of an LP of the same shape from: the basic column of every
/// row (variable `j`, or the logical of row `k` as `n + k`) and which columns sit at their upper
/// bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    /// The basic column of each row.
    pub head: Vec<usize>,
    /// Whether each column (nonbasic) is at its upper bound.
    pub at_upper: Vec<bool>,
    /// The engine's inverse of this basis, where it keeps one: an LP with the same constraint
    /// matrix (the bound-tightening LPs of a node differ only in their cost) starts from it
    /// instead of factoring the basis again.
    pub factor: Option<Factor>,
}

/// A basis inverse as an engine left it, for the engine that made it.
#[derive(Clone)]
pub struct Factor {
    /// A fingerprint of the constraint matrix it inverts a basis of.
    pub matrix: u64,
    /// Pivots applied since it was computed from scratch.
    pub updates: usize,
    /// The inverse, in the engine's layout.
    pub inverse: Arc<Vec<f64>>,
    /// Whatever else of the matrix the engine keeps with it (its columns, say), for it alone.
    pub matrix_data: Arc<dyn std::any::Any + Send + Sync>,
}

impl std::fmt::Debug for Factor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Factor")
            .field("matrix", &self.matrix)
            .field("updates", &self.updates)
            .finish_non_exhaustive()
    }
}

impl PartialEq for Factor {
    fn eq(&self, other: &Self) -> bool {
        self.matrix == other.matrix
            && self.updates == other.updates
            && self.inverse == other.inverse
    }
}

/// What a warm-startable solve returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// The answer.
    pub outcome: LpOutcome,
    /// The final basis, where the engine has one: the next LP of the same shape can start
    /// from it.
    pub basis: Option<Basis>,
    /// The reduced costs of an optimum, where the engine has them.
    pub sensitivity: Option<Sensitivity>,
}

impl From<LpOutcome> for Solved {
    fn from(outcome: LpOutcome) -> Self {
        Self {
            outcome,
            basis: None,
            sensitivity: None,
        }
    }
}

/// A linear-programming engine.
pub trait LpEngine: Send + Sync {
    /// Solves `lp` within `limit` (its deadline, and the cancellation of the work it is for).
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome;
    /// Solves `lp` starting from `start` (the basis of a solve of an LP of the same shape) where
    /// the engine can; returns its final basis and reduced costs where it has them.
    fn solve_from(&self, lp: &LinearProgram, limit: &Limit, _start: Option<&Basis>) -> Solved {
        self.solve(lp, limit).into()
    }
    /// LPs with the rows and bounds of `lp` under costs that change from one solve to the next
    /// (the bound-tightening LPs of a node), the first started from `start`. An engine that
    /// keeps its iterate between them skips rebuilding it; by default each solve starts from
    /// the last one's basis.
    fn recost<'e>(&'e self, _lp: &LinearProgram, start: Option<&Basis>) -> Box<dyn Recost + 'e> {
        Box::new(Chained {
            engine: self,
            basis: start.cloned(),
        })
    }
    /// A short name for reports and benchmarks.
    fn name(&self) -> &'static str;
}

/// A run of LPs that differ in their cost alone; see [`LpEngine::recost`].
pub trait Recost {
    /// Solves `lp`, whose rows and bounds must be those the run began with (its cost is
    /// whatever this solve asks for). The answer carries no basis.
    fn solve(&mut self, lp: &LinearProgram, limit: &Limit) -> Solved;
}

/// The default run: each solve from the previous one's basis.
struct Chained<'e, E: ?Sized> {
    engine: &'e E,
    basis: Option<Basis>,
}

impl<E: LpEngine + ?Sized> Recost for Chained<'_, E> {
    fn solve(&mut self, lp: &LinearProgram, limit: &Limit) -> Solved {
        let mut solved = self.engine.solve_from(lp, limit, self.basis.as_ref());
        if let Some(basis) = solved.basis.take() {
            self.basis = Some(basis);
        }
        solved
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `min -x - y` s.t. `x + 2y <= 4`, `3x + y <= 6`, `0 <= x, y <= 100`: optimum (1.6, 1.2),
    /// -2.8.
    pub fn small_lp() -> LinearProgram {
        let mut lp = LinearProgram::default();
        let x = lp.add_var(-1.0, 0.0, 100.0);
        let y = lp.add_var(-1.0, 0.0, 100.0);
        lp.add_row(vec![(x, 1.0), (y, 2.0)], Sense::Le, 4.0);
        lp.add_row(vec![(x, 3.0), (y, 1.0)], Sense::Le, 6.0);
        lp
    }

    /// Checks an engine on a small LP, an infeasible one and one with equalities.
    pub fn check_engine(engine: &dyn LpEngine) {
        let t = &Limit::after(std::time::Duration::from_secs(5));
        match engine.solve(&small_lp(), t) {
            LpOutcome::Optimal { x, objective } => {
                assert!((objective + 2.8).abs() < 1e-7, "{objective}");
                assert!(
                    (x[0] - 1.6).abs() < 1e-6 && (x[1] - 1.2).abs() < 1e-6,
                    "{x:?}"
                );
            }
            other => panic!("{}: {other:?}", engine.name()),
        }
        let mut infeasible = small_lp();
        infeasible.add_row(vec![(0, 1.0), (1, 1.0)], Sense::Ge, 10.0);
        assert_eq!(engine.solve(&infeasible, t), LpOutcome::Infeasible);
        let mut eq = small_lp();
        eq.add_row(vec![(0, 1.0), (1, -1.0)], Sense::Eq, 0.5);
        eq.upper[1] = 1.0;
        match engine.solve(&eq, t) {
            LpOutcome::Optimal { x, .. } => {
                assert!((x[0] - x[1] - 0.5).abs() < 1e-7);
                assert!(x[1] <= 1.0 + 1e-7);
            }
            other => panic!("{}: {other:?}", engine.name()),
        }
    }

    #[test]
    fn merges_repeated_terms() {
        assert_eq!(
            merge_terms(vec![(2, 1.0), (0, 1.0), (2, 0.5), (1, 0.0)]),
            vec![(0, 1.0), (2, 1.5)]
        );
    }
}

impl<E: LpEngine + ?Sized> LpEngine for &E {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        (**self).solve(lp, limit)
    }

    fn solve_from(&self, lp: &LinearProgram, limit: &Limit, start: Option<&Basis>) -> Solved {
        (**self).solve_from(lp, limit, start)
    }

    fn recost<'e>(&'e self, lp: &LinearProgram, start: Option<&Basis>) -> Box<dyn Recost + 'e> {
        (**self).recost(lp, start)
    }

    fn name(&self) -> &'static str {
        (**self).name()
    }
}

/// Solves with `A`, and with `B` where `A` fails for numerical reasons or declines (not where it
/// proves infeasibility or runs out of time).
#[derive(Debug, Clone, Copy, Default)]
pub struct Fallback<A, B>(pub A, pub B);

impl<A: LpEngine, B: LpEngine> LpEngine for Fallback<A, B> {
    fn solve(&self, lp: &LinearProgram, limit: &Limit) -> LpOutcome {
        self.solve_from(lp, limit, None).outcome
    }

    fn solve_from(&self, lp: &LinearProgram, limit: &Limit, start: Option<&Basis>) -> Solved {
        let first = self.0.solve_from(lp, limit, start);
        match first.outcome {
            LpOutcome::Failed(LpFailure::Numerical(_) | LpFailure::Declined(_))
                if !limit.is_reached() =>
            {
                self.1.solve_from(lp, limit, start)
            }
            LpOutcome::Failed(LpFailure::Numerical(_) | LpFailure::Declined(_)) => {
                LpOutcome::Failed(LpFailure::TimeLimit).into()
            }
            _ => first,
        }
    }

    fn recost<'e>(&'e self, lp: &LinearProgram, start: Option<&Basis>) -> Box<dyn Recost + 'e> {
        Box::new(FallbackRun {
            first: self.0.recost(lp, start),
            second: &self.1,
        })
    }

    fn name(&self) -> &'static str {
        "fallback"
    }
}

/// [`Fallback`]'s run: the first engine's, with the second answering where it fails.
struct FallbackRun<'e, B> {
    first: Box<dyn Recost + 'e>,
    second: &'e B,
}

impl<B: LpEngine> Recost for FallbackRun<'_, B> {
    fn solve(&mut self, lp: &LinearProgram, limit: &Limit) -> Solved {
        let first = self.first.solve(lp, limit);
        match first.outcome {
            LpOutcome::Failed(LpFailure::Numerical(_) | LpFailure::Declined(_))
                if !limit.is_reached() =>
            {
                let mut second = self.second.solve_from(lp, limit, None);
                second.basis = None;
                second
            }
            LpOutcome::Failed(LpFailure::Numerical(_) | LpFailure::Declined(_)) => {
                LpOutcome::Failed(LpFailure::TimeLimit).into()
            }
            _ => first,
        }
    }
}
