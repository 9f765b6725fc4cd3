use std::sync::LazyLock;

use axum::http::header::{CACHE_CONTROL, CONTENT_SECURITY_POLICY, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};

/// The page, with the worked instance, the batch reactor and the three-loop floor inlined as
/// JSON, and the example link log as CSV.
static PAGE: LazyLock<String> = LazyLock::new(|| {
    let reactor = crate::api::examples::simulate();
    let reactor = serde_json::json!({
        "plant": reactor["plant"],
        "rate_law": reactor["rate_law"],
    });
    include_str!("../dashboard/index.html")
        .replace(
            "__WORKED_INSTANCE__",
            &inline(&crate::api::examples::codesign()),
        )
        .replace("__BATCH_REACTOR__", &inline(&reactor))
        .replace(
            "__FLOOR_EXAMPLE__",
            &inline(&crate::api::examples::floor_codesign()),
        )
        // Names, numbers and commas: nothing in a link log can close its `<script>` early.
        .replace(
            "__LINK_LOG__",
            include_str!("../../../examples/link-log.csv"),
        )
});

/// JSON safe inside a `<script>` element: no `</` can close it early.
fn inline(value: &serde_json::Value) -> String {
    value.to_string().replace("</", "<\\/")
}

/// The planning dashboard: one self-contained page (no external scripts, styles or fonts, so it
/// works on a plant network without internet) with the worked instance preloaded. It runs
/// co-designs, sweeps, trade-offs, simulations, floors of many loops and estimates from link logs
/// against this service, shows tables and the SVG charts, downloads CSV, and gives the equivalent
/// `curl` command.
#[utoipa::path(get, path = "/", tag = "service",
    responses((status = 200, description = "The dashboard page", body = String, content_type = "text/html")))]
pub async fn dashboard() -> Response {
    (
        [
            (CONTENT_TYPE, "text/html; charset=utf-8"),
            (
                CONTENT_SECURITY_POLICY,
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; \
                 connect-src 'self'; img-src 'self' data: blob:; base-uri 'none'; \
                 form-action 'none'",
            ),
            (CACHE_CONTROL, "no-cache"),
        ],
        PAGE.as_str(),
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_has_its_data_inlined() {
        assert!(!PAGE.contains("__WORKED_INSTANCE__"));
        assert!(!PAGE.contains("__BATCH_REACTOR__"));
        assert!(!PAGE.contains("__FLOOR_EXAMPLE__"));
        assert!(PAGE.contains("\"lambda_bar\":0.9"));
        assert!(
            !PAGE.contains("https://"),
            "the page must not load anything from outside"
        );
    }
}
