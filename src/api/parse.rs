//! Reading a request body: strict JSON whose every failure is a problem naming the place.

use serde::de::DeserializeOwned;

use super::ApiError;
use super::strict::Strict;

/// Parses a JSON document, telling syntax errors (400) from shape errors (422, with the path).
/// Parsing is strict: a struct must be an object and no object may repeat a key.
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    // JSON is UTF-8 (RFC 8259 section 8.1); serde_json would report a bad byte inside a name as
    // a field it cannot name.
    if let Err(e) = std::str::from_utf8(bytes) {
        return Err(ApiError::MalformedJson(format!(
            "the body is not valid UTF-8: {e}"
        )));
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(Strict(&mut de)).map_err(|err| {
        let path = err.path().to_string();
        let inner = err.into_inner();
        // serde_json reports some values of valid JSON as syntax errors: a number or a list
        // where a name (an enum) is expected, and a number beyond f64's range (1e999). The body
        // is then valid JSON of the wrong shape: a 422 at that path.
        let valid_json = || serde_json::from_slice::<serde::de::IgnoredAny>(bytes).is_ok();
        if (inner.is_syntax() || inner.is_eof()) && !valid_json() {
            ApiError::MalformedJson(format!("invalid JSON: {inner}"))
        } else if inner.is_syntax() {
            let what = inner.to_string();
            let what = what.split(" at line ").next().unwrap_or_default();
            let what = if what == "expected value" {
                "invalid type: expected one of the documented names, as a string"
            } else {
                what
            };
            ApiError::InvalidBody {
                field: (path != ".").then_some(path),
                message: format!("{what} (line {} column {})", inner.line(), inner.column()),
            }
        } else {
            let message = inner.to_string();
            let path = (path != ".").then_some(path);
            let missing = message
                .strip_prefix("missing field `")
                .and_then(|rest| rest.split('`').next())
                .map(|name| match &path {
                    Some(parent) => format!("{parent}.{name}"),
                    None => name.to_string(),
                });
            ApiError::InvalidBody {
                field: missing.or(path),
                message,
            }
        }
    })?;
    de.end()
        .map_err(|e| ApiError::MalformedJson(format!("invalid JSON: {e}")))?;
    Ok(value)
}
