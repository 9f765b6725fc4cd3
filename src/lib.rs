//! `sdmc-codesign`: co-design of the control policy of an environment MDP and the transmission
//! power policy of a radio link modelled as a state-dependent Markov channel (Hu & Tamba), served
//! over HTTP.
//!
//! The numerical core (`model`, `analysis`, `channel`, `solve`, `sim`, and `control`, which they
//! share for cancellation and progress) knows nothing of HTTP; nor do `study` (the parameters a
//! planning study varies) and `render` (CSV tables and SVG charts). `http` is a thin layer over
//! them, and `config` holds the service settings.

pub mod analysis;
pub mod api;
pub mod channel;
pub mod cli;
pub mod config;
pub mod control;
pub mod http;
pub mod jobs;
pub mod linalg;
pub mod model;
pub mod ops;
pub mod render;
pub mod sim;
pub mod solve;
pub mod study;
