use utoipa::OpenApi;

use super::Problem;

/// Title, description and tags of the document; the paths come from the handlers.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "sdmc-codesign",
        description = "Co-design of transmission power and control policies for networked control \
                       over state-dependent Markov channels (Hu & Tamba). Every error is an RFC 9457 \
                       problem document whose `field` names the offending request field."
    ),
    components(schemas(Problem)),
    tags(
        (name = "codesign", description = "Optimal control and power policies with stability certificates"),
        (name = "analysis", description = "MATI bounds and stability of given policies"),
        (name = "studies", description = "Sweeps and trade-off curves for planning, as JSON, CSV or SVG"),
        (name = "simulation", description = "Monte Carlo validation of policies and MATI bounds"),
        (name = "channels", description = "Channels derived from radio physics"),
        (name = "service", description = "Liveness and readiness"),
    )
)]
struct ApiDoc;

/// The document's base, before the routes add their paths.
pub fn base() -> utoipa::openapi::OpenApi {
    ApiDoc::openapi()
}

/// The problems of every route that reads a JSON body, as the OpenAPI document lists them: one
/// place for the rows the routes share (each route adds its own 200 and 422).
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum BodyProblems {
    /// The body is not valid JSON.
    #[response(
        status = 400,
        description = "Malformed JSON",
        content_type = "application/problem+json"
    )]
    MalformedJson(Problem),
    /// No valid token.
    #[response(
        status = 401,
        description = "A bearer token is required (when the service has tokens) and was missing or unknown",
        content_type = "application/problem+json"
    )]
    Unauthorized(Problem),
    /// Over the body limit.
    #[response(
        status = 413,
        description = "Body too large",
        content_type = "application/problem+json"
    )]
    PayloadTooLarge(Problem),
    /// Not JSON.
    #[response(
        status = 415,
        description = "Not JSON",
        content_type = "application/problem+json"
    )]
    UnsupportedMediaType(Problem),
    /// The token's rate limit.
    #[response(
        status = 429,
        description = "The token's rate limit is reached; see Retry-After",
        content_type = "application/problem+json"
    )]
    RateLimited(Problem),
}

/// Every computation slot is taken.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum BusyProblem {
    /// Busy.
    #[response(
        status = 503,
        description = "Busy; see Retry-After",
        content_type = "application/problem+json"
    )]
    Busy(Problem),
}

/// `Accept` names no form the route answers in.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum NotAcceptableProblem {
    /// Not acceptable.
    #[response(
        status = 406,
        description = "Accept names no form this route answers in",
        content_type = "application/problem+json"
    )]
    NotAcceptable(Problem),
}
