//! `ApiJson`, the JSON body extractor whose every rejection is a problem document.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::http::header::CONTENT_TYPE;
use serde::de::DeserializeOwned;

use crate::api::parse;

use super::ApiError;
use super::state::AppState;

/// A JSON request body of type `T`. Rejections: 415 without a JSON content type, 413 past the
/// body limit, 400 for malformed JSON, 422 naming the field for JSON of the wrong shape.
#[derive(Debug)]
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let bytes = json_body(req, state).await?;
        parse(&bytes).map(ApiJson)
    }
}

/// A JSON request body as `T` and as the document it was read from, for routes that make
/// requests of their own from it (the planning studies).
#[derive(Debug)]
pub struct ApiJsonDocument<T>(pub T, pub serde_json::Value);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJsonDocument<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let bytes = json_body(req, state).await?;
        let typed = parse(&bytes)?;
        let doc = serde_json::from_slice(&bytes)
            .map_err(|e| ApiError::MalformedJson(format!("invalid JSON: {e}")))?;
        Ok(ApiJsonDocument(typed, doc))
    }
}

/// The bytes of a body sent as JSON, within the body limit.
pub(crate) async fn json_body(req: Request, state: &AppState) -> Result<Bytes, ApiError> {
    let content_type = req
        .headers()
        .get(CONTENT_TYPE)
        .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned());
    if !content_type.as_deref().is_some_and(is_json) {
        return Err(ApiError::UnsupportedMediaType(
            content_type.unwrap_or_else(|| "(none)".into()),
        ));
    }
    // The whole body within the body timeout: the layer around the routes bounds only the gap
    // between two reads, which a client sending a byte at a time never exceeds.
    let whole = std::time::Duration::from_millis(state.settings.body_timeout_ms);
    let read = tokio::time::timeout(whole, Bytes::from_request(req, state))
        .await
        .map_err(|_| {
            ApiError::MalformedJson(format!(
                "the body was not received within {} ms (SDMC_BODY_TIMEOUT_MS)",
                state.settings.body_timeout_ms
            ))
        })?;
    read.map_err(|rejection| {
        if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::PayloadTooLarge(state.settings.body_limit_bytes)
        } else {
            ApiError::MalformedJson(format!("the body could not be read: {rejection}"))
        }
    })
}

/// `application/json` or any `application/*+json`, parameters ignored.
fn is_json(content_type: &str) -> bool {
    let essence = content_type.split(';').next().unwrap_or("").trim();
    let essence = essence.to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_media_types() {
        assert!(is_json("application/json"));
        assert!(is_json("Application/JSON; charset=utf-8"));
        assert!(is_json("application/problem+json"));
        assert!(!is_json("text/plain"));
        assert!(!is_json("application/x-www-form-urlencoded"));
    }
}
