use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::Serialize;
use utoipa::ToSchema;

use crate::http::AppState;

/// Liveness or readiness.
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// The service's state.
    pub status: HealthStatus,
    /// `/readyz`: the job store's state: `ok`, `unavailable` (the jobs routes answer 503; the
    /// synchronous routes keep working, so readiness stays 200), or `none`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub database: Option<&'static str>,
}

/// What `/healthz` and `/readyz` say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum HealthStatus {
    /// `/healthz`: the process is up and answering.
    Ok,
    /// `/readyz`: accepting work.
    Ready,
    /// `/readyz`: shutdown has begun; no new work is accepted.
    Draining,
}

/// Liveness: the process is up and answering.
#[utoipa::path(get, path = "/healthz", tag = "service",
    responses((status = 200, description = "The service is alive", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: HealthStatus::Ok,
        database: None,
    })
}

/// Readiness: 200 while accepting work, 503 once shutdown has begun; `database` tells whether
/// the job store answers.
#[utoipa::path(get, path = "/readyz", tag = "service",
    responses(
        (status = 200, description = "Accepting work", body = Health),
        (status = 503, description = "Shutting down", body = Health),
    ))]
pub async fn readyz(State(state): State<AppState>) -> (StatusCode, Json<Health>) {
    let database = Some(state.jobs.database().await);
    if state.is_ready() {
        (
            StatusCode::OK,
            Json(Health {
                status: HealthStatus::Ready,
                database,
            }),
        )
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(Health {
                status: HealthStatus::Draining,
                database,
            }),
        )
    }
}
