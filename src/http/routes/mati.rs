use axum::extract::State;
use axum::response::Response;

use crate::api::mati::{MatiRequest, MatiResponse};
use crate::http::openapi::BodyProblems;
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// MATI bound of Theorem 1, the largest level for a required interval, or the level a `Pbar`
/// needs.
///
/// Send `L` and `zeta` with exactly one of: `lambda_bar` (the MATI at that level), `interval_s`
/// (the largest `lambda_bar` whose MATI is at least that interval), or `rates` with `pbar` (the
/// smallest levels meeting the infinity- and one-norm conditions, and the MATI at the former).
#[utoipa::path(post, path = "/v1/mati", tag = "analysis", request_body = MatiRequest,
    responses(
        (status = 200, description = "The bound", body = MatiResponse),
        (status = 422, description = "Invalid field, named in `field`", body = Problem, content_type = "application/problem+json"),
        BodyProblems,
    ))]
pub async fn mati(State(state): State<AppState>, body: JsonBody) -> Result<Response, ApiError> {
    operate(&state, Operation::Mati, None, body).await
}
