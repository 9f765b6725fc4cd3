//! Co-design under the almost-sure certificate of the box-quantizer loop (mathematics section 9):
//! the rate marginals `m_r` of the occupation measure are the chain's rate frequencies, so the
//! condition `sum_r m_r ln(1/lambda_r) >= L_b T` is one linear row and the whole design is one
//! LP, in either model, for any number of rates.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::lp::{LinearProgram, LpFailure, LpOutcome, Sense};
use super::outcome::{MethodResult, Solver, Status};
use super::program::OccupationProgram;
use super::report::SolvedPolicy;
use crate::model::{Distribution, Policy, Spec};

/// Relative slack kept below the largest certified interval when the cheapest policy at it is
/// sought: the LP's own feasibility tolerance, so that the second LP is not infeasible by
/// round-off.
const AT_THE_LARGEST: f64 = 1e-9;

/// What interval to design for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntervalTarget {
    /// The cheapest policy certified at this interval, seconds.
    Interval(f64),
    /// The largest certified interval, and the cheapest policy at it.
    Largest,
}

/// `sum_r ln(1/lambda_r) m_r(x)` as a linear form.
pub(super) fn contraction_form(program: &OccupationProgram) -> Vec<(usize, f64)> {
    program
        .marginal
        .iter()
        .zip(&program.lambda_sq)
        .flat_map(|(form, l2)| {
            let weight = -0.5 * l2.ln();
            form.iter().map(move |(v, c)| (*v, weight * c))
        })
        .collect()
}

/// The base program plus the almost-sure row at `interval_s`.
pub fn almost_sure_lp(
    program: &OccupationProgram,
    growth_rate: f64,
    interval_s: f64,
) -> LinearProgram {
    let mut lp = program.base.clone();
    lp.add_row(
        contraction_form(program),
        Sense::Ge,
        growth_rate * interval_s,
    );
    lp
}

/// Solves the almost-sure design; returns the result and the interval it designed for (the
/// largest certified one for [`IntervalTarget::Largest`]).
pub fn almost_sure(
    program: &OccupationProgram,
    growth_rate: f64,
    target: IntervalTarget,
    solver: &mut Solver,
) -> (MethodResult, Option<f64>) {
    let interval_s = match target {
        IntervalTarget::Interval(t) => t,
        IntervalTarget::Largest => {
            let mut widest = program.base.clone();
            widest.cost = vec![0.0; widest.n_vars()];
            for (v, c) in contraction_form(program) {
                widest.cost[v] -= c;
            }
            match solver.solve(&widest) {
                // No policy shrinks the box (every reachable rate has lambda = 1, say): no
                // positive interval is certified, as the trade-off curve says too.
                LpOutcome::Optimal { objective, .. } if -objective <= 0.0 => {
                    return (
                        MethodResult {
                            lp_solves: solver.solves,
                            ..MethodResult::bare(Status::Infeasible)
                        },
                        None,
                    );
                }
                LpOutcome::Optimal { objective, .. } => {
                    (-objective / growth_rate) * (1.0 - AT_THE_LARGEST)
                }
                other => return (failed(other, solver), None),
            }
        }
    };
    let outcome = solver.solve(&almost_sure_lp(program, growth_rate, interval_s));
    let result = match outcome {
        LpOutcome::Optimal { x, objective } => MethodResult {
            x: Some(x),
            lower_bound: Some(objective * program.cost_scale),
            lp_solves: solver.solves,
            ..MethodResult::bare(Status::Optimal)
        },
        other => failed(other, solver),
    };
    (result, Some(interval_s))
}

fn failed(outcome: LpOutcome, solver: &Solver) -> MethodResult {
    let status = match outcome {
        LpOutcome::Infeasible => Status::Infeasible,
        LpOutcome::Failed(LpFailure::TimeLimit) => solver.stopped(),
        _ => Status::NumericalError,
    };
    MethodResult {
        lp_solves: solver.solves,
        ..MethodResult::bare(status)
    }
}

