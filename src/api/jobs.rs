//! Bodies of the job routes.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::openapi::schema::{
    AdditionalProperties, AllOfBuilder, Discriminator, ObjectBuilder, OneOfBuilder, Schema, Type,
};
use utoipa::openapi::{Ref, RefOr};
use utoipa::{IntoParams, PartialSchema, ToSchema};

use crate::jobs::{JobRecord, JobState};
use crate::model::ValidationError;

/// The kinds of job: the synchronous route each one's request is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKindDto {
    /// `POST /v1/codesign`.
    Codesign,
    /// `POST /v1/simulate`.
    Simulate,
    /// `POST /v1/simulate/mati`.
    SimulateMati,
    /// `POST /v1/simulate/mati/sweep`.
    SimulateMatiSweep,
    /// `POST /v1/sweep`: its points in chunks, spread over the replicas.
    Sweep,
    /// `POST /v1/tradeoff`.
    Tradeoff,
    /// `POST /v1/floor/codesign`.
    FloorCodesign,
    /// `POST /v1/floor/sweep`.
    FloorSweep,
}

impl JobKindDto {
    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobKindDto::Codesign => "codesign",
            JobKindDto::Simulate => "simulate",
            JobKindDto::SimulateMati => "simulate_mati",
            JobKindDto::SimulateMatiSweep => "simulate_mati_sweep",
            JobKindDto::Sweep => "sweep",
            JobKindDto::Tradeoff => "tradeoff",
            JobKindDto::FloorCodesign => "floor_codesign",
            JobKindDto::FloorSweep => "floor_sweep",
        }
    }
}

/// A job to run: the kind, and the body its synchronous route would take. The body is read
/// here as JSON and validated, as that route would, once the kind is known (a bad one is a 422
/// naming `request.<field>`); the document describes it as one schema per kind (see the
/// `ToSchema` impl below), so that a generated client types `request` by `kind`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubmitJobRequest {
    /// Which route's work.
    pub kind: JobKindDto,
    /// The request body that route takes.
    pub request: Value,
}

/// Each kind of job: its name, the components of its submission and of the job, and its route's
/// request and answer schemas.
macro_rules! job_kinds {
    ($($kind:literal => $submit:literal, $request:ty; $job:literal, $answer:ty;)*) => {
        /// The document's schemas of a submission and of a job of each kind, and every schema
        /// they use.
        fn job_kind_schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
            $(
                schemas.push(($submit.into(), submission($kind, &<$request as ToSchema>::name())));
                schemas.push((<$request as ToSchema>::name().into(), <$request as PartialSchema>::schema()));
                <$request as ToSchema>::schemas(schemas);
                schemas.push(($job.into(), job_of_kind($kind, &<$answer as ToSchema>::name())));
                schemas.push((<$answer as ToSchema>::name().into(), <$answer as PartialSchema>::schema()));
                <$answer as ToSchema>::schemas(schemas);
            )*
            schemas.push((<JobFieldsDto as ToSchema>::name().into(), <JobFieldsDto as PartialSchema>::schema()));
            <JobFieldsDto as ToSchema>::schemas(schemas);
        }
        /// `(kind, submission component, job component)` of every kind of job.
        const JOB_KINDS: &[(&str, &str, &str)] = &[$(($kind, $submit, $job)),*];
    };
}

