use axum::extract::State;
use axum::response::Response;

use crate::api::tradeoff::{TradeoffRequest, TradeoffResponse};
use crate::http::openapi::{
    AsyncJob, AsyncParams, BodyProblems, BusyProblem, NotAcceptableProblem, TokenProblems,
};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Negotiated, Problem};
use crate::ops::Operation;

/// The cost of every transmission interval (or level), per method and certificate; with a
/// `plant`, the almost-sure LP's exact piecewise-linear curve (`breakpoints`); with
/// `tradeoff.pareto`, the Pareto front of communication against control cost by weighting.
///
/// `Accept: text/csv` gives the points (`?plot=breakpoints` or `pareto` for those tables);
/// `Accept: image/svg+xml` a chart: `?plot=cost` (default; the almost-sure curve with its
/// feasible region shaded), `pareto` or `mati`.
#[utoipa::path(post, path = "/v1/tradeoff", tag = "studies", request_body = TradeoffRequest,
    params(AsyncParams,
        ("plot" = Option<String>, Query, description = "`cost` (default), `pareto`, `mati`; for CSV also `breakpoints`"),
        ("series" = Option<String>, Query, description = "SVG only: the series a MATI plot shows (default the first)"),
        ("layout" = Option<String>, Query, description = "CSV of `?plot=cost` only: `wide` (default; one row per point) or `long` (one row per point, series and quantity: `point, <parameters>, series, quantity, value`)"),
    ),
    responses(
        (status = 200, description = "The trade-off; CSV and SVG by Accept",
            content(
                (TradeoffResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field: a value that no request could take, too many points, an empty range; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn tradeoff_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::Tradeoff, Some(negotiated), body).await
}
