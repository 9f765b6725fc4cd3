//! The floor's exact method: branch-and-bound over boxes of environment policies (mathematics
//! section 13). A node's program (`floor_lp` over its boxes) bounds every decentralised design
//! whose `pi` lies in them from below; the fixed-policy program at the node's own `pi` is a
//! design, an upper bound. Nodes are split at the state and action where the loops' occupations
//! disagree most with the node's `pi`, at `pi`'s value, which cuts the node's point off in both
//! children. The two nodes of lowest bound are branched together; their children's programs,
//! each started from its parent's basis, are solved side by side (rayon), each with a solver of
//! its own, and read in order, so the search is the same on one core or many.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use super::problem::Floor;
use super::program::{FloorPoint, NamedBasis, Objective, floor_lp, loop_lp};
use super::vertices::{ActionBox, MIN_WIDTH};
use crate::control::Progress;
use crate::solve::branch::relative_gap;
use crate::solve::lp::{LpFailure, LpOutcome};
use crate::solve::options::SolveOptions;
use crate::solve::outcome::{Solver, Status};

/// A disagreement `|Z_i(r, s, a, p) - pi(a | s) W_i(r, s, p)|` summed below this is round-off:
/// the node's point is decentralised.
const DECENTRALISED: f64 = 1e-10;

/// A node is split at its own `pi(a | s)` unless that lies within this fraction of the box's
/// width from an end; then at the middle, so that no child is a sliver that cuts nothing off.
/// Measured by node counts on the bench's 20 random floors: 3,048 at 1%, 3,248 at 5%, 3,938 at
/// 20%.
const EDGE: f64 = 0.01;

/// A design: its cost, environment policy (`pi[s][a]`) and occupation measures.
#[derive(Debug, Clone, PartialEq)]
pub struct Incumbent {
    /// Its objective's value: its long-run cost, or minus a loop's log-contraction.
    pub cost: f64,
    /// `pi(a | s)` at `[s][a]`.
    pub pi: Vec<Vec<f64>>,
    /// The fixed-policy program's optimum at `pi`.
    pub point: FloorPoint,
}

/// What a floor search found.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// How it ended.
    pub status: Status,
    /// The best design found.
    pub incumbent: Option<Incumbent>,
    /// A proven lower bound on every decentralised design's cost.
    pub lower_bound: Option<f64>,
    /// Nodes whose program was solved.
    pub nodes: u64,
    /// LP solves.
    pub lp_solves: u64,
}

struct Node {
    bound: f64,
    boxes: Vec<ActionBox>,
    point: FloorPoint,
    /// Its program's optimal basis, where the engine gave one: its children start from it.
    basis: Option<NamedBasis>,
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
    /// Reversed: the max-heap pops the lowest bound first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

/// An LP's answer as the search sees it.
enum Solve {
    Optimal(f64, FloorPoint, Option<NamedBasis>),
    Infeasible,
    /// Cut short by the deadline or a cancellation.
    Stopped,
    /// Every engine failed.
    Failed,
}

struct Search<'f, 's, 'a> {
    floor: &'f Floor,
    objective: Objective,
    solver: &'s mut Solver<'a>,
    incumbent: Option<Incumbent>,
    failures: u64,
    stopped: bool,
}

impl<'f, 's, 'a> Search<'f, 's, 'a> {
    fn new(floor: &'f Floor, objective: Objective, solver: &'s mut Solver<'a>) -> Self {
        Self {
            floor,
            objective,
            solver,
            incumbent: None,
            failures: 0,
            stopped: false,
        }
    }

    /// The root: the program over the whole simplex at every state (the LP bound), with the
    /// design at its `pi` tried as the first incumbent, and the design at `start`'s policy
    /// too; the status when it has no optimum.
    fn root(&mut self, start: Option<&Incumbent>) -> Result<Node, Status> {
        let env = self.floor.environment();
        let na = env.n_actions();
        let boxes = vec![ActionBox::simplex(na); env.n_states()];
        match self.solve(&boxes) {
            Solve::Optimal(bound, point, basis) => {
                self.try_policy(policy_of(&point, &boxes), &point.nu(na));
                if let Some(start) = start {
                    self.try_policy(start.pi.clone(), &start.point.nu(na));
                }
                Ok(Node {
                    bound,
                    boxes,
                    point,
                    basis,
                })
            }
            Solve::Infeasible => Err(Status::Infeasible),
            Solve::Stopped => Err(self.solver.stopped()),
            Solve::Failed => Err(Status::NumericalError),
        }
    }

