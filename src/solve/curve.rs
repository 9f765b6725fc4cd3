//! The almost-sure design's whole trade-off curve (mathematics section 9): the least cost `f(T)`
//! of a policy certified at interval `T` is the optimum of an LP whose one almost-sure row has
//! right-hand side `L_b T`, so `f` is convex and piecewise linear in `T`. Its breakpoints are
//! the vertices of the lower boundary of the occupation polytope's image under
//! `x -> (g(x) / L_b, c(x))`, where `g` is the contraction form: each is found by one LP with the
//! weighted cost `c - mu g` (Eisner and Severance's bisection of a piecewise-linear curve), so
//! the breakpoints are exact to the LP's tolerance rather than sampled.

use super::almost_sure::contraction_form;
use super::lp::{LinearProgram, LpOutcome, Sense};
use super::outcome::{Solver, Status};
use super::program::OccupationProgram;

/// Most vertices a curve may have before its bisection stops (a curve of a policy program has a
/// handful; this bounds the work of a degenerate one).
pub const MAX_VERTICES: usize = 256;

/// Relative slack under which a point counts as on a segment: the LP's own tolerance.
const ON_SEGMENT: f64 = 1e-9;

/// A vertex of the curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Vertex {
    /// The interval, seconds.
    pub interval_s: f64,
    /// The least cost of a policy certified there, `(communication, control)`.
    pub cost: (f64, f64),
}

impl Vertex {
    /// The total cost there, communication plus control.
    pub fn total_cost(&self) -> f64 {
        self.cost.0 + self.cost.1
    }
}

/// The curve from interval 0 to the largest certified one.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// `optimal`, `infeasible` (no positive interval can be certified), `time_limit` or
    /// `numerical_error` (the vertices found so far are kept).
    pub status: Status,
    /// The vertices by increasing interval: the start (interval 0), every breakpoint, the end
    /// (the largest certified interval).
    pub vertices: Vec<Vertex>,
    /// LP solves.
    pub lp_solves: u64,
}

/// A point of the image: the interval it certifies, its objective in program units, and the
/// occupation measure.
#[derive(Debug, Clone)]
struct Image {
    interval_s: f64,
    objective: f64,
    x: Vec<f64>,
}

