//! Content negotiation for the routes whose answers are also tables and charts: JSON by
//! default, `text/csv` (RFC 4180) and `image/svg+xml` when `Accept` prefers them. The chart is
//! chosen with the query parameters `plot` (what to draw) and `series` (which of the answer's
//! series, where a chart shows one).

use axum::extract::FromRequestParts;
use axum::http::header::{ACCEPT, CONTENT_TYPE, HeaderValue};
use axum::http::request::Parts;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::ApiError;
use crate::render::Table;

/// A form an answer can take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `application/json`.
    Json,
    /// `text/csv`.
    Csv,
    /// `image/svg+xml`.
    Svg,
}

impl Format {
    fn media_type(self) -> &'static str {
        match self {
            Format::Json => "application/json",
            Format::Csv => "text/csv; charset=utf-8; header=present",
            Format::Svg => "image/svg+xml",
        }
    }
}

/// The forms a negotiating route offers, in order of preference when `Accept` ties.
const OFFERED: [Format; 3] = [Format::Json, Format::Csv, Format::Svg];

/// Which form `accept` prefers among [`OFFERED`]: the highest `q`, the first offered on a tie;
/// JSON when there is no `Accept`. `None` when it accepts none of them.
pub fn negotiate(accept: Option<&str>) -> Option<Format> {
    let Some(accept) = accept.filter(|a| !a.trim().is_empty()) else {
        return Some(Format::Json);
    };
    let mut best: Option<(Format, f64, u8)> = None;
    for range in accept.split(',') {
        let mut parts = range.split(';');
        let essence = parts.next().unwrap_or("").trim().to_ascii_lowercase();
        let q = parts
            .filter_map(|p| p.trim().strip_prefix("q="))
            .find_map(|v| v.trim().parse::<f64>().ok())
            .unwrap_or(1.0);
        if q.is_nan() || q <= 0.0 {
            continue;
        }
        for format in OFFERED {
            let full = format.media_type().split(';').next().unwrap_or("");
            let (kind, _) = full.split_once('/').unwrap_or((full, ""));
            // More specific ranges win over wildcards at the same q.
            let specificity = if essence == full {
                2
            } else if essence == format!("{kind}/*") {
                1
            } else if essence == "*/*" {
                0
            } else {
                continue;
            };
            let better = match best {
                None => true,
                Some((_, bq, bs)) => q > bq || (q == bq && specificity > bs),
            };
            if better {
                best = Some((format, q, specificity));
            }
        }
    }
    best.map(|(f, _, _)| f)
}

/// The chart options of a request: `?plot=...&series=...`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlotQuery {
    /// What to draw; each route documents its plots and its default.
    pub plot: Option<String>,
    /// Which series, where a plot shows one.
    pub series: Option<String>,
}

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
        let mut query = PlotQuery::default();
        for pair in parts.uri.query().unwrap_or("").split('&') {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let value = percent_decode(value);
            match key {
                "plot" => query.plot = Some(value),
                "series" => query.series = Some(value),
                _ => {}
            }
        }
        Ok(Self { format, query })
    }
}

/// `%XX` escapes and `+` (a space) of a query value; a malformed escape is kept as written.
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' if i + 2 < bytes.len() => {
                let hex = |b: u8| (b as char).to_digit(16);
                match (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                    (Some(h), Some(l)) => {
                        out.push((h * 16 + l) as u8);
                        i += 3;
                        continue;
                    }
                    _ => out.push(b'%'),
                }
            }
            b'+' => out.push(b' '),
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// An answer that is also a table and a chart.
pub trait Tabular: Serialize {
    /// The answer as a table, as `query` asks (`plot` also picks the table where an answer has
    /// several).
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError>;
    /// The answer as an SVG chart, as `query` asks; a 422 names a `plot` or `series` it does not
    /// have.
    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError>;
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

/// A 422 on the query parameter `name`.
pub fn bad_query(name: &str, message: String) -> ApiError {
    ApiError::InvalidField(crate::model::ValidationError::new(name, message))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accept_picks_the_preferred_offered_form() {
        assert_eq!(negotiate(None), Some(Format::Json));
        assert_eq!(negotiate(Some("")), Some(Format::Json));
        assert_eq!(negotiate(Some("*/*")), Some(Format::Json));
        assert_eq!(negotiate(Some("text/csv")), Some(Format::Csv));
        assert_eq!(negotiate(Some("image/*")), Some(Format::Svg));
        assert_eq!(
            negotiate(Some("application/json;q=0.5, image/svg+xml")),
            Some(Format::Svg)
        );
        assert_eq!(negotiate(Some("text/*, */*;q=0.1")), Some(Format::Csv));
        assert_eq!(negotiate(Some("text/html")), None);
        assert_eq!(negotiate(Some("text/csv;q=0")), None);
    }

    #[test]
    fn query_values_are_percent_decoded() {
        assert_eq!(percent_decode("exact%2Ftheorem1"), "exact/theorem1");
        assert_eq!(percent_decode("a+b%zz"), "a b%zz");
        assert_eq!(percent_decode("%4"), "%4");
    }
}
