//! A cap on the computations one client runs at once (`SDMC_MAX_SOLVES_PER_CLIENT`), so that
//! one client's minute-long solves cannot take every computation slot while others wait. A
//! client is its token's name when tokens are configured, else its IP address. Past its cap a
//! client's request waits up to `SDMC_QUEUE_WAIT_MS`, as for a slot, then gets a 503.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::Method;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::{ApiError, AppState};

/// The routes whose work takes a computation slot.
const TAKES_A_SLOT: [&str; 7] = [
    "/v1/codesign",
    "/v1/stability",
    "/v1/simulate",
    "/v1/simulate/mati",
    "/v1/simulate/mati/sweep",
    "/v1/sweep",
    "/v1/tradeoff",
];

/// The peer's address, set on each request by the server loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeerAddr(pub IpAddr);

/// The token's name, set by the access check when tokens are configured.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TokenName(pub String);

/// Each client's permits.
#[derive(Debug, Default)]
pub struct ClientSlots {
    clients: Mutex<HashMap<String, Arc<Semaphore>>>,
}

impl ClientSlots {
    /// A permit for one computation of `client`, who may run `cap` at once, waiting at most
    /// `wait`.
    pub async fn acquire(
        &self,
        client: &str,
        cap: usize,
        wait: Duration,
    ) -> Result<OwnedSemaphorePermit, ApiError> {
        let semaphore = {
            let mut clients = self.clients.lock().unwrap_or_else(|e| e.into_inner());
            // Forget clients with nothing running, so that the map holds only active ones.
            if clients.len() > 1024 {
                clients.retain(|_, s| s.available_permits() < cap);
            }
            clients
                .entry(client.to_string())
                .or_insert_with(|| Arc::new(Semaphore::new(cap)))
                .clone()
        };
        if let Ok(permit) = semaphore.clone().try_acquire_owned() {
            return Ok(permit);
        }
        match tokio::time::timeout(wait, semaphore.acquire_owned()).await {
            Ok(Ok(permit)) => Ok(permit),
            _ => Err(ApiError::ClientBusy(cap)),
        }
    }
}

/// Who sent `req`: its token's name, else its peer's address.
fn client_of(req: &Request) -> String {
    if let Some(TokenName(name)) = req.extensions().get::<TokenName>() {
        return format!("token:{name}");
    }
    match req.extensions().get::<PeerAddr>() {
        Some(PeerAddr(ip)) => format!("ip:{ip}"),
        None => "local".into(),
    }
}

/// Holds one of the client's permits while a computation route answers.
pub async fn limit_per_client(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let cap = state.settings.max_solves_per_client;
    if cap == 0 || req.method() != Method::POST || !TAKES_A_SLOT.contains(&req.uri().path()) {
        return next.run(req).await;
    }
    let wait = Duration::from_millis(state.settings.queue_wait_ms);
    match state
        .client_slots
        .acquire(&client_of(&req), cap, wait)
        .await
    {
        Ok(permit) => {
            let response = next.run(req).await;
            drop(permit);
            response
        }
        Err(e) => e.into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_client_past_its_cap_waits_then_is_refused() {
        let slots = ClientSlots::default();
        let wait = Duration::from_millis(20);
        let first = slots.acquire("a", 1, wait).await.unwrap();
        assert_eq!(
            slots.acquire("a", 1, wait).await.unwrap_err(),
            ApiError::ClientBusy(1)
        );
        // Another client is not held back.
        let other = slots.acquire("b", 1, wait).await.unwrap();
        drop(first);
        let again = slots.acquire("a", 1, wait).await.unwrap();
        drop((other, again));
    }
}
