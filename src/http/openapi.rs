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

/// The name of the bearer-token scheme in the document.
const BEARER: &str = "bearer";

/// The document once the routes are in: served from where it is read (a relative server), and
/// the bearer tokens described, each operation saying whether it takes one (those
/// `access::is_open` lets through take none), so that Swagger UI offers its Authorize button and
/// a client generator knows which calls carry the token.
pub fn finish(mut api: utoipa::openapi::OpenApi) -> utoipa::openapi::OpenApi {
    use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityRequirement};
    use utoipa::openapi::server::ServerBuilder;
    let server = ServerBuilder::new()
        .url("/")
        .description(Some("the service that serves this document"))
        .build();
    api.servers = Some(vec![server]);
    let scheme = HttpBuilder::new()
        .scheme(HttpAuthScheme::Bearer)
        .description(Some(
            "`Authorization: Bearer <token>`, when the service has tokens (`SDMC_API_TOKENS`); \
             without them every route is open",
        ))
        .build();
    api.components
        .get_or_insert_with(Default::default)
        .add_security_scheme(
            BEARER,
            utoipa::openapi::security::SecurityScheme::Http(scheme),
        );
    for (path, item) in api.paths.paths.iter_mut() {
        let operations = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.patch,
        ];
        for operation in operations.into_iter().flatten() {
            operation.security = Some(if super::access::is_open(path) {
                Vec::new()
            } else {
                vec![SecurityRequirement::new(BEARER, Vec::<String>::new())]
            });
        }
    }
    api
}

/// The problems of every route that reads a JSON body, as the OpenAPI document lists them: one
/// place for the rows the routes share (each route adds its own 200 and 422, and lists
/// [`TokenProblems`] beside these).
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
}

/// The problems of every route that takes the bearer token: the token missing or unknown (when
/// the service has tokens), and the token's rate limit.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum TokenProblems {
    /// No valid token.
    #[response(
        status = 401,
        description = "A bearer token is required (when the service has tokens) and was missing or unknown",
        content_type = "application/problem+json"
    )]
    Unauthorized(Problem),
    /// The token's rate limit.
    #[response(
        status = 429,
        description = "The token's rate limit is reached; see Retry-After",
        content_type = "application/problem+json",
        headers(("Retry-After" = u32, description = "Seconds until the token may send again"))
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
        content_type = "application/problem+json",
        headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))
    )]
    Busy(Problem),
}

/// `Prefer: respond-async` (RFC 7240) on a route whose work can run as a job.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Header)]
#[allow(dead_code)]
pub struct AsyncParams {
    /// `respond-async`: run the request as a job and answer 202 with it (as `POST /v1/jobs`
    /// does), instead of answering when the work is done.
    #[param(rename = "Prefer")]
    prefer: Option<String>,
    /// With `Prefer: respond-async`: submitting the same key and body again returns the same
    /// job.
    #[param(rename = "Idempotency-Key")]
    idempotency_key: Option<String>,
}

/// The answers of `Prefer: respond-async`.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum AsyncJob {
    /// The request became a job.
    #[response(
        status = 202,
        description = "With `Prefer: respond-async`: the request is a job now; follow Location",
        content_type = "application/json",
        headers(
            ("Location" = String, description = "The job, `/v1/jobs/{id}`"),
            ("Preference-Applied" = String, description = "`respond-async`")
        )
    )]
    Accepted(crate::api::jobs::JobDto),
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
