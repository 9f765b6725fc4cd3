use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::compute::ComputeError;
use super::{ApiError, AppState};
use crate::control::{Control, ProgressFn};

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
/// the request's future is dropped, which is what happens when the client disconnects. Run as
/// a job's task ([`JOB`]), the flag is the job's, set when the job is cancelled, and the
/// controls it makes report progress to the job.
pub async fn run_cancellable<T, F>(state: &AppState, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(Stop) -> Result<T, ApiError> + Send + 'static,
{
    let stop = JOB.try_with(Stop::clone).unwrap_or_else(|_| Stop {
        cancel: Arc::new(AtomicBool::new(false)),
        progress: None,
    });
    let mut stop_if_dropped = CancelOnDrop(Some(stop.cancel.clone()));
    let out = run_blocking(state, move || work(stop)).await;
    // The work ended by itself: nothing to stop (the flag may be a job's, which must not read
    // as cancelled).
    stop_if_dropped.0 = None;
    out
}

tokio::task_local! {
    /// The job task a request runs for, when it runs for one.
    pub static JOB: Stop;
}

/// How work learns to stop: a flag, and where its progress goes.
#[derive(Clone)]
pub struct Stop {
    /// Set to stop.
    pub cancel: Arc<AtomicBool>,
    /// Whom the controls made report progress to.
    pub progress: Option<ProgressFn>,
}

impl Stop {
    /// A control with this flag and time limit, reporting progress where there is a listener.
    pub fn control(&self, time_limit: Duration) -> Control {
        let control = Control::new(self.cancel.clone(), time_limit);
        match &self.progress {
            Some(p) => control.with_progress(p.clone()),
            None => control,
        }
    }

    /// The flag.
    pub fn flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }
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
