//! Optional bearer tokens and per-token rate limits. Tokens are kept only as SHA-256 hashes and
//! compared in constant time; health, readiness and the docs stay open.

use std::num::NonZeroU32;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::header::AUTHORIZATION;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use governor::clock::{Clock, DefaultClock};
use governor::state::keyed::DefaultKeyedStateStore;
use governor::{Quota, RateLimiter};

use super::{ApiError, AppState};
pub use crate::config::Tokens;

/// Requests per second (and burst) allowed to each token.
pub type Limiter = RateLimiter<String, DefaultKeyedStateStore<String>, DefaultClock>;

/// A keyed limiter of `per_second` requests with bursts of `burst`, or none when
/// `per_second` is 0.
pub fn limiter(per_second: u32, burst: u32) -> Option<Arc<Limiter>> {
    let rate = NonZeroU32::new(per_second)?;
    let burst = NonZeroU32::new(burst).unwrap_or(rate);
    Some(Arc::new(RateLimiter::keyed(
        Quota::per_second(rate).allow_burst(burst),
    )))
}

/// Paths that stay open without a token: the dashboard page (its calls carry the token),
/// probes and the API's own description.
pub(crate) fn is_open(path: &str) -> bool {
    matches!(path, "/" | "/healthz" | "/readyz" | "/openapi.json") || path.starts_with("/docs")
}

/// The token of an `Authorization: Bearer <token>` value; the scheme's name is
/// case-insensitive (RFC 9110 section 11.1).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim_start().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

/// Checks the bearer token (when tokens are configured) and the token's rate, and records the
/// token's name in the request's span.
pub async fn authorize(State(state): State<AppState>, mut req: Request, next: Next) -> Response {
    let tokens = &state.settings.api_tokens;
    if tokens.is_empty() || is_open(req.uri().path()) {
        return next.run(req).await;
    }
    let presented = req
        .headers()
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(bearer_token);
    let Some(name) = presented.and_then(|t| tokens.identify(t)) else {
        return ApiError::Unauthorized.into_response();
    };
    tracing::Span::current().record("token", name);
    if let Some(limiter) = &state.limiter
        && let Err(not_until) = limiter.check_key(&name.to_string())
    {
        let wait = not_until.wait_time_from(DefaultClock::default().now());
        let seconds = wait.as_secs() + u64::from(wait.subsec_nanos() > 0);
        return ApiError::RateLimited(seconds.max(1)).into_response();
    }
    req.extensions_mut()
        .insert(super::fairness::TokenName(name.to_string()));
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bearer_scheme_is_case_insensitive() {
        assert_eq!(bearer_token("Bearer abc"), Some("abc"));
        assert_eq!(bearer_token("bearer abc"), Some("abc"));
        assert_eq!(bearer_token("BEARER  abc "), Some("abc"));
        assert_eq!(bearer_token("Basic abc"), None);
        assert_eq!(bearer_token("Bearerabc"), None);
    }

    #[test]
    fn tokens_are_named_and_compared_by_hash() {
        let tokens = Tokens::parse("# fleet\nplanner: s3cret\ndashboard:d4sh\n", "file").unwrap();
        assert_eq!(tokens.identify("s3cret"), Some("planner"));
        assert_eq!(tokens.identify("d4sh"), Some("dashboard"));
        assert_eq!(tokens.identify("s3cre"), None);
        assert!(!format!("{tokens:?}").contains("s3cret"));
        let one = Tokens::parse("ci:abc", "SDMC_API_TOKENS").unwrap();
        assert_eq!(one.identify("abc"), Some("ci"));
    }

    #[test]
    fn bad_token_lists_are_refused() {
        assert_eq!(
            Tokens::parse("justatoken", "file").unwrap_err(),
            "file: entry 1 is not name:token"
        );
        assert_eq!(
            Tokens::parse("a:1\na:2", "file").unwrap_err(),
            "file: the name \"a\" is given twice"
        );
        assert!(Tokens::parse("\n# none\n", "file").is_err());
    }
}
