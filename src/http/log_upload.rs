//! A link log streamed as CSV to `/v1/channels/estimate`: read line by line as its chunks
//! arrive (never held whole), counted on the request's task, then estimated on a computation
//! slot.

use axum::Json;
use axum::body::Body;
use axum::http::HeaderMap;
use axum::http::header::CONTENT_TYPE;
use axum::response::{IntoResponse, Response};
use tokio_stream::StreamExt;

use super::{AppState, run_blocking};
use crate::api::ApiError;
use crate::api::link_log::LineSplitter;
use crate::ops::estimate::CsvEstimate;

/// Whether the body is sent as `text/csv`.
pub fn is_csv(headers: &HeaderMap) -> bool {
    headers
        .get(CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|essence| essence.trim().eq_ignore_ascii_case("text/csv"))
}

/// The estimate of the CSV log `body`, named by the query string `query`; past
/// `SDMC_LOG_LIMIT_BYTES` a 413.
pub async fn estimate_csv(
    state: &AppState,
    query: String,
    body: Body,
) -> Result<Response, ApiError> {
    let limit = state.settings.log_limit_bytes;
    let mut log = CsvEstimate::new(&query, &state.settings.limits)?;
    let mut lines = LineSplitter::default();
    let mut stream = body.into_data_stream();
    let mut seen = 0usize;
    while let Some(chunk) = stream.next().await {
        let chunk = chunk
            .map_err(|e| ApiError::MalformedJson(format!("the body could not be read: {e}")))?;
        seen += chunk.len();
        if seen > limit {
            return Err(ApiError::PayloadTooLarge(limit));
        }
        lines.push(&chunk, |line| log.line(line))?;
    }
    lines.finish(|line| log.line(line))?;
    let answer = run_blocking(state, move || log.finish()).await?;
    Ok(Json(answer).into_response())
}
