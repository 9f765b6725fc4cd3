//! Content negotiation over HTTP: the form `Accept` prefers and the chart options of the
//! query, and an answer sent in that form.

use axum::extract::FromRequestParts;
use axum::http::header::{ACCEPT, CONTENT_TYPE, HeaderValue};
use axum::http::request::Parts;
use axum::response::{IntoResponse, Response};

use crate::api::{ApiError, Format, PlotQuery, Tabular, negotiate};
use crate::ops::Rendered;

/// The negotiated form and the chart options, from the request's head.
#[derive(Debug, Clone)]
pub struct Negotiated {
    /// The form of the answer.
    pub format: Format,
    /// The chart options.
    pub query: PlotQuery,
}

impl<S: Send + Sync> FromRequestParts<S> for Negotiated {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, ApiError> {
        let accept = parts
            .headers
            .get_all(ACCEPT)
            .iter()
            .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
            .collect::<Vec<_>>()
            .join(",");
        let format = negotiate(Some(&accept)).ok_or_else(|| {
            ApiError::NotAcceptable("application/json, text/csv and image/svg+xml".into())
        })?;
        let query = PlotQuery::from_query(parts.uri.query().unwrap_or(""));
        Ok(Self { format, query })
    }
}

/// `answer` in the negotiated form.
pub fn respond<T: Tabular>(negotiated: &Negotiated, answer: &T) -> Response {
    let (body, format) = match negotiated.format {
        Format::Json => return axum::Json(answer).into_response(),
        Format::Csv => (
            answer.table(&negotiated.query).map(|t| t.to_csv()),
            Format::Csv,
        ),
        Format::Svg => (answer.chart(&negotiated.query), Format::Svg),
    };
    match body {
        Ok(body) => {
            let mut response = body.into_response();
            response
                .headers_mut()
                .insert(CONTENT_TYPE, HeaderValue::from_static(format.media_type()));
            response
        }
        Err(e) => e.into_response(),
    }
}

/// An answer written out, as a response with its media type.
pub fn send(rendered: Rendered) -> Response {
    let mut response = rendered.body.into_response();
    response
        .headers_mut()
        .insert(CONTENT_TYPE, HeaderValue::from_static(rendered.media_type));
    response
}
