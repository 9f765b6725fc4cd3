//! Channels: derived from radio physics, or estimated from link logs.

mod beta;
mod estimate;
mod posterior;
mod rayleigh;

pub use beta::{beta_cdf, beta_quantile};
pub use estimate::{
    BIC_MARGIN, Fit, LinkCounts, LogPosterior, LogShape, OrderCheck, RowEstimate, Slot,
    TraceCursor, row_posterior,
};
pub use posterior::ChannelPosterior;
pub use rayleigh::{RayleighChannel, RayleighParams, rayleigh_channel};