job_kinds! {
    "codesign" => "SubmitCodesignJob", crate::api::codesign::CodesignRequest;
        "CodesignJob", crate::api::codesign::CodesignResponse;
    "simulate" => "SubmitSimulateJob", crate::api::simulate::SimulateRequest;
        "SimulateJob", crate::api::simulate::SimulateResponse;
    "simulate_mati" => "SubmitSimulateMatiJob", crate::api::simulate::SimulateMatiRequest;
        "SimulateMatiJob", crate::api::simulate::SimulateMatiResponse;
    "simulate_mati_sweep" => "SubmitSimulateMatiSweepJob", crate::api::simulate::SimulateMatiSweepRequest;
        "SimulateMatiSweepJob", crate::api::mati_sweep::MatiSweepResponse;
    "sweep" => "SubmitSweepJob", crate::api::sweep::SweepRequest;
        "SweepJob", crate::api::sweep::SweepResponse;
    "tradeoff" => "SubmitTradeoffJob", crate::api::tradeoff::TradeoffRequest;
        "TradeoffJob", crate::api::tradeoff::TradeoffResponse;
    "floor_codesign" => "SubmitFloorCodesignJob", crate::api::floor::FloorCodesignRequest;
        "FloorCodesignJob", crate::api::floor::FloorCodesignResponse;
    "floor_sweep" => "SubmitFloorSweepJob", crate::api::floor_sweep::FloorSweepRequest;
        "FloorSweepJob", crate::api::floor_sweep::FloorSweepResponse;
}

/// A job of kind `kind`: what every job has, `kind`, and `result` the route's answer `answer`.
fn job_of_kind(kind: &str, answer: &str) -> RefOr<Schema> {
    let own = ObjectBuilder::new()
        .property(
            "kind",
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some([kind]))
                .description(Some("The kind.")),
        )
        .required("kind")
        .property(
            "result",
            OneOfBuilder::new()
                .item(ObjectBuilder::new().schema_type(Type::Null))
                .item(Ref::from_schema_name(answer))
                .description(Some(
                    "The answer, as the route gives it (a sweep's points joined); for a \
                     cancelled job, what was found; for a failed one whose answer missed its \
                     `require`, that answer.",
                )),
        )
        .required("result");
    AllOfBuilder::new()
        .description(Some(format!("A job of kind `{kind}`.")))
        .item(Ref::from_schema_name("JobFieldsDto"))
        .item(own)
        .into()
}

impl PartialSchema for JobDto {
    fn schema() -> RefOr<Schema> {
        let mut discriminator = Discriminator::new("kind");
        let mut one_of = OneOfBuilder::new().description(Some(
            "A job: its kind, its result typed by that kind, and what every job has.",
        ));
        for (kind, _, job) in JOB_KINDS {
            discriminator
                .mapping
                .insert((*kind).into(), format!("#/components/schemas/{job}"));
            one_of = one_of.item(Ref::from_schema_name(*job));
        }
        one_of.discriminator(Some(discriminator)).into()
    }
}

impl ToSchema for JobDto {
    fn name() -> std::borrow::Cow<'static, str> {
        "JobDto".into()
    }

    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        job_kind_schemas(schemas);
    }
}

/// `{kind: <kind>, request: <the route's request>}`.
fn submission(kind: &str, request: &str) -> RefOr<Schema> {
    ObjectBuilder::new()
        .description(Some(format!(
            "A job of kind `{kind}`: `request` is the body its route takes."
        )))
        .property(
            "kind",
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some([kind])),
        )
        .required("kind")
        .property("request", Ref::from_schema_name(request))
        .required("request")
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
        .into()
}

impl PartialSchema for SubmitJobRequest {
    fn schema() -> RefOr<Schema> {
        let mut discriminator = Discriminator::new("kind");
        let mut one_of = OneOfBuilder::new().description(Some(
            "A job to run: the kind, and the body its synchronous route would take; validated \
             now, as that route would (a bad one is a 422 naming `request.<field>`).",
        ));
        for (kind, variant, _) in JOB_KINDS {
            discriminator
                .mapping
                .insert((*kind).into(), format!("#/components/schemas/{variant}"));
            one_of = one_of.item(Ref::from_schema_name(*variant));
        }
        one_of
            .discriminator(Some(discriminator))
            .examples([crate::api::examples::job()])
            .into()
    }
}

impl ToSchema for SubmitJobRequest {
    fn name() -> std::borrow::Cow<'static, str> {
        "SubmitJobRequest".into()
    }

    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        job_kind_schemas(schemas);
    }
}

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStateDto {
    /// Accepted; no task has started.
    Queued,
    /// Running.
    Running,
    /// Ended with an answer in `result`.
    Succeeded,
    /// Ended with the problem in `problem`.
    Failed,
    /// Cancelled; `result` holds what the tasks had found, where they had.
    Cancelled,
}

