//! `sdp`: Theorem 3's route for two-rate channels. The quadratic constraints of Lemma 1 (with the
//! Bayes correction) are lifted to a moment matrix `[1 x'; x X] >= 0` (Shor) with RLT cuts, and
//! solved on clarabel's PSD cone; above [`MAX_FULL_LIFT`] variables, to the moment matrix of
//! the five linear forms those constraints involve. The optimum is a lower bound; a feasible policy comes from the
//! rank-one point when there is one, else from the fixed-marginal LP at the relaxation's marginals.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, PSDTriangleConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::{DMatrix, SymmetricEigen};

use super::branch::relative_gap;
use super::conic::ConicRows;
use super::fixed::fixed_marginal_lp;
use super::lp::{LpOutcome, Sense};
use super::one_norm::one_norm_lp;
use super::options::SolveOptions;
use super::outcome::{MethodResult, SdpDiagnostics, Solver, Status};
use super::program::{Form, OccupationProgram, eval};
use crate::analysis::meets_level;

/// Largest number of occupation variables the `sdp` method accepts.
pub const MAX_SDP_VARS: usize = 256;

/// Up to this many occupation variables the moment matrix is that of `(1, x)`; its
/// `(n + 1)^2` entries and the RLT cuts grow with `n^2` (clarabel's KKT system with the square
/// of that), so larger instances use the lift projected on Lemma 1's forms.
pub const MAX_FULL_LIFT: usize = 32;

/// Below this ratio of its two largest eigenvalues the moment matrix counts as rank one.
const RANK_ONE: f64 = 1e-6;

/// Index of entry `(k, l)`, `k <= l`, in the column-major upper triangle.
fn tri(k: usize, l: usize) -> usize {
    let (k, l) = if k <= l { (k, l) } else { (l, k) };
    l * (l + 1) / 2 + k
}

fn dense(form: &[(usize, f64)], n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    for (j, c) in form {
        v[*j] += c;
    }
    v
}

/// `Q_i` of Lemma 1, corrected: `x' Q_i x = lambda_i^2 (w_i1 m_2 + w_i2 m_1) - lambda_bar^2 m_1 m_2`,
/// returned as its symmetric part.
pub fn lemma_one_q(program: &OccupationProgram, lambda_bar: f64, i: usize) -> DMatrix<f64> {
    let n = program.n_vars();
    let u = [
        dense(&program.marginal[0], n),
        dense(&program.marginal[1], n),
    ];
    let w = [dense(&program.flow[0][i], n), dense(&program.flow[1][i], n)];
    let l2 = program.lambda_sq[i];
    let lb2 = lambda_bar * lambda_bar;
    let q = DMatrix::from_fn(n, n, |k, l| {
        l2 * (w[0][k] * u[1][l] + w[1][k] * u[0][l]) - lb2 * u[0][k] * u[1][l]
    });
    (&q + q.transpose()) * 0.5
}

/// A lifted program for clarabel: `min cost'v` subject to `A v + s = b`, `s` in `cones`, with
/// the occupation measure and the moment matrix at known places in `v`.
pub(super) struct Lifted {
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub cost: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
    /// Where `x_k` is in `v`.
    pub x_at: Vec<usize>,
    /// The moment matrix's side and the offset of its upper triangle (column-major) in `v`.
    pub moment: (usize, usize),
}

impl Lifted {
    /// The program of `rows` (equalities first, `n_eq` of them, then `A v <= b` rows) over `size`
    /// variables, with the moment matrix PSD and the base cost on `x`.
    fn new(
        program: &OccupationProgram,
        mut rows: ConicRows,
        n_eq: usize,
        size: usize,
        x_at: Vec<usize>,
        moment: (usize, usize),
    ) -> Self {
        let n_ineq = rows.len() - n_eq;
        let (dim, offset) = moment;
        push_psd(&mut rows, dim, offset);
        let (a, b) = rows.into_parts(size);
        let mut cost = vec![0.0; size];
        for (at, c) in x_at.iter().zip(&program.base.cost) {
            cost[*at] = *c;
        }
        Lifted {
            a,
            b,
            cost,
            cones: vec![
                ZeroConeT(n_eq),
                NonnegativeConeT(n_ineq),
                PSDTriangleConeT(dim),
            ],
            x_at,
            moment,
        }
    }
}