/// The almost-sure trade-off curve of `program` for a box growing at `growth_rate` (`L_b`).
pub fn almost_sure_curve(
    program: &OccupationProgram,
    growth_rate: f64,
    solver: &mut Solver,
) -> Curve {
    let form = contraction_form(program);
    let image = |x: Vec<f64>| Image {
        interval_s: super::program::eval(&form, &x) / growth_rate,
        objective: program.base.objective(&x),
        x,
    };
    let finish = |status, images: Vec<Image>, solver: &Solver| Curve {
        status,
        vertices: vertices_from(program, &images),
        lp_solves: solver.solves,
    };
    // min c'x - w g'x over the base polytope.
    let weighted = |w: f64| {
        let mut lp = program.base.clone();
        for &(v, c) in &form {
            lp.cost[v] -= w * c;
        }
        lp
    };
    let solve = |lp: &LinearProgram, solver: &mut Solver| match solver.solve(lp) {
        LpOutcome::Optimal { x, .. } => Ok(x),
        LpOutcome::Infeasible => Err(Status::Infeasible),
        LpOutcome::Failed(super::lp::LpFailure::TimeLimit) => Err(solver.stopped()),
        LpOutcome::Failed(_) => Err(Status::NumericalError),
    };
    // The right end: the largest g, and the cheapest point there.
    let mut widest = weighted(0.0);
    widest.cost = vec![0.0; widest.n_vars()];
    for &(v, c) in &form {
        widest.cost[v] -= c;
    }
    let right = match solve(&widest, solver) {
        Ok(x) => image(x),
        Err(status) => return finish(status, vec![], solver),
    };
    if right.interval_s <= 0.0 {
        return finish(Status::Infeasible, vec![], solver);
    }
    let mut at_right = program.base.clone();
    at_right.add_row(
        form.clone(),
        Sense::Ge,
        growth_rate * right.interval_s * (1.0 - ON_SEGMENT),
    );
    let right = match solve(&at_right, solver) {
        Ok(x) => image(x),
        Err(status) => return finish(status, vec![], solver),
    };
    // The left end: the cheapest point, and the largest g among the cheapest.
    let cheapest = match solve(&program.base, solver) {
        Ok(x) => image(x),
        Err(status) => return finish(status, vec![], solver),
    };
    let mut among_cheapest = widest.clone();
    among_cheapest.add_row(
        program.base.cost.iter().copied().enumerate().collect(),
        Sense::Le,
        cheapest.objective + ON_SEGMENT * cheapest.objective.abs().max(1.0),
    );
    let widest_cheap = match solve(&among_cheapest, solver) {
        Ok(x) => image(x),
        Err(status) => return finish(status, vec![], solver),
    };
    // That point's cost may sit up to the slack above the cheapest; the cheapest point that
    // certifies its interval has the flat part's true cost (the one a co-design there returns).
    let mut at_left = program.base.clone();
    let g_left = growth_rate * widest_cheap.interval_s;
    at_left.add_row(form.clone(), Sense::Ge, g_left - ON_SEGMENT * g_left.abs());
    let left = match solve(&at_left, solver) {
        Ok(x) => image(x),
        Err(status) => return finish(status, vec![], solver),
    };
    // Where the cheapest point certifies less than `left`, the curve rises within the slack
    // between them: both are vertices, so the start costs exactly the cheapest.
    let mut done = if cheapest.interval_s < left.interval_s && cheapest.objective < left.objective {
        vec![cheapest, left.clone()]
    } else {
        vec![left.clone()]
    };
    if right.interval_s <= left.interval_s * (1.0 + ON_SEGMENT) {
        return finish(Status::Optimal, done, solver);
    }
    // Bisection: each segment's slope weights the cost; a point below the segment is a vertex.
    let mut todo = vec![(left, right)];
    while let Some((a, b)) = todo.pop() {
        if done.len() + todo.len() + 1 >= MAX_VERTICES || solver.control.is_expired() {
            done.push(b);
            done.extend(todo.into_iter().map(|(_, b)| b));
            done.sort_by(|p, q| p.interval_s.total_cmp(&q.interval_s));
            return finish(Status::TimeLimit, done, solver);
        }
        // In program units of g: slope of the objective per unit of g.
        let w = (b.objective - a.objective) / (growth_rate * (b.interval_s - a.interval_s));
        let m = match solve(&weighted(w), solver) {
            Ok(x) => image(x),
            Err(status) => {
                done.push(b);
                done.sort_by(|p, q| p.interval_s.total_cmp(&q.interval_s));
                return finish(status, done, solver);
            }
        };
        let on_line = a.objective - w * growth_rate * a.interval_s;
        let value = m.objective - w * growth_rate * m.interval_s;
        let below = value < on_line - ON_SEGMENT * on_line.abs().max(a.objective.abs()).max(1.0);
        let inside = m.interval_s > a.interval_s && m.interval_s < b.interval_s;
        if below && inside {
            todo.push((m.clone(), b));
            todo.push((a, m));
        } else {
            done.push(b);
        }
    }
    done.sort_by(|p, q| p.interval_s.total_cmp(&q.interval_s));
    finish(Status::Optimal, done, solver)
}

/// The vertices at nonnegative intervals, in real cost units, starting at interval 0: where the
/// cheapest policy certifies no positive interval the start is on the first segment that
/// crosses 0, and it is flat before the first vertex otherwise.
fn vertices_from(program: &OccupationProgram, images: &[Image]) -> Vec<Vertex> {
    let vertex = |interval_s: f64, x: &[f64]| Vertex {
        interval_s,
        cost: program.cost_breakdown(x),
    };
    let Some(first_positive) = images.iter().position(|p| p.interval_s > 0.0) else {
        return vec![];
    };
    let mut out = Vec::with_capacity(images.len() + 1);
    if first_positive == 0 {
        out.push(vertex(0.0, &images[0].x));
    } else {
        // The segment from a vertex at T_a <= 0 to one at T_b > 0 passes 0 at weight
        // t = -T_a / (T_b - T_a): the convex combination of their points is optimal there.
        let (a, b) = (&images[first_positive - 1], &images[first_positive]);
        let t = -a.interval_s / (b.interval_s - a.interval_s);
        let x: Vec<f64> = a.x.iter().zip(&b.x).map(|(p, q)| p + t * (q - p)).collect();
        out.push(vertex(0.0, &x));
    }
    out.extend(
        images[first_positive..]
            .iter()
            .map(|p| vertex(p.interval_s, &p.x)),
    );
    drop_collinear(out)
}

/// The vertices without those on the segment between their neighbours (within the LP's
/// tolerance): points the search met on a segment, not breakpoints.
fn drop_collinear(vertices: Vec<Vertex>) -> Vec<Vertex> {
    let total = |v: &Vertex| v.cost.0 + v.cost.1;
    let mut out: Vec<Vertex> = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let (Some(a), Some(b)) = (out.last(), vertices.get(i + 1)) else {
            out.push(v.clone());
            continue;
        };
        let t = (v.interval_s - a.interval_s) / (b.interval_s - a.interval_s);
        let on_chord = total(a) + t * (total(b) - total(a));
        if (total(v) - on_chord).abs() > ON_SEGMENT * total(v).abs().max(1.0) {
            out.push(v.clone());
        }
    }
    out
}
