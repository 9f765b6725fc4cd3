//! Cancellation, deadlines and progress reports for long work: a co-design solve, a Monte Carlo
//! simulation. The solvers and the simulation check a [`Control`] between steps; whoever started
//! the work (an HTTP request, a job) holds the other end. It belongs to none of them.

mod progress;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub use progress::Progress;

/// Callback receiving progress reports.
pub type ProgressFn = Arc<dyn Fn(&Progress) + Send + Sync>;

/// What a solve checks between steps: a cancellation flag, a deadline, and whom to tell how it
/// goes. Cheap to clone.
#[derive(Clone)]
pub struct Control {
    cancel: Arc<AtomicBool>,
    started: Instant,
    deadline: Instant,
    progress: Option<ProgressFn>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancelled", &self.is_cancelled())
            .field("remaining", &self.remaining())
            .finish()
    }
}

/// `start + limit`; a limit too long to add to `start` (`Duration::MAX`, say) is no limit, and
/// a year stands for it.
pub fn deadline_after(start: Instant, limit: Duration) -> Instant {
    start
        .checked_add(limit)
        .unwrap_or_else(|| start + Duration::from_secs(365 * 24 * 3600))
}

impl Control {
    /// A control with this flag and time limit, starting now.
    pub fn new(cancel: Arc<AtomicBool>, time_limit: Duration) -> Self {
        let started = Instant::now();
        let deadline = deadline_after(started, time_limit);
        Self {
            cancel,
            started,
            deadline,
            progress: None,
        }
    }

    /// A control that is never cancelled, with this time limit.
    pub fn with_time_limit(time_limit: Duration) -> Self {
        Self::new(Arc::new(AtomicBool::new(false)), time_limit)
    }

    /// Also send progress reports to `progress`.
    pub fn with_progress(mut self, progress: ProgressFn) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Whether the solve has been asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The cancellation flag itself, for a kernel that reads it in its inner loop.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }

    /// Whether the time limit has passed.
    pub fn is_expired(&self) -> bool {
        Instant::now() >= self.deadline
    }

    /// Time left before the deadline (zero once passed).
    pub fn remaining(&self) -> Duration {
        self.deadline.saturating_duration_since(Instant::now())
    }

    /// Time since the start.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// Sends a progress report, if anyone listens.
    pub fn report(&self, progress: &Progress) {
        if let Some(f) = &self.progress {
            f(progress);
        }
    }

    /// The limit of one step of the work (an LP), which stops on this control's cancellation
    /// as well as at its deadline; at least `floor` from now, so that a step started at the
    /// deadline still answers.
    pub fn limit(&self, floor: Duration) -> Limit {
        Limit {
            deadline: self.deadline.max(deadline_after(Instant::now(), floor)),
            cancel: Some(self.cancel.clone()),
        }
    }
}

/// When one step of long work (an LP) must stop: at its deadline, or as soon as the work it is
/// part of is cancelled. Checked between the step's iterations.
#[derive(Debug, Clone)]
pub struct Limit {
    deadline: Instant,
    cancel: Option<Arc<AtomicBool>>,
}

impl Limit {
    /// A limit of `time_limit` from now, with nothing to cancel it.
    pub fn after(time_limit: Duration) -> Self {
        Self {
            deadline: deadline_after(Instant::now(), time_limit),
            cancel: None,
        }
    }

    /// Whether the work was cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Whether the deadline has passed.
    pub fn is_expired(&self) -> bool {
        Instant::now() >= self.deadline
    }

    /// Whether the step must stop: cancelled, or past its deadline.
    pub fn is_reached(&self) -> bool {
        self.is_cancelled() || self.is_expired()
    }

    /// Time left before the deadline (zero once passed).
    pub fn remaining(&self) -> Duration {
        self.deadline.saturating_duration_since(Instant::now())
    }
}

/// How work learns to stop: a flag, and where its progress goes.
#[derive(Clone, Default)]
pub struct Stop {
    /// Set to stop.
    pub cancel: Arc<AtomicBool>,
    /// Whom the controls made report progress to.
    pub progress: Option<ProgressFn>,
}

impl Stop {
    /// A flag nobody has set yet, and no listener.
    pub fn new() -> Self {
        Self {
            cancel: Arc::new(AtomicBool::new(false)),
            progress: None,
        }
    }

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
