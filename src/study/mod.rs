//! Planning studies: many co-design (or simulation) requests made from one by varying a
//! parameter. A study is described on the request document itself, so that every point is a
//! request the service would answer on its own and is validated the same way:
//! - [`axis`]: the values a parameter takes;
//! - [`edit`]: what a parameter names in the request (`lambda_bar`, a cost scale, a JSON Pointer)
//!   and how a value is written into a copy of it;
//! - [`pareto`]: the non-dominated points of a two-objective trade-off;
//! - [`plan`]: a study's parameters, the grid of their values and each point's validated problem.

pub mod axis;
pub mod edit;
pub mod pareto;
pub mod plan;

pub use axis::{Axis, MAX_STEPS};
pub use edit::{Edit, EditError};
pub use pareto::{pareto_front, weighted_front};
pub use plan::{Planned, StudyAxis, grid};
