//! The worker: claims tasks, runs them under a renewed lease, records their answers.

use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::Value;
use tokio::sync::Notify;

use super::answers::Answer;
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

/// How long a batch of claimed tasks may run before the tasks it has not started go back to
/// the queue; a batch that ends within it is followed by a larger one.
pub const BATCH_BUDGET: Duration = Duration::from_millis(20);

/// Most tasks claimed at once.
pub const MAX_BATCH: usize = 16;

/// The next batch's size after `ran` tasks of a batch of `batch` took `took`: as many tasks as
/// fill [`BATCH_BUDGET`] at the batch's mean time per task, at most twice the batch (a queue
/// that had fewer is not read as fast tasks) and [`MAX_BATCH`], at least one.
pub fn next_batch(batch: usize, ran: usize, took: Duration) -> usize {
    if ran == 0 {
        return 1;
    }
    let per_task = took.as_secs_f64() / ran as f64;
    let fits = (BATCH_BUDGET.as_secs_f64() / per_task.max(1e-6)).floor() as usize;
    fits.clamp(1, (2 * batch).min(MAX_BATCH))
}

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

    /// Claims tasks in batches and runs each batch's tasks one after another, their answers
    /// recorded together. A batch starts at one task and is sized by the last one's tasks to
    /// fill [`BATCH_BUDGET`] ([`next_batch`]): short tasks share their claims' and answers'
    /// commits, and a long task is never held by a replica busy with another. A batch that
    /// runs past its budget gives its tasks not yet started back to the queue at once (a long
    /// task still running), for any replica.
    async fn work(&self) {
        let mut batch = 1;
        while !self.stopping.load(Ordering::Relaxed) {
            let s = &self.settings;
            match self
                .store
                .claim_many(&s.owner, s.lease, s.max_attempts, batch)
                .await
            {
                Ok(tasks) if tasks.is_empty() => {
                    batch = 1;
                    let _ = tokio::time::timeout(s.poll, self.wake.notified()).await;
                }
                Ok(tasks) => {
                    let claimed = tasks.len();
                    let started = tokio::time::Instant::now();
                    let mut answers = Vec::with_capacity(claimed);
                    let mut given_back = 0;
                    let mut tasks = tasks.into_iter();
                    while let Some(task) = tasks.next() {
                        let run = self.run(task);
                        tokio::pin!(run);
                        // The tasks not started yet go back the moment the budget runs out,
                        // even while a long task runs: their leases are not renewed until they
                        // start, and must not run out in the batch.
                        let answer = if tasks.as_slice().is_empty() {
                            run.await
                        } else {
                            tokio::select! {
                                biased;
                                answer = &mut run => answer,
                                _ = tokio::time::sleep_until(started + BATCH_BUDGET) => {
                                    given_back = tasks.len();
                                    self.give_back(tasks.by_ref().collect()).await;
                                    run.await
                                }
                            }
                        };
                        answers.extend(answer);
                    }
                    let ran = claimed - given_back;
                    let took = started.elapsed();
                    self.record(answers).await;
                    batch = next_batch(batch, ran, took);
                }
                Err(err) => {
                    tracing::warn!(%err, "claiming a task");
                    batch = 1;
                    tokio::time::sleep(s.poll.max(Duration::from_millis(500))).await;
                }
            }
        }
    }

    /// Gives a batch's tasks not yet started back to the queue; where that fails, their
    /// leases run out and they are queued again by the sweep.
    async fn give_back(&self, tasks: Vec<Claimed>) {
        if let Err(err) = self.store.unclaim(&tasks, &self.settings.owner).await {
            tracing::warn!(%err, n = tasks.len(), "giving claimed tasks back");
        }
    }

    /// Runs `task` under its renewed lease: its answer to record, or none (the lease was
    /// lost, or this replica is stopping).
    async fn run(&self, task: Claimed) -> Option<Answer> {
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
            return None;
        };
        if self.stopping.load(Ordering::Relaxed) && matches!(outcome, TaskOutcome::Cancelled(_)) {
            // Stopped by this replica's shutdown, not by a cancellation: leave the task to be
            // claimed again once its lease runs out.
            return None;
        }
        let progress = run.progress.lock().expect("not poisoned").clone();
        Some(Answer {
            task,
            owner: s.owner.clone(),
            outcome,
            progress,
        })
    }

    /// Records a batch's answers in one group, trying again those that failed (each answer
    /// is safe to retry: a try that was written counts as done).
    async fn record(&self, mut answers: Vec<Answer>) {
        for attempt in 0..5u32 {
            if answers.is_empty() {
                return;
            }
            let recorded = self.store.complete_all(answers.clone()).await;
            let mut failed = Vec::new();
            for (answer, recorded) in answers.into_iter().zip(recorded) {
                let (job, task) = (&answer.task.job_id, answer.task.idx);
                match recorded {
                    Ok(true) => tracing::info!(job, task, "task ended"),
                    Ok(false) => tracing::warn!(job, task, "lease lost before the answer"),
                    Err(err) => {
                        tracing::warn!(%err, attempt, job, task, "recording a task's answer");
                        failed.push(answer);
                    }
                }
            }
            answers = failed;
            if !answers.is_empty() {
                tokio::time::sleep(Duration::from_millis(200 << attempt)).await;
            }
        }
        for answer in &answers {
            tracing::warn!(
                job = answer.task.job_id,
                task = answer.task.idx,
                "answer not recorded: the task's lease runs out and it is claimed again"
            );
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_fills_its_budget_and_grows_at_most_twofold() {
        let ms = Duration::from_millis;
        // 20 ms at 1 ms a task: twice the batch, not 20 at once.
        assert_eq!(next_batch(1, 1, ms(1)), 2);
        assert_eq!(next_batch(8, 8, ms(8)), MAX_BATCH);
        // 3 ms a task: six fill the budget.
        assert_eq!(next_batch(8, 8, ms(24)), 6);
        // A long task, or none run: one at a time.
        assert_eq!(next_batch(4, 2, ms(100)), 1);
        assert_eq!(next_batch(4, 0, ms(1)), 1);
    }
}
