//! `sdp`: Theorem 3's route for two-rate channels. The quadratic constraints of Lemma 1 (with the
//! Bayes correction) are lifted to a moment matrix `[1 x'; x X] >= 0` (Shor) with RLT cuts, and
//! solved on clarabel's PSD cone. The optimum is a lower bound; a feasible policy comes from the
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
use super::program::{OccupationProgram, eval};
use crate::analysis::meets_level;

/// Largest number of occupation variables the lifted program accepts: the moment matrix has
/// `(n + 1)^2` entries and the RLT cuts grow with `n^2`.
pub const MAX_SDP_VARS: usize = 64;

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

/// Solves the Shor + RLT relaxation of the two-rate infinity-norm program.
pub fn sdp(
    program: &OccupationProgram,
    lambda_bar: f64,
    options: &SolveOptions,
    solver: &mut Solver,
) -> MethodResult {
    let n = program.n_vars();
    let dim = n + 1;
    let size = dim * (dim + 1) / 2;
    let x_var = |k: usize| tri(0, k + 1);
    let xx_var = |k: usize, l: usize| tri(k + 1, l + 1);

    let mut rows = ConicRows::default();
    // Equalities: the constant, the base rows, and their products with every x_k (RLT).
    rows.push(vec![(tri(0, 0), 1.0)], 1.0);
    let equalities: Vec<_> = program
        .base
        .rows
        .iter()
        .filter(|r| r.sense == Sense::Eq)
        .collect();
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
    let qs: Vec<DMatrix<f64>> = (0..2)
        .map(|i| lemma_one_q(program, lambda_bar, i))
        .collect();
    for q in &qs {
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
    let n_ineq = rows.len() - n_eq;
    // The moment matrix itself: s = svec(M), off-diagonal entries scaled by sqrt(2).
    for l in 0..dim {
        for k in 0..=l {
            let scale = if k == l {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            rows.push(vec![(tri(k, l), -scale)], 0.0);
        }
    }
    let (a, b) = rows.into_parts(size);
    let p = CscMatrix::zeros((size, size));
    let mut q_obj = vec![0.0; size];
    for k in 0..n {
        q_obj[x_var(k)] = program.base.cost[k];
    }
    let cones: Vec<SupportedConeT<f64>> = vec![
        ZeroConeT(n_eq),
        NonnegativeConeT(n_ineq),
        PSDTriangleConeT(dim),
    ];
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
        DefaultSolver::new(&p, &q_obj, &a, &b, &cones, s).map_err(|e| format!("{e:?}"))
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
    let moment = DMatrix::from_fn(dim, dim, |k, l| v[tri(k, l)]);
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

    let point: Vec<f64> = (0..n).map(|k| v[x_var(k)].max(0.0)).collect();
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
