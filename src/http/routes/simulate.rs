use axum::extract::State;
use axum::response::Response;

use crate::api::mati_sweep::MatiSweepResponse;
use crate::api::simulate::{
    SimulateMatiRequest, SimulateMatiResponse, SimulateMatiSweepRequest, SimulateRequest,
    SimulateResponse,
};
use crate::http::openapi::{
    AsyncJob, AsyncParams, BodyProblems, BusyProblem, NotAcceptableProblem, TokenProblems,
};
use crate::http::operate::{JsonBody, operate};
use crate::http::{ApiError, AppState, Negotiated, Problem};
use crate::ops::Operation;

/// Monte Carlo runs of the loop closed over the channel: a linear plant with a model-based
/// controller and a box quantizer whose packets carry each rate's `bits`.
///
/// Give `policy` (pasted from a `/v1/codesign` response, with `powers`, `environment` and
/// `channel`) or `rate_law` (`{"iid": {rate: p}}`). The same seed gives the same output.
#[utoipa::path(post, path = "/v1/simulate", tag = "simulation", request_body = SimulateRequest,
    params(AsyncParams),
    responses(
        (status = 200, description = "Envelopes, divergences, empirical against predicted values; `text/csv` gives the envelopes per sample time, `image/svg+xml` the max/min envelope on a log axis (Fig. 3)",
            content(
                (SimulateResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn simulate_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::Simulate, Some(negotiated), body).await
}

/// The empirical (necessary) MATI of the paper's Fig. 4: bisection on the interval within
/// `[lo_s, hi_s]` for the largest at which at most `tolerance` of the runs diverge.
#[utoipa::path(post, path = "/v1/simulate/mati", tag = "simulation", request_body = SimulateMatiRequest,
    params(AsyncParams),
    responses(
        (status = 200, description = "The empirical MATI and every probe; `text/csv` gives the probes by interval (`interval_s`, `diverged_fraction`, `probe`: its place in the search), `image/svg+xml` draws them",
            content(
                (SimulateMatiResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn simulate_mati_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::SimulateMati, Some(negotiated), body).await
}

/// The empirical MATI search at every value of one parameter, beside every certificate's
/// sufficient MATI at that value: the paper's Fig. 4 in one request (`Accept: image/svg+xml`
/// draws it; `text/csv` gives a row per value). The points run one after another, each search
/// using every core; the whole sweep is held to `SDMC_MAX_SIM_STEPS`.
#[utoipa::path(post, path = "/v1/simulate/mati/sweep", tag = "simulation", request_body = SimulateMatiSweepRequest,
    params(AsyncParams),
    responses(
        (status = 200, description = "Each value's empirical and sufficient MATIs; CSV and SVG by Accept",
            content(
                (MatiSweepResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 422, description = "Invalid field: a bad parameter or value, too many points, more work than the service allows", body = Problem, content_type = "application/problem+json"),
        AsyncJob, BodyProblems, TokenProblems, BusyProblem, NotAcceptableProblem,
    ))]
pub async fn simulate_mati_sweep_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    body: JsonBody,
) -> Result<Response, ApiError> {
    operate(&state, Operation::SimulateMatiSweep, Some(negotiated), body).await
}