    fn solve(&mut self, boxes: &[ActionBox]) -> Solve {
        let solved = solve_program(self.floor, self.objective, self.solver, boxes, None);
        self.note(&solved);
        solved
    }

    /// The programs over `children`'s boxes, each started from its parent's basis, side by
    /// side (each a solve of its own, so that the cores of a small machine share the work), in
    /// order.
    fn solve_children(&mut self, children: &[(&[ActionBox], Option<&NamedBasis>)]) -> Vec<Solve> {
        let (floor, objective) = (self.floor, self.objective);
        let mut solvers: Vec<Solver> = children.iter().map(|_| self.solver.fork()).collect();
        let solved: Vec<Solve> = solvers
            .par_iter_mut()
            .zip(children.par_iter())
            .map(|(solver, (boxes, start))| solve_program(floor, objective, solver, boxes, *start))
            .collect();
        self.solver.solves += solvers.iter().map(|s| s.solves).sum::<u64>();
        solved.iter().for_each(|s| self.note(s));
        solved
    }

    /// Counts a stopped or failed solve.
    fn note(&mut self, solved: &Solve) {
        match solved {
            Solve::Stopped => self.stopped = true,
            Solve::Failed => self.failures += 1,
            Solve::Optimal(..) | Solve::Infeasible => {}
        }
    }

    /// The design at `pi`, whose environment has the stationary distribution `nu` (that of
    /// the point `pi` was read from, which meets the environment's balance), kept when it is
    /// the cheapest so far: the environment's cost, and each loop's own LP at `pi` and `nu`.
    /// Its failure costs a candidate, not the bound.
    fn try_policy(&mut self, pi: Vec<Vec<f64>>, nu: &[f64]) {
        let env = self.floor.environment();
        let (ns, na) = (env.n_states(), env.n_actions());
        let y: Vec<f64> = (0..ns * na)
            .map(|sa| nu[sa / na] * pi[sa / na][sa % na])
            .collect();
        let mut cost: f64 = (0..ns * na)
            .map(|sa| y[sa] * self.objective.environment(env, sa / na, sa % na))
            .sum();
        let (mut w, mut z) = (Vec::new(), Vec::new());
        for (i, l) in self.floor.loops.iter().enumerate() {
            let (lp, scale) = loop_lp(self.floor, i, &pi, nu, self.objective);
            let LpOutcome::Optimal { x, objective } = self.solver.solve(&lp) else {
                return;
            };
            cost += objective * scale;
            let np = l.spec.n_powers();
            let mut zi = vec![0.0; x.len() * na];
            for (k, v) in x.iter().enumerate() {
                let (rs, p) = (k / np, k % np);
                for a in 0..na {
                    zi[(rs * na + a) * np + p] = pi[rs % ns][a] * v.max(0.0);
                }
            }
            w.push(x.iter().map(|v| v.max(0.0)).collect());
            z.push(zi);
            // Every part of the cost is at least 0: past the incumbent already, it stays past.
            if self.objective == Objective::Cost && self.upper() <= cost {
                return;
            }
        }
        if self.incumbent.as_ref().is_none_or(|best| cost < best.cost) {
            self.incumbent = Some(Incumbent {
                cost,
                pi,
                point: FloorPoint { y, w, z },
            });
        }
    }

    fn upper(&self) -> f64 {
        self.incumbent.as_ref().map_or(f64::INFINITY, |i| i.cost)
    }
}

/// The children of `node`: its boxes split at the state and action where the loops disagree
/// most with the node's `pi`, at `pi`'s value (at the middle when that lies within [`EDGE`] of
/// an end); `None` when the node's point is decentralised already (its design is its bound) or
/// every box with disagreement is too small to split.
fn branch(floor: &Floor, node: &Node) -> Option<Vec<Vec<ActionBox>>> {
    let na = floor.environment().n_actions();
    let pi = policy_of(&node.point, &node.boxes);
    let gaps = disagreement(floor, &node.point, &pi);
    let sa = (0..gaps.len())
        .filter(|&sa| {
            let bx = &node.boxes[sa / na];
            bx.upper[sa % na] - bx.lower[sa % na] > MIN_WIDTH
        })
        .max_by(|x, y| gaps[*x].total_cmp(&gaps[*y]))
        .filter(|&sa| gaps[sa] > DECENTRALISED)?;
    let (s, a) = (sa / na, sa % na);
    let (lo, hi) = (node.boxes[s].lower[a], node.boxes[s].upper[a]);
    let width = hi - lo;
    let at = pi[s][a];
    let at = if at > lo + EDGE * width && at < hi - EDGE * width {
        at
    } else {
        0.5 * (lo + hi)
    };
    Some(
        node.boxes[s]
            .split(a, at)
            .into_iter()
            .flatten()
            .map(|child| {
                let mut boxes = node.boxes.clone();
                boxes[s] = child;
                boxes
            })
            .collect(),
    )
}

