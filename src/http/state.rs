use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use tokio::sync::Semaphore;

use super::access::{Limiter, limiter};
use super::fairness::ClientSlots;
use super::jobs::Jobs;
use super::metrics::Metrics;
use crate::config::Settings;

/// Shared state of the service: its settings, the computation slots and the readiness flag.
#[derive(Clone)]
pub struct AppState {
    /// The settings the service was started with.
    pub settings: Arc<Settings>,
    /// One permit per computation that may run at once in the blocking pool.
    pub slots: Arc<Semaphore>,
    /// Each token's request rate, when limited.
    pub limiter: Option<Arc<Limiter>>,
    /// Each client's computations in flight, for `SDMC_MAX_SOLVES_PER_CLIENT`.
    pub client_slots: Arc<ClientSlots>,
    /// The job store and workers, once started.
    pub jobs: Jobs,
    /// What `/metrics` shows.
    pub metrics: Arc<Metrics>,
    ready: Arc<AtomicBool>,
}

impl std::fmt::Debug for AppState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AppState")
            .field("settings", &self.settings)
            .field("ready", &self.is_ready())
            .finish()
    }
}

impl AppState {
    /// State for a service with these settings, ready to serve.
    pub fn new(settings: Settings) -> Self {
        Self {
            slots: Arc::new(Semaphore::new(settings.max_concurrent)),
            limiter: limiter(settings.rate_limit_per_s, settings.rate_burst),
            client_slots: Arc::new(ClientSlots::default()),
            jobs: Jobs::default(),
            metrics: Arc::new(Metrics::new()),
            settings: Arc::new(settings),
            ready: Arc::new(AtomicBool::new(true)),
        }
    }

    /// False once shutdown has begun, so that load balancers stop sending work.
    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::Relaxed)
    }

    /// The same service with another `settings` and computation slots of its own, sharing
    /// the jobs and metrics: the lane job tasks run in.
    pub fn lane(&self, settings: Settings) -> Self {
        Self {
            slots: Arc::new(Semaphore::new(settings.max_concurrent)),
            settings: Arc::new(settings),
            ..self.clone()
        }
    }

    /// Marks the service as draining.
    pub fn set_draining(&self) {
        self.ready.store(false, Ordering::Relaxed);
    }
}
