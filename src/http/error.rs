//! Failures as HTTP responses: the status and problem document [`ApiError::problem`] gives,
//! with the headers that go with them.

use axum::http::StatusCode;
use axum::http::header::{CONTENT_TYPE, HeaderValue, RETRY_AFTER, WWW_AUTHENTICATE};
use axum::response::{IntoResponse, Response};

use crate::api::{ApiError, PROBLEM_JSON, Problem};

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(message) = &self {
            tracing::error!(%message, "internal error");
        }
        let unauthorized = matches!(self, ApiError::Unauthorized);
        let (problem, retry_after_s) = self.problem();
        let mut response = send_problem(&problem, retry_after_s);
        if unauthorized {
            response.headers_mut().insert(
                WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"sdmc-codesign\""),
            );
        }
        response
    }
}

/// `problem` as a response with its status.
pub(crate) fn send_problem(problem: &Problem, retry_after_s: Option<u32>) -> Response {
    let status = StatusCode::from_u16(problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    let json = serde_json::to_vec(problem).unwrap_or_default();
    let mut response = (status, json).into_response();
    let headers = response.headers_mut();
    headers.insert(CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    if let Some(seconds) = retry_after_s {
        headers.insert(RETRY_AFTER, HeaderValue::from(seconds));
    }
    response
}
