//! Many loops on one floor (mathematics section 13): every loop's radio and the shared
//! environment co-designed together, each loop certified almost surely at its own interval.

mod problem;
mod program;
mod search;
mod steer;
mod verify;
mod vertices;

use std::time::Duration;

pub use problem::{Floor, FloorLoop};
pub use verify::{FloorPolicy, LoopCheck, check_floor, check_loop, evaluated_cost};
pub use vertices::MAX_EXACT_ACTIONS;

use program::Objective;
use search::{Incumbent, SearchResult};

use super::branch::relative_gap;
use super::lp::LpEngine;
use super::options::SolveOptions;
use super::outcome::{Solver, Status};
use super::verification::COST_TOLERANCE;
use crate::control::Control;
use crate::model::Distribution;

/// Mass below this is round-off: the state is not visited.
const NO_MASS: f64 = 1e-12;

/// Relative slack kept below the largest interval found when the cheapest design at it is
/// sought, so that the second search is not infeasible by round-off (as for one loop).
const AT_THE_LARGEST: f64 = 1e-9;

/// Which method solves a floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloorMethod {
    /// Branch-and-bound over the environment's policy to a certified gap.
    Exact,
    /// The LP bound and the design at its environment policy, with the gap between them.
    Lp,
}

/// What the design gives one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopDesign {
    /// Its long-run communication cost (unweighted).
    pub communication_cost: f64,
    /// Its stationary rate frequencies `m_r`.
    pub rate_frequency: Vec<f64>,
    /// The almost-sure MATI of the design's rate frequencies, `sum_r m_r ln(1/lambda_r) / L_b`.
    pub mati_s: f64,
    /// The loop re-evaluated from the returned policies.
    pub check: LoopCheck,
    /// Whether the evaluated communication and control costs are the program's, within
    /// [`COST_TOLERANCE`] relative.
    pub matches_program: bool,
    /// `(rate, state)` rows without mass steered toward the visited ones.
    pub steered: Vec<(usize, usize)>,
}

/// The answer to a floor co-design.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorDesign {
    /// How the solve ended.
    pub status: Status,
    /// The method used.
    pub method: FloorMethod,
    /// The design's long-run total cost: control plus every loop's weighted communication.
    pub cost: Option<f64>,
    /// Its control cost.
    pub control_cost: Option<f64>,
    /// A proven lower bound on every decentralised design's cost.
    pub lower_bound: Option<f64>,
    /// Relative gap between `cost` and `lower_bound`.
    pub gap: Option<f64>,
    /// The policies.
    pub policy: Option<FloorPolicy>,
    /// Per loop, what the design gives it (with a policy).
    pub loops: Vec<LoopDesign>,
    /// Environment states without mass whose rows were steered toward the visited ones.
    pub steered_states: Vec<usize>,
    /// Nodes whose program was solved.
    pub nodes: u64,
    /// LP solves.
    pub lp_solves: u64,
    /// Wall-clock time.
    pub elapsed: Duration,
    /// With a loop whose interval is maximised: the interval designed for and a proven bound on
    /// every decentralised design's largest.
    pub largest_interval: Option<LargestInterval>,
}

/// The largest interval a floor's maximised loop is certified at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LargestInterval {
    /// The loop's index.
    pub loop_index: usize,
    /// The interval designed for, seconds: certified by the design found.
    pub interval_s: f64,
    /// No decentralised design certifies the loop at more than this, seconds.
    pub bound_s: f64,
}

impl FloorDesign {
    /// Whether every loop's check passed: its costs the program's and every closed class it
    /// reaches certified; `None` without a policy.
    pub fn verified(&self) -> Option<bool> {
        self.policy.as_ref().map(|_| {
            self.loops
                .iter()
                .all(|l| l.matches_program && l.check.all_classes_certified)
        })
    }
}

