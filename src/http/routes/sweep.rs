use std::time::Instant;

use axum::extract::State;
use axum::response::Response;

use crate::http::dto::require::gate;
use crate::http::dto::sweep::{SweepRequest, SweepResponse};
use crate::http::study::{base_document, run_study, sweep_study};
use crate::http::{ApiError, ApiJsonDocument, AppState, Negotiated, Problem, respond};

/// Solves a co-design request at every value of one parameter, or on a grid of two, for each
/// method and certificate of `sweep`: the paper's Figs. 5 and 6 in one request.
///
/// Every point is validated as `/v1/codesign` would validate it before any is solved; a value
/// that breaks the request (a row that no longer sums to 1, say) is a 422 naming it. The points
/// run in parallel in one computation slot. `Accept: text/csv` gives one row per point;
/// `Accept: image/svg+xml` a chart: `?plot=cost` (default; a heat map on a grid), `policy`
/// (the key probabilities) or `mati` (every certificate's MATI of the `?series=` policy).
#[utoipa::path(post, path = "/v1/sweep", tag = "studies", request_body = SweepRequest,
    params(
        ("plot" = Option<String>, Query, description = "SVG only: `cost` (default), `policy` or `mati`"),
        ("series" = Option<String>, Query, description = "SVG only: the series a heat map or MATI plot shows (default the first)"),
    ),
    responses(
        (status = 200, description = "Every point's result per series; CSV and SVG by Accept",
            content(
                (SweepResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "Accept names no form this route answers in", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field: an unknown pointer, a non-numeric target, a value that breaks a row, too many points, an empty range; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn sweep_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    ApiJsonDocument(req, doc): ApiJsonDocument<SweepRequest>,
) -> Result<Response, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        let cancel = stop.flag();
        let started = Instant::now();
        let base = base_document(&doc, "sweep");
        let axes = req.axes(&base)?;
        let solved = run_study(&base, &axes, &sweep_study(&req), &settings, &cancel)?;
        let out = SweepResponse::new(
            &axes,
            &solved.series,
            &solved.planned,
            &solved.answers,
            started.elapsed(),
        );
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(respond(&negotiated, &out))
}
