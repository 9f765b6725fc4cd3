//! Jobs over the service's own routes: what each kind of job validates before it is queued,
//! which tasks it splits into, how a task runs (its route, called in-process) and how the tasks'
//! answers make the job's.
//!
//! A task is `{path, body}`: the synchronous route that answers it and the body to send. Run in
//! the jobs' lane ([`JOB`] set), the route's work takes the job's cancellation flag and reports
//! progress to it, so a cancelled co-design answers with its incumbent.

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use tower::ServiceExt;

use super::blocking::{JOB, Stop};
use super::dto::codesign::CodesignRequest;
use super::dto::require::{Require, StudyRequireDto, unmet_problem};
use super::dto::simulate::{SimulateMatiRequest, SimulateMatiSweepRequest, SimulateRequest};
use super::dto::sweep::SweepRequest;
use super::dto::tradeoff::TradeoffRequest;
use super::study::{
    base_document, plan_mati_sweep, plan_pareto, plan_study, sweep_study, tradeoff_axis,
    tradeoff_study,
};
use super::{ApiError, parse};
use crate::config::Settings;
use crate::control::Progress;
use crate::jobs::{
    NewJob, Runner, Store, TaskOutcome, TaskRun, Worker, WorkerSettings, single_task,
};
use crate::model::ValidationError;

/// The kinds of job, with the route that answers each.
pub const KINDS: [(&str, &str); 6] = [
    ("codesign", "/v1/codesign"),
    ("simulate", "/v1/simulate"),
    ("simulate_mati", "/v1/simulate/mati"),
    ("simulate_mati_sweep", "/v1/simulate/mati/sweep"),
    ("sweep", "/v1/sweep"),
    ("tradeoff", "/v1/tradeoff"),
];

/// The kind of job a synchronous route's request makes (for `Prefer: respond-async`).
pub fn kind_of_path(path: &str) -> Option<&'static str> {
    KINDS.iter().find(|(_, p)| *p == path).map(|(k, _)| *k)
}

fn path_of_kind(kind: &str) -> Option<&'static str> {
    KINDS.iter().find(|(k, _)| *k == kind).map(|(_, p)| *p)
}

/// A validation error inside the submitted `request`, named from the submission's root.
fn under(prefix: &str, e: ApiError) -> ApiError {
    let name = |f: String| {
        if prefix.is_empty() {
            f
        } else if f.is_empty() {
            prefix.to_string()
        } else {
            format!("{prefix}.{f}")
        }
    };
    match e {
        ApiError::InvalidField(v) => {
            ApiError::InvalidField(ValidationError::new(name(v.field), v.message))
        }
        ApiError::InvalidBody { field, message } => ApiError::InvalidBody {
            field: Some(name(field.unwrap_or_default())),
            message,
        },
        ApiError::Unanswerable {
            kind,
            detail,
            field,
        } => ApiError::Unanswerable {
            kind,
            detail,
            field: field.map(name),
        },
        other => other,
    }
}

/// Validates `request` as its route would, without solving, and splits it into tasks: one
/// per point of a sweep, one for anything else. Errors name fields under `prefix` (`request`
/// for `POST /v1/jobs`, nothing for `Prefer: respond-async`).
pub fn plan_job(
    kind: &str,
    request: &Value,
    settings: &Settings,
    prefix: &str,
) -> Result<Vec<Value>, ApiError> {
    let Some(path) = path_of_kind(kind) else {
        let known: Vec<&str> = KINDS.iter().map(|(k, _)| *k).collect();
        return Err(ValidationError::new(
            "kind",
            format!("unknown kind {kind:?}; one of {}", known.join(", ")),
        )
        .into());
    };
    let bytes = serde_json::to_vec(request).map_err(|e| ApiError::Internal(e.to_string()))?;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    let one = || Ok(vec![json!({"path": path, "body": request})]);
    let checked: Result<Vec<Value>, ApiError> = (|| match kind {
        "codesign" => {
            parse::<CodesignRequest>(&bytes)?.to_input(&settings.limits, max_time)?;
            one()
        }
        "simulate" => {
            let req = parse::<SimulateRequest>(&bytes)?;
            req.to_simulation(&settings.limits, settings.sim_limits())?
                .check_work("interval_s", req.interval_s, 1)?;
            one()
        }
        "simulate_mati" => {
            let req = parse::<SimulateMatiRequest>(&bytes)?;
            req.to_simulation(&settings.limits, settings.sim_limits())?
                .check_search((req.lo_s, req.hi_s), req.tolerance, req.probes)?;
            one()
        }
        "simulate_mati_sweep" => {
            plan_mati_sweep(
                &parse::<SimulateMatiSweepRequest>(&bytes)?,
                request,
                settings,
            )?;
            one()
        }
        "tradeoff" => {
            let req = parse::<TradeoffRequest>(&bytes)?;
            let base = base_document(request, "tradeoff");
            let axes = [tradeoff_axis(&req, &base)?];
            plan_study(&base, &axes, &tradeoff_study(&req), settings)?;
            if let Some(p) = &req.tradeoff.pareto {
                plan_pareto(&base, p.steps, settings)?;
            }
            one()
        }
        _ => sweep_tasks(&parse::<SweepRequest>(&bytes)?, request, settings),
    })();
    checked.map_err(|e| under(prefix, e))
}

