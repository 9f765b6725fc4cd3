//! The computation slots: a fixed set of threads that take CPU-bound work first come, first
//! served.
//!
//! A thread that finishes one computation takes the next queued one at once, without waking
//! the async runtime in between; with a semaphore in front of the runtime's blocking pool the
//! cores sat idle for the two wake-ups between one solve and the next (a fifth of the time
//! when solves take a millisecond).

use std::collections::VecDeque;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

use tokio::sync::oneshot;

/// Why a computation did not give its answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ComputeError {
    /// No slot came free within the wait (or the pool is shutting down).
    Busy,
    /// The computation panicked; the message.
    Panicked(String),
}

/// A task's claim: waiting in the queue, taken by a thread, or given up by its caller.
const QUEUED: u8 = 0;
const TAKEN: u8 = 1;
const ABANDONED: u8 = 2;

struct Task {
    claim: Arc<AtomicU8>,
    work: Box<dyn FnOnce() + Send>,
}

struct Queue {
    tasks: VecDeque<Task>,
    /// Threads not running a task.
    free: usize,
    closed: bool,
}

struct Shared {
    queue: Mutex<Queue>,
    wake: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        // A task's panic is caught before it can poison the lock; recover the guard anyway.
        self.queue.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// `threads` computation slots. Dropping the pool lets each thread finish what it runs and
/// answers the queued tasks [`ComputeError::Busy`].
pub struct ComputePool {
    shared: Arc<Shared>,
    threads: usize,
}

impl std::fmt::Debug for ComputePool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ComputePool")
            .field("busy", &self.busy())
            .finish()
    }
}

impl ComputePool {
    /// A pool of `threads` (at least one) threads named `name`.
    pub fn new(threads: usize, name: &str) -> Self {
        let threads = threads.max(1);
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue {
                tasks: VecDeque::new(),
                free: threads,
                closed: false,
            }),
            wake: Condvar::new(),
        });
        for _ in 0..threads {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name(name.to_string())
                .spawn(move || work_loop(&shared))
                .expect("the computation thread starts");
        }
        Self { shared, threads }
    }

    /// Computations running now.
    pub fn busy(&self) -> usize {
        self.threads - self.shared.lock().free
    }

    /// Computations waiting for a slot now.
    pub fn queued(&self) -> usize {
        self.shared.lock().tasks.len()
    }

    /// Runs `work` on a free slot, waiting for one at most `wait`. Once started, the work runs
    /// to its end; a caller that goes away while its task is still queued withdraws it.
    pub async fn run<T, F>(&self, wait: Duration, work: F) -> Result<T, ComputeError>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let claim = Arc::new(AtomicU8::new(QUEUED));
        let (send, mut answer) = oneshot::channel();
        let task = Task {
            claim: claim.clone(),
            work: Box::new(move || {
                let _ = send.send(catch_unwind(AssertUnwindSafe(work)));
            }),
        };
        let sure_of_a_thread = {
            let mut queue = self.shared.lock();
            if queue.closed {
                return Err(ComputeError::Busy);
            }
            // A free thread for every task ahead and this one: it starts without waiting.
            let sure = queue.free > queue.tasks.len();
            if !sure && wait.is_zero() {
                return Err(ComputeError::Busy);
            }
            queue.tasks.push_back(task);
            sure
        };
        self.shared.wake.notify_one();
        let withdraw = Withdraw(claim);
        let outcome = if sure_of_a_thread {
            (&mut answer).await
        } else {
            match tokio::time::timeout(wait, &mut answer).await {
                Ok(outcome) => outcome,
                Err(_) if withdraw.now() => return Err(ComputeError::Busy),
                Err(_) => (&mut answer).await,
            }
        };
        match outcome {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(panic)) => Err(ComputeError::Panicked(panic_message(panic.as_ref()))),
            Err(_) => Err(ComputeError::Busy),
        }
    }
}

impl Drop for ComputePool {
    fn drop(&mut self) {
        let queued = {
            let mut queue = self.shared.lock();
            queue.closed = true;
            std::mem::take(&mut queue.tasks)
        };
        self.shared.wake.notify_all();
        // Dropped outside the lock: each closes its caller's answer channel.
        drop(queued);
    }
}

