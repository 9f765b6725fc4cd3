//! The wire format, shared by every front door (the HTTP routes, the job worker, the CLI):
//! the request and answer bodies and their conversion to and from the core's types, strict
//! parsing, the forms an answer takes (JSON, CSV, SVG), and the problem documents of failures.
//! Conversion only: no file here computes a number or a verdict; no HTTP type appears here.
//!
//! Name-keyed tables are written out as nested `IndexMap`s in the bodies, not through aliases:
//! utoipa describes a field from its literal type, and an alias would become a bogus schema.
#![allow(clippy::type_complexity)]

pub mod certificates;
pub mod codesign;
mod error;
pub mod estimate;
pub(crate) mod examples;
pub mod floor;
pub mod floor_sweep;
mod format;
pub mod jobs;
pub mod link_log;
pub mod mati;
pub mod mati_sweep;
mod parameter_label;
mod parse;
pub mod policy;
pub mod posterior;
mod problem;
pub mod rayleigh;
pub mod require;
pub mod series;
pub mod simulate;
pub mod simulate_views;
pub mod spec;
pub mod stability;
mod strict;
pub mod sweep;
pub mod tables;
pub mod tradeoff;

pub use error::ApiError;
pub use format::{Format, PlotQuery, Tabular, bad_query, negotiate};
pub use parse::parse;
pub use problem::{PROBLEM_JSON, Problem, ProblemType};
