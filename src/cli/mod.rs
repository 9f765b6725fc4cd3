//! The command line: `serve` (the default) runs the service, `openapi` prints its document,
//! and one command per operation answers a request file without a server, exactly as its
//! route would.

mod args;
mod oneshot;

pub use args::{Command, OneShot, parse_args, usage};
pub use oneshot::{EXIT_BAD_INPUT, EXIT_FAILED, EXIT_REQUIREMENT_NOT_MET, run_oneshot};
