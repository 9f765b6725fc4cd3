//! RFC 9457 problem details, the body of every error response.

use serde::Serialize;
use utoipa::ToSchema;
use utoipa::openapi::schema::{AnyOfBuilder, Schema};
use utoipa::openapi::{Ref, RefOr};

use super::require::UnmetDto;

/// The kind of a problem, as the URN in its `type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub enum ProblemType {
    /// 422: a value out of range, an unknown or repeated name, a distribution that does not sum
    /// to 1, a size cap exceeded.
    #[serde(rename = "urn:sdmc-codesign:problem:invalid-field")]
    InvalidField,
    /// 422: a required field is missing, a field has the wrong type, or a field is unknown.
    #[serde(rename = "urn:sdmc-codesign:problem:invalid-body")]
    InvalidBody,
    /// 422: the policy's (rate, state) chain has several closed classes.
    #[serde(rename = "urn:sdmc-codesign:problem:multiple-stationary-distributions")]
    MultipleStationaryDistributions,
    /// 422: the stationary equations of the policy could not be solved accurately.
    #[serde(rename = "urn:sdmc-codesign:problem:numerical-error")]
    NumericalError,
    /// 422: the method does not apply to this instance (`sdp` with other than two rates, or too
    /// many variables).
    #[serde(rename = "urn:sdmc-codesign:problem:unsupported-method")]
    UnsupportedMethod,
    /// 400: the body is not valid JSON.
    #[serde(rename = "urn:sdmc-codesign:problem:malformed-json")]
    MalformedJson,
    /// 404: no such route.
    #[serde(rename = "urn:sdmc-codesign:problem:not-found")]
    NotFound,
    /// 404: no job with this id (never submitted, or expired after `SDMC_JOB_TTL`).
    #[serde(rename = "urn:sdmc-codesign:problem:job-not-found")]
    JobNotFound,
    /// 409: the job has no result yet (it is queued or running), or it failed without an answer.
    #[serde(rename = "urn:sdmc-codesign:problem:job-has-no-result")]
    JobHasNoResult,
    /// 503: the job store does not answer; see `Retry-After`.
    #[serde(rename = "urn:sdmc-codesign:problem:job-store-unavailable")]
    JobStoreUnavailable,
    /// 503: as many jobs wait or run as `SDMC_MAX_OPEN_JOBS` allows; see `Retry-After`.
    #[serde(rename = "urn:sdmc-codesign:problem:job-queue-full")]
    JobQueueFull,
    /// 405: the route does not accept that method.
    #[serde(rename = "urn:sdmc-codesign:problem:method-not-allowed")]
    MethodNotAllowed,
    /// 413: the body is larger than `SDMC_BODY_LIMIT_BYTES`.
    #[serde(rename = "urn:sdmc-codesign:problem:payload-too-large")]
    PayloadTooLarge,
    /// 406: none of the media types in `Accept` is one the route answers in.
    #[serde(rename = "urn:sdmc-codesign:problem:not-acceptable")]
    NotAcceptable,
    /// 415: the content type is not JSON.
    #[serde(rename = "urn:sdmc-codesign:problem:unsupported-media-type")]
    UnsupportedMediaType,
    /// 401: a bearer token is required and was missing or unknown (see `WWW-Authenticate`).
    #[serde(rename = "urn:sdmc-codesign:problem:unauthorized")]
    Unauthorized,
    /// 429: the token's request rate is over its limit; retry after `Retry-After` seconds.
    #[serde(rename = "urn:sdmc-codesign:problem:rate-limited")]
    RateLimited,
    /// 503: every computation slot is in use; retry after `Retry-After` seconds.
    #[serde(rename = "urn:sdmc-codesign:problem:busy")]
    Busy,
    /// 422: the answer was computed but misses a requirement of the request's `require`; the
    /// problem lists them in `unmet` and carries the answer in `answer`.
    #[serde(rename = "urn:sdmc-codesign:problem:requirement-not-met")]
    RequirementNotMet,
    /// 500: a failure of the service, logged with the request id.
    #[serde(rename = "urn:sdmc-codesign:problem:internal")]
    Internal,
}

/// An RFC 9457 problem document (`application/problem+json`).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:sdmc-codesign:problem:invalid-field",
    "title": "Invalid field",
    "status": 422,
    "detail": "lambda_bar: must satisfy 0 < lambda_bar < 1, got 1.2",
    "field": "lambda_bar"
}))]
pub struct Problem {
    /// A URN naming the kind of problem.
    #[serde(rename = "type")]
    pub kind: ProblemType,
    /// Short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code.
    #[schema(minimum = 400, maximum = 599)]
    pub status: u16,
    /// What went wrong in this request, naming the field and value at fault.
    pub detail: String,
    /// Path of the offending field in the request body (`channel.r1.s1.L`), when one is at fault.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// `requirement-not-met`: each requirement the answer misses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unmet: Option<Vec<UnmetDto>>,
    /// `requirement-not-met`: the whole answer, as a 200 would have sent it.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = gated_answer)]
    pub answer: Option<Box<serde_json::Value>>,
}

/// The answers a `require` can gate (`ops::require::gate`), so that a typed client reads
/// `answer.cost` of a refused co-design without a cast: `anyOf`, as the answers share no
/// discriminating field and one body may fit several of their schemas.
fn gated_answer() -> RefOr<Schema> {
    let mut any_of = AnyOfBuilder::new().description(Some(
        "`requirement-not-met`: the whole answer, as a 200 would have sent it.",
    ));
    for answer in [
        "CodesignResponse",
        "StabilityResponse",
        "SimulateResponse",
        "SimulateMatiResponse",
        "SweepResponse",
        "TradeoffResponse",
    ] {
        any_of = any_of.item(Ref::from_schema_name(answer));
    }
    any_of.into()
}

/// The media type of problem documents.
pub const PROBLEM_JSON: &str = "application/problem+json";
