//! Sparse linear algebra: matrices stored by lines, a fill-reducing order and an LU without
//! pivoting for the diagonally dominant systems of large Markov chains (mathematics section 12).

mod lu;
mod ordering;
mod sparse;
mod stochastic;

pub use lu::{Singular, SparseLu};
pub use ordering::fill_reducing_order;
pub use sparse::Sparse;
pub use stochastic::stationary_system;
