use axum::extract::State;
use axum::response::Response;

use crate::api::floor::{
    FloorCodesignRequest, FloorCodesignResponse, FloorStabilityRequest, FloorStabilityResponse,
};
use crate::api::floor_sweep::{FloorSweepRequest, FloorSweepResponse};
use crate::http::openapi::{
    AsyncJob, AsyncParams, BodyProblems, BusyProblem, NotAcceptableProblem, TokenProblems,
};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Negotiated, Problem};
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
    params(AsyncParams),
    responses(
        (status = 200, description = "The answer, whatever its status", body = FloorCodesignResponse),
        (status = 422, description = "Invalid field, named as `loops[i]....`", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem,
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
        BodyProblems, TokenProblems, BusyProblem,
    ))]
pub async fn floor_stability(
    State(state): State<AppState>,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::FloorStability, None, body).await
}

/// Solves a floor co-design at every value of one number of the floor, or on a grid of two,
/// for each method of `sweep`.
///
/// The parameter is a JSON Pointer: a loop's interval (`/loops/0/stability/interval_s`), its
/// weight, a channel entry (with `complement`), an environment cost. Every point is validated as `/v1/floor/codesign` would validate it before any is solved; a
/// value that breaks the request is a 422 naming it. The points run in parallel in one
/// computation slot. `Accept: text/csv` gives one row per point; `Accept: image/svg+xml` a
/// chart: `?plot=cost` (default; a heat map on a grid), `mati` (each loop's certified MATI) or
/// `policy` (the environment policy), of the `?series=` method.
#[utoipa::path(post, path = "/v1/floor/sweep", tag = "studies", request_body = FloorSweepRequest,
    params(AsyncParams,
        ("plot" = Option<String>, Query, description = "SVG only: `cost` (default), `mati` or `policy`"),
        ("series" = Option<String>, Query, description = "SVG only: the method a heat map, MATI or policy plot shows (default the first)"),
        ("layout" = Option<String>, Query, description = "CSV only: `wide` (default; one row per point) or `long` (one row per point, series and quantity: `point, <parameters>, series, quantity, value`)"),
    ),
    responses(
        (status = 200, description = "Every point's result per method; CSV and SVG by Accept",
            content(
                (FloorSweepResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field: a parameter that is not a JSON Pointer, an unknown pointer, a value that breaks the floor (named `sweep.values[j]`), too many points", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn floor_sweep(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::FloorSweep, Some(negotiated), body).await
}
