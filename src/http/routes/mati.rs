use axum::extract::State;
use axum::response::Response;

use crate::api::mati::{MatiRequest, MatiResponse};
use crate::http::openapi::{BodyProblems, BusyProblem, TokenProblems};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// MATI bound of Theorem 1, the largest level for a required interval, or the level a `Pbar`
/// needs.
///
/// Send `L` and `zeta` with exactly one of: `lambda_bar` (the MATI at that level), `interval_s`
/// (the largest `lambda_bar` whose MATI is at least that interval), or `rates` with `pbar` (the
/// smallest levels meeting the infinity- and one-norm conditions, and the MATI at the former).
/// With `pbar_posterior` instead of `pbar` the chain is known from its link log: the answer is
/// the posterior mean's, and `posterior` gives each certificate's MATI over posterior draws
/// (that question takes a computation slot, so it can be busy).
#[utoipa::path(post, path = "/v1/mati", tag = "analysis", request_body = MatiRequest,
    responses(
        (status = 200, description = "The bound", body = MatiResponse),
        (status = 422, description = "Invalid field, named in `field`", body = Problem, content_type = "application/problem+json"),
        BodyProblems, TokenProblems, BusyProblem,
    ))]
pub async fn mati(State(state): State<AppState>, body: JsonBody) -> Result<Response, ApiError> {
    operate(&state, Operation::Mati, None, body).await
}
