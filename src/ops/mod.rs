//! The operations: each one a use case of the core behind the wire format, run the same way
//! whichever front door a request came through (an HTTP route, a job's task, the CLI).
//!
//! - [`operation`]: the table: each operation's name, route, request and answer;
//! - [`run`]: each operation's use case;
//! - [`answer`]: an answer in the form a caller asks for;
//! - [`study`]: the runner of the planning studies;
//! - [`floor_sweep`]: the runner of a floor's sweep;
//! - [`tasks`]: how a job of each kind splits into tasks and how their answers join.

mod answer;
pub mod estimate;
pub mod floor_sweep;
mod operation;
mod require;
mod run;
pub mod study;
pub mod tasks;

pub use answer::{Answer, Rendered};
pub use operation::{Context, OPERATIONS, OnSolve, Operation, Request};
