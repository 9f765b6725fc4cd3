use std::convert::Infallible;
use std::time::Duration;

use axum::Json;
use axum::extract::{Path, Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde_json::Value;
use tokio_stream::Stream;
use tokio_stream::wrappers::ReceiverStream;

use crate::api::Format;
use crate::api::jobs::{
    JobDto, JobEventDto, JobListQuery, JobPageDto, SubmitJobRequest, is_job_id,
};
use crate::http::openapi::{BodyProblems, NotAcceptableProblem, TokenProblems};
use crate::http::{ApiError, ApiJson, AppState, Negotiated, Problem, parse, send};
use crate::jobs::events::{Following, JobChange};
use crate::jobs::{JobRecord, StoreError, new_id};
use crate::model::ValidationError;
use crate::ops::Operation;
use crate::ops::tasks::{kind_of_path, new_job};

/// The header that makes a submission idempotent.
const IDEMPOTENCY_KEY: &str = "idempotency-key";

/// How long an event stream waits for its job's next change before it reads the job itself
/// (a change announced while the PostgreSQL listener was reconnecting, or by a replica that died
/// between the change and its announcement, or the job's expiry).
const EVENT_RESYNC: Duration = Duration::from_secs(10);

/// How often an event stream reads its job while changes are not pushed (the PostgreSQL
/// listener's connection is down).
const EVENT_FALLBACK_POLL: Duration = Duration::from_secs(1);

/// Longest an event stream stays open.
const EVENT_STREAM_MAX: Duration = Duration::from_secs(3600);

fn store_error(e: StoreError) -> ApiError {
    match e {
        StoreError::Full(cap) => ApiError::QueueFull(cap),
        StoreError::KeyReused => ApiError::InvalidField(ValidationError::new(
            "Idempotency-Key",
            "this key was used with another request body; use a new key for a new request",
        )),
        StoreError::Unavailable(why) | StoreError::BadUrl(why) => ApiError::StoreUnavailable(why),
    }
}

fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(value) = headers.get(IDEMPOTENCY_KEY) else {
        return Ok(None);
    };
    let key = value.to_str().unwrap_or_default().trim();
    if key.is_empty() || key.len() > 255 || !key.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(ValidationError::new(
            "Idempotency-Key",
            "must be 1 to 255 visible ASCII characters",
        )
        .into());
    }
    Ok(Some(key.to_string()))
}

/// Validates and stores a job: 202 with its `Location`, or 200 with the job a repeated
/// `Idempotency-Key` (and body) made before.
async fn submit(
    state: &AppState,
    kind: &'static str,
    request: Value,
    (key, owner): (Option<String>, String),
    prefix: &'static str,
) -> Result<Response, ApiError> {
    let settings = state.settings.for_jobs();
    // Validating a large sweep means building every point: off the async threads. A bad
    // request is refused as such even while the store is down.
    let job =
        tokio::task::spawn_blocking(move || new_job(kind, request, key, owner, &settings, prefix))
            .await
            .map_err(|e| ApiError::Internal(format!("validating a job: {e}")))??;
    let worker = state.jobs.worker()?.clone();
    let id = new_id().map_err(|e| ApiError::Internal(format!("drawing a job id: {e}")))?;
    let (record, created) = worker
        .store()
        .submit(&id, &job, state.settings.max_open_jobs)
        .await
        .map_err(store_error)?;
    worker.wake();
    accepted(&record, created)
}

