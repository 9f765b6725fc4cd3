use std::time::Duration;

use axum::Json;
use axum::extract::State;

use crate::control::Control;
use crate::http::dto::simulate::{
    SimulateMatiRequest, SimulateMatiResponse, SimulateRequest, SimulateResponse,
};
use crate::http::{ApiError, ApiJson, AppState, Problem};

/// Monte Carlo runs of the loop closed over the channel: a linear plant with a model-based
/// controller and a box quantizer whose packets carry each rate's `bits`.
///
/// Give `policy` (pasted from a `/v1/codesign` response, with `powers`, `environment` and
/// `channel`) or `rate_law` (`{"iid": {rate: p}}`). The same seed gives the same output.
#[utoipa::path(post, path = "/v1/simulate", tag = "simulation", request_body = SimulateRequest,
    responses(
        (status = 200, description = "Envelopes, divergences, empirical against predicted values", body = SimulateResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_handler(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<SimulateRequest>,
) -> Result<Json<SimulateResponse>, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |cancel| {
        let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
        let (setup, report) = sim.run(req.interval_s, &Control::new(cancel, Duration::MAX))?;
        Ok(SimulateResponse::new(&sim, &setup, &report))
    })
    .await?;
    Ok(Json(out))
}

/// The empirical (necessary) MATI of the paper's Fig. 4: bisection on the interval within
/// `[lo_s, hi_s]` for the largest at which at most `tolerance` of the runs diverge.
#[utoipa::path(post, path = "/v1/simulate/mati", tag = "simulation", request_body = SimulateMatiRequest,
    responses(
        (status = 200, description = "The empirical MATI and every probe", body = SimulateMatiResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_mati_handler(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<SimulateMatiRequest>,
) -> Result<Json<SimulateMatiResponse>, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |cancel| {
        let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
        let search = sim.empirical_mati(
            (req.lo_s, req.hi_s),
            req.tolerance,
            req.probes,
            &Control::new(cancel, Duration::MAX),
        )?;
        Ok(SimulateMatiResponse::new(&sim, &search))
    })
    .await?;
    Ok(Json(out))
}
