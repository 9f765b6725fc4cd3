//! The HTTP layer: routes, request and response bodies, errors and the OpenAPI document. It
//! depends on the core; the core never depends on it.

pub mod access;
mod blocking;
mod compute;
mod connections;
mod docs;
mod encoding;
mod error;
mod extract;
mod fairness;
mod format;
pub mod jobs;
mod log_upload;
pub mod metrics;
pub(crate) mod openapi;
mod operate;
pub mod routes;
mod server;
mod state;

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::{HeaderName, HeaderValue, Method, Request, Uri};
use axum::middleware::{self, Next};
use axum::response::IntoResponse;
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::RequestBodyTimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use tracing::Level;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

pub use crate::api::{ApiError, PROBLEM_JSON, Problem, ProblemType, parse};
pub use blocking::{run_blocking, run_cancellable};

use crate::ops::Operation;
pub use compute::{ComputeError, ComputePool};
pub use extract::{ApiJson, ApiJsonDocument};
pub use fairness::PeerAddr;
pub use format::{Negotiated, respond, send};
pub use server::serve;
pub use state::AppState;

/// Header carrying the request id, set when the client sends none and echoed on the response.
pub const REQUEST_ID: &str = "x-request-id";

/// The routes with their OpenAPI description, before state and middleware.
fn routes() -> (Router<AppState>, utoipa::openapi::OpenApi) {
    let (router, api) = OpenApiRouter::with_openapi(openapi::base())
        .routes(routes!(routes::dashboard::dashboard))
        .routes(routes!(routes::health::healthz))
        .routes(routes!(routes::health::readyz))
        .routes(routes!(routes::mati::mati))
        .routes(routes!(routes::stability::stability))
        .routes(routes!(routes::channels::rayleigh))
        .routes(routes!(routes::channels::estimate))
        .routes(routes!(routes::codesign::codesign_handler))
        .routes(routes!(routes::floor::floor_codesign))
        .routes(routes!(routes::floor::floor_stability))
        .routes(routes!(routes::floor::floor_sweep))
        .routes(routes!(routes::simulate::simulate_handler))
        .routes(routes!(routes::simulate::simulate_mati_handler))
        .routes(routes!(routes::simulate::simulate_mati_sweep_handler))
        .routes(routes!(routes::sweep::sweep_handler))
        .routes(routes!(routes::tradeoff::tradeoff_handler))
        .routes(routes!(routes::jobs::submit_job, routes::jobs::list_jobs))
        .routes(routes!(routes::jobs::get_job, routes::jobs::cancel_job))
        .routes(routes!(routes::jobs::job_events))
        .routes(routes!(routes::jobs::job_result))
        .routes(routes!(routes::jobs::metrics))
        .split_for_parts();
    (router, openapi::finish(api))
}

/// Opens the job store (`SDMC_DATABASE_URL`, else the SQLite file in `SDMC_DATA_DIR`) and
/// starts this replica's job workers, in the background: the service answers meanwhile, and
/// the job routes say 503 until the store is open.
pub fn start_jobs(state: &AppState) -> Result<(), crate::config::SettingsError> {
    let s = &state.settings;
    let url = s.job_store_url()?;
    let workers = crate::jobs::WorkerSettings {
        owner: s.replica_id.clone(),
        workers: s.job_workers,
        lease: Duration::from_millis(s.job_lease_ms),
        max_attempts: s.job_max_attempts,
        poll: Duration::from_millis(250),
        ttl: Duration::from_secs(s.job_ttl_s),
    };
    let runner = jobs::OperationRunner {
        slots: Arc::new(ComputePool::new(s.job_workers, "sdmc-job-task")),
        settings: Arc::new(s.for_jobs()),
        metrics: state.metrics.clone(),
    };
    let pool = u32::try_from(s.database_pool).ok().filter(|&n| n > 0);
    state.jobs.start((url, pool), Arc::new(runner), workers);
    Ok(())
}

/// The OpenAPI document of the service, as committed in `openapi/openapi.json`.
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes().1
}

/// The whole service: routes, `/openapi.json`, Swagger UI at `/docs`, and the middleware
/// (request ids, tracing, body limit, CORS, panic guard, problem+json fallbacks).
pub fn app(state: AppState) -> Router {
    let (router, api) = routes();
    let router = router.route_layer(middleware::from_fn_with_state(
        state.clone(),
        metrics::track,
    ));
    let settings = state.settings.clone();
    let request_id = HeaderName::from_static(REQUEST_ID);
    let trace = TraceLayer::new_for_http()
        .make_span_with(|req: &Request<_>| {
            let id = req
                .headers()
                .get(REQUEST_ID)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("-");
            tracing::info_span!(
                "request",
                method = %req.method(),
                path = %req.uri().path(),
                request_id = %id,
                token = tracing::field::Empty
            )
        })
        .on_response(DefaultOnResponse::new().level(Level::INFO));
    let router = router
        .merge(docs::router(&api))
        .fallback(|uri: Uri| async move { ApiError::NotFound(uri.path().to_string()) })
        .method_not_allowed_fallback(|| async { ApiError::MethodNotAllowed })
        .layer(DefaultBodyLimit::max(settings.body_limit_bytes))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            routes::jobs::respond_async,
        ))
        .layer(RequestBodyTimeoutLayer::new(Duration::from_millis(
            settings.body_timeout_ms,
        )))
        .layer(encoding::decompression())
        .layer(middleware::from_fn(encoding::accept_encodings))
        .layer(middleware::from_fn_with_state(
            (settings.body_limit_bytes, settings.log_limit_bytes),
            refuse_declared_oversize,
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            fairness::limit_per_client,
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            access::authorize,
        ))
        .with_state(state);
    let router = match cors(&settings.cors_origins) {
        Some(cors) => router.layer(cors),
        None => router,
    };
    router.layer(
        ServiceBuilder::new()
            .layer(SetRequestIdLayer::new(request_id.clone(), MakeRequestUuid))
            .layer(encoding::compression())
            .layer(trace)
            .layer(PropagateRequestIdLayer::new(request_id))
            .layer(CatchPanicLayer::custom(
                |_: Box<dyn std::any::Any + Send>| {
                    ApiError::Internal("a handler panicked".into()).into_response()
                },
            )),
    )
}

/// A 413 before reading a byte of a body whose declared `Content-Length` is over the limit.
async fn refuse_declared_oversize(
    State((limit, log_limit)): State<(usize, usize)>,
    req: Request<axum::body::Body>,
    next: Next,
) -> axum::response::Response {
    // A link log streamed as CSV is read line by line, never held: it has a limit of its own.
    let limit =
        if req.uri().path() == Operation::Estimate.path() && log_upload::is_csv(req.headers()) {
            log_limit
        } else {
            limit
        };
    let declared = req
        .headers()
        .get(axum::http::header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return ApiError::PayloadTooLarge(limit).into_response();
    }
    next.run(req).await
}

/// CORS for the configured origins, or none when the list is empty.
fn cors(origins: &[String]) -> Option<CorsLayer> {
    if origins.is_empty() {
        return None;
    }
    let origins: Vec<HeaderValue> = origins
        .iter()
        .filter_map(|o| HeaderValue::from_str(o).ok())
        .collect();
    Some(
        CorsLayer::new()
            .allow_origin(AllowOrigin::list(origins))
            .allow_methods([Method::GET, Method::POST])
            .allow_headers([
                axum::http::header::CONTENT_TYPE,
                axum::http::header::AUTHORIZATION,
                HeaderName::from_static(REQUEST_ID),
            ])
            .expose_headers([HeaderName::from_static(REQUEST_ID)]),
    )
}
