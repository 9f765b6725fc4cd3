//! A route's whole work: read the body as its operation's request, answer it through the
//! operations table (on a computation slot where it needs one), send it in the negotiated form.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request as HttpRequest};
use axum::response::Response;

use super::extract::json_body;
use super::{AppState, Negotiated, run_cancellable, send};
use crate::api::{ApiError, Format, PlotQuery};
use crate::config::Settings;
use crate::control::Stop;
use crate::ops::{Answer, Context, OnSolve, Operation, Request};

/// A body sent as JSON, within the body limit and timeout, not yet read as any type.
#[derive(Debug)]
pub struct JsonBody(pub Bytes);

impl FromRequest<AppState> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(req: HttpRequest, state: &AppState) -> Result<Self, ApiError> {
        json_body(req, state).await.map(JsonBody)
    }
}

/// Answers `body` as a request of `operation`, in the form `negotiated` asks for (JSON when the
/// route does not negotiate). The body is read before a computation slot is taken, so a bad
/// body is a 4xx however busy the service is.
pub async fn operate(
    state: &AppState,
    operation: Operation,
    negotiated: Option<Negotiated>,
    JsonBody(body): JsonBody,
) -> Result<Response, ApiError> {
    let request = Request::parse(operation, &body)?;
    let answer = if request.needs_slot() {
        let (settings, metrics) = (state.settings.clone(), state.metrics.clone());
        run_cancellable(state, move |stop| {
            let observe = |m: &str, s: &str, e| metrics.observe_solve(m, s, e);
            answer(request, &settings, &stop, Some(&observe))
        })
        .await?
    } else {
        answer(request, &state.settings, &Stop::new(), None)?
    };
    let (format, query) = negotiated.map_or((Format::Json, PlotQuery::default()), |n| {
        (n.format, n.query)
    });
    Ok(send(answer.render(format, &query)?))
}

fn answer(
    request: Request,
    settings: &Settings,
    stop: &Stop,
    on_solve: Option<&OnSolve<'_>>,
) -> Result<Answer, ApiError> {
    request.answer(&Context {
        settings,
        stop,
        on_solve,
    })
}