impl From<JobState> for JobStateDto {
    fn from(s: JobState) -> Self {
        match s {
            JobState::Queued => JobStateDto::Queued,
            JobState::Running => JobStateDto::Running,
            JobState::Succeeded => JobStateDto::Succeeded,
            JobState::Failed => JobStateDto::Failed,
            JobState::Cancelled => JobStateDto::Cancelled,
        }
    }
}

/// A job's tasks.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobTasksDto {
    /// Tasks in all (a sweep's chunks of points, each claimed on its own).
    pub total: i64,
    /// Tasks ended.
    pub done: i64,
}

/// Where to follow a job.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobLinksDto {
    /// The job.
    #[serde(rename = "self")]
    pub self_: String,
    /// Its server-sent events.
    pub events: String,
    /// Its result, as JSON, or for a study or a simulation as CSV or SVG by `Accept`.
    pub result: String,
}

/// A job: its kind and result, and what every job has. The document describes it as one schema
/// per kind (see the `ToSchema` impl below), so that a generated client types `result` by
/// `kind`. It is written with its keys in one fixed order, `id` first (see the `Serialize`
/// impl): scripts read the id off the front of the answer.
#[derive(Debug, Clone)]
pub struct JobDto {
    /// The kind.
    pub kind: String,
    /// The answer, as the synchronous route gives it (a sweep's points joined); for a
    /// cancelled job, what was found; for a failed one whose answer missed its `require`, that
    /// answer.
    pub result: Option<Value>,
    /// What every job has.
    pub job: JobFieldsDto,
}

impl Serialize for JobDto {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let j = &self.job;
        let mut map = serializer.serialize_map(Some(13))?;
        map.serialize_entry("id", &j.id)?;
        map.serialize_entry("kind", &self.kind)?;
        map.serialize_entry("state", &j.state)?;
        map.serialize_entry("created_at", &j.created_at)?;
        map.serialize_entry("started_at", &j.started_at)?;
        map.serialize_entry("finished_at", &j.finished_at)?;
        map.serialize_entry("attempts", &j.attempts)?;
        map.serialize_entry("tasks", &j.tasks)?;
        map.serialize_entry("progress", &j.progress)?;
        map.serialize_entry("result", &self.result)?;
        map.serialize_entry("problem", &j.problem)?;
        map.serialize_entry("cancel_requested", &j.cancel_requested)?;
        map.serialize_entry("links", &j.links)?;
        map.end()
    }
}

/// What every job has, whatever its kind.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobFieldsDto {
    /// 128 random bits, hexadecimal.
    pub id: String,
    /// The state.
    pub state: JobStateDto,
    /// When it was accepted (RFC 3339, UTC).
    pub created_at: String,
    /// When its first task started.
    pub started_at: Option<String>,
    /// When it ended.
    pub finished_at: Option<String>,
    /// Claims of its tasks so far: one per task unless a replica died running it.
    pub attempts: i64,
    /// Its tasks.
    pub tasks: JobTasksDto,
    /// Progress: a co-design's `nodes`, `incumbent`, `bound`, `gap`; a simulation's `runs_done`
    /// of `runs`; a sweep's `points_done` of `points`.
    #[schema(value_type = Option<JobProgressDto>)]
    pub progress: Option<Value>,
    /// The problem of a failed job (RFC 9457).
    #[schema(value_type = Option<crate::api::Problem>)]
    pub problem: Option<Value>,
    /// Whether a cancellation was asked for.
    pub cancel_requested: bool,
    /// Links.
    pub links: JobLinksDto,
}