/// Solves the two-rate infinity-norm program's relaxation: up to [`MAX_FULL_LIFT`] occupation
/// variables the full Shor + RLT lift, above it the lift projected on the forms of Lemma 1
/// ([`projected_lift`]).
pub fn sdp(
    program: &OccupationProgram,
    lambda_bar: f64,
    options: &SolveOptions,
    solver: &mut Solver,
) -> MethodResult {
    let n = program.n_vars();
    let lifted = if n <= MAX_FULL_LIFT {
        full_lift(program, lambda_bar)
    } else {
        projected_lift(program, lambda_bar)
    };
    let qs: Vec<DMatrix<f64>> = (0..2)
        .map(|i| lemma_one_q(program, lambda_bar, i))
        .collect();
    let diagnostics = |rank_one: bool, ratio: f64, extracted: bool| SdpDiagnostics {
        q_psd: qs
            .iter()
            .map(|q| min_eigenvalue(q) >= -1e-12 * scale_of(q))
            .collect(),
        q_min_eigenvalue: qs.iter().map(min_eigenvalue).collect(),
        rank_one,
        eigenvalue_ratio: ratio,
        extracted,
    };

    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .time_limit(solver.control.remaining().as_secs_f64())
        .build();
    let solved = settings.map_err(|e| format!("{e:?}")).and_then(|s| {
        let p = CscMatrix::zeros((lifted.cost.len(), lifted.cost.len()));
        DefaultSolver::new(&p, &lifted.cost, &lifted.a, &lifted.b, &lifted.cones, s)
            .map_err(|e| format!("{e:?}"))
    });
    solver.solves += 1;
    let mut engine = match solved {
        Ok(engine) => engine,
        Err(_) => return with_lp_solves(MethodResult::bare(Status::NumericalError), solver),
    };
    engine.solve();
    let status = engine.solution.status;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            let mut r = MethodResult::bare(Status::Infeasible);
            r.sdp = Some(diagnostics(false, f64::NAN, false));
            return with_lp_solves(r, solver);
        }
        SolverStatus::MaxTime => {
            return with_lp_solves(MethodResult::bare(Status::TimeLimit), solver);
        }
        _ => return with_lp_solves(MethodResult::bare(Status::NumericalError), solver),
    }
    let v = &engine.solution.x;
    let bound = engine.solution.obj_val;
    let (dim, offset) = lifted.moment;
    let moment = DMatrix::from_fn(dim, dim, |k, l| v[offset + tri(k, l)]);
    let mut eig: Vec<f64> = SymmetricEigen::new(moment)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    eig.sort_by(|a, b| b.total_cmp(a));
    let ratio = if eig[0] > 0.0 {
        eig.get(1).copied().unwrap_or(0.0).max(0.0) / eig[0]
    } else {
        1.0
    };
    let rank_one = ratio < RANK_ONE;

    let point: Vec<f64> = lifted.x_at.iter().map(|at| v[*at].max(0.0)).collect();
    let feasible_point = rank_one
        && program.base.max_violation(&point) <= 1e-9
        && meets_level(program.required_lambda_bar(&point), lambda_bar);
    let incumbent = if feasible_point {
        Some(point)
    } else {
        // The fixed-marginal LP at the relaxation's marginals; failing that, the one-norm
        // optimum, which meets the infinity-norm condition too.
        let marginals: Vec<f64> = program.marginal.iter().map(|f| eval(f, &point)).collect();
        match solver.solve(&fixed_marginal_lp(program, lambda_bar, &marginals)) {
            LpOutcome::Optimal { x, .. } => Some(x),
            _ => match solver.solve(&one_norm_lp(program, lambda_bar)) {
                LpOutcome::Optimal { x, .. } => Some(x),
                _ => None,
            },
        }
    };
    // A lower bound above a feasible point's cost is the interior point's round-off (clarabel
    // may stop at its reduced tolerances, `AlmostSolved`, when the optimum's moment matrix is
    // of rank one): the point's cost is then the better bound.
    let bound = match &incumbent {
        Some(x) => bound.min(program.base.objective(x)),
        None => bound,
    };
    let status = match &incumbent {
        Some(x) if relative_gap(program.base.objective(x), bound) <= options.gap => Status::Optimal,
        Some(_) => Status::Feasible,
        None => Status::BoundOnly,
    };
    let result = MethodResult {
        status,
        x: incumbent,
        lower_bound: Some(bound * program.cost_scale),
        nodes: 0,
        lp_solves: 0,
        sdp: Some(diagnostics(rank_one, ratio, feasible_point)),
    };
    with_lp_solves(result, solver)
}

