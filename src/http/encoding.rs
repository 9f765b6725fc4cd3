//! Compressed bodies: a request may come gzip-compressed (`Content-Encoding: gzip`; a 40 x 40
//! floor is 1.4 MB of JSON and 60 kB compressed), and an answer is compressed as the client's
//! `Accept-Encoding` asks (gzip or br), event streams excepted.
//!
//! The body limit counts the decompressed bytes (the extractors read through the
//! decompression), so a small body that inflates past it is a 413 like any other; a declared
//! `Content-Length` over the limit is refused before decompression, unread.

use axum::extract::Request;
use axum::http::HeaderValue;
use axum::http::header::CONTENT_ENCODING;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tower_http::compression::CompressionLayer;
use tower_http::decompression::RequestDecompressionLayer;

use crate::api::ApiError;

/// Refuses, as problem+json, a body in an encoding other than gzip or identity (the
/// decompression layer would answer a bare 415), and spells the accepted ones as it expects.
pub(super) async fn accept_encodings(mut req: Request, next: Next) -> Response {
    if let Some(value) = req.headers().get(CONTENT_ENCODING) {
        let encoding = String::from_utf8_lossy(value.as_bytes())
            .trim()
            .to_ascii_lowercase();
        match encoding.as_str() {
            "gzip" | "x-gzip" => {
                req.headers_mut()
                    .insert(CONTENT_ENCODING, HeaderValue::from_static("gzip"));
            }
            "identity" | "" => {
                req.headers_mut().remove(CONTENT_ENCODING);
            }
            _ => return ApiError::UnsupportedEncoding(encoding).into_response(),
        }
    }
    next.run(req).await
}

/// Decompresses gzip request bodies.
pub(super) fn decompression() -> RequestDecompressionLayer {
    RequestDecompressionLayer::new()
}

/// Compresses answers by `Accept-Encoding`: gzip or br, over 32 bytes, not event streams.
pub(super) fn compression() -> CompressionLayer {
    CompressionLayer::new()
}