/// A sweep's tasks: the sweep narrowed to each point of its grid in turn, after every point
/// is validated as `/v1/sweep` validates it.
fn sweep_tasks(
    req: &SweepRequest,
    doc: &Value,
    settings: &Settings,
) -> Result<Vec<Value>, ApiError> {
    let base = base_document(doc, "sweep");
    let axes = req.axes(&base)?;
    let (_, _, planned) = plan_study(&base, &axes, &sweep_study(req), settings)?;
    let narrow = |axis: &mut Value, value: f64| {
        if let Value::Object(map) = axis {
            for key in ["from", "to", "steps"] {
                map.shift_remove(key);
            }
            map.insert("values".into(), json!([value]));
        }
    };
    Ok(planned
        .points
        .iter()
        .map(|point| {
            let mut body = doc.clone();
            if let Value::Object(map) = &mut body {
                map.shift_remove("require");
            }
            let sweep = &mut body["sweep"];
            if sweep.get("parameters").is_some() {
                for (k, &j) in point.iter().enumerate() {
                    narrow(&mut sweep["parameters"][k], axes[k].axis.values()[j]);
                }
            } else {
                narrow(sweep, axes[0].axis.values()[point[0]]);
            }
            json!({"path": "/v1/sweep", "body": body})
        })
        .collect())
}

/// The job's answer from its tasks' outcomes, in order: a sweep's points joined (its
/// `elapsed_ms` the points' times summed), anything else its one task's answer.
pub fn merge(kind: &str, request: &Value, outcomes: &[TaskOutcome]) -> Option<TaskOutcome> {
    if kind != "sweep" {
        return single_task(kind, request, outcomes);
    }
    let answers: Vec<&Value> = outcomes
        .iter()
        .filter_map(|o| match o {
            TaskOutcome::Succeeded(v) | TaskOutcome::Cancelled(Some(v)) => Some(v),
            _ => None,
        })
        .collect();
    let first = answers.first()?;
    let mut joined = (*first).clone();
    let points: Vec<Value> = answers
        .iter()
        .flat_map(|a| a["points"].as_array().cloned().unwrap_or_default())
        .collect();
    let elapsed: f64 = answers
        .iter()
        .filter_map(|a| a["elapsed_ms"].as_f64())
        .sum();
    joined["points"] = Value::Array(points);
    joined["elapsed_ms"] = json!(elapsed);
    let all = answers.len() == outcomes.len()
        && outcomes
            .iter()
            .all(|o| matches!(o, TaskOutcome::Succeeded(_)));
    if !all {
        return Some(TaskOutcome::Cancelled(Some(joined)));
    }
    // The points ran without the sweep's `require`: it judges the whole sweep.
    let require = request
        .get("require")
        .and_then(|r| serde_json::from_value::<StudyRequireDto>(r.clone()).ok());
    if let Some(require) = require {
        let unmet = require.unmet(&joined);
        if !unmet.is_empty() {
            let problem = serde_json::to_value(unmet_problem(unmet, joined)).unwrap_or_default();
            return Some(TaskOutcome::Failed(problem));
        }
    }
    Some(TaskOutcome::Succeeded(joined))
}

