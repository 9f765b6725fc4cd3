use std::time::Duration;

use axum::Json;
use axum::extract::State;

use crate::http::dto::codesign::{CodesignRequest, CodesignResponse};
use crate::http::dto::require::gate;
use crate::http::{ApiError, ApiJson, AppState, Problem};

/// Co-designs the control and transmission-power policies: the cheapest joint policy whose rate
/// transitions meet the stability condition at `lambda_bar`.
///
/// `model` is `joint` (default) or `paper`; `method` is `exact` (default, certified global optimum
/// of the infinity-norm program), `lp` (one-norm LP), `sdp` (two-rate relaxation) or `separation`
/// (the paper's baseline). Infeasible and time- or node-limited solves are 200 answers with that
/// `status`. A client that disconnects stops its solve.
#[utoipa::path(post, path = "/v1/codesign", tag = "codesign", request_body = CodesignRequest,
    responses(
        (status = 200, description = "The answer, whatever its status", body = CodesignResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or a method this instance does not support; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn codesign_handler(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<CodesignRequest>,
) -> Result<Json<CodesignResponse>, ApiError> {
    let settings = state.settings.clone();
    let metrics = state.metrics.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        let max_time = Duration::from_millis(settings.max_time_limit_ms);
        let input = req.to_input(&settings.limits, max_time)?;
        let started = std::time::Instant::now();
        let solved = input.solve(&stop.control(input.options.time_limit))?;
        let out = CodesignResponse::new(&input, &solved);
        metrics.observe_solve(
            &crate::http::study::wire(out.method),
            &crate::http::study::wire(out.status),
            started.elapsed(),
        );
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(Json(out))
}
