//! The floor's program over a box of environment policies (mathematics section 13). At each state
//! `s` the box's vertices `v_1..v_K` span every `pi(. | s)` it holds, and loop `i`'s occupation
//! `Z_i(r, s, ., p)` is written `sum_k theta_i(r, s, p, k) v_k`: over the whole simplex that is
//! the LP bound (the vertices are the unit vectors), over one policy the fixed-policy LP, and
//! between them a relaxation of the decentralised program that tightens as the box shrinks.

use super::problem::{Floor, FloorLoop};
use super::vertices::ActionBox;
use crate::model::Environment;
use crate::solve::lp::{Basis, LinearProgram, Sense};

/// What a floor's program minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The floor's cost: control plus every loop's weighted communication.
    Cost,
    /// Minus loop `j`'s log-contraction per transmission, its own certificate row left out:
    /// the largest interval it can be certified at (times its `L_b`) while every other loop
    /// keeps its own.
    Contraction(usize),
}

impl Objective {
    /// The cost of `Y(s, a)`.
    pub fn environment(self, env: &Environment, s: usize, a: usize) -> f64 {
        match self {
            Objective::Cost => env.cost(s, a),
            Objective::Contraction(_) => 0.0,
        }
    }

    /// The cost of loop `i`'s mass at `(r, s, p)`.
    pub fn mass(self, i: usize, l: &FloorLoop, r: usize, s: usize, p: usize) -> f64 {
        match self {
            Objective::Cost => l.weight * l.spec.comm_cost(r, s, p),
            Objective::Contraction(j) if j == i => -l.log_contraction()[r],
            Objective::Contraction(_) => 0.0,
        }
    }

    /// The right-hand side of loop `i`'s certificate row: vacuous for the loop whose
    /// contraction is the objective (its masses sum to 1, so its left-hand side is at least its
    /// least contraction).
    pub fn certificate(self, i: usize, l: &FloorLoop) -> f64 {
        match self {
            Objective::Contraction(j) if j == i => {
                l.log_contraction().iter().fold(0.0_f64, |m, c| m.min(*c)) - 1.0
            }
            _ => l.growth_rate * l.interval_s,
        }
    }
}

/// A column of the program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Column {
    /// `Y(s, a)`.
    Environment { s: usize, a: usize },
    /// `theta_i(r, s, p, k)`.
    Loop {
        i: usize,
        r: usize,
        s: usize,
        p: usize,
        k: usize,
    },
}

/// The program over a box, and how to read its solution.
pub struct FloorLp {
    /// The LP, its objective divided by `cost_scale`.
    pub lp: LinearProgram,
    /// What the objective was divided by.
    pub cost_scale: f64,
    columns: Vec<Column>,
    vertices: Vec<Vec<Vec<f64>>>,
    /// Per loop, the first column of each `(r, s, p)` at `(r * S + s) * P + p`: its vertices'
    /// columns follow in order.
    blocks: Vec<Vec<usize>>,
}

/// A column named by what it stands for rather than where it sits, so that the basis of a
/// node's program can start its children's: a child's program has the same rows and the same
/// columns but at the split state, where the vertices its box shares with its parent's keep
/// theirs and those cut off give way to the new vertices on the cut.
#[derive(Debug, Clone, PartialEq)]
enum Named {
    /// `Y(s, a)`, at `s * A + a`.
    Environment(usize),
    /// Loop `i`'s weight at `(r, s, p)` (at `(r * S + s) * P + p`) on this vertex.
    Loop {
        i: usize,
        rsp: usize,
        vertex: Vec<f64>,
    },
    /// Row `k`'s logical.
    Logical(usize),
}

/// An optimal basis of a node's program, column by column by name ([`FloorLp::named`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NamedBasis {
    head: Vec<Named>,
    at_upper: Vec<Named>,
}

/// A row being assembled: its terms, sense and right-hand side.
type PendingRow = (Vec<(usize, f64)>, Sense, f64);

