use axum::extract::State;
use axum::response::Response;

use crate::api::rayleigh::{RayleighRequest, RayleighResponse};
use crate::http::openapi::BodyProblems;
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// Derives an SD-MC channel from Rayleigh-fading radio physics (the paper's Example 1).
///
/// The `channel` of the response can be pasted into the other endpoints' requests. A packet time
/// so long that a self-transition would be negative is a 422 on `packet_time_s`.
#[utoipa::path(post, path = "/v1/channels/rayleigh", tag = "channels", request_body = RayleighRequest,
    responses(
        (status = 200, description = "The channel", body = RayleighResponse),
        (status = 422, description = "Invalid field, named in `field`", body = Problem, content_type = "application/problem+json"),
        BodyProblems,
    ))]
pub async fn rayleigh(State(state): State<AppState>, body: JsonBody) -> Result<Response, ApiError> {
    operate(&state, Operation::Rayleigh, None, body).await
}
