//! A replica's job changes as they happen, fanned out to the event streams that follow each job.
//!
//! Every change anyone can see (a claim that starts a job, a progress report, an ended task, a
//! cancellation, the end) is announced by the store that makes it with the job as it then stands,
//! without its result. On SQLite, the one replica hears its own store directly; on PostgreSQL the
//! store sends each change with `NOTIFY` (delivered to every replica, the one that made it
//! included), and one connection per replica `LISTEN`s. Here the announcement goes to the
//! followers of that job only: a stream waits for its job's changes and reads the database only
//! when one may have been missed (a lagging stream, a lost listener connection), so streams
//! neither poll nor take the workers' connections, and a change shorter than a poll is still
//! seen.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use tokio::sync::broadcast;

use super::model::JobRecord;

/// The PostgreSQL channel the store's notices go on.
pub const CHANNEL: &str = "sdmc_job_changes";

/// Changes kept for a follower that has not read them yet; one that falls further behind reads
/// its job again.
const BACKLOG: usize = 64;

/// Largest notice sent whole: PostgreSQL refuses a payload of 8000 bytes or more. A larger one
/// (a failed job whose problem holds its answer) is sent as the id alone, and read.
pub const MAX_NOTICE: usize = 7_000;

/// What a follower hears.
#[derive(Debug, Clone)]
pub enum JobChange {
    /// The job as it stood after a change, without its result.
    Changed(Arc<JobRecord>),
    /// A change may have been missed: read the job again.
    Resync,
}

/// A change as it goes over `NOTIFY`: the job, or its id alone when the job is too large to send.
#[derive(Debug, Serialize, Deserialize)]
pub struct Notice {
    /// The job's id.
    pub id: String,
    /// The job without its result, when small enough.
    pub job: Option<JobRecord>,
}

/// The followers of each job on this replica.
#[derive(Debug, Default)]
pub struct JobEvents {
    jobs: Mutex<HashMap<String, broadcast::Sender<JobChange>>>,
    live: AtomicBool,
}

/// One follower of one job; it stops following when dropped.
#[derive(Debug)]
pub struct Following {
    events: Arc<JobEvents>,
    id: String,
    rx: Option<broadcast::Receiver<JobChange>>,
}

impl JobEvents {
    /// Follows job `id` from now on.
    pub fn follow(self: &Arc<Self>, id: &str) -> Following {
        let rx = self
            .jobs
            .lock()
            .expect("not poisoned")
            .entry(id.to_string())
            .or_insert_with(|| broadcast::channel(BACKLOG).0)
            .subscribe();
        Following {
            events: self.clone(),
            id: id.to_string(),
            rx: Some(rx),
        }
    }

    /// Whether changes reach the followers as they are made: always on SQLite, on PostgreSQL
    /// while the listener's connection is up.
    pub fn live(&self) -> bool {
        self.live.load(Ordering::Relaxed)
    }

    /// Says whether changes reach the followers as they are made.
    pub fn set_live(&self, live: bool) {
        self.live.store(live, Ordering::Relaxed);
    }

    /// Whether anyone on this replica follows job `id`.
    pub fn followed(&self, id: &str) -> bool {
        self.jobs.lock().expect("not poisoned").contains_key(id)
    }

    /// Tells the followers of `job` that it changed.
    pub fn changed(&self, job: JobRecord) {
        if let Some(tx) = self.jobs.lock().expect("not poisoned").get(&job.id) {
            let _ = tx.send(JobChange::Changed(Arc::new(job)));
        }
    }

    /// Tells every follower that changes may have been missed.
    pub fn resync(&self) {
        for tx in self.jobs.lock().expect("not poisoned").values() {
            let _ = tx.send(JobChange::Resync);
        }
    }
}

impl Following {
    /// The next change; [`JobChange::Resync`] after changes were missed.
    pub async fn next(&mut self) -> JobChange {
        let rx = self.rx.as_mut().expect("held until dropped");
        match rx.recv().await {
            Ok(change) => change,
            Err(broadcast::error::RecvError::Lagged(_) | broadcast::error::RecvError::Closed) => {
                JobChange::Resync
            }
        }
    }
}

impl Drop for Following {
    fn drop(&mut self) {
        drop(self.rx.take());
        let mut jobs = self.events.jobs.lock().expect("not poisoned");
        if jobs
            .get(&self.id)
            .is_some_and(|tx| tx.receiver_count() == 0)
        {
            jobs.remove(&self.id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(id: &str, version: i64) -> JobRecord {
        JobRecord {
            id: id.into(),
            kind: "codesign".into(),
            owner: String::new(),
            state: super::super::JobState::Running,
            created_ms: 0,
            started_ms: None,
            finished_ms: None,
            tasks_total: 1,
            tasks_done: 0,
            points_total: 1,
            points_done: 0,
            attempts: 1,
            progress: None,
            result: None,
            problem: None,
            cancel_requested: false,
            version,
        }
    }

    /// A follower hears its own job's changes, in order, and no other job's; the last
    /// follower's leaving forgets the job; one that falls behind is told to read again.
    #[tokio::test]
    async fn followers_hear_their_own_jobs_changes_in_order() {
        let events = Arc::new(JobEvents::default());
        let mut a = events.follow("a");
        let mut a2 = events.follow("a");
        events.changed(job("b", 1));
        events.changed(job("a", 2));
        events.changed(job("a", 3));
        for follower in [&mut a, &mut a2] {
            for version in [2, 3] {
                match follower.next().await {
                    JobChange::Changed(j) => assert_eq!((j.id.as_str(), j.version), ("a", version)),
                    JobChange::Resync => panic!("nothing was missed"),
                }
            }
        }
        drop(a);
        assert!(events.followed("a"));
        for v in 0..BACKLOG as i64 + 1 {
            events.changed(job("a", v));
        }
        assert!(matches!(a2.next().await, JobChange::Resync));
        drop(a2);
        assert!(!events.followed("a") && !events.followed("b"));
    }
}