/// A point of the program read as occupation measures.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorPoint {
    /// `Y(s, a)` at `s * A + a`.
    pub y: Vec<f64>,
    /// Per loop, `W_i(r, s, p) = sum_a Z_i(r, s, a, p)` at `(r * S + s) * P + p`.
    pub w: Vec<Vec<f64>>,
    /// Per loop, `Z_i(r, s, a, p)` at `((r * S + s) * A + a) * P + p`.
    pub z: Vec<Vec<f64>>,
}

impl FloorPoint {
    /// `nu(s) = sum_a Y(s, a)`.
    pub fn nu(&self, n_actions: usize) -> Vec<f64> {
        self.y
            .chunks(n_actions)
            .map(|row| row.iter().sum())
            .collect()
    }
}

/// Builds the program over `boxes` (one per state) under `objective`.
pub fn floor_lp(floor: &Floor, boxes: &[ActionBox], objective: Objective) -> FloorLp {
    let env = floor.environment();
    let (ns, na) = (env.n_states(), env.n_actions());
    let vertices: Vec<Vec<Vec<f64>>> = boxes.iter().map(ActionBox::vertices).collect();
    let mut lp = LinearProgram::default();
    let mut columns = Vec::new();
    for s in 0..ns {
        for a in 0..na {
            lp.add_var(objective.environment(env, s, a), 0.0, 1.0);
            columns.push(Column::Environment { s, a });
        }
    }
    // Rows, as lists of terms: the environment's balance (all states but the last, which the
    // others imply) and unit sum, then each loop's links, balance and certificate.
    let mut rows: Vec<PendingRow> = Vec::new();
    let env_balance = rows.len();
    for _ in 0..ns - 1 {
        rows.push((Vec::new(), Sense::Eq, 0.0));
    }
    for s in 0..ns {
        for a in 0..na {
            let y = s * na + a;
            if s < ns - 1 {
                rows[env_balance + s].0.push((y, 1.0));
            }
            for &(s2, q) in env.successors(s, a) {
                if s2 < ns - 1 {
                    rows[env_balance + s2].0.push((y, -q));
                }
            }
        }
    }
    rows.push(((0..ns * na).map(|y| (y, 1.0)).collect(), Sense::Eq, 1.0));
    // Each vertex's move of the environment, `sum_a v(a) q(. | s, a)`, by state.
    let moves: Vec<Vec<Vec<(usize, f64)>>> = (0..ns)
        .map(|s| {
            vertices[s]
                .iter()
                .map(|v| env.mixed_successors(s, v))
                .collect()
        })
        .collect();
    let mut blocks = Vec::with_capacity(floor.loops.len());
    for (i, lp_loop) in floor.loops.iter().enumerate() {
        let spec = &lp_loop.spec;
        let (m, np) = (spec.n_rates(), spec.n_powers());
        let mut starts = Vec::with_capacity(m * ns * np);
        let link = rows.len();
        for s in 0..ns {
            for a in 0..na {
                rows.push((vec![(s * na + a, -1.0)], Sense::Eq, 0.0));
            }
        }
        // Balance of every (r', s') with r' below the last rate: the last one's follow from
        // the environment's balance through the links.
        let balance = rows.len();
        for _ in 0..(m - 1) * ns {
            rows.push((Vec::new(), Sense::Eq, 0.0));
        }
        let certificate = rows.len();
        rows.push((Vec::new(), Sense::Ge, objective.certificate(i, lp_loop)));
        let contraction = lp_loop.log_contraction();
        for r in 0..m {
            for s in 0..ns {
                for p in 0..np {
                    let cost = objective.mass(i, lp_loop, r, s, p);
                    starts.push(columns.len());
                    for (k, v) in vertices[s].iter().enumerate() {
                        let col = lp.add_var(cost, 0.0, 1.0);
                        columns.push(Column::Loop { i, r, s, p, k });
                        for (a, va) in v.iter().enumerate() {
                            if *va > 0.0 {
                                rows[link + s * na + a].0.push((col, *va));
                            }
                        }
                        if r < m - 1 {
                            rows[balance + r * ns + s].0.push((col, 1.0));
                        }
                        for (r2, pr) in spec.channel().next_rate(r, s, p).iter().enumerate() {
                            if r2 == m - 1 || *pr == 0.0 {
                                continue;
                            }
                            for &(s2, q) in &moves[s][k] {
                                rows[balance + r2 * ns + s2].0.push((col, -pr * q));
                            }
                        }
                        if contraction[r] != 0.0 {
                            rows[certificate].0.push((col, contraction[r]));
                        }
                    }
                }
            }
        }
        blocks.push(starts);
    }
    for (terms, sense, rhs) in rows {
        lp.add_row(terms, sense, rhs);
    }
    let largest = lp.cost.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let cost_scale = if largest > 0.0 { largest } else { 1.0 };
    lp.cost.iter_mut().for_each(|c| *c /= cost_scale);
    FloorLp {
        lp,
        cost_scale,
        columns,
        vertices,
        blocks,
    }
}

