use super::{ApiError, AppState};

/// Runs CPU-bound `work` in the blocking pool, holding one computation slot; answers
/// [`ApiError::Busy`] at once when every slot is taken, rather than queueing without bound.
pub async fn run_blocking<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce() -> Result<T, ApiError> + Send + 'static,
{
    let permit = state
        .slots
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError::Busy)?;
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        work()
    })
    .await
    .map_err(|e| ApiError::Internal(format!("computation task failed: {e}")))?
}