/// The full lift: `v = svec([1 x'; x X])`, the base equalities and their products with every
/// `x_k` (RLT), `x >= 0`, `X >= 0`, the lifted Lemma 1 rows, and the moment matrix PSD.
fn full_lift(program: &OccupationProgram, lambda_bar: f64) -> Lifted {
    let n = program.n_vars();
    let dim = n + 1;
    let size = dim * (dim + 1) / 2;
    let x_var = |k: usize| tri(0, k + 1);
    let xx_var = |k: usize, l: usize| tri(k + 1, l + 1);

    let mut rows = ConicRows::default();
    // Equalities: the constant, the base rows, and their products with every x_k (RLT).
    rows.push(vec![(tri(0, 0), 1.0)], 1.0);
    let equalities = equalities(program);
    for r in &equalities {
        rows.push(r.terms.iter().map(|(j, c)| (x_var(*j), *c)), r.rhs);
    }
    for r in &equalities {
        for k in 0..n {
            let mut terms: Vec<(usize, f64)> =
                r.terms.iter().map(|(j, c)| (xx_var(*j, k), *c)).collect();
            terms.push((x_var(k), -r.rhs));
            rows.push(terms, 0.0);
        }
    }
    let n_eq = rows.len();
    // Inequalities (A v <= b): x >= 0, X >= 0 (products of x_k >= 0), and the lifted Lemma 1 rows.
    for k in 0..n {
        rows.push(vec![(x_var(k), -1.0)], 0.0);
        for l in k..n {
            rows.push(vec![(xx_var(k, l), -1.0)], 0.0);
        }
    }
    for i in 0..2 {
        let q = lemma_one_q(program, lambda_bar, i);
        let mut terms = Vec::new();
        for k in 0..n {
            for l in k..n {
                let c = if k == l { q[(k, k)] } else { 2.0 * q[(k, l)] };
                if c != 0.0 {
                    terms.push((xx_var(k, l), c));
                }
            }
        }
        rows.push(terms, 0.0);
    }
    Lifted::new(
        program,
        rows,
        n_eq,
        size,
        (0..n).map(x_var).collect(),
        (dim, 0),
    )
}