impl FloorLp {
    /// Column or logical `j` by name.
    fn name(&self, floor: &Floor, j: usize) -> Named {
        let n = self.columns.len();
        if j >= n {
            return Named::Logical(j - n);
        }
        let na = floor.environment().n_actions();
        let ns = floor.environment().n_states();
        match self.columns[j] {
            Column::Environment { s, a } => Named::Environment(s * na + a),
            Column::Loop { i, r, s, p, k } => Named::Loop {
                i,
                rsp: (r * ns + s) * floor.loops[i].spec.n_powers() + p,
                vertex: self.vertices[s][k].clone(),
            },
        }
    }

    /// The column `name` stands for in this program: a loop's weight on a vertex this box
    /// lacks (one its parent's box had, cut off by the split) stands for its weight on the
    /// nearest vertex this box has, which lies on the cut. A basis so carried over to a child
    /// keeps the parent's structure and is often primal feasible at once, where leaving those
    /// columns out (logicals in their place) cost about 200 dual simplex iterations a program
    /// on the bench's floors.
    fn column(&self, floor: &Floor, name: &Named) -> usize {
        match name {
            Named::Environment(sa) => *sa,
            Named::Logical(k) => self.columns.len() + k,
            Named::Loop { i, rsp, vertex } => {
                let s = (rsp / floor.loops[*i].spec.n_powers()) % floor.environment().n_states();
                let distance = |v: &[f64]| -> f64 {
                    v.iter()
                        .zip(vertex)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                };
                let nearest = (0..self.vertices[s].len())
                    .min_by(|&x, &y| {
                        distance(&self.vertices[s][x]).total_cmp(&distance(&self.vertices[s][y]))
                    })
                    .expect("a box has a vertex");
                self.blocks[*i][*rsp] + nearest
            }
        }
    }

    /// `basis`, of this program, by name.
    pub fn named(&self, floor: &Floor, basis: &Basis) -> NamedBasis {
        NamedBasis {
            head: basis.head.iter().map(|&j| self.name(floor, j)).collect(),
            at_upper: (0..self.columns.len())
                .filter(|&j| basis.at_upper.get(j) == Some(&true))
                .map(|j| self.name(floor, j))
                .collect(),
        }
    }

    /// A start for this program from a parent's `named` basis, column by column
    /// ([`FloorLp::column`]). A column named twice is made basic once; the simplex keeps a
    /// logical in the row it leaves.
    pub fn start(&self, floor: &Floor, named: &NamedBasis) -> Basis {
        let mut at_upper = vec![false; self.columns.len() + self.lp.rows.len()];
        for n in &named.at_upper {
            at_upper[self.column(floor, n)] = true;
        }
        Basis {
            head: named.head.iter().map(|n| self.column(floor, n)).collect(),
            at_upper,
            factor: None,
        }
    }

