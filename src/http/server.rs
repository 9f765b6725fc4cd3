//! The server loop around [`app`]: a cap on open connections, a deadline for each request's
//! headers (which also bounds an idle keep-alive connection), and a shutdown that stops
//! accepting, reports draining, lets requests in flight finish, and returns within the grace
//! period whatever the clients do.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

use super::{AppState, PeerAddr, app};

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
    let graceful = GracefulShutdown::new();
    let header_timeout = Duration::from_millis(settings.header_timeout_ms);
    tokio::pin!(shutdown);
    loop {
        // At the cap, stop accepting until a connection closes: new ones wait in the kernel's
        // backlog instead of costing a descriptor and memory each.
        let permit = tokio::select! {
            permit = connections.clone().acquire_owned() => permit.expect("the semaphore stays open"),
            () = &mut shutdown => break,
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
            () = &mut shutdown => break,
        };
        // Each request carries its peer's address, which names the client for the cap on
        // computations per client.
        let peer = PeerAddr(peer.ip());
        let service = TowerToHyperService::new(
            tower::ServiceBuilder::new()
                .map_request(move |mut req: axum::http::Request<hyper::body::Incoming>| {
                    req.extensions_mut().insert(peer);
                    req
                })
                .service(router.clone()),
        );
        let connection = http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(header_timeout)
            .serve_connection(TokioIo::new(stream), service);
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            let _permit = permit;
            if let Err(err) = connection.await {
                tracing::debug!(%err, "connection closed with an error");
            }
        });
    }
    state.set_draining();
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
