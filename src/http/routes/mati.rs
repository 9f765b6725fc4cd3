use axum::Json;
use axum::extract::State;

use crate::http::dto::mati::{MatiRequest, MatiResponse};
use crate::http::{ApiError, ApiJson, AppState, Problem};

/// MATI bound of Theorem 1, the largest level for a required interval, or the level a `Pbar`
/// needs.
///
/// Send `L` and `zeta` with exactly one of: `lambda_bar` (the MATI at that level), `interval_s`
/// (the largest `lambda_bar` whose MATI is at least that interval), or `rates` with `pbar` (the
/// smallest levels meeting the infinity- and one-norm conditions, and the MATI at the former).
#[utoipa::path(post, path = "/v1/mati", tag = "analysis", request_body = MatiRequest,
    responses(
        (status = 200, description = "The bound", body = MatiResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, named in `field`", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn mati(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<MatiRequest>,
) -> Result<Json<MatiResponse>, ApiError> {
    // Microseconds of work: answered on the request's task, without a computation slot, so that
    // long solves holding every slot do not turn it away.
    Ok(Json(req.answer(&state.settings.limits)?))
}