    /// `x` read as occupation measures.
    pub fn point(&self, floor: &Floor, x: &[f64]) -> FloorPoint {
        let env = floor.environment();
        let (ns, na) = (env.n_states(), env.n_actions());
        let mut y = vec![0.0; ns * na];
        let mut w: Vec<Vec<f64>> = floor
            .loops
            .iter()
            .map(|l| vec![0.0; l.spec.n_rates() * ns * l.spec.n_powers()])
            .collect();
        let mut z: Vec<Vec<f64>> = floor
            .loops
            .iter()
            .map(|l| vec![0.0; l.spec.n_rates() * ns * na * l.spec.n_powers()])
            .collect();
        for (column, value) in self.columns.iter().zip(x) {
            let value = value.max(0.0);
            match *column {
                Column::Environment { s, a } => y[s * na + a] = value,
                Column::Loop { i, r, s, p, k } => {
                    let np = floor.loops[i].spec.n_powers();
                    w[i][(r * ns + s) * np + p] += value;
                    for (a, va) in self.vertices[s][k].iter().enumerate() {
                        z[i][((r * ns + s) * na + a) * np + p] += va * value;
                    }
                }
            }
        }
        FloorPoint { y, w, z }
    }
}

/// Loop `i`'s program at a fixed environment policy `pi` (`pi[s][a]`) whose stationary
/// distribution is `nu`: variables `W_i(r, s, p)` at `(r * S + s) * P + p`, with
/// `sum_{r, p} W_i(r, s, p) = nu(s)`, the pair balance under `sum_a pi(a | s) q(. | s, a)` on every
/// rate but the last (the environment's balance implies its rows) and the loop's certificate.
/// Its objective is the loop's part of `objective`, divided by the returned scale.
pub fn loop_lp(
    floor: &Floor,
    i: usize,
    pi: &[Vec<f64>],
    nu: &[f64],
    objective: Objective,
) -> (LinearProgram, f64) {
    let env = floor.environment();
    let ns = env.n_states();
    let l = &floor.loops[i];
    let spec = &l.spec;
    let (m, np) = (spec.n_rates(), spec.n_powers());
    let moves: Vec<Vec<(usize, f64)>> = (0..ns).map(|s| env.mixed_successors(s, &pi[s])).collect();
    let mut lp = LinearProgram::default();
    let mut marginal: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ns];
    let mut balance: Vec<Vec<(usize, f64)>> = vec![Vec::new(); (m - 1) * ns];
    let mut certificate = Vec::new();
    let contraction = l.log_contraction();
    for r in 0..m {
        for s in 0..ns {
            for p in 0..np {
                let col = lp.add_var(objective.mass(i, l, r, s, p), 0.0, 1.0);
                marginal[s].push((col, 1.0));
                if r < m - 1 {
                    balance[r * ns + s].push((col, 1.0));
                }
                for (r2, pr) in spec.channel().next_rate(r, s, p).iter().enumerate() {
                    if r2 == m - 1 || *pr == 0.0 {
                        continue;
                    }
                    for &(s2, q) in &moves[s] {
                        balance[r2 * ns + s2].push((col, -pr * q));
                    }
                }
                if contraction[r] != 0.0 {
                    certificate.push((col, contraction[r]));
                }
            }
        }
    }
    for (s, row) in marginal.into_iter().enumerate() {
        lp.add_row(row, Sense::Eq, nu[s]);
    }
    for row in balance {
        lp.add_row(row, Sense::Eq, 0.0);
    }
    lp.add_row(certificate, Sense::Ge, objective.certificate(i, l));
    let largest = lp.cost.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let scale = if largest > 0.0 { largest } else { 1.0 };
    lp.cost.iter_mut().for_each(|c| *c /= scale);
    (lp, scale)
}
