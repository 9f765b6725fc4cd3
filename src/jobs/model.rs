//! What the store keeps: jobs, their states, and what a task ends with.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    /// Accepted; no task has started.
    Queued,
    /// Some task has started and some has not finished.
    Running,
    /// Every task answered; `result` holds the answer.
    Succeeded,
    /// A task's request was refused or its work failed; `problem` says why.
    Failed,
    /// Cancelled; `result` holds what the running tasks had found, where they had.
    Cancelled,
}

impl JobState {
    /// The name stored and shown.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// The state of a stored name.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "queued" => JobState::Queued,
            "running" => JobState::Running,
            "succeeded" => JobState::Succeeded,
            "failed" => JobState::Failed,
            "cancelled" => JobState::Cancelled,
            _ => return None,
        })
    }

    /// Whether the job has ended.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

/// How a task ended.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskOutcome {
    /// The answer.
    Succeeded(Value),
    /// A problem document (RFC 9457).
    Failed(Value),
    /// Stopped by a cancellation, with what it had found where it answered.
    Cancelled(Option<Value>),
}

/// A task to store: its request and how many of its job's points it carries.
#[derive(Debug, Clone, PartialEq)]
pub struct NewTask {
    /// The request.
    pub request: Value,
    /// The job's points it answers (a sweep's chunk of points; 1 for a task of its own).
    pub points: i64,
}

impl NewTask {
    /// A task that is its job's one point.
    pub fn single(request: Value) -> Self {
        Self { request, points: 1 }
    }
}

/// A job to store: its kind, the request as given, its tasks and, with an `Idempotency-Key`,
/// the key and a hash of the body.
#[derive(Debug, Clone)]
pub struct NewJob {
    /// The kind (`codesign`, `sweep`, ...).
    pub kind: String,
    /// The request as submitted.
    pub request: Value,
    /// Its tasks, in order.
    pub tasks: Vec<NewTask>,
    /// `(key, body hash)` of an `Idempotency-Key` submission.
    pub idempotency: Option<(String, String)>,
    /// Who submitted it: the token's name, `""` when the service has no tokens. Only the same
    /// owner sees, lists or cancels it.
    pub owner: String,
}

/// A job as stored (and, without its result, as its changes are announced: [`super::events`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The id.
    pub id: String,
    /// The kind.
    pub kind: String,
    /// Who submitted it ([`NewJob::owner`]).
    pub owner: String,
    /// The state.
    pub state: JobState,
    /// When it was accepted, ms since the epoch.
    pub created_ms: i64,
    /// When its first task started.
    pub started_ms: Option<i64>,
    /// When it ended.
    pub finished_ms: Option<i64>,
    /// Its tasks.
    pub tasks_total: i64,
    /// Its tasks that have ended.
    pub tasks_done: i64,
    /// Its points: the tasks' points summed.
    pub points_total: i64,
    /// The points of its tasks that have ended.
    pub points_done: i64,
    /// Claims of its tasks so far (a task claimed again after its replica died counts twice).
    pub attempts: i64,
    /// The last progress report, where there is one.
    pub progress: Option<Value>,
    /// The answer (or, cancelled, what was found).
    pub result: Option<Value>,
    /// The problem of a failed job.
    pub problem: Option<Value>,
    /// Whether a cancellation was asked for.
    pub cancel_requested: bool,
    /// Bumped at every change anyone can see: the id of the job's server-sent events.
    pub version: i64,
}

/// One page of a listing.
#[derive(Debug, Clone, PartialEq)]
pub struct Page {
    /// The jobs, oldest first.
    pub jobs: Vec<JobRecord>,
    /// Where the next page starts, when there may be one.
    pub next_cursor: Option<String>,
}
