//! Channels derived from radio physics.

mod rayleigh;

pub use rayleigh::{RayleighChannel, RayleighParams, rayleigh_channel};
