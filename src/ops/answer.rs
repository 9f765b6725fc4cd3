//! An operation's answer, in the form a caller asks for: JSON always, and CSV and SVG where
//! the answer is also a table and a chart.

use serde::Serialize;
use serde_json::Value;

use crate::api::{ApiError, Format, PlotQuery, Tabular};

/// An answer, ready to be written in any form it has.
pub struct Answer(Box<dyn Form + Send>);

/// An answer written out: its media type and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The media type (`application/json`, `text/csv; ...`, `image/svg+xml`).
    pub media_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

trait Form {
    fn value(&self) -> Result<Value, ApiError>;
    fn json(&self) -> Result<Vec<u8>, ApiError>;
    fn tabular(&self) -> Option<&dyn TabularForm>;
}

trait TabularForm {
    fn csv(&self, query: &PlotQuery) -> Result<String, ApiError>;
    fn svg(&self, query: &PlotQuery) -> Result<String, ApiError>;
}

struct JsonOnly<T>(T);
struct Tables<T>(T);

fn to_json<T: Serialize>(t: &T) -> Result<Vec<u8>, ApiError> {
    serde_json::to_vec(t).map_err(|e| ApiError::Internal(format!("answer to JSON: {e}")))
}

fn to_value<T: Serialize>(t: &T) -> Result<Value, ApiError> {
    serde_json::to_value(t).map_err(|e| ApiError::Internal(format!("answer to JSON: {e}")))
}

impl<T: Serialize> Form for JsonOnly<T> {
    fn value(&self) -> Result<Value, ApiError> {
        to_value(&self.0)
    }
    fn json(&self) -> Result<Vec<u8>, ApiError> {
        to_json(&self.0)
    }
    fn tabular(&self) -> Option<&dyn TabularForm> {
        None
    }
}

impl<T: Tabular> Form for Tables<T> {
    fn value(&self) -> Result<Value, ApiError> {
        to_value(&self.0)
    }
    fn json(&self) -> Result<Vec<u8>, ApiError> {
        to_json(&self.0)
    }
    fn tabular(&self) -> Option<&dyn TabularForm> {
        Some(self)
    }
}

impl<T: Tabular> TabularForm for Tables<T> {
    fn csv(&self, query: &PlotQuery) -> Result<String, ApiError> {
        self.0.table(query).map(|t| t.to_csv())
    }
    fn svg(&self, query: &PlotQuery) -> Result<String, ApiError> {
        self.0.chart(query)
    }
}

impl Answer {
    /// An answer that is JSON only.
    pub fn json<T: Serialize + Send + 'static>(answer: T) -> Self {
        Self(Box::new(JsonOnly(answer)))
    }

    /// An answer that is also a table and a chart.
    pub fn tabular<T: Tabular + Send + 'static>(answer: T) -> Self {
        Self(Box::new(Tables(answer)))
    }

    /// Whether the answer is also a table and a chart.
    pub fn has_tables(&self) -> bool {
        self.0.tabular().is_some()
    }

    /// The answer as a JSON document.
    pub fn value(&self) -> Result<Value, ApiError> {
        self.0.value()
    }

    /// The answer in `format`, the table and chart chosen by `query`. A JSON-only answer asked
    /// for as a table or chart is a 406.
    pub fn render(&self, format: Format, query: &PlotQuery) -> Result<Rendered, ApiError> {
        let body = match (format, self.0.tabular()) {
            (Format::Json, _) => self.0.json()?,
            (Format::Csv, Some(t)) => t.csv(query)?.into_bytes(),
            (Format::Svg, Some(t)) => t.svg(query)?.into_bytes(),
            (_, None) => return Err(ApiError::NotAcceptable("application/json".into())),
        };
        Ok(Rendered {
            media_type: format.media_type(),
            body,
        })
    }
}
