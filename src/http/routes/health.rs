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
    })
}

/// Readiness: 200 while accepting work, 503 once shutdown has begun.
#[utoipa::path(get, path = "/readyz", tag = "service",
    responses(
        (status = 200, description = "Accepting work", body = Health),
        (status = 503, description = "Shutting down", body = Health),
    ))]
pub async fn readyz(State(state): State<AppState>) -> (StatusCode, Json<Health>) {
    if state.is_ready() {
        (
            StatusCode::OK,
            Json(Health {
                status: HealthStatus::Ready,
            }),
        )
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(Health {
                status: HealthStatus::Draining,
            }),
        )
    }
}
