//! The worker: claims tasks, runs them under a renewed lease, records their answers.

use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::Value;
use tokio::sync::Notify;

use super::model::TaskOutcome;
use super::now_ms;
use super::store::{Claimed, Renewal, Store};

/// How often a running task's lease is renewed, its progress written and its job's
/// cancellation looked for: a job cancelled from another replica stops within about this.
pub const HEARTBEAT: Duration = Duration::from_millis(40);

/// How often a replica queues again the tasks whose lease ran out, fails those whose replica
/// kept dying, and looks for open jobs whose tasks have all ended (a job is ended by the
/// replica that records its last answer; this ends it when that replica stopped or lost the
/// database in between, and ends the jobs of failed abandoned tasks).
pub const FINISH_SWEEP: Duration = Duration::from_secs(1);

/// How a replica runs jobs.
#[derive(Debug, Clone)]
pub struct WorkerSettings {
    /// The name its leases are held under, unique among replicas.
    pub owner: String,
    /// Tasks run at once.
    pub workers: usize,
    /// How long a lease lasts unrenewed: a task whose replica died is claimed again this long
    /// after its last renewal.
    pub lease: Duration,
    /// Claims of one task before it fails.
    pub max_attempts: u32,
    /// How long an idle worker waits before looking for a task again (a submission to this
    /// replica wakes it at once).
    pub poll: Duration,
    /// How long an ended job is kept.
    pub ttl: Duration,
}

/// What a running task is given: its cancellation flag (set when its job is cancelled, or its
/// lease lost) and where its progress goes.
#[derive(Clone, Default)]
pub struct TaskRun {
    /// Set to stop the task.
    pub cancel: Arc<AtomicBool>,
    /// The latest progress report.
    pub progress: Arc<Mutex<Option<Value>>>,
}

/// What runs a task's request.
pub trait Runner: Send + Sync + 'static {
    /// Runs `request`; it should stop soon after `run.cancel` is set, with what it found.
    fn run(
        &self,
        request: Value,
        run: TaskRun,
    ) -> Pin<Box<dyn Future<Output = TaskOutcome> + Send>>;
}

/// One replica's workers.
#[derive(Clone)]
pub struct Worker {
    store: Store,
    runner: Arc<dyn Runner>,
    settings: WorkerSettings,
    wake: Arc<Notify>,
    stopping: Arc<AtomicBool>,
    /// The cancellation flags of the tasks running here, by job: a cancellation sent to this
    /// replica stops them at once.
    running: Arc<Mutex<HashMap<String, Vec<Arc<AtomicBool>>>>>,
}

impl Worker {
    /// Workers for `store` running tasks with `runner`.
    pub fn new(store: Store, runner: Arc<dyn Runner>, settings: WorkerSettings) -> Self {
        Self {
            store,
            runner,
            settings,
            wake: Arc::new(Notify::new()),
            stopping: Arc::new(AtomicBool::new(false)),
            running: Arc::new(Mutex::new(HashMap::new())),
        }
    }

    /// The store.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Starts the workers, the expiry of ended jobs and the sweep for jobs left open. Each of
    /// the `workers` computations has two claiming loops: while one loop's task computes, the
    /// other claims the next task and records the last answer, so a computation slot does not
    /// wait on the database between tasks (the runner's slots bound what computes at once).
    pub fn start(&self) {
        for _ in 0..2 * self.settings.workers.max(1) {
            let worker = self.clone();
            tokio::spawn(async move { worker.work().await });
        }
        let worker = self.clone();
        tokio::spawn(async move { worker.expire().await });
        let worker = self.clone();
        tokio::spawn(async move { worker.finish_ended().await });
    }

    /// Wakes an idle worker: a task was just queued.
    pub fn wake(&self) {
        self.wake.notify_one();
    }

    /// Stops the tasks of job `id` running on this replica.
    pub fn cancel_local(&self, id: &str) {
        if let Some(flags) = self.running.lock().expect("not poisoned").get(id) {
            flags.iter().for_each(|f| f.store(true, Ordering::Relaxed));
        }
    }