/// The moment matrix at `offset` PSD: `s = svec(M)`, off-diagonal entries scaled by sqrt(2).
fn push_psd(rows: &mut ConicRows, dim: usize, offset: usize) {
    for l in 0..dim {
        for k in 0..=l {
            let scale = if k == l {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            rows.push(vec![(offset + tri(k, l), -scale)], 0.0);
        }
    }
}

/// The lift projected on what Lemma 1 involves. Its quadratic rows are functions of five linear
/// forms of `x` only, `p = (m_0, w_00, w_01, w_10, w_11)` (`m_1 = 1 - m_0`), so the moment
/// matrix is that of `(1, p)`, 6 x 6 whatever the size of the instance. `v = (x, Y, svec([1 p';
/// p P]))`, where `Y[k][a]` stands for `x_k p_a`: `p` and `P` tied to `x` and `Y` through the
/// forms, the base rows on `x` and their products with each form (RLT), the McCormick products
/// of every `x_k` (in `[0, upper_k]`) with each of the six forms (in `[0, 1]`; they imply those
/// of pairs of forms), and the lifted Lemma 1 rows. Every point of the program, with `Y = x p'` and
/// `P = p p'`, is feasible here, so the optimum is a lower bound; a rank-one moment matrix makes
/// `x` itself meet Lemma 1.
pub(super) fn projected_lift(program: &OccupationProgram, lambda_bar: f64) -> Lifted {
    let n = program.n_vars();
    let forms: Vec<&Form> = std::iter::once(&program.marginal[0])
        .chain((0..2).flat_map(|j| (0..2).map(move |i| &program.flow[j][i])))
        .collect();
    let nf = forms.len();
    let dim = nf + 1;
    // v = (x, Y, svec(M)): Y[k][a] stands for x_k p_a.
    let y_var = |k: usize, a: usize| n + k * nf + a;
    let offset = n + n * nf;
    let size = offset + dim * (dim + 1) / 2;
    let m_var = |k: usize, l: usize| offset + tri(k, l);
    // An extended form, affine in p: constant, and coefficients on the moment entries (0, a+1).
    #[derive(Clone)]
    struct Affine(f64, Vec<(usize, f64)>);
    let reduced = |a: usize| Affine(0.0, vec![(a + 1, 1.0)]);
    // m_0, m_1 = 1 - m_0, then the flows.
    let mut extended = vec![reduced(0), Affine(1.0, vec![(1, -1.0)])];
    extended.extend((1..forms.len()).map(reduced));
    // The lifted product of two extended forms, as a constant and terms on v.
    let product = |e: &Affine, h: &Affine| {
        let mut terms: Vec<(usize, f64)> = Vec::new();
        for (a, ca) in &e.1 {
            terms.push((m_var(0, *a), h.0 * ca));
            for (b, cb) in &h.1 {
                terms.push((m_var(*a, *b), ca * cb));
            }
        }
        for (b, cb) in &h.1 {
            terms.push((m_var(0, *b), e.0 * cb));
        }
        (e.0 * h.0, terms)
    };
    let linear = |e: &Affine| -> (f64, Vec<(usize, f64)>) {
        (e.0, e.1.iter().map(|(a, c)| (m_var(0, *a), *c)).collect())
    };
    // x_k times an extended form, on x and Y.
    let times_x = |k: usize, e: &Affine| -> Vec<(usize, f64)> {
        std::iter::once((k, e.0))
            .chain(e.1.iter().map(|(a, c)| (y_var(k, *a - 1), *c)))
            .collect()
    };

    let mut rows = ConicRows::default();
    rows.push(vec![(m_var(0, 0), 1.0)], 1.0);
    for (a, form) in forms.iter().enumerate() {
        let mut terms = vec![(m_var(0, a + 1), 1.0)];
        terms.extend(form.iter().map(|(j, c)| (*j, -c)));
        rows.push(terms, 0.0);
    }
    let equalities = equalities(program);
    for r in &equalities {
        rows.push(r.terms.clone(), r.rhs);
    }
    // The products of the base equalities with each form (RLT), and M's entries as the forms
    // applied to Y (both ways round: X is symmetric).
    for r in &equalities {
        for a in 0..nf {
            let mut terms: Vec<(usize, f64)> =
                r.terms.iter().map(|(k, c)| (y_var(*k, a), *c)).collect();
            terms.push((m_var(0, a + 1), -r.rhs));
            rows.push(terms, 0.0);
        }
    }
    for a in 0..nf {
        for b in a..nf {
            let mut terms = vec![(m_var(a + 1, b + 1), 1.0)];
            terms.extend(forms[b].iter().map(|(k, c)| (y_var(*k, a), -c)));
            rows.push(terms, 0.0);
        }
    }
    let n_eq = rows.len();
    // A v <= b.
    let le = |rows: &mut ConicRows, constant: f64, terms: Vec<(usize, f64)>, sign: f64| {
        // sign * (constant + terms . v) >= 0, as -sign * terms . v <= sign * constant.
        rows.push(
            terms.into_iter().map(|(j, c)| (j, -sign * c)),
            sign * constant,
        );
    };
    for r in &program.base.rows {
        match r.sense {
            Sense::Eq => {}
            Sense::Le => le(&mut rows, r.rhs, negate(&r.terms), 1.0),
            Sense::Ge => le(&mut rows, -r.rhs, r.terms.clone(), 1.0),
        }
    }
    for k in 0..n {
        le(&mut rows, 0.0, vec![(k, 1.0)], 1.0);
        let upper = program.base.upper[k];
        if upper.is_finite() {
            le(&mut rows, upper, vec![(k, -1.0)], 1.0);
        }
        // x_k e >= 0 and x_k (1 - e) >= 0, and with x_k's upper bound u,
        // (u - x_k) e >= 0 and (u - x_k)(1 - e) >= 0.
        for e in &extended {
            let xe = times_x(k, e);
            le(&mut rows, 0.0, xe.clone(), 1.0);
            le(&mut rows, 0.0, [vec![(k, 1.0)], negate(&xe)].concat(), 1.0);
            if upper.is_finite() {
                let (c_e, te) = linear(e);
                let ue: Vec<(usize, f64)> = te.iter().map(|(j, c)| (*j, upper * c)).collect();
                le(
                    &mut rows,
                    upper * c_e,
                    [ue.clone(), negate(&xe)].concat(),
                    1.0,
                );
                le(
                    &mut rows,
                    upper * (1.0 - c_e),
                    [negate(&ue), vec![(k, -1.0)], xe].concat(),
                    1.0,
                );
            }
        }
    }
    // Lemma 1: lambda_i^2 (w_0i m_1 + w_1i m_0) - lambda_bar^2 m_0 m_1 <= 0, the flows being
    // extended forms 2 + 2j + i.
    let (m0, m1) = (&extended[0], &extended[1]);
    for i in 0..2 {
        let l2 = program.lambda_sq[i];
        let lb2 = lambda_bar * lambda_bar;
        let (c1, t1) = product(&extended[2 + i], m1);
        let (c2, t2) = product(&extended[4 + i], m0);
        let (c3, t3) = product(m0, m1);
        let constant = l2 * (c1 + c2) - lb2 * c3;
        let terms: Vec<(usize, f64)> = t1
            .iter()
            .chain(&t2)
            .map(|(j, c)| (*j, l2 * c))
            .chain(t3.iter().map(|(j, c)| (*j, -lb2 * c)))
            .collect();
        le(&mut rows, constant, terms, -1.0);
    }
    Lifted::new(program, rows, n_eq, size, (0..n).collect(), (dim, offset))
}

/// The base program's equality rows.
fn equalities(program: &OccupationProgram) -> Vec<&super::lp::Row> {
    program
        .base
        .rows
        .iter()
        .filter(|r| r.sense == Sense::Eq)
        .collect()
}

fn negate(terms: &[(usize, f64)]) -> Vec<(usize, f64)> {
    terms.iter().map(|(j, c)| (*j, -c)).collect()
}

fn with_lp_solves(mut result: MethodResult, solver: &Solver) -> MethodResult {
    result.lp_solves = solver.solves;
    result
}

fn min_eigenvalue(q: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new(q.clone())
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

fn scale_of(q: &DMatrix<f64>) -> f64 {
    q.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1.0)
}
