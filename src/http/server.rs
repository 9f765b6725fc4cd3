//! The server loop around [`app`]: a cap on open connections (at which the connection stalled
//! longest on its client makes room), a deadline for each request's headers (which also bounds
//! an idle keep-alive connection), a write timeout for clients that read none of their answer,
//! and a shutdown that goes on serving for the drain period while `/readyz` reports draining,
//! stops accepting, lets requests in flight finish, and returns within the grace period whatever
//! the clients do.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::connections::{Connections, Metered, Phase, Watched};
use super::{AppState, PeerAddr, app};

/// How often the connections are checked for a stalled writer.
const CHECK_EVERY: Duration = Duration::from_millis(100);

/// How often a connection waiting at the cap looks again for a stalled one to shed.
const RECHECK_AT_CAP: Duration = Duration::from_millis(10);

/// Serves `app(state)` on `listener` until `shutdown` resolves, then drains within
/// `state.settings.shutdown_grace_ms`.
pub async fn serve(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let settings = state.settings.clone();
    let router = app(state.clone());
    let connections = Arc::new(Semaphore::new(settings.max_connections));
    let registry = Connections::new();
    let graceful = GracefulShutdown::new();
    let header_timeout = Duration::from_millis(settings.header_timeout_ms);
    let write_timeout = Duration::from_millis(settings.write_timeout_ms);
    let reaper = tokio::spawn({
        let registry = registry.clone();
        async move {
            let mut tick = tokio::time::interval(CHECK_EVERY.min(write_timeout));
            loop {
                tick.tick().await;
                registry.cut_stalled_writers(write_timeout);
            }
        }
    });
    tokio::pin!(shutdown);
    // Set at SIGTERM: the service goes on serving until then, with /readyz answering 503.
    let mut drain_until: Option<tokio::time::Instant> = None;
    loop {
        let until = drain_until;
        let drained = async move {
            match until {
                Some(at) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                Err(err) => {
                    // Out of descriptors, say: back off briefly rather than spin.
                    tracing::warn!(%err, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown, if drain_until.is_none() => {
                state.set_draining();
                tracing::info!(drain_ms = settings.drain_ms, "draining: /readyz answers 503");
                let drain = Duration::from_millis(settings.drain_ms);
                drain_until = Some(tokio::time::Instant::now() + drain);
                continue;
            }
            () = drained => break,
        };
        // At the cap, the connection stalled longest on its client makes room; while none is
        // stalled, this one waits (and the ones after it in the kernel's backlog).
        let Some(permit) = room(
            &connections,
            &registry,
            &mut shutdown,
            drain_until.is_some(),
        )
        .await
        else {
            break;
        };
        let registered = registry.register();
        let activity = registered.activity.clone();
        // Each request carries its peer's address, which names the client for the cap on
        // computations per client.
        let peer = PeerAddr(peer.ip());
        let (on_request, on_response) = (activity.clone(), activity.clone());
        let service = TowerToHyperService::new(
            tower::ServiceBuilder::new()
                .map_request(move |req: axum::http::Request<hyper::body::Incoming>| {
                    let mut req = req.map(|body| {
                        Watched::new(body, on_request.clone(), Phase::Receiving, Phase::Computing)
                    });
                    req.extensions_mut().insert(peer);
                    req
                })
                .map_response(move |res: axum::response::Response| {
                    res.map(|body| {
                        Watched::new(body, on_response.clone(), Phase::Sending, Phase::Idle)
                    })
                })
                .service(router.clone()),
        );
        let connection = http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(header_timeout)
            .serve_connection(TokioIo::new(Metered::new(stream, activity)), service);
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            let _permit = permit;
            tokio::select! {
                result = connection => {
                    if let Err(err) = result {
                        tracing::debug!(%err, "connection closed with an error");
                    }
                }
                () = registered.activity.closed() => {}
            }
        });
    }
    state.set_draining();
    reaper.abort();
    // Job tasks running here stop; their leases run out for another replica (or this one,
    // restarted) to take them up.
    state.jobs.stop();
    drop(listener);
    let open = settings.max_connections - connections.available_permits();
    tracing::info!(open, "shutting down: finishing requests in flight");
    let grace = Duration::from_millis(settings.shutdown_grace_ms);
    tokio::select! {
        () = graceful.shutdown() => tracing::info!("every connection closed"),
        () = tokio::time::sleep(grace) => {
            let open = settings.max_connections - connections.available_permits();
            tracing::warn!(open, "grace period over: closing the connections left");
        }
    }
    Ok(())
}

/// A permit for one more connection: at once below the cap; at the cap, once a connection closes,
/// shedding the one stalled longest on its client whenever one has been for long enough. `None`
/// when shutdown comes first (before the drain has begun).
async fn room(
    connections: &Arc<Semaphore>,
    registry: &Connections,
    shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
    draining: bool,
) -> Option<OwnedSemaphorePermit> {
    loop {
        if let Ok(permit) = connections.clone().try_acquire_owned() {
            return Some(permit);
        }
        registry.shed_one();
        tokio::select! {
            permit = connections.clone().acquire_owned() => {
                return Some(permit.expect("the semaphore stays open"));
            }
            () = tokio::time::sleep(RECHECK_AT_CAP) => {}
            () = shutdown.as_mut(), if !draining => return None,
        }
    }
}
