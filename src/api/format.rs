//! The forms an answer takes: JSON by default, `text/csv` (RFC 4180) and `image/svg+xml` where
//! an answer is also a table and a chart, chosen by `plot` (what to draw) and `series` (which
//! of the answer's series, where a chart shows one), and a study's table in the `layout` asked.

use serde::Serialize;

use super::ApiError;
use crate::render::{Layout, Table};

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
    /// The media type an answer in this form is sent as.
    pub fn media_type(self) -> &'static str {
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
    /// A study's CSV layout: `wide` (the default) or `long`.
    pub layout: Option<String>,
}

impl PlotQuery {
    /// The options of a query string (`plot=mati&series=exact`); other keys are ignored.
    pub fn from_query(query: &str) -> Self {
        let mut out = Self::default();
        for pair in query.split('&') {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let value = percent_decode(value);
            match key {
                "plot" => out.plot = Some(value),
                "series" => out.series = Some(value),
                "layout" => out.layout = Some(value),
                _ => {}
            }
        }
        out
    }

    /// The layout a study's table is asked in; a 422 names `layout` when it is neither.
    pub fn layout(&self) -> Result<Layout, ApiError> {
        match self.layout.as_deref() {
            None | Some("wide") => Ok(Layout::Wide),
            Some("long") => Ok(Layout::Long),
            Some(other) => Err(bad_query(
                "layout",
                format!("unknown layout {other:?}; a table is wide or long"),
            )),
        }
    }

    /// Refuses `layout=long` for a table that is not a study's (already one row per item).
    pub fn wide_only(&self) -> Result<(), ApiError> {
        match self.layout()? {
            Layout::Wide => Ok(()),
            Layout::Long => Err(bad_query(
                "layout",
                "this table has one row per item and no series; layout=long is offered by \
                 the studies' tables (sweep, floor sweep, trade-off cost)"
                    .into(),
            )),
        }
    }
}

/// `%XX` escapes and `+` (a space) of a query value; a malformed escape is kept as written.
pub(crate) fn percent_decode(s: &str) -> String {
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
