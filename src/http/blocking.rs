use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::{ApiError, AppState};

/// Runs CPU-bound `work` in the blocking pool, holding one computation slot. When every slot is
/// taken the request waits for one, first come first served, for at most
/// `SDMC_QUEUE_WAIT_MS`; then it is answered [`ApiError::Busy`], rather than queueing without
/// bound.
pub async fn run_blocking<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce() -> Result<T, ApiError> + Send + 'static,
{
    let slots = state.slots.clone();
    let permit = match slots.clone().try_acquire_owned() {
        Ok(permit) => permit,
        Err(_) => {
            let wait = Duration::from_millis(state.settings.queue_wait_ms);
            tokio::time::timeout(wait, slots.acquire_owned())
                .await
                .map_err(|_| ApiError::Busy)?
                .map_err(|_| ApiError::Busy)?
        }
    };
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        work()
    })
    .await
    .map_err(|e| ApiError::Internal(format!("computation task failed: {e}")))?
}

/// [`run_blocking`] for work that can stop early: `work` gets a cancellation flag that is set when
/// the request's future is dropped, which is what happens when the client disconnects.
pub async fn run_cancellable<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(Arc<AtomicBool>) -> Result<T, ApiError> + Send + 'static,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let _stop_if_dropped = CancelOnDrop(cancel.clone());
    run_blocking(state, move || work(cancel)).await
}

/// Sets the flag when dropped: hold one in a request handler so that a client that disconnects
/// (and so drops the handler's future) stops its solve.
#[derive(Debug)]
struct CancelOnDrop(pub Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}
