//! Monte Carlo validation of a loop closed over the SD-MC channel (mathematics section 7): the plant,
//! its exact discretisation, the box quantizer, and the runs.
//!
//! Loops run over indices: the kernels index several parallel arrays (rates, states, actions,
//! powers) at once, which iterators would only obscure.
#![allow(clippy::needless_range_loop)]

mod batch;
mod quantizer;
mod rng;
mod run;
mod search;
mod setup;
mod simulate;

pub use quantizer::BoxQuantizer;
pub use rng::Xoshiro;
pub use run::{RateLaw, RunSetup};
pub use search::{MatiSearch, SearchStatus, empirical_mati};
pub use setup::{DEFAULT_PROBES, Prediction, SimLimits, Simulation, SimulationInput};
pub use simulate::{Envelope, Estimate, SimConfig, SimReport, simulate};
