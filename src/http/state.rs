use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::access::{Limiter, limiter};
use super::compute::ComputePool;
use super::fairness::ClientSlots;
use super::jobs::Jobs;
use super::metrics::Metrics;
use crate::config::Settings;

/// Shared state of the service: its settings, the computation slots and the readiness flag.
///
/// One `Arc` around them all: every request clones the state a few times (each middleware and
/// the handler take it), and one reference count touched per clone, rather than one per
/// field, keeps the cores from trading cache lines at tens of thousands of requests a second.
#[derive(Clone)]
pub struct AppState(Arc<Shared>);

/// What [`AppState`] holds.
pub struct Shared {
    /// The settings the service was started with.
    pub settings: Arc<Settings>,
    /// The threads computations run on, one per computation that may run at once.
    pub slots: Arc<ComputePool>,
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

impl std::ops::Deref for AppState {
    type Target = Shared;

    fn deref(&self) -> &Shared {
        &self.0
    }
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
        Self(Arc::new(Shared {
            slots: Arc::new(ComputePool::new(settings.max_concurrent, "sdmc-compute")),
            limiter: limiter(settings.rate_limit_per_s, settings.rate_burst),
            client_slots: Arc::new(ClientSlots::default()),
            jobs: Jobs::default(),
            metrics: Arc::new(Metrics::new()),
            settings: Arc::new(settings),
            ready: Arc::new(AtomicBool::new(true)),
        }))
    }

    /// False once shutdown has begun, so that load balancers stop sending work.
    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::Relaxed)
    }

    /// Marks the service as draining.
    pub fn set_draining(&self) {
        self.ready.store(false, Ordering::Relaxed);
    }
}
