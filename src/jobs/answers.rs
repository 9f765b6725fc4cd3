//! Answers committed together: every task's answer that reaches a replica's store while another
//! group of answers is being written goes into the next group, one transaction and one commit
//! for all of them, as submissions do. A commit waits for the log to reach the disk, and that
//! wait and the transaction's own statements (its start, the count of ended jobs, the
//! announcement, the commit) are what an answer cost alone; grouped, they are shared.
//!
//! There is no writer task: the answer that finds no group being written writes the group,
//! every answer waiting by then included, and tells each how it went. An answer waits its turn
//! for the group's lock only after it is queued, so some holder of the lock after it takes it
//! up: no answer is left behind.

use std::future::Future;
use std::sync::Mutex;

use serde_json::Value;
use tokio::sync::oneshot;

use super::model::TaskOutcome;
use super::store::{Claimed, StoreError};

/// Answers in one group at most.
pub const GROUP: usize = 64;

/// A task's answer to record.
#[derive(Debug, Clone)]
pub struct Answer {
    /// The task.
    pub task: Claimed,
    /// The lease's holder.
    pub owner: String,
    /// How it ended.
    pub outcome: TaskOutcome,
    /// Its last progress report.
    pub progress: Option<Value>,
}

/// What writing an answer found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Written {
    /// Recorded, with its job's count (and end, after its last task).
    Recorded,
    /// Not recorded: the task was not running under this lease (an earlier try of the same
    /// answer was committed, or the lease was lost).
    NotHeld,
}

struct Waiting {
    answer: Answer,
    reply: oneshot::Sender<Result<Written, String>>,
}

/// The answers waiting for their group, and the lock of the group being written.
#[derive(Default)]
pub struct AnswerGroups {
    waiting: Mutex<Vec<Waiting>>,
    writing: tokio::sync::Mutex<()>,
}

impl AnswerGroups {
    /// Writes `answers` with the next groups, by `write` (a group's answers in, how each went
    /// out, in order, or why the group's transaction failed): how each of `answers` went, in
    /// order.
    pub async fn write<F, Fut>(
        &self,
        answers: Vec<Answer>,
        write: F,
    ) -> Vec<Result<Written, StoreError>>
    where
        F: Fn(Vec<Answer>) -> Fut,
        Fut: Future<Output = Result<Vec<Written>, StoreError>>,
    {
        let mut outcomes = Vec::with_capacity(answers.len());
        {
            let mut waiting = self.waiting.lock().expect("not poisoned");
            for answer in answers {
                let (reply, outcome) = oneshot::channel();
                waiting.push(Waiting { answer, reply });
                outcomes.push(outcome);
            }
        }
        // Every group's writer tells its answers how they went before it lets go of the lock,
        // so once this holds the lock, each of `answers` has been told or is still waiting.
        loop {
            let _turn = self.writing.lock().await;
            let group: Vec<Waiting> = {
                let mut waiting = self.waiting.lock().expect("not poisoned");
                let take = waiting.len().min(GROUP);
                waiting.drain(..take).collect()
            };
            if group.is_empty() {
                break;
            }
            let (answers, replies): (Vec<Answer>, Vec<_>) =
                group.into_iter().map(|w| (w.answer, w.reply)).unzip();
            match write(answers).await {
                Ok(written) => {
                    for (reply, written) in replies.into_iter().zip(written) {
                        // An answerer that stopped waiting is not told.
                        let _ = reply.send(Ok(written));
                    }
                }
                Err(err) => {
                    let message = err.to_string();
                    for reply in replies {
                        let _ = reply.send(Err(message.clone()));
                    }
                }
            }
            if outcomes.iter().all(|o| !o.is_empty()) {
                break;
            }
        }
        let mut told = Vec::with_capacity(outcomes.len());
        for outcome in outcomes {
            told.push(match outcome.await {
                Ok(Ok(written)) => Ok(written),
                Ok(Err(message)) => Err(StoreError::Unavailable(message)),
                Err(_) => Err(StoreError::Unavailable(
                    "the group writing this answer stopped".into(),
                )),
            });
        }
        told
    }
}
