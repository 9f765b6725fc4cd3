use axum::extract::State;
use axum::response::Response;

use crate::api::sweep::{SweepRequest, SweepResponse};
use crate::http::openapi::{
    AsyncJob, AsyncParams, BodyProblems, BusyProblem, NotAcceptableProblem, TokenProblems,
};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Negotiated, Problem};
use crate::ops::Operation;

/// Solves a co-design request at every value of one parameter, or on a grid of two, for each
/// method and certificate of `sweep`: the paper's Figs. 5 and 6 in one request.
///
/// Every point is validated as `/v1/codesign` would validate it before any is solved; a value
/// that breaks the request (a row that no longer sums to 1, say) is a 422 naming it. The points
/// run in parallel in one computation slot. `Accept: text/csv` gives one row per point;
/// `Accept: image/svg+xml` a chart: `?plot=cost` (default; a heat map on a grid), `policy`
/// (the key probabilities) or `mati` (every certificate's MATI of the `?series=` policy).
#[utoipa::path(post, path = "/v1/sweep", tag = "studies", request_body = SweepRequest,
    params(AsyncParams,
        ("plot" = Option<String>, Query, description = "SVG only: `cost` (default), `policy` or `mati`"),
        ("series" = Option<String>, Query, description = "SVG only: the series a heat map or MATI plot shows (default the first)"),
        ("layout" = Option<String>, Query, description = "CSV only: `wide` (default; one row per point) or `long` (one row per point, series and quantity: `point, <parameters>, series, quantity, value`)"),
    ),
    responses(
        (status = 200, description = "Every point's result per series; CSV and SVG by Accept",
            content(
                (SweepResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field: an unknown pointer, a non-numeric target, a value that breaks a row, too many points, an empty range; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn sweep_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::Sweep, Some(negotiated), body).await
}
