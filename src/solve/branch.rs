//! `exact`: spatial branch-and-bound over the rate marginals (mathematics section 5). At fixed marginals
//! the infinity-norm program is an LP; over a box of marginals its McCormick relaxation is an LP
//! that bounds it from below.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::fixed::fixed_marginal_lp;
use super::linearized::linearized_lp;
use super::lp::{Basis, LinearProgram, LpFailure, LpOutcome, Sense, Solved};
use super::one_norm::one_norm_lp;
use super::options::SolveOptions;
use super::outcome::{MethodResult, Solver, Status};
use super::program::{OccupationProgram, eval};
use super::relaxation::{BoxCertificate, Relaxation, SearchBox, Split, relaxation};
use super::sensitivity::Sensitivity;
use crate::control::Progress;

/// A violation `lambda_i^2 |w_ij / m_j - t_ij|` below this is round-off: the envelope is exact.
const EXACT_ENVELOPE: f64 = 1e-12;

/// Most transitions `t_ij` tightened at a node (with every marginal): all of them up to four
/// rates; beyond, the tightening LPs (each larger with `M^2`) would crowd out the search.
const MAX_TIGHTENED: usize = 16;

/// Slack subtracted from a tightened bound, so that round-off in an LP's optimum never cuts off
/// a point; also how close to a bound an LP's point must be for that bound to count as attained
/// (then the LP that would tighten it is skipped: its optimum could only move the bound by less
/// than this slack, which the bound does not take).
const ATTAINED: f64 = 1e-9;

/// Boxes narrower than this in every marginal are not split further.
const MIN_WIDTH: f64 = 1e-10;

/// Most steps (two LPs each) of the local search for an incumbent at the root
/// (`Search::improve`). On the 20 instances of the `many_rates` bench it stops after 3 to 5
/// steps on 18, after 12 on one, and one walks along the condition with ever smaller steps
/// until this cap.
const LOCAL_STEPS: usize = 20;

/// How far (relative) a step of the local search may move each marginal. On the `many_rates`
/// bench, 0.2 to 1000 give the same incumbents and node counts; 0.05 stalls before reaching
/// the optimum on most 8-rate instances (up to 1,267 nodes instead of 69).
const LOCAL_TRUST: f64 = 0.5;

/// The local search stops when a step lowers the incumbent's cost by less than this (relative).
const LOCAL_GAIN: f64 = 1e-9;

/// An open node: its box, and the bound and solution of its relaxation.
struct Node {
    bound: f64,
    bx: SearchBox,
    marginals: Vec<f64>,
    /// `t` of the relaxation's solution, `[j][i]`.
    t: Vec<Vec<f64>>,
    /// `lambda_i^2 |w_ij / m_j - t_ij|` at the relaxation's solution, `[j][i]`.
    violation: Vec<Vec<f64>>,
    /// The relaxation's final basis, where the engine has one: its children start from it.
    basis: Option<Basis>,
    /// What the relaxation's reduced costs say about the box, where the engine has them: the
    /// box shrinks by it once the incumbent is known.
    certificate: Option<BoxCertificate>,
}

/// An LP's optimum.
struct Optimum {
    x: Vec<f64>,
    objective: f64,
    basis: Option<Basis>,
    sensitivity: Option<Sensitivity>,
}

impl PartialEq for Node {
    fn eq(&self, other: &Self) -> bool {
        self.bound == other.bound
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    /// Reversed, so that the max-heap pops the lowest bound first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

/// Whether a node with this bound cannot hold a solution better than `upper` by more than the
/// gap.
fn prunable(bound: f64, upper: f64, gap: f64) -> bool {
    upper.is_finite() && bound >= upper - gap * upper.abs()
}

/// Relative gap between an upper and a lower bound.
pub fn relative_gap(upper: f64, lower: f64) -> f64 {
    ((upper - lower) / upper.abs().max(1e-12)).max(0.0)
}

struct Search<'p, 's, 'a> {
    program: &'p OccupationProgram,
    lambda_bar: f64,
    solver: &'s mut Solver<'a>,
    incumbent: Option<(f64, Vec<f64>)>,
    /// The basis of the last fixed-marginal LP: the next one has the same shape.
    incumbent_basis: Option<Basis>,
    /// LP solves that failed for numerical reasons.
    failures: u64,
    /// Whether an LP stopped at the deadline.
    timed_out: bool,
}

impl Search<'_, '_, '_> {
    /// Solves `lp` from `start`: its optimum and final basis, or `None` when infeasible or
    /// failed (counted).
    fn solve(&mut self, lp: &LinearProgram, start: Option<&Basis>) -> Option<Optimum> {
        let Solved {
            outcome,
            basis,
            sensitivity,
        } = self.solver.solve_from(lp, start);
        match outcome {
            LpOutcome::Optimal { x, objective } => Some(Optimum {
                x,
                objective,
                basis,
                sensitivity,
            }),
            LpOutcome::Infeasible => None,
            LpOutcome::Failed(LpFailure::TimeLimit) => {
                self.timed_out = true;
                None
            }
            LpOutcome::Failed(_) => {
                self.failures += 1;
                None
            }
        }
    }

