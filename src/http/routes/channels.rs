use axum::extract::{FromRequest, RawQuery, Request, State};
use axum::response::Response;

use crate::api::estimate::{EstimateRequest, EstimateResponse};
use crate::api::rayleigh::{RayleighRequest, RayleighResponse};
use crate::http::log_upload::{estimate_csv, is_csv};
use crate::http::openapi::{BodyProblems, BusyProblem, TokenProblems};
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
        BodyProblems, TokenProblems,
    ))]
pub async fn rayleigh(State(state): State<AppState>, body: JsonBody) -> Result<Response, ApiError> {
    operate(&state, Operation::Rayleigh, None, body).await
}

/// Estimates the SD-MC channel (and, with actions, the environment's transitions) from link
/// logs: posterior means that paste into `/v1/codesign`, each entry's credible interval, the
/// rows never logged, and whether a first-order chain fits the rate.
///
/// The body is JSON (`traces` of slots `{state, action?, power, rate | snr_db}`), or `text/csv`
/// (`trace,state,action,power,rate`, a header required, one row per slot), read line by line as
/// it streams in, with the names in order in the query: `?rates=r1,r2&powers=L,H&states=s1,s2`
/// (and `&actions=stay,go` when logged; `&min_snr_db=0,10` for an `snr_db` column; `&prior=0.5`;
/// `&credibility=0.95`). A CSV problem names its line: `line 18: state`.
#[utoipa::path(post, path = "/v1/channels/estimate", tag = "channels",
    request_body(content(
        (EstimateRequest = "application/json"),
        (String = "text/csv"),
    )),
    params(
        ("rates" = Option<String>, Query, description = "CSV only: the rate names, ascending, comma-separated"),
        ("powers" = Option<String>, Query, description = "CSV only: the power names"),
        ("states" = Option<String>, Query, description = "CSV only: the environment's state names"),
        ("actions" = Option<String>, Query, description = "CSV only: the action names, when the log has an action column"),
        ("min_snr_db" = Option<String>, Query, description = "CSV only: each rate's SNR threshold in dB, for an snr_db column"),
        ("prior" = Option<String>, Query, description = "CSV only: the Dirichlet prior per entry, a positive number (default 0.5)"),
        ("credibility" = Option<String>, Query, description = "CSV only: the intervals' probability, a number in (0, 1) (default 0.95)"),
    ),
    responses(
        (status = 200, description = "The estimate", body = EstimateResponse),
        (status = 422, description = "Invalid field: an unknown name (`traces[0][4].state`, `line 18: state`), an empty trace or one of one slot, a missing header, a credibility outside (0, 1), `snr_db` without thresholds", body = Problem, content_type = "application/problem+json"),
        BodyProblems, TokenProblems, BusyProblem,
    ))]
pub async fn estimate(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
    req: Request,
) -> Result<Response, ApiError> {
    if is_csv(req.headers()) {
        return estimate_csv(&state, query.unwrap_or_default(), req.into_body()).await;
    }
    let body = JsonBody::from_request(req, &state).await?;
    operate(&state, Operation::Estimate, None, body).await
}