/// A progress report as the job shows it.
pub fn progress_json(progress: &Progress) -> Value {
    match progress {
        Progress::Search {
            nodes,
            lp_solves,
            incumbent,
            bound,
            gap,
            elapsed,
        } => json!({
            "kind": "search",
            "nodes": nodes,
            "lp_solves": lp_solves,
            "incumbent": incumbent,
            "bound": bound,
            "gap": gap,
            "elapsed_ms": elapsed.as_secs_f64() * 1e3,
        }),
        Progress::Runs {
            done,
            total,
            elapsed,
        } => json!({
            "kind": "runs",
            "runs_done": done,
            "runs": total,
            "elapsed_ms": elapsed.as_secs_f64() * 1e3,
        }),
    }
}

/// Runs a task by calling its route on `router` (the service's routes without the access
/// layers: the job was authorised when it was submitted).
struct RouteRunner {
    router: Router,
}

impl Runner for RouteRunner {
    fn run(&self, task: Value, run: TaskRun) -> Pin<Box<dyn Future<Output = TaskOutcome> + Send>> {
        let router = self.router.clone();
        Box::pin(async move {
            let path = task["path"].as_str().unwrap_or_default().to_string();
            let body = task["body"].to_string();
            let request = Request::post(path)
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::from(body));
            let request = match request {
                Ok(r) => r,
                Err(e) => return TaskOutcome::Failed(internal(&e.to_string())),
            };
            let sink = run.progress.clone();
            let stop = Stop {
                cancel: run.cancel.clone(),
                progress: Some(Arc::new(move |p: &Progress| {
                    *sink.lock().expect("not poisoned") = Some(progress_json(p));
                })),
            };
            let response = match JOB.scope(stop, router.oneshot(request)).await {
                Ok(r) => r,
                Err(e) => return TaskOutcome::Failed(internal(&e.to_string())),
            };
            let status = response.status();
            let bytes = match axum::body::to_bytes(response.into_body(), usize::MAX).await {
                Ok(b) => b,
                Err(e) => return TaskOutcome::Failed(internal(&e.to_string())),
            };
            let value: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
            if status == StatusCode::OK {
                if run.cancel.load(Ordering::Relaxed) {
                    TaskOutcome::Cancelled(Some(value))
                } else {
                    TaskOutcome::Succeeded(value)
                }
            } else if status == StatusCode::SERVICE_UNAVAILABLE
                && run.cancel.load(Ordering::Relaxed)
            {
                TaskOutcome::Cancelled(None)
            } else {
                TaskOutcome::Failed(value)
            }
        })
    }
}

fn internal(detail: &str) -> Value {
    tracing::error!(detail, "a job task failed inside the service");
    json!({
        "type": "urn:sdmc-codesign:problem:internal",
        "title": "Internal error",
        "status": 500,
        "detail": "the service failed on this task; it has been logged",
    })
}

/// A SHA-256 of a submission, to tell a repeated `Idempotency-Key` with the same body from
/// one with another.
pub fn body_hash(kind: &str, request: &Value) -> String {
    let digest = Sha256::digest(format!("{kind}\n{request}").as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The replica's jobs: its store and workers once the store has opened.
#[derive(Clone, Default)]
pub struct Jobs {
    worker: Arc<OnceLock<Worker>>,
    /// Why the store is not open yet, while it is not.
    failure: Arc<std::sync::Mutex<Option<String>>>,
    configured: Arc<AtomicBool>,
    /// The store's last known state, for `/readyz`.
    health: Arc<StoreHealth>,
}

/// What the last ping of the store found, and whether one is under way: `/readyz` answers from
/// it at once and starts the next ping in the background when it is older than
/// [`HEALTH_FRESH`], so a store that does not answer (a ping waits seconds for a connection)
/// never holds up the probe.
#[derive(Default)]
struct StoreHealth {
    /// Whether the last ping answered.
    up: AtomicBool,
    /// Whether any ping has finished.
    known: AtomicBool,
    /// Whether a ping is under way.
    pinging: AtomicBool,
    /// When the last ping finished.
    at: std::sync::Mutex<Option<std::time::Instant>>,
}

/// How long a ping's answer stands for the store's state.
const HEALTH_FRESH: Duration = Duration::from_secs(1);

/// How long a ping may take before the store counts as not answering.
const PING_TIMEOUT: Duration = Duration::from_secs(2);

impl std::fmt::Debug for Jobs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Jobs")
            .field("open", &self.worker.get().is_some())
            .finish()
    }
}

