use std::time::Instant;

use axum::extract::State;
use axum::response::Response;

use crate::http::dto::require::gate;
use crate::http::dto::sweep::study_points;
use crate::http::dto::tradeoff::{TradeoffRequest, TradeoffResponse};
use crate::http::study::{
    Solved, base_document, breakpoints, pareto, run_study, tradeoff_axis, tradeoff_study,
};
use crate::http::{ApiError, ApiJsonDocument, AppState, Negotiated, Problem, respond};

/// The cost of every transmission interval (or level), per method and certificate; with a
/// `plant`, the almost-sure LP's exact piecewise-linear curve (`breakpoints`); with
/// `tradeoff.pareto`, the Pareto front of communication against control cost by weighting.
///
/// `Accept: text/csv` gives the points (`?plot=breakpoints` or `pareto` for those tables);
/// `Accept: image/svg+xml` a chart: `?plot=cost` (default; the almost-sure curve with its
/// feasible region shaded), `pareto` or `mati`.
#[utoipa::path(post, path = "/v1/tradeoff", tag = "studies", request_body = TradeoffRequest,
    params(
        ("plot" = Option<String>, Query, description = "`cost` (default), `pareto`, `mati`; for CSV also `breakpoints`"),
        ("series" = Option<String>, Query, description = "SVG only: the series a MATI plot shows (default the first)"),
    ),
    responses(
        (status = 200, description = "The trade-off; CSV and SVG by Accept",
            content(
                (TradeoffResponse = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "A bearer token is required (when the service has tokens) and was missing or unknown", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "Accept names no form this route answers in", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid field: a value that no request could take, too many points, an empty range; or `requirement-not-met`: the answer misses `require` (listed in `unmet`, the answer in `answer`)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's rate limit is reached; see Retry-After", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; see Retry-After", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn tradeoff_handler(
    State(state): State<AppState>,
    negotiated: Negotiated,
    ApiJsonDocument(req, doc): ApiJsonDocument<TradeoffRequest>,
) -> Result<Response, ApiError> {
    let settings = state.settings.clone();
    let out = crate::http::run_cancellable(&state, move |stop| {
        let cancel = stop.flag();
        let started = Instant::now();
        let t = &req.tradeoff;
        let base = base_document(&doc, "tradeoff");
        let axes = [tradeoff_axis(&req, &base)?];
        let study = tradeoff_study(&req);
        let Solved {
            series,
            planned,
            answers,
            deadline,
        } = run_study(&base, &axes, &study, &settings, &cancel)?;
        let breakpoints = breakpoints(&planned, &cancel, deadline);
        let pareto = t
            .pareto
            .as_ref()
            .map(|p| pareto(&base, p.steps, &settings, &cancel, deadline))
            .transpose()?;
        let out = TradeoffResponse {
            against: t.against,
            series: series.iter().map(Into::into).collect(),
            points: study_points(&axes, &series, &planned, &answers),
            breakpoints,
            pareto,
            elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        };
        gate(req.require.as_ref(), &out)?;
        Ok(out)
    })
    .await?;
    Ok(respond(&negotiated, &out))
}