    /// Tries the fixed-marginal LP at `marginals` as a new incumbent. Its failure costs a
    /// candidate, not the validity of the bound, so it is not counted.
    /// Returns that LP's optimum, its cost and its occupation measure, whether or not it is a
    /// new incumbent.
    fn try_incumbent(&mut self, marginals: &[f64]) -> Option<(f64, Vec<f64>)> {
        let lp = fixed_marginal_lp(self.program, self.lambda_bar, marginals);
        let solved = self.solver.solve_from(&lp, self.incumbent_basis.as_ref());
        if solved.basis.is_some() {
            self.incumbent_basis = solved.basis;
        }
        let LpOutcome::Optimal { x, objective: cost } = solved.outcome else {
            return None;
        };
        let x = x[..self.program.n_vars()].to_vec();
        if self.incumbent.as_ref().is_none_or(|(best, _)| cost < *best) {
            self.incumbent = Some((cost, x.clone()));
        }
        Some((cost, x))
    }

    /// Local search for an incumbent from `start`, the root relaxation's solution: sequential
    /// linear programming. Each step solves the program with the condition linearized at the
    /// current point (`linearized_lp`), then polishes the step by the fixed-marginal LP at its
    /// marginals, which meets the condition exactly. A polished step that gains is the next
    /// point; one that does not halves the trust region, unless the step itself met the
    /// condition: then the linearization was right and the point is a local optimum. The
    /// relaxation's marginals alone seldom admit a stable policy where stability binds; the
    /// first steps find one, the next ones walk downhill along the condition.
    ///
    /// Measured on the `many_rates` bench (20 instances with 6 and 8 rates), the search found
    /// its first incumbent only after 60 to 130 nodes without this, and spent most of its time
    /// before the incumbent came near the optimum; with it the root's incumbent is the optimum
    /// to 1e-6 on most of them. Its failures cost candidates, not the bound, so they are not
    /// counted.
    fn improve(&mut self, start: &[f64]) {
        let mut x = start.to_vec();
        // Whether `x` is a polished point that meets the condition: then a step that violates
        // it went too far, and the next one starts from `x` again with half the trust.
        let mut anchored = false;
        let mut trust = LOCAL_TRUST;
        let mut basis = None;
        let mut last = f64::INFINITY;
        for _ in 0..LOCAL_STEPS {
            let control = self.solver.control;
            if control.is_cancelled() || control.is_expired() {
                return;
            }
            let lp = linearized_lp(self.program, self.lambda_bar, &x, trust);
            let solved = self.solver.solve_from(&lp, basis.as_ref());
            if solved.basis.is_some() {
                basis = solved.basis;
            }
            let LpOutcome::Optimal { x: step, .. } = solved.outcome else {
                return;
            };
            let step = step[..self.program.n_vars()].to_vec();
            // The best point with the step's marginals: it meets the condition when the step
            // does, and often when the step violates it by the linearization's error.
            let meets = self.program.required_lambda_bar(&step) <= self.lambda_bar * (1.0 + 1e-9);
            match self.try_incumbent(&self.program.marginals(&step)) {
                Some((cost, polished)) if cost + LOCAL_GAIN * cost.abs() < last => {
                    (last, x, anchored) = (cost, polished, true);
                }
                // A step the linearization got right gains nothing: a local optimum.
                _ if anchored && meets => return,
                _ if anchored => trust *= 0.5,
                // Not yet at a point that meets the condition: linearize at the step.
                _ => x = step,
            }
        }
    }

    fn upper(&self) -> f64 {
        self.incumbent.as_ref().map_or(f64::INFINITY, |(c, _)| *c)
    }