/// Where the occupation measure has no mass (a joint-model state whose row is uniform), chooses
/// the action and power that lead soonest into the states that have mass: backwards from them,
/// each such state takes the deterministic `(a, p)` with the largest probability of entering the
/// states already settled. Uniform rows can create closed classes the LP never saw; steered
/// rows lead into the certified one. Returns the steered `(r, s)` states.
///
/// Each round settles the unsettled state and choice of largest entering probability (the
/// first in `(r, s)`, then `(a, p)`, order among equals). The probabilities are kept in a
/// priority queue and recomputed only for the predecessors of the state just settled, each as
/// the same sum in the same order as a full rescan would form, so the choices are those of a
/// rescan at every round, in time near-linear in the chain's transitions (a rescan per round
/// was cubic: 3 s of a 14 x 14 floor's 3.1 s).
pub fn steer_unvisited(spec: &Spec, solved: &mut SolvedPolicy) -> Vec<(usize, usize)> {
    let Some(joint) = solved.joint.as_mut() else {
        return Vec::new();
    };
    let (_, ns, na, np) = spec.dims();
    let width = na * np;
    let mut settled = vec![true; joint.len() / width];
    for (r, s) in solved
        .uniform
        .iter()
        .filter_map(|(r, s)| r.map(|r| (r, *s)))
    {
        settled[r * ns + s] = false;
    }
    if settled.iter().all(|s| *s) {
        return Vec::new();
    }
    let (channel, env) = (spec.channel(), spec.environment());
    // The environment's moves, sparse: (next state, probability), ascending.
    let moves: Vec<&[(usize, f64)]> = (0..ns * na)
        .map(|sa| env.successors(sa / na, sa % na))
        .collect();
    // P(enter the settled states | y, a, p): one running sum over (r2, s2) in order, the
    // settled ones only (the zero terms a dense scan adds change no sum).
    let enter = |settled: &[bool], y: usize, choice: usize| -> f64 {
        let (r, s, a, p) = (y / ns, y % ns, choice / np, choice % np);
        let moves = moves[s * na + a];
        channel
            .next_rate(r, s, p)
            .iter()
            .enumerate()
            .flat_map(|(r2, pr)| {
                moves
                    .iter()
                    .filter(move |(s2, _)| settled[r2 * ns + s2])
                    .map(move |(_, ps)| pr * ps)
            })
            .sum()
    };
    // Who can enter each state: its predecessors (y, choice), once each.
    let mut predecessors: Vec<Vec<(usize, usize)>> = vec![Vec::new(); settled.len()];
    for y in (0..settled.len()).filter(|&y| !settled[y]) {
        let (r, s) = (y / ns, y % ns);
        for choice in 0..width {
            let (a, p) = (choice / np, choice % np);
            for (r2, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                if *pr > 0.0 {
                    for (s2, _) in moves[s * na + a] {
                        let z = r2 * ns + s2;
                        if predecessors[z].last() != Some(&(y, choice)) {
                            predecessors[z].push((y, choice));
                        }
                    }
                }
            }
        }
    }
    // Largest probability first; among equals the smallest (y, choice), as a rescan finds.
    let mut queue: BinaryHeap<(OrderedProb, Reverse<(usize, usize)>)> = BinaryHeap::new();
    let mut current = vec![0.0; settled.len() * width];
    for y in (0..settled.len()).filter(|&y| !settled[y]) {
        for choice in 0..width {
            let e = enter(&settled, y, choice);
            current[y * width + choice] = e;
            if e > 0.0 {
                queue.push((OrderedProb(e), Reverse((y, choice))));
            }
        }
    }
    let mut steered = Vec::new();
    while let Some((OrderedProb(e), Reverse((y, choice)))) = queue.pop() {
        if settled[y] || current[y * width + choice] != e {
            continue;
        }
        let row = &mut joint[y * width..(y + 1) * width];
        row.fill(0.0);
        row[choice] = 1.0;
        settled[y] = true;
        steered.push((y / ns, y % ns));
        for &(w, c) in &predecessors[y] {
            if !settled[w] {
                let e = enter(&settled, w, c);
                if e != current[w * width + c] {
                    current[w * width + c] = e;
                    queue.push((OrderedProb(e), Reverse((w, c))));
                }
            }
        }
    }
    if !steered.is_empty() {
        let mut was_steered = vec![false; settled.len()];
        for &(r, s) in &steered {
            was_steered[r * ns + s] = true;
        }
        solved
            .uniform
            .retain(|(r, s)| !r.is_some_and(|r| was_steered[r * ns + *s]));
        for &(r, s) in &steered {
            let y = r * ns + s;
            let row = &joint[y * width..(y + 1) * width];
            for p in 0..np {
                solved.power_by_state[y * np + p] = (0..na).map(|a| row[a * np + p]).sum();
            }
        }
        let rows = joint
            .chunks(width)
            .map(|row| Distribution::parse("policy", row.to_vec()).expect("a distribution"))
            .collect();
        solved.policy = Policy::joint(spec, rows);
    }
    steered
}

/// A probability ordered by `total_cmp`, for the priority queue.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedProb(f64);

impl Eq for OrderedProb {}

impl PartialOrd for OrderedProb {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedProb {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