/// The answer to a submission: 202 with the new job, or 200 with the one an idempotency key
/// already made; its `Location` either way.
fn accepted(record: &JobRecord, created: bool) -> Result<Response, ApiError> {
    let status = if created {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    let location = HeaderValue::from_str(&format!("/v1/jobs/{}", record.id))
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    let mut response = (status, Json(JobDto::from(record))).into_response();
    response.headers_mut().insert(header::LOCATION, location);
    Ok(response)
}

/// Submits a job: `kind` names the synchronous route whose work it is and `request` is that
/// route's body, validated now as the route would (a bad one is a 422 naming
/// `request.<field>`). Answers 202 with `Location: /v1/jobs/{id}`; with an `Idempotency-Key`
/// already used for the same body, 200 and that job. A sweep is split into tasks of a chunk of
/// points each, which any replica sharing the store may run.
#[utoipa::path(post, path = "/v1/jobs", tag = "jobs", request_body = SubmitJobRequest,
    params(("Idempotency-Key" = Option<String>, Header, description = "Submitting the same key and body again returns the same job")),
    responses(
        (status = 202, description = "Accepted; follow Location", body = JobDto,
            headers(("Location" = String, description = "The job, `/v1/jobs/{id}`"))),
        (status = 200, description = "The job this Idempotency-Key and body made before", body = JobDto),
        (status = 422, description = "Invalid field of the request, an unknown kind, or an Idempotency-Key used with another body", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable or the queue is full; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        BodyProblems, TokenProblems,
    ))]
pub async fn submit_job(
    State(state): State<AppState>,
    owner: Owner,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SubmitJobRequest>,
) -> Result<Response, ApiError> {
    let key = idempotency_key(&headers)?;
    let who = (key, owner.0);
    submit(&state, req.kind.as_str(), req.request, who, "request").await
}

/// Whose jobs a request may see: its token's name (`""` when the service has no tokens). A job
/// belongs to the token that submitted it; to any other it does not exist (404).
pub struct Owner(pub String);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Owner {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _: &S,
    ) -> Result<Self, Self::Rejection> {
        Ok(Owner(owner_of(&parts.extensions)))
    }
}

fn owner_of(extensions: &axum::http::Extensions) -> String {
    extensions
        .get::<crate::http::fairness::TokenName>()
        .map(|t| t.0.clone())
        .unwrap_or_default()
}

/// `Prefer: respond-async` (RFC 7240) on a synchronous route's `POST`: the request becomes a
/// job, answered 202 as `POST /v1/jobs` answers, with `Preference-Applied`.
pub async fn respond_async(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let wants_async = req
        .headers()
        .get_all(header::HeaderName::from_static("prefer"))
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim().eq_ignore_ascii_case("respond-async"));
    let kind = (req.method() == axum::http::Method::POST)
        .then(|| kind_of_path(req.uri().path()))
        .flatten();
    let (Some(kind), true) = (kind, wants_async) else {
        return next.run(req).await;
    };
    let answer = async {
        let key = idempotency_key(req.headers())?;
        let owner = owner_of(req.extensions());
        // The body as the synchronous route would take it: the same media types, limit and
        // read errors.
        let bytes = crate::http::extract::json_body(req, &state).await?;
        let request: Value = parse(&bytes)?;
        submit(&state, kind, request, (key, owner), "").await
    };
    match answer.await {
        Ok(mut response) => {
            response.headers_mut().insert(
                header::HeaderName::from_static("preference-applied"),
                HeaderValue::from_static("respond-async"),
            );
            response
        }
        Err(e) => e.into_response(),
    }
}

fn checked_id(id: &str) -> Result<(), ApiError> {
    if is_job_id(id) {
        Ok(())
    } else {
        Err(ApiError::JobNotFound(id.to_string()))
    }
}

/// The job `id` if it is `owner`'s: another's is as missing as one never submitted.
async fn find(state: &AppState, id: &str, owner: &Owner) -> Result<JobRecord, ApiError> {
    checked_id(id)?;
    state
        .jobs
        .worker()?
        .store()
        .get(id)
        .await
        .map_err(store_error)?
        .filter(|job| job.owner == owner.0)
        .ok_or_else(|| ApiError::JobNotFound(id.to_string()))
}

/// A job: its state, timestamps, attempts, progress, and its result or problem once ended.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "The job's id", pattern = "^[0-9a-f]{32}$")),
    responses(
        (status = 200, description = "The job", body = JobDto),
        (status = 404, description = "No such job (or it expired)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        TokenProblems,
    ))]
