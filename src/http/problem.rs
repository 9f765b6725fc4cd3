//! RFC 9457 problem details, the body of every error response.

use axum::http::StatusCode;
use axum::http::header::{CONTENT_TYPE, HeaderValue, RETRY_AFTER};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

/// An RFC 9457 problem document (`application/problem+json`).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Problem {
    /// A URN naming the kind of problem, e.g. `urn:sdmc-codesign:problem:invalid-field`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong in this request, naming the field and value at fault.
    pub detail: String,
    /// Path of the offending field in the request body (`channel.r1.s1.L`), when one is at fault.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

/// The media type of problem documents.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// A problem with its status, ready to be a response.
pub(crate) fn problem_response(
    status: StatusCode,
    slug: &str,
    title: &str,
    detail: String,
    field: Option<String>,
    retry_after_s: Option<u32>,
) -> Response {
    let body = Problem {
        kind: format!("urn:sdmc-codesign:problem:{slug}"),
        title: title.to_string(),
        status: status.as_u16(),
        detail,
        field,
    };
    let json = serde_json::to_vec(&body).unwrap_or_default();
    let mut response = (status, json).into_response();
    let headers = response.headers_mut();
    headers.insert(CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    if let Some(seconds) = retry_after_s {
        headers.insert(RETRY_AFTER, HeaderValue::from(seconds));
    }
    response
}
