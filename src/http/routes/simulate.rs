use std::time::Duration;

use axum::extract::State;

use axum::response::Response;

use crate::http::dto::mati_sweep::MatiSweepResponse;
use crate::http::dto::require::gate;
use crate::http::dto::simulate::{
    SimulateMatiRequest, SimulateMatiResponse, SimulateMatiSweepRequest, SimulateRequest,
    SimulateResponse,
};
use crate::http::study::mati_sweep;
use crate::http::{ApiError, ApiJson, ApiJsonDocument, AppState, Negotiated, Problem, respond};

/// Monte Carlo runs of the loop closed over the channel: a linear plant with a model-based
/// controller and a box quantizer whose packets carry each rate's `bits`.
///
/// Give `policy` (pasted from a `/v1/codesign` response, with `powers`, `environment` and
/// `channel`) or `rate_law` (`{"iid": {rate: p}}`). The same seed gives the same output.
#[utoipa::path(post, path = "/v1/simulate", tag = "simulation", request_body = SimulateRequest,
    responses(
        (status = 200, description = "Envelopes, divergences, empirical against predicted values; `text/csv` gives the envelopes per sample time, `image/svg+xml` the max/min envelope on a log axis (Fig. 3)",
            content(
                (SimulateResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 406, description = "Accept names no form this route answers in", body = Problem, content_type = "application/problem+json"),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    ApiJson(req): ApiJson<SimulateRequest>,
) -> Result<Response, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
        let (setup, report) = sim.run(req.interval_s, &stop.control(Duration::MAX))?;
        let out = SimulateResponse::new(&sim, &setup, &report);
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(respond(&negotiated, &out))
}

/// The empirical (necessary) MATI of the paper's Fig. 4: bisection on the interval within
/// `[lo_s, hi_s]` for the largest at which at most `tolerance` of the runs diverge.
#[utoipa::path(post, path = "/v1/simulate/mati", tag = "simulation", request_body = SimulateMatiRequest,
    responses(
        (status = 200, description = "The empirical MATI and every probe; `text/csv` gives the probes, `image/svg+xml` draws them",
            content(
                (SimulateMatiResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 406, description = "Accept names no form this route answers in", body = Problem, content_type = "application/problem+json"),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_mati_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    ApiJson(req): ApiJson<SimulateMatiRequest>,
) -> Result<Response, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
        let search = sim.empirical_mati(
            (req.lo_s, req.hi_s),
            req.tolerance,
            req.probes,
            &stop.control(Duration::MAX),
        )?;
        let out = SimulateMatiResponse::new(&sim, &search);
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(respond(&negotiated, &out))
}

/// The empirical MATI search at every value of one parameter, beside every certificate's
/// sufficient MATI at that value: the paper's Fig. 4 in one request (`Accept: image/svg+xml`
/// draws it; `text/csv` gives a row per value). The points run one after another, each search
/// using every core; the whole sweep is held to `SDMC_MAX_SIM_STEPS`.
#[utoipa::path(post, path = "/v1/simulate/mati/sweep", tag = "simulation", request_body = SimulateMatiSweepRequest,
    responses(
        (status = 200, description = "Each value's empirical and sufficient MATIs; CSV and SVG by Accept",
            content(
                (MatiSweepResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "Accept names no form this route answers in", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field: a bad parameter or value, too many points, more work than the service allows", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_mati_sweep_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    ApiJsonDocument(req, doc): ApiJsonDocument<SimulateMatiSweepRequest>,
) -> Result<Response, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        mati_sweep(&req, &doc, &settings, stop.flag())
    })
    .await?;
    Ok(respond(&negotiated, &out))
}
