//! The API's own description: `/openapi.json`, and Swagger UI at `/docs` with its assets
//! embedded (it works with no internet). The page answers at `/docs` itself, not by a redirect to
//! `/docs/`, so that `curl localhost:8080/docs` prints it; a `<base>` resolves its relative links
//! against `/docs/`.

use std::sync::Arc;

use axum::Router;
use axum::extract::Path;
use axum::http::header::CONTENT_TYPE;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use utoipa_swagger_ui::Config;

use super::{ApiError, AppState};

/// Where the page and its assets are.
const DOCS: &str = "/docs";

/// The routes of `/openapi.json` (the document `api`) and of Swagger UI.
pub fn router(api: &utoipa::openapi::OpenApi) -> Router<AppState> {
    let document = Arc::new(serde_json::to_vec(api).expect("the document serialises"));
    let config = Arc::new(Config::from("/openapi.json"));
    let (page, slash) = (config.clone(), config.clone());
    Router::new()
        .route(
            "/openapi.json",
            get(move || {
                let document = document.clone();
                async move { ([(CONTENT_TYPE, "application/json")], document.to_vec()) }
            }),
        )
        .route(DOCS, get(move || index(page.clone())))
        .route("/docs/", get(move || index(slash.clone())))
        .route(
            "/docs/{*file}",
            get(move |Path(file): Path<String>| asset(file, config.clone())),
        )
}

async fn index(config: Arc<Config<'static>>) -> Result<Response, ApiError> {
    asset(String::new(), config).await
}

/// A file of Swagger UI (its page for `""` or `index.html`).
async fn asset(file: String, config: Arc<Config<'static>>) -> Result<Response, ApiError> {
    let served = utoipa_swagger_ui::serve(&file, config)
        .map_err(|e| ApiError::Internal(format!("Swagger UI's {file:?}: {e}")))?
        .ok_or_else(|| ApiError::NotFound(format!("{DOCS}/{file}")))?;
    let mut bytes = served.bytes.into_owned();
    if file.is_empty() || file == "index.html" {
        let page = String::from_utf8_lossy(&bytes).replacen(
            "<head>",
            &format!("<head>\n    <base href=\"{DOCS}/\">"),
            1,
        );
        bytes = page.into_bytes();
    }
    Ok(([(CONTENT_TYPE, served.content_type)], bytes).into_response())
}
