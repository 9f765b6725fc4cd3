use axum::extract::State;
use axum::response::Response;

use crate::api::stability::{StabilityRequest, StabilityResponse};
use crate::http::openapi::{BodyProblems, BusyProblem, TokenProblems};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Problem};
use crate::ops::Operation;

/// Evaluates a policy: stationary distribution, `Pbar`, the stability levels it needs, whether
/// it meets `lambda_bar`, its MATI and its long-run costs.
///
/// The policy is joint (`policy.joint`) or decentralised (`policy.control` with
/// `policy.power_by_state` or `policy.power`). When the (rate, state) chain under the policy has
/// several closed classes there is no single stationary distribution: the answer is a 422 naming
/// the classes.
#[utoipa::path(post, path = "/v1/stability", tag = "analysis", request_body = StabilityRequest,
    responses(
        (status = 200, description = "The evaluation", body = StabilityResponse),
        (status = 422, description = "Invalid field, or no unique stationary distribution; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        BodyProblems, TokenProblems, BusyProblem,
    ))]
pub async fn stability(
    State(state): State<AppState>,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::Stability, None, body).await
}
