use axum::Json;
use axum::extract::State;

use crate::analysis::{evaluate, policy_certificates};
use crate::http::dto::require::gate;
use crate::http::dto::spec::check_box_rate_dtos;
use crate::http::dto::stability::{StabilityRequest, StabilityResponse};
use crate::http::{ApiError, ApiJson, AppState, Problem};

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
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field, or no unique stationary distribution; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn stability(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<StabilityRequest>,
) -> Result<Json<StabilityResponse>, ApiError> {
    let limits = state.settings.limits;
    let max_time = std::time::Duration::from_millis(state.settings.max_time_limit_ms);
    let out = crate::http::run_blocking(&state, move || {
        // Not used here, but a pasted co-design request's options must be valid ones.
        if let Some(options) = &req.options {
            options.to_options(max_time)?;
        }
        let spec = req.to_spec(&limits)?;
        let params = req.stability_params()?;
        let policy = req.policy.to_policy(&spec)?;
        let initial = req.initial(&spec)?;
        let eval = evaluate(&spec, &policy, initial)?;
        let certificates = match params.linear {
            Some(linear) => {
                check_box_rate_dtos(&req.rates, spec.rates())?;
                Some(policy_certificates(
                    &spec,
                    &policy,
                    initial,
                    linear.growth_rate,
                )?)
            }
            None => None,
        };
        let out = StabilityResponse::new(&spec, &params, &eval, certificates.as_ref());
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(Json(out))
}