/// The program over `boxes` under `objective`, solved by `solver` from `start` (the parent's
/// basis), with its optimal basis by name.
fn solve_program(
    floor: &Floor,
    objective: Objective,
    solver: &mut Solver,
    boxes: &[ActionBox],
    start: Option<&NamedBasis>,
) -> Solve {
    let program = floor_lp(floor, boxes, objective);
    let start = start.map(|named| program.start(floor, named));
    let solved = solver.solve_from(&program.lp, start.as_ref());
    match solved.outcome {
        LpOutcome::Optimal { x, objective } => Solve::Optimal(
            objective * program.cost_scale,
            program.point(floor, &x),
            solved.basis.map(|b| program.named(floor, &b)),
        ),
        LpOutcome::Infeasible => Solve::Infeasible,
        LpOutcome::Failed(LpFailure::TimeLimit) => Solve::Stopped,
        LpOutcome::Failed(_) => Solve::Failed,
    }
}

/// `pi(a | s) = Y(s, a) / nu(s)` of a point; at a state without mass, the centre of its box.
pub fn policy_of(point: &FloorPoint, boxes: &[ActionBox]) -> Vec<Vec<f64>> {
    let na = boxes[0].lower.len();
    point
        .y
        .chunks(na)
        .zip(boxes)
        .map(|(row, bx)| {
            let nu: f64 = row.iter().sum();
            if nu > 1e-12 {
                row.iter().map(|y| y / nu).collect()
            } else {
                let vertices = bx.vertices();
                let k = vertices.len() as f64;
                (0..na)
                    .map(|a| vertices.iter().map(|v| v[a]).sum::<f64>() / k)
                    .collect()
            }
        })
        .collect()
}

/// How far each `(s, a)` of `point` is from decentralised: `sum_i w_i sum_{r, p}
/// |Z_i(r, s, a, p) - pi(a | s) W_i(r, s, p)|`, at `s * A + a`.
fn disagreement(floor: &Floor, point: &FloorPoint, pi: &[Vec<f64>]) -> Vec<f64> {
    let env = floor.environment();
    let (ns, na) = (env.n_states(), env.n_actions());
    let mut out = vec![0.0; ns * na];
    for (i, l) in floor.loops.iter().enumerate() {
        let (m, np) = (l.spec.n_rates(), l.spec.n_powers());
        for r in 0..m {
            for s in 0..ns {
                for p in 0..np {
                    let w = point.w[i][(r * ns + s) * np + p];
                    for a in 0..na {
                        let z = point.z[i][((r * ns + s) * na + a) * np + p];
                        out[s * na + a] += (z - pi[s][a] * w).abs();
                    }
                }
            }
        }
    }
    out
}

/// The LP method: the program without its decentralisation rows (a lower bound) and the design
/// at its `pi` (an upper bound), or at `start`'s where that is cheaper.
pub fn bounds(
    floor: &Floor,
    objective: Objective,
    start: Option<&Incumbent>,
    options: &SolveOptions,
    solver: &mut Solver,
) -> SearchResult {
    let mut search = Search::new(floor, objective, solver);
    let (status, lower_bound) = match search.root(start) {
        Ok(root) => {
            let status = match search.incumbent.as_ref() {
                Some(best) if relative_gap(best.cost, root.bound) <= options.gap => Status::Optimal,
                Some(_) => Status::Feasible,
                None => Status::BoundOnly,
            };
            let bound = search
                .incumbent
                .as_ref()
                .map_or(root.bound, |i| root.bound.min(i.cost));
            (status, Some(bound))
        }
        Err(status) => (status, None),
    };
    SearchResult {
        status,
        lower_bound,
        incumbent: search.incumbent,
        nodes: 1,
        lp_solves: search.solver.solves,
    }
}

