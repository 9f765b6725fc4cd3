//! Durable jobs: long work submitted, run by any replica, and fetched later.
//!
//! A job is a request of one kind (`codesign`, `sweep`, ...) split into tasks; a co-design or a
//! simulation is one task, a sweep one task per chunk of its points, so that a large study
//! spreads over every replica that shares the store. The [`Store`] keeps jobs and tasks in
//! SQLite or PostgreSQL; a [`Worker`] claims a task with a lease, renews it while the task runs
//! (reporting progress and noticing cancellation), and records the answer. A task whose replica
//! dies is claimed again once its lease runs out, up to a number of attempts. Every change to a
//! job is announced to the replica's event streams that follow it ([`events`]). What a task does
//! is the [`Runner`]'s business: the store and the worker know requests only as JSON.

mod answers;
pub mod events;
mod id;
mod model;
mod store;
mod submissions;
mod worker;

pub use answers::Answer;
pub use id::new_id;
pub use model::{JobRecord, JobState, NewJob, NewTask, Page, TaskOutcome};
pub use store::{Claimed, Merge, Store, StoreError, single_task};
pub use worker::{Runner, TaskRun, Worker, WorkerSettings};

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}