pub async fn get_job(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Json<JobDto>, ApiError> {
    Ok(Json(JobDto::from(&find(&state, &id, &owner).await?)))
}

/// A job's result in the form `Accept` asks for: JSON (the job's `result`, as its route would
/// have answered), or for a study or a simulation `text/csv` and `image/svg+xml`, with the
/// route's `plot`, `series` and `layout`. The table and the chart are drawn from the stored
/// answer: one computation is shown and exported as often as needed. A job that has not ended,
/// or that failed without an answer, has no result (409).
#[utoipa::path(get, path = "/v1/jobs/{id}/result", tag = "jobs",
    params(
        ("id" = String, Path, description = "The job's id", pattern = "^[0-9a-f]{32}$"),
        ("plot" = Option<String>, Query, description = "CSV and SVG: the table or chart, as the job's route takes it"),
        ("series" = Option<String>, Query, description = "SVG: the series, as the job's route takes it"),
        ("layout" = Option<String>, Query, description = "CSV of a study: `wide` (default) or `long`, as the job's route takes it"),
    ),
    responses(
        (status = 200, description = "The job's result: JSON always; CSV and SVG for the studies and simulations",
            content(
                (Value = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 404, description = "No such job (or it expired)", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no result: it waits or runs, or it failed without an answer", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A `plot`, `series` or `layout` the job's route does not offer", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        TokenProblems, NotAcceptableProblem,
    ))]
pub async fn job_result(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    negotiated: Negotiated,
) -> Result<Response, ApiError> {
    let job = find(&state, &id, &owner).await?;
    let Some(result) = job.result else {
        return Err(ApiError::JobHasNoResult {
            id,
            state: job.state.as_str().to_string(),
        });
    };
    if negotiated.format == Format::Json {
        return Ok(Json(result).into_response());
    }
    let operation = Operation::from_name(&job.kind)
        .ok_or_else(|| ApiError::Internal(format!("job {id} has an unknown kind {}", job.kind)))?;
    // Drawing a large sweep takes a while: off the runtime's threads.
    let rendered = tokio::task::spawn_blocking(move || {
        operation
            .stored_answer(result)?
            .render(negotiated.format, &negotiated.query)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("drawing a job's result: {e}")))??;
    Ok(send(rendered))
}

/// Cancels a job: its waiting tasks end at once and its running ones stop (within 100 ms on
/// this replica, within a lease renewal on another) keeping what they found: a co-design its
/// incumbent. Cancelling an ended job changes nothing. Answers the job as it then stands.
#[utoipa::path(delete, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "The job's id", pattern = "^[0-9a-f]{32}$")),
    responses(
        (status = 200, description = "The job, its cancellation asked for", body = JobDto),
        (status = 404, description = "No such job (or it expired)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        TokenProblems,
    ))]
pub async fn cancel_job(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Json<JobDto>, ApiError> {
    find(&state, &id, &owner).await?;
    let worker = state.jobs.worker()?;
    let job = worker.store().cancel(&id).await.map_err(store_error)?;
    worker.cancel_local(&id);
    let job = job.ok_or_else(|| ApiError::JobNotFound(id.clone()))?;
    Ok(Json(JobDto::from(&job)))
}

/// The jobs, oldest first, a page at a time: `state` filters, `limit` (1 to 100, default 20)
/// sizes the page, `cursor` (a page's `next_cursor`) starts the next.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", params(JobListQuery),
    responses(
        (status = 200, description = "A page of jobs", body = JobPageDto),
        (status = 422, description = "A bad state, limit or cursor", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        TokenProblems,
    ))]
pub async fn list_jobs(
    State(state): State<AppState>,
    owner: Owner,
    Query(pairs): Query<Vec<(String, String)>>,
) -> Result<Json<JobPageDto>, ApiError> {
    let (job_state, limit, cursor) = JobListQuery::from_pairs(pairs)?.read()?;
    let page = state
        .jobs
        .worker()?
        .store()
        .list(&owner.0, job_state, limit, cursor)
        .await
        .map_err(store_error)?;
    Ok(Json(JobPageDto {
        jobs: page.jobs.iter().map(JobDto::from).collect(),
        next_cursor: page.next_cursor,
    }))
}

/// The job's progress as server-sent events: one event (`id` the job's version, `event` its
/// state, `data` the job without its result) at every change, the last when it ends. A client
/// that reconnects with `Last-Event-ID` gets only what changed since. Changes are pushed to the
/// stream as the store makes them; the result is fetched from the job's `links.self`.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(
        ("id" = String, Path, description = "The job's id", pattern = "^[0-9a-f]{32}$"),
        ("Last-Event-ID" = Option<String>, Header, description = "The last event's id seen, to resume after"),
    ),
    responses(
        (status = 200, description = "A stream of `text/event-stream` events, each with the job (a `JobDto` without its `result`; GET `links.self` for it) as its `data`", body = JobEventDto, content_type = "text/event-stream"),
        (status = 404, description = "No such job (or it expired)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store is unavailable; see Retry-After", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u32, description = "Seconds to wait before trying again"))),
        TokenProblems,
    ))]