/// The exact method: branch-and-bound to a relative gap of `options.gap`, `start`'s policy
/// tried as an incumbent at the root.
pub fn branch_and_bound(
    floor: &Floor,
    objective: Objective,
    start: Option<&Incumbent>,
    options: &SolveOptions,
    solver: &mut Solver,
) -> SearchResult {
    let na = floor.environment().n_actions();
    let mut search = Search::new(floor, objective, solver);
    let mut nodes = 1u64;
    let first = match search.root(start) {
        Ok(root) => root,
        Err(status) => {
            return SearchResult {
                status,
                incumbent: None,
                lower_bound: None,
                nodes,
                lp_solves: search.solver.solves,
            };
        }
    };
    // Bounds of nodes closed without being split (pruned within the gap, or too small to
    // split): the final bound cannot exceed them.
    let mut closed = f64::INFINITY;
    // Whether a node too small to split was closed with a bound and no design below it: then
    // infeasibility is not proven.
    let mut unproven = false;
    let mut open = BinaryHeap::from([first]);
    let ending = loop {
        let lower = open.peek().map_or(f64::INFINITY, |n| n.bound).min(closed);
        let upper = search.upper();
        let control = search.solver.control;
        control.report(&Progress::Search {
            nodes,
            lp_solves: search.solver.solves,
            incumbent: upper.is_finite().then_some(upper),
            bound: lower.is_finite().then_some(lower),
            gap: (upper.is_finite() && lower.is_finite()).then(|| relative_gap(upper, lower)),
            elapsed: control.elapsed(),
        });
        if open.is_empty() || (upper.is_finite() && relative_gap(upper, lower) <= options.gap) {
            break None;
        }
        if control.is_cancelled() {
            break Some(Status::Cancelled);
        }
        if control.is_expired() {
            break Some(Status::TimeLimit);
        }
        if nodes >= options.max_nodes {
            break Some(Status::NodeLimit);
        }
        let node = open.pop().expect("checked non-empty");
        if upper.is_finite() && relative_gap(upper, node.bound) <= options.gap {
            closed = closed.min(node.bound);
            continue;
        }
        let Some(children) = branch(floor, &node) else {
            // Decentralised already (its design is its bound), or too small to split.
            closed = closed.min(node.bound);
            unproven |= search.incumbent.is_none();
            continue;
        };
        let mut branched = vec![(node, children)];
        // The next node by bound is branched with this one, when it is not closed already: the
        // programs of both nodes' children are solved side by side, so that the cores stay busy
        // while the longest of them runs.
        if let Some(next) = open.peek()
            && !(upper.is_finite() && relative_gap(upper, next.bound) <= options.gap)
        {
            let next = open.pop().expect("peeked");
            match branch(floor, &next) {
                Some(children) => branched.push((next, children)),
                None => {
                    closed = closed.min(next.bound);
                    unproven |= search.incumbent.is_none();
                }
            }
        }
        let programs: Vec<(&[ActionBox], Option<&NamedBasis>)> = branched
            .iter()
            .flat_map(|(node, children)| {
                children
                    .iter()
                    .map(|boxes| (boxes.as_slice(), node.basis.as_ref()))
            })
            .collect();
        let mut solved = search.solve_children(&programs).into_iter();
        for (node, children) in branched {
            for (boxes, solved) in children.into_iter().zip(solved.by_ref()) {
                nodes += 1;
                match solved {
                    Solve::Optimal(bound, point, basis) => {
                        if relative_gap(search.upper(), bound) > options.gap {
                            search.try_policy(policy_of(&point, &boxes), &point.nu(na));
                        }
                        if search.upper().is_finite()
                            && relative_gap(search.upper(), bound) <= options.gap
                        {
                            closed = closed.min(bound);
                        } else {
                            open.push(Node {
                                bound,
                                boxes,
                                point,
                                basis,
                            });
                        }
                    }
                    Solve::Infeasible => {}
                    // The node is lost; its parent's bound holds it.
                    Solve::Stopped | Solve::Failed => closed = closed.min(node.bound),
                }
            }
        }
    };
    let lower = open.peek().map_or(f64::INFINITY, |n| n.bound).min(closed);
    let upper = search.upper();
    let status = match ending {
        _ if search.stopped && search.solver.control.is_cancelled() => Status::Cancelled,
        Some(Status::TimeLimit | Status::NodeLimit)
            if search.failures == 0
                && upper.is_finite()
                && relative_gap(upper, lower) <= options.gap =>
        {
            Status::Optimal
        }
        Some(limit) => limit,
        None if search.stopped => Status::TimeLimit,
        None if search.failures > 0 => Status::NumericalError,
        None if search.incumbent.is_some() => Status::Optimal,
        None if unproven => Status::NumericalError,
        None => Status::Infeasible,
    };
    SearchResult {
        status,
        lower_bound: lower.is_finite().then(|| lower.min(upper)),
        incumbent: search.incumbent,
        nodes,
        lp_solves: search.solver.solves,
    }
}