    /// Stops claiming; the tasks running here stop, and their leases run out for another
    /// replica to take them up.
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::Relaxed);
        for flags in self.running.lock().expect("not poisoned").values() {
            flags.iter().for_each(|f| f.store(true, Ordering::Relaxed));
        }
        self.wake.notify_waiters();
    }

    async fn work(&self) {
        while !self.stopping.load(Ordering::Relaxed) {
            let s = &self.settings;
            match self.store.claim(&s.owner, s.lease, s.max_attempts).await {
                Ok(Some(task)) => self.run(task).await,
                Ok(None) => {
                    let _ = tokio::time::timeout(s.poll, self.wake.notified()).await;
                }
                Err(err) => {
                    tracing::warn!(%err, "claiming a task");
                    tokio::time::sleep(s.poll.max(Duration::from_millis(500))).await;
                }
            }
        }
    }

    async fn run(&self, task: Claimed) {
        let s = &self.settings;
        tracing::info!(
            job = task.job_id,
            task = task.idx,
            attempt = task.attempts,
            "task started"
        );
        let run = TaskRun::default();
        self.running
            .lock()
            .expect("not poisoned")
            .entry(task.job_id.clone())
            .or_default()
            .push(run.cancel.clone());
        let work = self.runner.run(task.request.clone(), run.clone());
        tokio::pin!(work);
        // The first beat a period in: a task shorter than that costs its lease no write.
        let mut heartbeat =
            tokio::time::interval_at(tokio::time::Instant::now() + HEARTBEAT, HEARTBEAT);
        let mut written: Option<Value> = None;
        let mut lost = false;
        let outcome = loop {
            tokio::select! {
                outcome = &mut work => break Some(outcome),
                _ = heartbeat.tick() => {
                    let progress = run.progress.lock().expect("not poisoned").clone();
                    let fresh = (progress != written).then_some(progress.as_ref()).flatten();
                    match self.store.renew(&task, &s.owner, s.lease, fresh).await {
                        Ok(Renewal::Held) => written = progress,
                        Ok(Renewal::Cancel) => {
                            written = progress;
                            run.cancel.store(true, Ordering::Relaxed);
                        }
                        Ok(Renewal::Lost) => {
                            lost = true;
                            run.cancel.store(true, Ordering::Relaxed);
                            break None;
                        }
                        // The lease holds until it runs out; keep going and try again.
                        Err(err) => tracing::warn!(%err, "renewing a lease"),
                    }
                }
            }
        };
        self.forget(&task.job_id, &run.cancel);
        let Some(outcome) = outcome else {
            tracing::warn!(job = task.job_id, task = task.idx, lost, "task given up");
            return;
        };
        if self.stopping.load(Ordering::Relaxed) && matches!(outcome, TaskOutcome::Cancelled(_)) {
            // Stopped by this replica's shutdown, not by a cancellation: leave the task to be
            // claimed again once its lease runs out.
            return;
        }
        let progress = run.progress.lock().expect("not poisoned").clone();
        for attempt in 0..5u32 {
            match self
                .store
                .complete(&task, &s.owner, &outcome, progress.as_ref())
                .await
            {
                Ok(true) => break,
                Ok(false) => {
                    tracing::warn!(
                        job = task.job_id,
                        task = task.idx,
                        "lease lost before the answer"
                    );
                    break;
                }
                Err(err) => {
                    tracing::warn!(%err, attempt, "recording a task's answer");
                    tokio::time::sleep(Duration::from_millis(200 << attempt)).await;
                }
            }
        }
        tracing::info!(job = task.job_id, task = task.idx, "task ended");
    }

    fn forget(&self, job: &str, flag: &Arc<AtomicBool>) {
        let mut running = self.running.lock().expect("not poisoned");
        if let Some(flags) = running.get_mut(job) {
            flags.retain(|f| !Arc::ptr_eq(f, flag));
            if flags.is_empty() {
                running.remove(job);
            }
        }
    }

    /// Once a second: queues again the tasks whose lease ran out, fails those whose replica
    /// kept dying, and ends the jobs whose tasks have all ended (those, and any whose last answer's replica stopped before ending it).
    async fn finish_ended(&self) {
        while !self.stopping.load(Ordering::Relaxed) {
            match self.store.requeue_expired(self.settings.max_attempts).await {
                Ok(0) => {}
                Ok(n) => tracing::warn!(n, "tasks queued again: their leases ran out"),
                Err(err) => tracing::warn!(%err, "queueing tasks whose leases ran out"),
            }
            match self.store.fail_abandoned(self.settings.max_attempts).await {
                Ok(0) => {}
                Ok(n) => tracing::warn!(n, "tasks failed: their replicas kept dying"),
                Err(err) => tracing::warn!(%err, "failing abandoned tasks"),
            }
            match self.store.finish_ended().await {
                Ok(ended) if ended.is_empty() => {}
                Ok(ended) => tracing::info!(?ended, "ended jobs whose tasks had all ended"),
                Err(err) => tracing::warn!(%err, "looking for jobs left open"),
            }
            tokio::time::sleep(FINISH_SWEEP).await;
        }
    }

    async fn expire(&self) {
        let ttl = self.settings.ttl.as_millis() as i64;
        while !self.stopping.load(Ordering::Relaxed) {
            match self.store.expire(now_ms() - ttl).await {
                Ok(0) => {}
                Ok(n) => tracing::info!(n, "expired jobs deleted"),
                Err(err) => tracing::warn!(%err, "expiring jobs"),
            }
            let period = Duration::from_millis((ttl / 10).clamp(100, 60_000) as u64);
            tokio::time::sleep(period).await;
        }
    }
}
