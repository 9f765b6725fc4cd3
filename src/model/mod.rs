//! Validated domain types: the SD-MC channel, the environment MDP, costs, policies and the linear
//! plant.
//!
//! Everything here is built once from client input (see `crate::api`), with names resolved to
//! indices and every distribution checked. The analysis and solver code trusts these types.

mod distribution;
mod environment;
mod error;
mod limits;
mod names;
mod plant;
mod policy;
mod spec;
mod spectrum;

pub use distribution::{Distribution, SUM_TOLERANCE};
pub use environment::Environment;
pub use error::{MAX_COST, ValidationError, cost, non_negative, positive};
pub use limits::SizeLimits;
pub use names::Names;
pub use plant::{Growth, MAX_EXPONENT_NORM, MAX_STATE_DIM, Plant};
pub use policy::{Policy, PowerRule};
pub use spec::{Channel, Power, Rate, Spec};
pub use spectrum::eigenvalues;
