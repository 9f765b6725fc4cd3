use axum::extract::State;
use axum::response::Response;

use crate::api::floor::{
    FloorCodesignRequest, FloorCodesignResponse, FloorStabilityRequest, FloorStabilityResponse,
};
use crate::http::openapi::{BodyProblems, BusyProblem};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// Co-designs a floor: the environment policy `pi(a | s)` that every loop shares and each loop's
/// power policy `mu_i(p | r, s)`, the cheapest whose every loop is certified almost surely at its
/// `interval_s`.
///
/// `method` is `exact` (default: the optimum over decentralised policies, certified by
/// branch-and-bound to `options.gap`) or `lp` (the LP bound and the design at its environment
/// policy). Each loop's answer carries its re-evaluation from the returned policies. Infeasible
/// and limited solves are 200 answers with that `status`.
#[utoipa::path(post, path = "/v1/floor/codesign", tag = "codesign", request_body = FloorCodesignRequest,
    responses(
        (status = 200, description = "The answer, whatever its status", body = FloorCodesignResponse),
        (status = 422, description = "Invalid field, named as `loops[i]....`", body = Problem, content_type = "application/problem+json"),
        BodyProblems, BusyProblem,
    ))]
pub async fn floor_codesign(
    State(state): State<AppState>,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::FloorCodesign, None, body).await
}

/// Evaluates a floor's policies: every loop's long-run costs and the almost-sure, first-moment
/// and mean-square certificates of every closed class its chain reaches.
#[utoipa::path(post, path = "/v1/floor/stability", tag = "analysis", request_body = FloorStabilityRequest,
    responses(
        (status = 200, description = "Every loop's evaluation", body = FloorStabilityResponse),
        (status = 422, description = "Invalid field, named as `loops[i]....` or `policy....`", body = Problem, content_type = "application/problem+json"),
        BodyProblems, BusyProblem,
    ))]
pub async fn floor_stability(
    State(state): State<AppState>,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::FloorStability, None, body).await
}
