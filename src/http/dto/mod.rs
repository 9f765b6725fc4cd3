//! Request and response bodies, and their conversion to and from the domain types.
//!
//! Name-keyed tables are written out as nested `IndexMap`s in the bodies, not through aliases:
//! utoipa describes a field from its literal type, and an alias would become a bogus schema.
#![allow(clippy::type_complexity)]

pub mod certificates;
pub mod codesign;
pub mod jobs;
pub mod mati;
pub mod mati_sweep;
pub mod policy;
pub mod rayleigh;
pub mod require;
pub mod simulate;
pub mod simulate_views;
pub mod spec;
pub mod stability;
pub mod sweep;
pub mod tables;
pub mod tradeoff;