/// Co-designs `floor` by `method` under `control`. With a maximised loop, first the largest
/// interval it can be certified at (the same search under [`Objective::Contraction`]), then the
/// cheapest design at it.
pub fn floor_codesign(
    floor: &Floor,
    method: FloorMethod,
    options: &SolveOptions,
    control: &Control,
    engine: &dyn LpEngine,
) -> FloorDesign {
    let mut solver = Solver::new(engine, control);
    let search = |floor: &Floor, objective, start, solver: &mut Solver| match method {
        FloorMethod::Exact => search::branch_and_bound(floor, objective, start, options, solver),
        FloorMethod::Lp => search::bounds(floor, objective, start, options, solver),
    };
    let mut largest = None;
    let result = match floor.maximized {
        None => search(floor, Objective::Cost, None, &mut solver),
        Some(j) => {
            let widest = search(floor, Objective::Contraction(j), None, &mut solver);
            let l = &floor.loops[j];
            match widest.incumbent.as_ref().map(|i| -i.cost) {
                // No design shrinks the loop's box: no positive interval is certified.
                Some(contraction) if contraction > 0.0 => {
                    let interval_s = contraction / l.growth_rate * (1.0 - AT_THE_LARGEST);
                    let bound_s = widest
                        .lower_bound
                        .map_or(f64::INFINITY, |b| (-b / l.growth_rate).max(interval_s));
                    largest = Some(LargestInterval {
                        loop_index: j,
                        interval_s,
                        bound_s,
                    });
                    let mut at_largest = floor.clone();
                    at_largest.loops[j].interval_s = interval_s;
                    at_largest.maximized = None;
                    // The widest design certifies the interval: the search starts from it.
                    let cheapest = search(
                        &at_largest,
                        Objective::Cost,
                        widest.incumbent.as_ref(),
                        &mut solver,
                    );
                    after_widest(&widest, cheapest)
                }
                Some(_) => SearchResult {
                    status: Status::Infeasible,
                    incumbent: None,
                    lower_bound: None,
                    ..widest
                },
                None => SearchResult {
                    lower_bound: None,
                    ..widest
                },
            }
        }
    };
    let mut design = FloorDesign {
        status: result.status,
        method,
        cost: None,
        control_cost: None,
        lower_bound: result.lower_bound,
        gap: None,
        policy: None,
        loops: Vec::new(),
        steered_states: Vec::new(),
        nodes: result.nodes,
        lp_solves: solver.solves,
        elapsed: Duration::ZERO,
        largest_interval: largest,
    };
    if let Some(incumbent) = &result.incumbent {
        let mut designed = floor.clone();
        if let Some(l) = largest {
            designed.loops[l.loop_index].interval_s = l.interval_s;
        }
        fill_design(&designed, incumbent, &mut design);
    }
    design.gap = design
        .cost
        .zip(design.lower_bound)
        .map(|(c, b)| relative_gap(c, b));
    design.elapsed = control.elapsed();
    design
}

/// The cheapest design at the largest interval, after the search for that interval: its nodes
/// are both searches', and where the first stopped at a limit the interval is not proven the
/// largest, so that limit is the status.
fn after_widest(widest: &SearchResult, cheapest: SearchResult) -> SearchResult {
    let status = match widest.status {
        Status::TimeLimit | Status::NodeLimit | Status::Cancelled | Status::NumericalError => {
            widest.status
        }
        _ => cheapest.status,
    };
    SearchResult {
        status,
        nodes: widest.nodes + cheapest.nodes,
        ..cheapest
    }
}