    /// The relaxation over `bx`, solved from `start` (the parent's basis): its bound and
    /// solution, or `None` when it is infeasible.
    fn relax(&mut self, bx: SearchBox, start: Option<&Basis>) -> Option<Node> {
        self.relax_at(bx, start).map(|(node, _)| node)
    }

    /// [`Self::relax`], and the occupation measure of the relaxation's solution (which an open
    /// node does not keep).
    fn relax_at(&mut self, bx: SearchBox, start: Option<&Basis>) -> Option<(Node, Vec<f64>)> {
        let relaxed = relaxation(self.program, self.lambda_bar, &bx);
        let Optimum {
            x,
            objective: bound,
            basis,
            sensitivity,
        } = self.solve(&relaxed.lp, start)?;
        let certificate = sensitivity.map(|s| BoxCertificate::new(&relaxed, &s));
        let (n, m) = (self.program.n_vars(), self.program.n_rates());
        let marginals = self.program.marginals(&x[..n]);
        let t: Vec<Vec<f64>> = (0..m)
            .map(|j| x[n + j * m..n + (j + 1) * m].to_vec())
            .collect();
        let violation = (0..m)
            .map(|j| {
                (0..m)
                    .map(|i| {
                        let w = eval(&self.program.flow[j][i], &x[..n]);
                        let true_t = if marginals[j] > 0.0 {
                            w / marginals[j]
                        } else {
                            0.0
                        };
                        self.program.lambda_sq[i] * (true_t - t[j][i]).abs()
                    })
                    .collect()
            })
            .collect();
        let node = Node {
            bound,
            bx,
            marginals,
            t,
            violation,
            basis,
            certificate,
        };
        let mut x = x;
        x.truncate(n);
        Some((node, x))
    }

    /// Optimality-based bound tightening: the least and greatest value of every marginal and
    /// every `t_ij` over the relaxation on `bx` (among points costing at most `cutoff`), two LPs
    /// each, started from `start` (the relaxation's basis) and then from each other; `None` when
    /// the relaxation has no such point. An LP that fails leaves its bound. Of the `t_ij`, only
    /// those whose envelope is not exact at the relaxation's point (by `violation`), the worst
    /// `MAX_TIGHTENED` of them: the others do not hold the bound down, and skipping them saves
    /// 10 to 15% of the time on four to eight rates.
    ///
    /// Measured on random 288-variable instances, doing this at every node cuts the nodes
    /// needed for a 1e-6 gap from up to 22,000 to under 100, and the slowest solve from 10.8 s
    /// to 0.6 s; the worked instance needs 15 nodes instead of 61.
    fn tighten(
        &mut self,
        mut bx: SearchBox,
        cutoff: f64,
        start: Option<&Basis>,
        violation: &[Vec<f64>],
    ) -> Option<SearchBox> {
        let m = self.program.n_rates();
        // The transitions whose envelopes are furthest from exact, at most MAX_TIGHTENED.
        let mut inexact: Vec<(f64, usize, usize)> = (0..m)
            .flat_map(|j| (0..m).map(move |i| (violation[j][i], j, i)))
            .filter(|(v, _, _)| *v > EXACT_ENVELOPE)
            .collect();
        inexact.sort_by(|a, b| b.0.total_cmp(&a.0));
        inexact.truncate(MAX_TIGHTENED);
        let mut chosen = vec![vec![false; m]; m];
        for (_, j, i) in inexact {
            chosen[j][i] = true;
        }
        let Relaxation {
            mut lp,
            t: t_var,
            marginal: marginal_var,
        } = relaxation(self.program, self.lambda_bar, &bx);
        let mut basis = start.cloned();
        if cutoff.is_finite() {
            let terms = (0..lp.n_vars()).map(|v| (v, lp.cost[v])).collect();
            lp.add_row(terms, Sense::Le, cutoff + 1e-9 * cutoff.abs().max(1.0));
            // The relaxation's basis with the cutoff's logical basic: primal feasible, since
            // the relaxation's optimum costs less than the cutoff.
            if let Some(b) = basis.as_mut() {
                b.head.push(b.at_upper.len());
                b.at_upper.push(false);
            }
        }
        // The LPs differ in their cost alone. The optima found so far: all are points of `lp`.
        let mut run = self.solver.recost(&lp, basis.as_ref());
        let mut points = Vec::new();
        for j in 0..m {
            let columns = (0..m)
                .filter(|i| chosen[j][*i])
                .map(|i| (t_var[j][i], Some(i)));
            for (var, i) in std::iter::once((marginal_var[j], None)).chain(columns) {
                for sign in [1.0, -1.0] {
                    let control = self.solver.control;
                    if control.is_cancelled() || control.is_expired() {
                        // What is tightened so far holds; the search loop stops next.
                        return bx.tightened();
                    }
                    let (lower, upper) = match i {
                        None => (&mut bx.m_lower[j], &mut bx.m_upper[j]),
                        Some(i) => (&mut bx.t_lower[j][i], &mut bx.t_upper[j][i]),
                    };
                    // A point of this LP already at the bound: the LP cannot move it.
                    let bound = if sign > 0.0 { *lower } else { *upper };
                    if points
                        .iter()
                        .any(|x: &Vec<f64>| sign * (x[var] - bound) <= ATTAINED)
                    {
                        continue;
                    }
                    lp.cost.fill(0.0);
                    lp.cost[var] = sign;
                    let solved = self.solver.solve_recost(run.as_mut(), &lp);
                    let value = match solved.outcome {
                        LpOutcome::Optimal { objective, x } => {
                            points.push(x);
                            let proven = solved.sensitivity.map_or(objective, |s| s.bound);
                            sign * (proven.min(objective) - ATTAINED)
                        }
                        LpOutcome::Infeasible => return None,
                        LpOutcome::Failed(_) => continue,
                    };
                    if sign > 0.0 {
                        *lower = lower.max(value);
                    } else {
                        *upper = upper.min(value);
                    }
                    // The unit sums carry the new bound to the others at once, so that an LP
                    // point at a bound they imply skips that LP.
                    if *lower > *upper || !bx.shrink_to_unit_sum(i.map(|_| j)) {
                        return None;
                    }
                }
            }
        }
        bx.tightened()
    }