/// Withdraws a queued task when its caller goes away (or gives up waiting).
struct Withdraw(Arc<AtomicU8>);

impl Withdraw {
    /// True when the task was still queued and is now withdrawn.
    fn now(&self) -> bool {
        self.0
            .compare_exchange(QUEUED, ABANDONED, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }
}

impl Drop for Withdraw {
    fn drop(&mut self) {
        self.now();
    }
}

fn work_loop(shared: &Shared) {
    let mut queue = shared.lock();
    loop {
        let Some(task) = queue.tasks.pop_front() else {
            if queue.closed {
                return;
            }
            queue = shared.wake.wait(queue).unwrap_or_else(|e| e.into_inner());
            continue;
        };
        let taken = task
            .claim
            .compare_exchange(QUEUED, TAKEN, Ordering::AcqRel, Ordering::Acquire)
            .is_ok();
        if taken {
            queue.free -= 1;
            drop(queue);
            (task.work)();
            queue = shared.lock();
            queue.free += 1;
        }
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a computation panicked".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::sync::mpsc;

    /// Starts a task that holds a slot of `pool` until the sender is sent to, and answers
    /// "first"; returns once it runs.
    async fn occupy(
        pool: &Arc<ComputePool>,
    ) -> (
        mpsc::Sender<()>,
        tokio::task::JoinHandle<Result<&'static str, ComputeError>>,
    ) {
        let (release, hold) = mpsc::channel::<()>();
        let (started, is_started) = oneshot::channel::<()>();
        let pool = pool.clone();
        let running = tokio::spawn(async move {
            pool.run(Duration::ZERO, move || {
                started.send(()).unwrap();
                hold.recv().unwrap();
                "first"
            })
            .await
        });
        is_started.await.unwrap();
        (release, running)
    }

    #[tokio::test]
    async fn runs_work_and_reports_panics() {
        let pool = ComputePool::new(2, "test");
        assert_eq!(pool.run(Duration::ZERO, || 6 * 7).await, Ok(42));
        let err = pool
            .run(Duration::from_secs(1), || -> u32 { panic!("boom") })
            .await
            .unwrap_err();
        assert_eq!(err, ComputeError::Panicked("boom".to_string()));
        // The thread that caught the panic still serves.
        assert_eq!(pool.run(Duration::from_secs(1), || 1).await, Ok(1));
        assert_eq!(pool.run(Duration::from_secs(1), || 2).await, Ok(2));
    }

    #[tokio::test]
    async fn a_full_pool_answers_busy_after_the_wait_and_drops_the_task() {
        let pool = Arc::new(ComputePool::new(1, "test"));
        let (release, running) = occupy(&pool).await;
        assert_eq!(pool.busy(), 1);
        assert_eq!(
            pool.run(Duration::ZERO, || "no wait").await,
            Err(ComputeError::Busy)
        );
        let ran = Arc::new(AtomicUsize::new(0));
        let counted = ran.clone();
        let waited = pool
            .run(Duration::from_millis(30), move || {
                counted.fetch_add(1, Ordering::Relaxed);
            })
            .await;
        assert_eq!(waited, Err(ComputeError::Busy));
        release.send(()).unwrap();
        assert_eq!(running.await.unwrap(), Ok("first"));
        // The withdrawn task never runs; the next one does.
        assert_eq!(
            pool.run(Duration::from_secs(5), || "next").await,
            Ok("next")
        );
        assert_eq!(ran.load(Ordering::Relaxed), 0);
        // The thread counts itself free just after it hands over the answer.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while pool.busy() != 0 && std::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        assert_eq!(pool.busy(), 0);
    }

    #[tokio::test]
    async fn a_waiting_task_starts_when_a_slot_frees() {
        let pool = Arc::new(ComputePool::new(1, "test"));
        let (release, first) = occupy(&pool).await;
        let second = {
            let pool = pool.clone();
            tokio::spawn(async move { pool.run(Duration::from_secs(5), || "second").await })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        release.send(()).unwrap();
        assert_eq!(first.await.unwrap(), Ok("first"));
        assert_eq!(second.await.unwrap(), Ok("second"));
    }
}