/// The policies, costs and checks of `incumbent`.
fn fill_design(floor: &Floor, incumbent: &Incumbent, design: &mut FloorDesign) {
    let env = floor.environment();
    let (ns, na) = (env.n_states(), env.n_actions());
    let point = &incumbent.point;
    let nu = point.nu(na);
    let mut pi = incumbent.pi.clone();
    let mut settled: Vec<bool> = nu.iter().map(|m| *m > NO_MASS).collect();
    let steered = steer::steer(&mut settled, na, |s, a| env.successors(s, a).to_vec());
    for &(s, a) in &steered {
        pi[s] = (0..na).map(|b| if b == a { 1.0 } else { 0.0 }).collect();
    }
    design.steered_states = steered.into_iter().map(|(s, _)| s).collect();
    let environment: Vec<Distribution> = pi.iter().map(|row| distribution(row)).collect();
    let control_cost: f64 = (0..ns * na)
        .map(|sa| point.y[sa] * env.cost(sa / na, sa % na))
        .sum();
    let mut total = control_cost;
    let mut power = Vec::new();
    for (i, l) in floor.loops.iter().enumerate() {
        let (m, np) = (l.spec.n_rates(), l.spec.n_powers());
        let w = &point.w[i];
        let mut rows: Vec<Vec<f64>> = (0..m * ns)
            .map(|y| {
                let mass: f64 = w[y * np..(y + 1) * np].iter().sum();
                if mass > NO_MASS {
                    w[y * np..(y + 1) * np].iter().map(|v| v / mass).collect()
                } else {
                    vec![1.0 / np as f64; np]
                }
            })
            .collect();
        let mut settled: Vec<bool> = (0..m * ns)
            .map(|y| w[y * np..(y + 1) * np].iter().sum::<f64>() > NO_MASS)
            .collect();
        let channel = l.spec.channel();
        let moves: Vec<Vec<(usize, f64)>> =
            (0..ns).map(|s| env.mixed_successors(s, &pi[s])).collect();
        let steered = steer::steer(&mut settled, np, |y, p| {
            let (r, s) = (y / ns, y % ns);
            let next_rate = channel.next_rate(r, s, p);
            next_rate
                .iter()
                .enumerate()
                .filter(|(_, pr)| **pr > 0.0)
                .flat_map(|(r2, pr)| moves[s].iter().map(move |&(s2, q)| (r2 * ns + s2, pr * q)))
                .collect()
        });
        for &(y, p) in &steered {
            rows[y] = (0..np).map(|b| if b == p { 1.0 } else { 0.0 }).collect();
        }
        let communication_cost: f64 = (0..m * ns * np)
            .map(|k| w[k] * l.spec.comm_cost(k / np / ns, k / np % ns, k % np))
            .sum();
        total += l.weight * communication_cost;
        let mut rate_frequency = vec![0.0; m];
        for (k, v) in w.iter().enumerate() {
            rate_frequency[k / np / ns] += v;
        }
        let log_contraction: f64 = rate_frequency
            .iter()
            .zip(l.log_contraction())
            .map(|(f, c)| f * c)
            .sum();
        let power_rows: Vec<Distribution> = rows.iter().map(|row| distribution(row)).collect();
        let check = check_loop(floor, l, &environment, &power_rows);
        let close = |a: f64, b: f64| (a - b).abs() <= COST_TOLERANCE * a.abs().max(1.0);
        let matches_program = check
            .costs
            .as_ref()
            .is_ok_and(|(c, m)| close(communication_cost, *c) && close(control_cost, *m));
        power.push(power_rows);
        design.loops.push(LoopDesign {
            communication_cost,
            rate_frequency,
            mati_s: (log_contraction / l.growth_rate).max(0.0),
            check,
            matches_program,
            steered: steered.into_iter().map(|(y, _)| (y / ns, y % ns)).collect(),
        });
    }
    design.cost = Some(total);
    design.control_cost = Some(control_cost);
    design.lower_bound = design.lower_bound.map(|b| b.min(total));
    design.policy = Some(FloorPolicy { environment, power });
}

/// A row of probabilities, renormalised against round-off, as a distribution.
fn distribution(row: &[f64]) -> Distribution {
    let sum: f64 = row.iter().sum();
    Distribution::parse("policy", row.iter().map(|p| p / sum).collect()).expect("a distribution")
}
