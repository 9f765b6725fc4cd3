use axum::Json;
use axum::extract::State;

use crate::channel::rayleigh_channel;
use crate::http::dto::rayleigh::{RayleighRequest, RayleighResponse};
use crate::http::{ApiError, ApiJson, AppState, Problem};

/// Derives an SD-MC channel from Rayleigh-fading radio physics (the paper's Example 1).
///
/// The `channel` of the response can be pasted into the other endpoints' requests. A packet time
/// so long that a self-transition would be negative is a 422 on `packet_time_s`.
#[utoipa::path(post, path = "/v1/channels/rayleigh", tag = "channels", request_body = RayleighRequest,
    responses(
        (status = 200, description = "The channel", body = RayleighResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, named in `field`", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn rayleigh(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<RayleighRequest>,
) -> Result<Json<RayleighResponse>, ApiError> {
    // Microseconds of work (at most 16 rates x 64 states x 16 powers): answered on the request's
    // task, without a computation slot.
    let input = req.to_input(&state.settings.limits)?;
    let channel = rayleigh_channel(&input.params)?;
    Ok(Json(input.response(&channel)))
}
