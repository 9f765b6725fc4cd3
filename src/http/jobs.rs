//! The replica's jobs: the store, opened in the background, and the workers that run each task
//! through the operations table on the jobs' own computation slots.

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use serde_json::Value;

use super::compute::{ComputeError, ComputePool};
use super::metrics::Metrics;
use crate::api::ApiError;
use crate::config::Settings;
use crate::jobs::{Runner, Store, TaskOutcome, TaskRun, Worker, WorkerSettings};
use crate::ops::tasks::{merge, run_task, task_outcome};

/// Runs a task's operation on the jobs' computation slots, under the job caps.
pub struct OperationRunner {
    /// The jobs' own slots, so that jobs and synchronous requests do not starve each other.
    pub slots: Arc<ComputePool>,
    /// The job caps (`SDMC_MAX_JOB_*`).
    pub settings: Arc<Settings>,
    /// Where the solves are counted.
    pub metrics: Arc<Metrics>,
}

impl Runner for OperationRunner {
    fn run(&self, task: Value, run: TaskRun) -> Pin<Box<dyn Future<Output = TaskOutcome> + Send>> {
        let (slots, settings, metrics) = (
            self.slots.clone(),
            self.settings.clone(),
            self.metrics.clone(),
        );
        Box::pin(async move {
            let cancel = run.cancel.clone();
            let work = move || {
                let observe = |m: &str, s: &str, e: Duration| metrics.observe_solve(m, s, e);
                run_task(&task, &settings, &run, Some(&observe))
            };
            // A task waits for a slot as long as it takes: the job queue is the bound.
            match slots.run(Duration::from_millis(u64::MAX / 2), work).await {
                Ok(outcome) => outcome,
                Err(ComputeError::Busy) => {
                    task_outcome(Err(ApiError::Busy), cancel.load(Ordering::Relaxed))
                }
                Err(ComputeError::Panicked(message)) => task_outcome(
                    Err(ApiError::Internal(format!(
                        "computation task failed: {message}"
                    ))),
                    false,
                ),
            }
        })
    }
}

/// The replica's jobs: its store and workers once the store has opened.
#[derive(Clone, Default)]
pub struct Jobs {
    worker: Arc<OnceLock<Worker>>,
    /// Why the store is not open yet, while it is not.
    failure: Arc<std::sync::Mutex<Option<String>>>,
    configured: Arc<AtomicBool>,
    /// The store's last known state, for `/readyz`.
    health: Arc<StoreHealth>,
}

/// What the last ping of the store found, and whether one is under way: `/readyz` answers from
/// it at once and starts the next ping in the background when it is older than
/// [`HEALTH_FRESH`], so a store that does not answer (a ping waits seconds for a connection)
/// never holds up the probe.
#[derive(Default)]
struct StoreHealth {
    /// Whether the last ping answered.
    up: AtomicBool,
    /// Whether any ping has finished.
    known: AtomicBool,
    /// Whether a ping is under way.
    pinging: AtomicBool,
    /// When the last ping finished.
    at: std::sync::Mutex<Option<std::time::Instant>>,
}

/// How long a ping's answer stands for the store's state.
const HEALTH_FRESH: Duration = Duration::from_secs(1);

/// How long a ping may take before the store counts as not answering.
const PING_TIMEOUT: Duration = Duration::from_secs(2);

impl std::fmt::Debug for Jobs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Jobs")
            .field("open", &self.worker.get().is_some())
            .finish()
    }
}

impl Jobs {
    /// The worker, once the store is open.
    pub fn worker(&self) -> Result<&Worker, ApiError> {
        self.worker.get().ok_or_else(|| {
            let why = self
                .failure
                .lock()
                .expect("not poisoned")
                .clone()
                .unwrap_or_else(|| {
                    if self.configured.load(Ordering::Relaxed) {
                        "the job store is still opening".into()
                    } else {
                        "this service runs without a job store".into()
                    }
                });
            ApiError::StoreUnavailable(why)
        })
    }

    /// The store's state for `/readyz`: `ok`, `unavailable`, or `none` (no store). Answered
    /// from the last ping, at once; a stale answer starts the next ping in the background. The
    /// first call after the store opens waits for its first ping (it answers at once when the
    /// store is up).
    pub async fn database(&self) -> &'static str {
        let Some(worker) = self.worker.get() else {
            return if self.configured.load(Ordering::Relaxed) {
                "unavailable"
            } else {
                "none"
            };
        };
        let health = &self.health;
        let stale = health
            .at
            .lock()
            .expect("not poisoned")
            .is_none_or(|at| at.elapsed() >= HEALTH_FRESH);
        if stale && !health.pinging.swap(true, Ordering::AcqRel) {
            let (store, state) = (worker.store().clone(), self.health.clone());
            let ping = async move {
                // A ping that does not answer in time is a store that does not answer.
                let up = tokio::time::timeout(PING_TIMEOUT, store.ping())
                    .await
                    .unwrap_or(false);
                state.up.store(up, Ordering::Relaxed);
                state.known.store(true, Ordering::Relaxed);
                *state.at.lock().expect("not poisoned") = Some(std::time::Instant::now());
                state.pinging.store(false, Ordering::Release);
            };
            if health.known.load(Ordering::Relaxed) {
                tokio::spawn(ping);
            } else {
                ping.await;
            }
        }
        if health.up.load(Ordering::Relaxed) {
            "ok"
        } else {
            "unavailable"
        }
    }

    /// Opens the store at `url` with at most `pool` connections (retrying every two seconds
    /// while it does not answer) and starts `settings.workers` workers that run tasks with
    /// `runner`.
    pub fn start(
        &self,
        (url, pool): (String, Option<u32>),
        runner: Arc<dyn Runner>,
        settings: WorkerSettings,
    ) {
        self.configured.store(true, Ordering::Relaxed);
        let jobs = self.clone();
        tokio::spawn(async move {
            loop {
                match Store::open_pooled(&url, pool).await {
                    Ok(store) => {
                        let store = store.with_merge(Arc::new(merge));
                        let worker = Worker::new(store, runner, settings);
                        worker.start();
                        *jobs.failure.lock().expect("not poisoned") = None;
                        let _ = jobs.worker.set(worker);
                        tracing::info!("job store open");
                        return;
                    }
                    Err(err) => {
                        tracing::warn!(%err, "opening the job store; retrying in 2 s");
                        *jobs.failure.lock().expect("not poisoned") = Some(err.to_string());
                        tokio::time::sleep(Duration::from_secs(2)).await;
                    }
                }
            }
        });
    }

    /// Stops the workers (at shutdown).
    pub fn stop(&self) {
        if let Some(w) = self.worker.get() {
            w.stop();
        }
    }
}
