//! Every way a request can fail, and the one place that says which status and problem
//! document each failure is: the HTTP layer sends it, the CLI prints it.

use super::problem::{Problem, ProblemType};
use super::require::{UnmetDto, unmet_problem};
use crate::analysis::EvaluationError;
use crate::model::ValidationError;
use crate::solve::SolveError;

/// Every way a request can fail. Each variant maps to one status and problem type.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// A value that does not describe a valid model (422), naming the field.
    InvalidField(ValidationError),
    /// The body is JSON of the wrong shape: a missing field or a wrong type (422).
    InvalidBody {
        /// Path of the offending field, when serde knows it.
        field: Option<String>,
        /// serde's description.
        message: String,
    },
    /// A well-formed request that has no answer, e.g. no stationary distribution to pick (422).
    Unanswerable {
        /// The kind of problem.
        kind: ProblemType,
        /// What is missing, in words.
        detail: String,
        /// The field at fault, if one is.
        field: Option<String>,
    },
    /// The body is not valid JSON (400).
    MalformedJson(String),
    /// The body is not JSON at all (415).
    UnsupportedMediaType(String),
    /// The body is compressed in a way the service does not read (415); the text is the
    /// `Content-Encoding` sent.
    UnsupportedEncoding(String),
    /// No media type in `Accept` is one the route answers in (406); the text lists those it
    /// does.
    NotAcceptable(String),
    /// The body is larger than the configured limit (413).
    PayloadTooLarge(usize),
    /// Every computation slot is taken (503, with `Retry-After`).
    Busy,
    /// The client already runs its cap of computations (503, with `Retry-After`).
    ClientBusy(usize),
    /// No valid bearer token (401, with `WWW-Authenticate`).
    Unauthorized,
    /// The token's rate limit is reached (429, with `Retry-After` seconds).
    RateLimited(u64),
    /// No such route (404).
    NotFound(String),
    /// No job with this id (404): it never existed, or it ended longer ago than
    /// `SDMC_JOB_TTL`.
    JobNotFound(String),
    /// The job has no result to give (409): it is queued or running, or it failed without an
    /// answer.
    JobHasNoResult {
        /// The job's id.
        id: String,
        /// Its state.
        state: String,
    },
    /// The job store does not answer (503, with `Retry-After`); the text says why.
    StoreUnavailable(String),
    /// As many jobs wait or run as `SDMC_MAX_OPEN_JOBS` allows (503, with `Retry-After`).
    QueueFull(usize),
    /// The route exists but not with this method (405).
    MethodNotAllowed,
    /// The answer misses requirements of the request's `require` (422); the answer rides along.
    RequirementNotMet {
        /// What was missed.
        unmet: Vec<UnmetDto>,
        /// The whole answer, as a 200 would have sent it.
        answer: Box<serde_json::Value>,
    },
    /// A bug or a failed computation (500). The text is logged, never sent.
    Internal(String),
}

impl From<ValidationError> for ApiError {
    fn from(err: ValidationError) -> Self {
        ApiError::InvalidField(err)
    }
}

/// A policy without a single long-run behaviour: a 422 on `policy`.
impl From<EvaluationError> for ApiError {
    fn from(err: EvaluationError) -> Self {
        let kind = match err {
            EvaluationError::MultipleStationary(_) => ProblemType::MultipleStationaryDistributions,
            EvaluationError::Numerical => ProblemType::NumericalError,
        };
        ApiError::Unanswerable {
            kind,
            detail: err.to_string(),
            field: Some("policy".into()),
        }
    }
}

/// A chart that could not be drawn: a failure of the service (500).
impl From<crate::render::RenderError> for ApiError {
    fn from(err: crate::render::RenderError) -> Self {
        ApiError::Internal(err.to_string())
    }
}

/// A method that does not apply to the instance: a 422 on `method`.
impl From<SolveError> for ApiError {
    fn from(err: SolveError) -> Self {
        ApiError::Unanswerable {
            kind: ProblemType::UnsupportedMethod,
            detail: format!("method: {err}"),
            field: Some("method".into()),
        }
    }
}

