//! The co-design solvers (mathematics sections 4 and 5): the occupation-measure programs, the one-norm LP,
//! the certified branch-and-bound, the SDP relaxation and the separation baseline.
//!
//! Loops run over indices: the kernels index several parallel arrays (rates, states, actions,
//! powers) at once, which iterators would only obscure.
#![allow(clippy::needless_range_loop)]

mod almost_sure;
mod boxed_simplex;
mod branch;
mod codesign;
mod conic;
mod credible;
mod curve;
mod fixed;
mod floor;
mod input;
mod interior;
mod linearized;
mod lp;
mod mdp;
mod one_norm;
mod options;
mod outcome;
mod program;
mod relaxation;
mod report;
mod requirement;
mod sdp;
mod sensitivity;
mod separation;
mod simplex;
mod verification;

pub use almost_sure::{IntervalTarget, almost_sure_lp};
pub use boxed_simplex::BoxedSimplex;
pub use codesign::{
    AlmostSureVerification, Codesign, INTERVAL_TOLERANCE, Method, SolveError, almost_sure_tradeoff,
    codesign, codesign_almost_sure, design,
};
pub use credible::{Credibility, CredibleDesign, credible_codesign};
pub use curve::{Curve, MAX_VERTICES, Vertex};
pub use floor::{
    Floor, FloorDesign, FloorLoop, FloorMethod, FloorPolicy, LargestInterval, LoopCheck,
    LoopDesign, MAX_EXACT_ACTIONS, check_floor, evaluated_cost, floor_codesign,
};
pub use input::CodesignInput;
pub use interior::InteriorPoint;
pub use lp::{Basis, Fallback, LinearProgram, LpEngine, LpFailure, LpOutcome, Row, Sense, Solved};
pub use mdp::PolicyIteration;
pub use one_norm::one_norm_lp;
pub use requirement::Requirement;
pub use sensitivity::{Reduced, Sensitivity};

/// The engine the service uses: the boxed simplex, then microlp's simplex where it declines
/// or cannot prove its answer, then the interior-point method where that fails numerically.
pub type DefaultEngine = Fallback<BoxedSimplex, Fallback<Simplex, InteriorPoint>>;
pub use options::SolveOptions;
pub use outcome::{SdpDiagnostics, Status};
pub use program::{Model, OccupationProgram};
pub use report::SolvedPolicy;
pub use sdp::MAX_SDP_VARS;
pub use simplex::Simplex;
pub use verification::{COST_TOLERANCE, Verification, verify};