    /// The box of marginals reachable under the balance rows alone: min and max of each `m_j`.
    fn root_box(&mut self) -> Option<SearchBox> {
        let m = self.program.n_rates();
        let (mut lower, mut upper) = (vec![0.0; m], vec![1.0; m]);
        let mut basis = None;
        for j in 0..m {
            for sign in [1.0, -1.0] {
                let mut lp = self.program.base.clone();
                lp.cost = vec![0.0; lp.n_vars()];
                for (v, c) in &self.program.marginal[j] {
                    lp.cost[*v] = sign * c;
                }
                let optimum = self.solve(&lp, basis.as_ref())?;
                let value = optimum.objective;
                basis = optimum.basis;
                if sign > 0.0 {
                    lower[j] = (value - 1e-9).max(0.0);
                } else {
                    upper[j] = (-value + 1e-9).min(1.0);
                }
            }
        }
        SearchBox::new(self.program, lower, upper).tightened()
    }
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ending {
    /// Nothing is left to explore: every box was split to the end, pruned within the gap, or
    /// found empty.
    Closed,
    /// The control was cancelled.
    Cancelled,
    /// The deadline passed between nodes.
    Deadline,
    /// `options.max_nodes` were processed.
    NodeLimit,
}

/// The one place the search's status is decided. `unproven_leaf`: a box was closed (too small
/// to split) with a finite bound while no incumbent exists, so infeasibility is not proven;
/// `timed_out`: an LP was cut short by the deadline; `failures`: LPs that failed numerically.
/// A failed or cut-short LP loses its node (the bound stays valid, held by its parent), so it
/// leaves optimality and infeasibility unproven.
fn final_status(
    ending: Ending,
    has_incumbent: bool,
    unproven_leaf: bool,
    timed_out: bool,
    failures: u64,
) -> Status {
    match ending {
        Ending::Cancelled => Status::Cancelled,
        _ if timed_out => Status::TimeLimit,
        Ending::Deadline => Status::TimeLimit,
        Ending::NodeLimit => Status::NodeLimit,
        Ending::Closed if failures > 0 || (unproven_leaf && !has_incumbent) => {
            Status::NumericalError
        }
        Ending::Closed if has_incumbent => Status::Optimal,
        Ending::Closed => Status::Infeasible,
    }
}

/// A search stopped by its time or node limit whose incumbent and bound already meet the
/// requested gap has proven what an optimal answer proves: `optimal`, not the limit.
fn proven_by_gap(status: Status, gap: Option<f64>, wanted: f64, failures: u64) -> Status {
    match status {
        Status::TimeLimit | Status::NodeLimit
            if failures == 0 && gap.is_some_and(|g| g <= wanted) =>
        {
            Status::Optimal
        }
        other => other,
    }
}

/// Solves the infinity-norm program to a relative gap of `options.gap`.
pub fn branch_and_bound(
    program: &OccupationProgram,
    lambda_bar: f64,
    options: &SolveOptions,
    solver: &mut Solver,
) -> MethodResult {
    let mut search = Search {
        program,
        lambda_bar,
        solver,
        incumbent: None,
        incumbent_basis: None,
        failures: 0,
        timed_out: false,
    };
    let finish = |search: Search,
                  ending: Ending,
                  unproven_leaf: bool,
                  lower_bound: Option<f64>,
                  nodes: u64| {
        let lp_solves = search.solver.solves;
        // An LP cut short by a cancellation loses its node as one cut short by the deadline
        // does; the search ends for the cancellation.
        let ending = if search.timed_out && search.solver.control.is_cancelled() {
            Ending::Cancelled
        } else {
            ending
        };
        let status = final_status(
            ending,
            search.incumbent.is_some(),
            unproven_leaf,
            search.timed_out,
            search.failures,
        );
        let gap = search
            .incumbent
            .as_ref()
            .zip(lower_bound)
            .map(|((cost, _), bound)| relative_gap(*cost, bound));
        let status = proven_by_gap(status, gap, options.gap, search.failures);
        MethodResult {
            status,
            lower_bound: lower_bound.map(|b| b * search.program.cost_scale),
            x: search.incumbent.map(|(_, x)| x),
            nodes,
            lp_solves,
            sdp: None,
        }
    };

    let Some(root_box) = search.root_box() else {
        return finish(search, Ending::Closed, false, None, 0);
    };
    // The one-norm optimum is feasible for the infinity norm: a cheap first incumbent.
    if let Some(optimum) = search.solve(&one_norm_lp(program, lambda_bar), None) {
        let marginals = program.marginals(&optimum.x);
        search.try_incumbent(&marginals);
    }
    // The root's relaxation, an incumbent from it, then the root box tightened and relaxed
    // again. A box left empty holds no point cheaper than the incumbent, if there is one.
    let nothing_left = |search: Search| {
        let upper = search.upper();
        let bound = upper.is_finite().then_some(upper);
        finish(search, Ending::Closed, false, bound, 1)
    };
    let Some((first, point)) = search.relax_at(root_box.clone(), None) else {
        return nothing_left(search);
    };
    search.try_incumbent(&first.marginals.clone());
    search.improve(&point);
    let (upper, start) = (search.upper(), first.basis.as_ref());
    let Some(root_box) = search.tighten(root_box, upper, start, &first.violation) else {
        return nothing_left(search);
    };
    let Some(root) = search.relax(root_box.clone(), start) else {
        return nothing_left(search);
    };
    search.try_incumbent(&root.marginals.clone());

    let mut nodes = 1u64;
    // Bounds of nodes closed without being split: leaves too small to split, and nodes pruned
    // within the gap of the incumbent. The final lower bound cannot exceed them.
    let mut leaf_bound = f64::INFINITY;
    let mut open = BinaryHeap::from([root]);
    loop {
        let best_open = open.peek().map_or(f64::INFINITY, |n| n.bound);
        let lower = best_open.min(leaf_bound);
        let upper = search.upper();
        let (incumbent, bound) = (
            upper.is_finite().then_some(upper),
            lower.is_finite().then_some(lower),
        );
        // Reported in the answer's cost unit, as `cost` and `lower_bound` are; the gap is a
        // ratio and the same in either.
        let scale = search.program.cost_scale;
        search.solver.control.report(&Progress::Search {
            nodes,
            lp_solves: search.solver.solves,
            incumbent: incumbent.map(|u| u * scale),
            bound: bound.map(|l| l * scale),
            gap: incumbent.zip(bound).map(|(u, l)| relative_gap(u, l)),
            elapsed: search.solver.control.elapsed(),
        });
        if open.is_empty() || (upper.is_finite() && relative_gap(upper, lower) <= options.gap) {
            let bound = upper.is_finite().then(|| lower.min(upper));
            return finish(search, Ending::Closed, leaf_bound.is_finite(), bound, nodes);
        }
        let limit = if search.solver.control.is_cancelled() {
            Some(Ending::Cancelled)
        } else if search.solver.control.is_expired() {
            Some(Ending::Deadline)
        } else if nodes >= options.max_nodes {
            Some(Ending::NodeLimit)
        } else {
            None
        };
        if let Some(ending) = limit {
            return finish(search, ending, false, Some(lower), nodes);
        }

        let mut node = open.pop().expect("checked non-empty");
        if prunable(node.bound, upper, options.gap) {
            leaf_bound = leaf_bound.min(node.bound);
            continue;
        }
        // Bound tightening: the box shrunk to where the relaxation has points cheaper than the
        // incumbent, first by reduced costs (free), then by LPs (`tighten`). An empty box holds
        // no such point.
        if upper.is_finite() {
            let reduced = match &node.certificate {
                Some(certificate) => node.bx.clone().reduced(certificate, upper),
                None => Some(node.bx.clone()),
            };
            let (start, violation) = (node.basis.as_ref(), &node.violation);
            let Some(bx) = reduced.and_then(|bx| search.tighten(bx, upper, start, violation))
            else {
                leaf_bound = leaf_bound.min(upper);
                continue;
            };
            node.bx = bx;
        }

        let Some(split) = node.bx.split(&root_box, &node.violation, MIN_WIDTH) else {
            leaf_bound = leaf_bound.min(node.bound);
            continue;
        };
        // Split at the relaxation's own value, where the envelopes of both children are exact,
        // unless it sits near an end of the interval; then halve it.
        let (lo, hi) = node.bx.interval(split);
        let at = match split {
            Split::Marginal(j) => node.marginals[j],
            Split::Transition(j, i) => node.t[j][i],
        };
        let width = hi - lo;
        let at = if at > lo + 0.05 * width && at < hi - 0.05 * width {
            at
        } else {
            0.5 * (lo + hi)
        };
        for child in node.bx.children(split, at) {
            let Some(child) = child.tightened() else {
                continue;
            };
            nodes += 1;
            let Some(child) = search.relax(child, node.basis.as_ref()) else {
                continue;
            };
            if !prunable(child.bound, search.upper(), options.gap) {
                search.try_incumbent(&child.marginals.clone());
            }
            if prunable(child.bound, search.upper(), options.gap) {
                leaf_bound = leaf_bound.min(child.bound);
            } else {
                open.push(child);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_limit_reached_with_the_gap_closed_is_optimal() {
        let (t, n) = (Status::TimeLimit, Status::NodeLimit);
        assert_eq!(proven_by_gap(t, Some(1e-15), 1e-6, 0), Status::Optimal);
        assert_eq!(proven_by_gap(n, Some(1e-6), 1e-6, 0), Status::Optimal);
        assert_eq!(proven_by_gap(t, Some(2e-6), 1e-6, 0), t);
        assert_eq!(proven_by_gap(t, None, 1e-6, 0), t);
        // A failed LP leaves optimality unproven, and a cancellation stays one.
        assert_eq!(proven_by_gap(t, Some(0.0), 1e-6, 1), t);
        assert_eq!(
            proven_by_gap(Status::Cancelled, Some(0.0), 1e-6, 0),
            Status::Cancelled
        );
    }

    #[test]
    fn final_status_table() {
        use Ending::*;
        // (ending, incumbent, unproven leaf, timed out, failures) -> status
        let cases = [
            (Closed, true, false, false, 0, Status::Optimal),
            (Closed, false, false, false, 0, Status::Infeasible),
            (Closed, true, true, false, 0, Status::Optimal),
            (Closed, false, true, false, 0, Status::NumericalError),
            (Closed, true, false, false, 2, Status::NumericalError),
            (Closed, false, false, false, 2, Status::NumericalError),
            (Closed, true, false, true, 0, Status::TimeLimit),
            (Deadline, true, false, false, 0, Status::TimeLimit),
            (NodeLimit, true, false, false, 3, Status::NodeLimit),
            (NodeLimit, true, false, true, 0, Status::TimeLimit),
            (Cancelled, true, false, true, 1, Status::Cancelled),
        ];
        for (ending, incumbent, leaf, timed_out, failures, expected) in cases {
            assert_eq!(
                final_status(ending, incumbent, leaf, timed_out, failures),
                expected,
                "{ending:?} {incumbent} {leaf} {timed_out} {failures}"
            );
        }
    }
}
