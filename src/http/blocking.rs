use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::compute::ComputeError;
use super::{ApiError, AppState};
use crate::control::Stop;

/// Runs CPU-bound `work` on a computation slot. When every slot is taken the request waits for
/// one, first come first served, for at most `SDMC_QUEUE_WAIT_MS`; then it is answered
/// [`ApiError::Busy`], rather than queueing without bound.
pub async fn run_blocking<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce() -> Result<T, ApiError> + Send + 'static,
{
    let wait = Duration::from_millis(state.settings.queue_wait_ms);
    match state.slots.run(wait, work).await {
        Ok(out) => out,
        Err(ComputeError::Busy) => Err(ApiError::Busy),
        Err(ComputeError::Panicked(message)) => Err(ApiError::Internal(format!(
            "computation task failed: {message}"
        ))),
    }
}

/// [`run_blocking`] for work that can stop early: `work` gets a [`Stop`] whose flag is set when
/// the request's future is dropped, which is what happens when the client disconnects.
pub async fn run_cancellable<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(Stop) -> Result<T, ApiError> + Send + 'static,
{
    let stop = Stop::new();
    let mut stop_if_dropped = CancelOnDrop(Some(stop.cancel.clone()));
    let out = run_blocking(state, move || work(stop)).await;
    // The work ended by itself: nothing to stop.
    stop_if_dropped.0 = None;
    out
}

/// Sets the flag when dropped: hold one in a request handler so that a client that disconnects
/// (and so drops the handler's future) stops its solve.
#[derive(Debug)]
struct CancelOnDrop(Option<Arc<AtomicBool>>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if let Some(flag) = &self.0 {
            flag.store(true, Ordering::Relaxed);
        }
    }
}