/// How far a job has come: one of three forms, told apart by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobProgressDto {
    /// A branch-and-bound search (a co-design's `exact` or `separation`, a floor's `exact`).
    Search {
        /// Nodes processed so far.
        nodes: u64,
        /// LP solves so far.
        lp_solves: u64,
        /// Cost of the best design so far.
        incumbent: Option<f64>,
        /// Best proven lower bound so far.
        bound: Option<f64>,
        /// `(incumbent - bound) / incumbent`, when both are known.
        gap: Option<f64>,
        /// Milliseconds since the work started.
        elapsed_ms: f64,
    },
    /// Monte Carlo runs.
    Runs {
        /// Runs finished so far.
        runs_done: u64,
        /// Runs asked for.
        runs: u64,
        /// Milliseconds since the work started.
        elapsed_ms: f64,
    },
    /// A job of several points (a sweep's), counted as the tasks that carry them end.
    Points {
        /// Points answered (a cancelled job's points that never ran are not counted).
        points_done: i64,
        /// Points in all.
        points: i64,
    },
}

impl From<&crate::control::Progress> for JobProgressDto {
    fn from(progress: &crate::control::Progress) -> Self {
        use crate::control::Progress;
        match *progress {
            Progress::Search {
                nodes,
                lp_solves,
                incumbent,
                bound,
                gap,
                elapsed,
            } => JobProgressDto::Search {
                nodes,
                lp_solves,
                incumbent,
                bound,
                gap,
                elapsed_ms: elapsed.as_secs_f64() * 1e3,
            },
            Progress::Runs {
                done,
                total,
                elapsed,
            } => JobProgressDto::Runs {
                runs_done: done,
                runs: total,
                elapsed_ms: elapsed.as_secs_f64() * 1e3,
            },
        }
    }
}

/// A page of jobs.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobPageDto {
    /// The jobs, oldest first.
    pub jobs: Vec<JobDto>,
    /// Pass as `cursor` for the next page; absent on the last.
    pub next_cursor: Option<String>,
}

/// One server-sent event of `GET /v1/jobs/{id}/events`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobEventDto {
    /// The job's version: pass the last one seen as `Last-Event-ID` to resume.
    pub id: String,
    /// The job's state.
    #[schema(value_type = JobStateDto)]
    pub event: String,
    /// The job (a `JobDto` without its `result`: GET `links.self` for it), as JSON.
    pub data: String,
}

/// Filters of `GET /v1/jobs`. Read as text and checked by the handler, so that a bad value is a
/// 422 naming it.
#[derive(Debug, Clone, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct JobListQuery {
    /// Only jobs in this state.
    #[param(value_type = Option<JobStateDto>)]
    pub state: Option<String>,
    /// Jobs per page, 1 to 100 (default 20).
    #[param(value_type = Option<u32>, minimum = 1, maximum = 100)]
    pub limit: Option<String>,
    /// Where to start: a previous page's `next_cursor`.
    #[param(pattern = "^-?[0-9]+\\.[0-9a-f]{32}$")]
    pub cursor: Option<String>,
}

/// What `GET /v1/jobs` asks for: a state, a page size and where to start.
pub type JobListing = (Option<JobState>, usize, Option<(i64, String)>);

impl JobListQuery {
    /// The filters of a query string's `pairs`; other parameters (a cache buster, say) are not
    /// this route's. A filter given twice is a 422.
    pub fn from_pairs(pairs: Vec<(String, String)>) -> Result<Self, ValidationError> {
        let mut q = JobListQuery {
            state: None,
            limit: None,
            cursor: None,
        };
        for (key, value) in pairs {
            let slot = match key.as_str() {
                "state" => &mut q.state,
                "limit" => &mut q.limit,
                "cursor" => &mut q.cursor,
                _ => continue,
            };
            if slot.replace(value).is_some() {
                return Err(ValidationError::new(key, "is given more than once"));
            }
        }
        Ok(q)
    }

