use std::time::Duration;

use axum::Json;
use axum::extract::State;

use crate::http::dto::simulate::{
    ProbeDto, SimulateMatiResponse, SimulateRequest, SimulateResponse, mati_search,
    simulate_interval,
};
use crate::http::{ApiError, ApiJson, AppState, Problem};
use crate::sim::{SearchStatus, SimConfig, empirical_mati, simulate};
use crate::solve::Control;

/// Monte Carlo runs of the loop closed over the channel (SPEC section 7).
///
/// Give `policy` (pasted from a `/v1/codesign` response, with `powers`, `environment` and
/// `channel`) or `rate_law` (`{"iid": {rate: p}}`). The same seed gives the same output.
#[utoipa::path(post, path = "/v1/simulate", tag = "simulation", request_body = SimulateRequest,
    responses(
        (status = 200, description = "Envelopes, divergences, empirical against predicted values", body = SimulateResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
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
        let interval = simulate_interval(&req)?;
        let input = req.to_input(&settings.limits, settings.max_sim_steps)?;
        let setup = input.setup("interval_s", interval)?;
        let control = Control::new(cancel, Duration::MAX);
        let config = SimConfig {
            runs: input.runs,
            seed: input.seed,
        };
        let report = simulate(&setup, config, &control);
        Ok(input.response(&setup, interval, &report))
    })
    .await?;
    Ok(Json(out))
}

/// The empirical (necessary) MATI of the paper's Fig. 4: bisection on the interval within
/// `[lo_s, hi_s]` for the largest at which at most `tolerance` of the runs diverge.
#[utoipa::path(post, path = "/v1/simulate/mati", tag = "simulation", request_body = SimulateRequest,
    responses(
        (status = 200, description = "The empirical MATI and every probe", body = SimulateMatiResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or more runs x steps than the service allows", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn simulate_mati_handler(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<SimulateRequest>,
) -> Result<Json<SimulateMatiResponse>, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |cancel| {
        let (lo, hi, tolerance, probes) = mati_search(&req)?;
        let input = req.to_input(&settings.limits, settings.max_sim_steps)?;
        // The cap applies to the shortest interval probed.
        input.setup("lo_s", lo)?;
        let control = Control::new(cancel, Duration::MAX);
        let config = SimConfig {
            runs: input.runs,
            seed: input.seed,
        };
        let search = empirical_mati(
            |t| input.setup("lo_s", t),
            (lo, hi),
            tolerance,
            probes,
            config,
            &control,
        )?;
        let sufficient = input.sufficient_mati_s();
        Ok(SimulateMatiResponse {
            status: match search.status {
                SearchStatus::Bracketed => "bracketed",
                SearchStatus::StableAtHi => "stable_at_hi",
                SearchStatus::UnstableAtLo => "unstable_at_lo",
                SearchStatus::Cancelled => "cancelled",
            }
            .to_string(),
            empirical_mati_s: search.stable,
            bracket_s: [search.stable, search.unstable],
            probes: search
                .probes
                .iter()
                .map(|(interval_s, diverged_fraction)| ProbeDto {
                    interval_s: *interval_s,
                    diverged_fraction: *diverged_fraction,
                })
                .collect(),
            ratio_to_sufficient: search.stable.zip(sufficient).map(|(e, s)| e / s),
            sufficient_mati_s: sufficient,
            l: input.l(),
        })
    })
    .await?;
    Ok(Json(out))
}
