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