pub async fn job_events(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    checked_id(&id)?;
    let store = state.jobs.worker()?.store().clone();
    // Following before the first read: no change between the two is lost.
    let following = store.events().follow(&id);
    let first = find(&state, &id, &owner).await?;
    let seen: i64 = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(-1);
    let rx = job_event_stream(store, following, first, seen);
    Ok(Sse::new(ReceiverStream::new(rx)).keep_alive(KeepAlive::default()))
}

/// Prometheus metrics: requests by route and status, latency, co-design solve time by method
/// and status, computation slots in use, jobs by state, queued tasks and task attempts.
#[utoipa::path(get, path = "/metrics", tag = "service",
    responses(
        (status = 200, description = "Prometheus text exposition format 0.0.4", body = String, content_type = "text/plain"),
        TokenProblems,
    ))]
pub async fn metrics(State(state): State<AppState>) -> Response {
    let body = state.metrics.render(&state).await;
    (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
        )],
        body,
    )
        .into_response()
}

/// The events of the job `first` after version `seen`: each change its `following` hears, and
/// the job as read again when a change may have been missed, until the job ends, expires or the
/// stream has been open an hour.
fn job_event_stream(
    store: crate::jobs::Store,
    mut following: Following,
    first: JobRecord,
    seen: i64,
) -> tokio::sync::mpsc::Receiver<Result<Event, Infallible>> {
    let (tx, rx) = tokio::sync::mpsc::channel(8);
    tokio::spawn(async move {
        let deadline = tokio::time::Instant::now() + EVENT_STREAM_MAX;
        let id = first.id.clone();
        let mut last = seen;
        let mut job = Some(first);
        loop {
            if let Some(mut j) = job.take() {
                if j.version > last {
                    last = j.version;
                    j.result = None;
                    if tx.send(Ok(job_event(&j))).await.is_err() {
                        return;
                    }
                }
                if j.state.is_final() {
                    return;
                }
            }
            let read = tokio::select! {
                change = following.next() => match change {
                    JobChange::Changed(j) => {
                        job = Some(JobRecord::clone(&j));
                        false
                    }
                    JobChange::Resync => true,
                },
                _ = tokio::time::sleep(resync_after(&store)) => true,
                _ = tokio::time::sleep_until(deadline) => return,
                _ = tx.closed() => return,
            };
            if read {
                match store.get(&id).await {
                    Ok(Some(j)) => job = Some(j),
                    // Expired (or deleted): nothing is left to send.
                    Ok(None) => return,
                    // The store did not answer this time: ask again at the next change or
                    // resync, so that the stream still ends with the job's final state.
                    Err(err) => tracing::debug!(%err, job = id, "reading a streamed job"),
                }
            }
        }
    });
    rx
}

/// How long a stream waits for a change before it reads its job itself.
fn resync_after(store: &crate::jobs::Store) -> Duration {
    if store.events().live() {
        EVENT_RESYNC
    } else {
        EVENT_FALLBACK_POLL
    }
}

/// The event of a job's change: its version, its state and the job (without its result).
fn job_event(job: &JobRecord) -> Event {
    let mut data = serde_json::to_value(JobDto::from(job)).unwrap_or_default();
    if let Value::Object(map) = &mut data {
        map.shift_remove("result");
    }
    Event::default()
        .id(job.version.to_string())
        .event(job.state.as_str())
        .json_data(data)
        .unwrap_or_default()
}