impl ApiError {
    /// The problem document of this failure, and the seconds a client should wait before it
    /// retries (sent as `Retry-After`), where it should.
    pub fn problem(self) -> (Problem, Option<u32>) {
        match self {
            ApiError::InvalidField(e) => failure(
                422,
                ProblemType::InvalidField,
                "Invalid field",
                format!("{}: {}", e.field, e.message),
                Some(e.field),
                None,
            ),
            ApiError::InvalidBody { field, message } => failure(
                422,
                ProblemType::InvalidBody,
                "Request body does not match the schema",
                match &field {
                    Some(f) => format!("{f}: {message}"),
                    None => message,
                },
                field,
                None,
            ),
            ApiError::Unanswerable {
                kind,
                detail,
                field,
            } => failure(422, kind, "No answer for this input", detail, field, None),
            ApiError::MalformedJson(message) => failure(
                400,
                ProblemType::MalformedJson,
                "Malformed JSON",
                message,
                None,
                None,
            ),
            ApiError::UnsupportedMediaType(found) => failure(
                415,
                ProblemType::UnsupportedMediaType,
                "Unsupported media type",
                format!("send the body as application/json, got content-type {found}"),
                None,
                None,
            ),
            ApiError::UnsupportedEncoding(found) => failure(
                415,
                ProblemType::UnsupportedMediaType,
                "Unsupported media type",
                format!(
                    "send the body uncompressed or gzip-compressed (Content-Encoding gzip), got \
                     Content-Encoding {found}"
                ),
                None,
                None,
            ),
            ApiError::NotAcceptable(offered) => failure(
                406,
                ProblemType::NotAcceptable,
                "Not acceptable",
                format!("this route answers in {offered}; ask for one of them in Accept"),
                None,
                None,
            ),
            ApiError::PayloadTooLarge(limit) => failure(
                413,
                ProblemType::PayloadTooLarge,
                "Payload too large",
                format!("the request body exceeds this service's limit of {limit} bytes"),
                None,
                None,
            ),
            ApiError::Busy => failure(
                503,
                ProblemType::Busy,
                "Service busy",
                "every computation slot is in use; retry after the number of seconds in \
                 Retry-After"
                    .into(),
                None,
                Some(1),
            ),
            ApiError::ClientBusy(cap) => failure(
                503,
                ProblemType::Busy,
                "Service busy",
                format!(
                    "this client already runs {cap} computation(s) at once, this service's cap \
                     per client (SDMC_MAX_SOLVES_PER_CLIENT); retry after the number of seconds \
                     in Retry-After"
                ),
                None,
                Some(1),
            ),
            ApiError::Unauthorized => failure(
                401,
                ProblemType::Unauthorized,
                "Unauthorized",
                "send a valid token as Authorization: Bearer <token>".into(),
                None,
                None,
            ),
            ApiError::RateLimited(seconds) => failure(
                429,
                ProblemType::RateLimited,
                "Too many requests",
                format!(
                    "this token's request rate is over the service's limit; retry after {seconds} \
                     s"
                ),
                None,
                Some(u32::try_from(seconds).unwrap_or(u32::MAX)),
            ),
            ApiError::NotFound(path) => failure(
                404,
                ProblemType::NotFound,
                "Not found",
                format!("no route {path}; see /openapi.json or /docs"),
                None,
                None,
            ),
            ApiError::JobNotFound(id) => failure(
                404,
                ProblemType::JobNotFound,
                "Job not found",
                format!(
                    "no job {id}: it was never submitted here, or it ended longer ago than this \
                     service keeps results (SDMC_JOB_TTL)"
                ),
                None,
                None,
            ),
            ApiError::JobHasNoResult { id, state } => failure(
                409,
                ProblemType::JobHasNoResult,
                "Job has no result",
                if state == "queued" || state == "running" {
                    format!(
                        "job {id} is {state}: its result comes when it ends; follow \
                         /v1/jobs/{id}/events until then"
                    )
                } else {
                    format!("job {id} {state} without an answer; GET /v1/jobs/{id} for its problem")
                },
                None,
                None,
            ),
            ApiError::StoreUnavailable(why) => failure(
                503,
                ProblemType::JobStoreUnavailable,
                "Job store unavailable",
                format!(
                    "{why}; the synchronous routes still answer; retry after the number of \
                     seconds in Retry-After"
                ),
                None,
                Some(2),
            ),
            ApiError::QueueFull(cap) => failure(
                503,
                ProblemType::JobQueueFull,
                "Job queue full",
                format!(
                    "{cap} jobs are waiting or running, this service's cap (SDMC_MAX_OPEN_JOBS); \
                     retry after the number of seconds in Retry-After"
                ),
                None,
                Some(5),
            ),
            ApiError::MethodNotAllowed => failure(
                405,
                ProblemType::MethodNotAllowed,
                "Method not allowed",
                "this route does not accept that method; see /openapi.json".into(),
                None,
                None,
            ),
            ApiError::RequirementNotMet { unmet, answer } => (unmet_problem(unmet, *answer), None),
            ApiError::Internal(_) => failure(
                500,
                ProblemType::Internal,
                "Internal error",
                "the service failed on this request; it has been logged with the request id".into(),
                None,
                None,
            ),
        }
    }
}

/// A problem of `kind` with `status`, and its `Retry-After`.
fn failure(
    status: u16,
    kind: ProblemType,
    title: &str,
    detail: String,
    field: Option<String>,
    retry_after_s: Option<u32>,
) -> (Problem, Option<u32>) {
    let problem = Problem {
        kind,
        title: title.to_string(),
        status,
        detail,
        field,
        unmet: None,
        answer: None,
    };
    (problem, retry_after_s)
}