    /// The filters read: the state, the page size (default 20) and the cursor.
    pub fn read(&self) -> Result<JobListing, ValidationError> {
        let state = match self.state.as_deref() {
            None => None,
            Some(s) => Some(JobState::parse(s).ok_or_else(|| {
                ValidationError::new(
                    "state",
                    format!("{s:?} is not one of queued, running, succeeded, failed, cancelled"),
                )
            })?),
        };
        let limit = match self.limit.as_deref() {
            None => 20,
            Some(l) => l
                .parse::<usize>()
                .ok()
                .filter(|n| (1..=100).contains(n))
                .ok_or_else(|| {
                    ValidationError::new("limit", format!("must be 1 to 100, got {l:?}"))
                })?,
        };
        let cursor = match self.cursor.as_deref() {
            None => None,
            Some(c) => Some(
                c.split_once('.')
                    .and_then(|(ms, id)| Some((ms.parse::<i64>().ok()?, id.to_string())))
                    .filter(|(_, id)| is_job_id(id))
                    .ok_or_else(|| {
                        ValidationError::new("cursor", format!("{c:?} is not a page's next_cursor"))
                    })?,
            ),
        };
        Ok((state, limit, cursor))
    }
}

/// Whether `id` has the shape of a job id: 32 hexadecimal digits.
pub fn is_job_id(id: &str) -> bool {
    id.len() == 32 && id.bytes().all(|b| b.is_ascii_hexdigit())
}

/// A time in ms since the epoch as RFC 3339 (UTC, milliseconds).
pub fn rfc3339(ms: i64) -> String {
    let (secs, millis) = (ms.div_euclid(1000), ms.rem_euclid(1000));
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (the proleptic Gregorian calendar).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

impl From<&JobRecord> for JobDto {
    fn from(j: &JobRecord) -> Self {
        let progress = if j.points_total > 1 {
            serde_json::to_value(JobProgressDto::Points {
                points_done: j.points_done,
                points: j.points_total,
            })
            .ok()
        } else {
            j.progress.clone()
        };
        let job = JobFieldsDto {
            id: j.id.clone(),
            state: j.state.into(),
            created_at: rfc3339(j.created_ms),
            started_at: j.started_ms.map(rfc3339),
            finished_at: j.finished_ms.map(rfc3339),
            attempts: j.attempts,
            tasks: JobTasksDto {
                total: j.tasks_total,
                done: j.tasks_done,
            },
            progress,
            problem: j.problem.clone(),
            cancel_requested: j.cancel_requested,
            links: JobLinksDto {
                self_: format!("/v1/jobs/{}", j.id),
                events: format!("/v1/jobs/{}/events", j.id),
                result: format!("/v1/jobs/{}/result", j.id),
            },
        };
        Self {
            kind: j.kind.clone(),
            result: j.result.clone(),
            job,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of a job, `id` first, in the order the answer has always had: scripts read the
    /// id off its front (the README's CI gate does, with `sed`).
    #[test]
    fn a_job_is_written_id_first_with_every_field_once() {
        let job = JobDto {
            kind: "codesign".into(),
            result: None,
            job: JobFieldsDto {
                id: "ab".into(),
                state: JobStateDto::Queued,
                created_at: rfc3339(0),
                started_at: None,
                finished_at: None,
                attempts: 0,
                tasks: JobTasksDto { total: 1, done: 0 },
                progress: None,
                problem: None,
                cancel_requested: false,
                links: JobLinksDto {
                    self_: "/v1/jobs/ab".into(),
                    events: "/v1/jobs/ab/events".into(),
                    result: "/v1/jobs/ab/result".into(),
                },
            },
        };
        let text = serde_json::to_string(&job).unwrap();
        assert!(
            text.starts_with(r#"{"id":"ab","kind":"codesign","state":"queued","#),
            "{text}"
        );
        let value: Value = serde_json::from_str(&text).unwrap();
        let mut keys: Vec<&str> = value
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort_unstable();
        let mut fields: Vec<String> = serde_json::to_value(&job.job)
            .unwrap()
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .chain(["kind".to_string(), "result".to_string()])
            .collect();
        fields.sort_unstable();
        assert_eq!(keys, fields);
    }

    #[test]
    fn formats_times_as_rfc3339() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(rfc3339(951_782_400_123), "2000-02-29T00:00:00.123Z");
        assert_eq!(rfc3339(1_797_379_200_000), "2026-12-16T00:00:00.000Z");
    }
}
