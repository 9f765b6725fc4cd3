//! The open connections and what each is waiting for, so that the server can tell a client that
//! keeps it waiting from a request it is still computing.
//!
//! Each connection's socket is wrapped in [`Metered`], which notes when a byte last arrived and
//! since when a write has been refused, and its requests and responses in [`Watched`] bodies,
//! which note the connection's [`Phase`]. Two rules use them:
//! - a response that no byte of has been taken for the write timeout is cut (a client that
//!   pipelines requests and never reads would otherwise hold its unsent answers for ever);
//! - at the connection cap, the connection stalled longest on its client (idle, or sending its
//!   body or headers, or not reading its answer, for at least [`STALLED_AFTER`]) is closed to
//!   make room, so that a thousand tricklers cannot keep `/healthz` out. A connection whose
//!   request is being computed is never chosen.

use std::collections::HashMap;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use hyper::body::{Body, Frame, SizeHint};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::sync::Notify;

/// How long a connection must have kept the server waiting before it may be closed to make room
/// at the cap: long enough that a connection is not closed between the packets of a request
/// on a local network, short enough that a probe at the cap is answered within 100 ms.
pub const STALLED_AFTER: Duration = Duration::from_millis(50);

/// What a connection is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    /// Between requests, or reading a request's headers: waiting on the client.
    Idle = 0,
    /// Reading a request's body: waiting on the client.
    Receiving = 1,
    /// The request is complete and being answered: waiting on the server.
    Computing = 2,
    /// Sending the answer: waiting on the client only while a write is refused.
    Sending = 3,
}

impl Phase {
    fn from_u8(v: u8) -> Self {
        match v {
            1 => Phase::Receiving,
            2 => Phase::Computing,
            3 => Phase::Sending,
            _ => Phase::Idle,
        }
    }
}

/// One connection's state, shared by its socket, its bodies and the registry.
#[derive(Debug)]
pub struct Activity {
    epoch: Instant,
    phase: AtomicU8,
    /// Milliseconds since `epoch` when the client was last heard from or answered: a byte
    /// arrived, the connection opened, or an answer began or ended (its silence counts from
    /// then: a request computed for a minute has not kept the server waiting).
    last_read_ms: AtomicU64,
    /// Milliseconds since `epoch`, plus 1, since when writes have been refused; 0 if none is.
    write_blocked_ms: AtomicU64,
    close: Notify,
}

impl Activity {
    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    /// Sets the phase; an answer beginning or ending restarts the client's silence.
    pub fn set(&self, phase: Phase) {
        if matches!(phase, Phase::Sending | Phase::Idle) {
            self.last_read_ms.store(self.now_ms(), Ordering::Relaxed);
        }
        self.phase.store(phase as u8, Ordering::Relaxed);
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        Phase::from_u8(self.phase.load(Ordering::Relaxed))
    }

    /// How long the connection has kept the server waiting on its client, if it is.
    fn stalled_for(&self, now_ms: u64) -> Option<u64> {
        let blocked = self.write_blocked_ms.load(Ordering::Relaxed);
        if blocked > 0 {
            return Some(now_ms.saturating_sub(blocked - 1));
        }
        match self.phase() {
            Phase::Idle | Phase::Receiving => {
                Some(now_ms.saturating_sub(self.last_read_ms.load(Ordering::Relaxed)))
            }
            Phase::Computing | Phase::Sending => None,
        }
    }

    /// How long writes have been refused, if they are.
    fn write_blocked_for(&self, now_ms: u64) -> Option<u64> {
        let blocked = self.write_blocked_ms.load(Ordering::Relaxed);
        (blocked > 0).then(|| now_ms.saturating_sub(blocked - 1))
    }

    /// Resolves when the server decides to close this connection.
    pub async fn closed(&self) {
        self.close.notified().await;
    }
}

/// Every open connection.
#[derive(Debug)]
pub struct Connections {
    epoch: Instant,
    next: AtomicU64,
    open: Mutex<HashMap<u64, Arc<Activity>>>,
}

/// A connection's place in the registry; leaving it drops the entry.
pub struct Registered {
    id: u64,
    registry: Arc<Connections>,
    /// The connection's state.
    pub activity: Arc<Activity>,
}

impl Drop for Registered {
    fn drop(&mut self) {
        self.registry.lock().remove(&self.id);
    }
}