impl Jobs {
    /// The worker, once the store is open.
    pub fn worker(&self) -> Result<&Worker, ApiError> {
        self.worker.get().ok_or_else(|| {
            let why = self
                .failure
                .lock()
                .expect("not poisoned")
                .clone()
                .unwrap_or_else(|| {
                    if self.configured.load(Ordering::Relaxed) {
                        "the job store is still opening".into()
                    } else {
                        "this service runs without a job store".into()
                    }
                });
            ApiError::StoreUnavailable(why)
        })
    }

    /// The store's state for `/readyz`: `ok`, `unavailable`, or `none` (no store). Answered
    /// from the last ping, at once; a stale answer starts the next ping in the background. The
    /// first call after the store opens waits for its first ping (it answers at once when the
    /// store is up).
    pub async fn database(&self) -> &'static str {
        let Some(worker) = self.worker.get() else {
            return if self.configured.load(Ordering::Relaxed) {
                "unavailable"
            } else {
                "none"
            };
        };
        let health = &self.health;
        let stale = health
            .at
            .lock()
            .expect("not poisoned")
            .is_none_or(|at| at.elapsed() >= HEALTH_FRESH);
        if stale && !health.pinging.swap(true, Ordering::AcqRel) {
            let (store, state) = (worker.store().clone(), self.health.clone());
            let ping = async move {
                // A ping that does not answer in time is a store that does not answer.
                let up = tokio::time::timeout(PING_TIMEOUT, store.ping())
                    .await
                    .unwrap_or(false);
                state.up.store(up, Ordering::Relaxed);
                state.known.store(true, Ordering::Relaxed);
                *state.at.lock().expect("not poisoned") = Some(std::time::Instant::now());
                state.pinging.store(false, Ordering::Release);
            };
            if health.known.load(Ordering::Relaxed) {
                tokio::spawn(ping);
            } else {
                ping.await;
            }
        }
        if health.up.load(Ordering::Relaxed) {
            "ok"
        } else {
            "unavailable"
        }
    }

    /// Opens the store at `url` (retrying every two seconds while it does not answer) and
    /// starts `settings.workers` workers that run tasks through `router`'s routes.
    pub fn start(&self, url: String, router: Router, settings: WorkerSettings) {
        self.configured.store(true, Ordering::Relaxed);
        let jobs = self.clone();
        tokio::spawn(async move {
            loop {
                match Store::open(&url).await {
                    Ok(store) => {
                        let store = store.with_merge(Arc::new(merge));
                        let runner = Arc::new(RouteRunner { router });
                        let worker = Worker::new(store, runner, settings);
                        worker.start();
                        *jobs.failure.lock().expect("not poisoned") = None;
                        let _ = jobs.worker.set(worker);
                        tracing::info!("job store open");
                        return;
                    }
                    Err(err) => {
                        tracing::warn!(%err, "opening the job store; retrying in 2 s");
                        *jobs.failure.lock().expect("not poisoned") = Some(err.to_string());
                        tokio::time::sleep(Duration::from_secs(2)).await;
                    }
                }
            }
        });
    }

    /// Stops the workers (at shutdown).
    pub fn stop(&self) {
        if let Some(w) = self.worker.get() {
            w.stop();
        }
    }
}

/// A new job of `kind` for `request`, validated and split into tasks.
pub fn new_job(
    kind: &str,
    request: Value,
    idempotency_key: Option<String>,
    owner: String,
    settings: &Settings,
    prefix: &str,
) -> Result<NewJob, ApiError> {
    let tasks = plan_job(kind, &request, settings, prefix)?;
    let idempotency = idempotency_key.map(|k| (k, body_hash(kind, &request)));
    Ok(NewJob {
        kind: kind.to_string(),
        request,
        tasks,
        idempotency,
        owner,
    })
}
