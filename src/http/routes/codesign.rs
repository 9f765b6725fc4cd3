use axum::extract::State;
use axum::response::Response;

use crate::api::codesign::{CodesignRequest, CodesignResponse};
use crate::http::openapi::{AsyncJob, AsyncParams, BodyProblems, BusyProblem, TokenProblems};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// Co-designs the control and transmission-power policies: the cheapest joint policy whose rate
/// transitions meet the stability condition at `lambda_bar`.
///
/// `model` is `joint` (default) or `paper`; `method` is `exact` (default, certified global optimum
/// of the infinity-norm program), `lp` (one-norm LP), `sdp` (two-rate relaxation) or `separation`
/// (the paper's baseline). Infeasible and time- or node-limited solves are 200 answers with that
/// `status`. A client that disconnects stops its solve.
#[utoipa::path(post, path = "/v1/codesign", tag = "codesign", request_body = CodesignRequest,
    params(AsyncParams),
    responses(
        (status = 200, description = "The answer, whatever its status", body = CodesignResponse),
        (status = 422, description = "Invalid field, or a method this instance does not support; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem,
    ))]
pub async fn codesign_handler(
    State(state): State<AppState>,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::Codesign, None, body).await
}