impl Connections {
    /// An empty registry.
    pub fn new() -> Arc<Self> {
        Arc::new(Self {
            epoch: Instant::now(),
            next: AtomicU64::new(0),
            open: Mutex::new(HashMap::new()),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Arc<Activity>>> {
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    /// Registers a connection that has just opened.
    pub fn register(self: &Arc<Self>) -> Registered {
        let activity = Arc::new(Activity {
            epoch: self.epoch,
            phase: AtomicU8::new(Phase::Idle as u8),
            last_read_ms: AtomicU64::new(self.now_ms()),
            write_blocked_ms: AtomicU64::new(0),
            close: Notify::new(),
        });
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        self.lock().insert(id, activity.clone());
        Registered {
            id,
            registry: self.clone(),
            activity,
        }
    }

    /// Closes the connection stalled longest on its client, if one has been for at least
    /// [`STALLED_AFTER`]; returns whether one was.
    pub fn shed_one(&self) -> bool {
        let now = self.now_ms();
        let threshold = STALLED_AFTER.as_millis() as u64;
        let open = self.lock();
        let victim = open
            .values()
            .filter_map(|a| a.stalled_for(now).map(|t| (t, a)))
            .filter(|(t, _)| *t >= threshold)
            .max_by_key(|(t, _)| *t);
        match victim {
            Some((waited, activity)) => {
                tracing::info!(
                    stalled_ms = waited,
                    "at the connection cap: closing the connection stalled longest"
                );
                activity.close.notify_one();
                true
            }
            None => false,
        }
    }

    /// Closes every connection whose writes have been refused for `write_timeout`; returns how
    /// many.
    pub fn cut_stalled_writers(&self, write_timeout: Duration) -> usize {
        let now = self.now_ms();
        let limit = write_timeout.as_millis() as u64;
        let open = self.lock();
        let mut cut = 0;
        for activity in open.values() {
            if activity.write_blocked_for(now).is_some_and(|t| t >= limit) {
                activity.close.notify_one();
                cut += 1;
            }
        }
        if cut > 0 {
            tracing::info!(cut, "closing connections that read none of their answer");
        }
        cut
    }
}

/// A socket that reports to its connection's [`Activity`].
pub struct Metered<S> {
    inner: S,
    activity: Arc<Activity>,
}

impl<S> Metered<S> {
    /// Wraps `inner`.
    pub fn new(inner: S, activity: Arc<Activity>) -> Self {
        Self { inner, activity }
    }

    fn wrote(&self, result: &Poll<io::Result<usize>>) {
        let a = &self.activity;
        match result {
            Poll::Ready(Ok(n)) if *n > 0 => a.write_blocked_ms.store(0, Ordering::Relaxed),
            Poll::Pending => {
                let now = a.now_ms() + 1;
                let _ = a.write_blocked_ms.compare_exchange(
                    0,
                    now,
                    Ordering::Relaxed,
                    Ordering::Relaxed,
                );
            }
            _ => {}
        }
    }
}

impl<S: AsyncRead + Unpin> AsyncRead for Metered<S> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let result = Pin::new(&mut self.inner).poll_read(cx, buf);
        if matches!(result, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            let now = self.activity.now_ms();
            self.activity.last_read_ms.store(now, Ordering::Relaxed);
        }
        result
    }
}

impl<S: AsyncWrite + Unpin> AsyncWrite for Metered<S> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let result = Pin::new(&mut self.inner).poll_write(cx, buf);
        self.wrote(&result);
        result
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let result = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        self.wrote(&result);
        result
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// A request or response body that sets its connection's phase to `then` when it ends.
pub struct Watched<B> {
    inner: B,
    activity: Arc<Activity>,
    then: Phase,
}

impl<B: Body> Watched<B> {
    /// Wraps `inner`; an empty body sets `then` at once.
    pub fn new(inner: B, activity: Arc<Activity>, during: Phase, then: Phase) -> Self {
        activity.set(if inner.is_end_stream() { then } else { during });
        Self {
            inner,
            activity,
            then,
        }
    }
}

impl<B: Body + Unpin> Body for Watched<B> {
    type Data = B::Data;
    type Error = B::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Self::Data>, Self::Error>>> {
        let result = Pin::new(&mut self.inner).poll_frame(cx);
        if matches!(result, Poll::Ready(None)) || self.inner.is_end_stream() {
            self.activity.set(self.then);
        }
        result
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}
