//! One module per resource; each handler extracts, hands the work to the core and maps the result.

pub mod channels;
pub mod codesign;
pub mod dashboard;
pub mod floor;
pub mod health;
pub mod jobs;
pub mod mati;
pub mod simulate;
pub mod stability;
pub mod sweep;
pub mod tradeoff;
