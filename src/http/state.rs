use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use tokio::sync::Semaphore;

use crate::config::Settings;

/// Shared state of the service: its settings, the computation slots and the readiness flag.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The settings the service was started with.
    pub settings: Arc<Settings>,
    /// One permit per computation that may run at once in the blocking pool.
    pub slots: Arc<Semaphore>,
    ready: Arc<AtomicBool>,
}

impl AppState {
    /// State for a service with these settings, ready to serve.
    pub fn new(settings: Settings) -> Self {
        Self {
            slots: Arc::new(Semaphore::new(settings.max_concurrent)),
            settings: Arc::new(settings),
            ready: Arc::new(AtomicBool::new(true)),
        }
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
