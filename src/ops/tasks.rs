//! Jobs over the operations: what each kind of job validates before it is queued, which tasks
//! it splits into, how a task runs (its operation, called directly) and how the tasks' answers
//! make the job's.
//!
//! A task is `{path, body}`: the route of the operation that answers it and the body to send
//! (the route names the operation, so that tasks stored by any version of the service still
//! run). A task's work takes the job's cancellation flag and reports progress to it, so a
//! cancelled co-design answers with its incumbent.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use super::require::Require;
use super::study::{
    base_document, plan_mati_sweep, plan_pareto, plan_study, sweep_study, tradeoff_axis,
    tradeoff_study,
};
use super::{Context, OPERATIONS, OnSolve, Operation, Request};
use crate::api::ApiError;
use crate::api::require::{StudyRequireDto, unmet_problem};
use crate::api::sweep::SweepRequest;
use crate::config::Settings;
use crate::control::{Progress, Stop};
use crate::jobs::{NewJob, TaskOutcome, TaskRun, single_task};
use crate::model::ValidationError;

/// The kind of job a synchronous route's request makes (for `Prefer: respond-async`).
pub fn kind_of_path(path: &str) -> Option<&'static str> {
    Operation::from_path(path)
        .filter(|o| o.is_job_kind())
        .map(Operation::name)
}

/// The operation of a job kind.
fn operation_of_kind(kind: &str) -> Option<Operation> {
    Operation::from_name(kind).filter(|o| o.is_job_kind())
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
    let Some(operation) = operation_of_kind(kind) else {
        let known: Vec<&str> = OPERATIONS
            .into_iter()
            .filter(|o| o.is_job_kind())
            .map(Operation::name)
            .collect();
        return Err(ValidationError::new(
            "kind",
            format!("unknown kind {kind:?}; one of {}", known.join(", ")),
        )
        .into());
    };
    let bytes = serde_json::to_vec(request).map_err(|e| ApiError::Internal(e.to_string()))?;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    let one = || Ok(vec![json!({"path": operation.path(), "body": request})]);
    let checked: Result<Vec<Value>, ApiError> = (|| match Request::parse(operation, &bytes)? {
        Request::Codesign(req) => {
            let input = req.to_input(&settings.limits, max_time)?;
            super::run::credible_request(&req, &input)?;
            one()
        }
        Request::Simulate(req) => {
            req.to_simulation(&settings.limits, settings.sim_limits())?
                .check_work("interval_s", req.interval_s, 1)?;
            one()
        }
        Request::SimulateMati(req) => {
            req.to_simulation(&settings.limits, settings.sim_limits())?
                .check_search((req.lo_s, req.hi_s), req.tolerance, req.probes)?;
            one()
        }
        Request::SimulateMatiSweep(req, _) => {
            plan_mati_sweep(&req, request, settings)?;
            one()
        }
        Request::Tradeoff(req, _) => {
            let base = base_document(request, "tradeoff");
            let axes = [tradeoff_axis(&req, &base)?];
            plan_study(&base, &axes, &tradeoff_study(&req), settings)?;
            if let Some(p) = &req.tradeoff.pareto {
                plan_pareto(&base, p.steps, settings)?;
            }
            one()
        }
        Request::Sweep(req, _) => sweep_tasks(&req, request, settings),
        Request::FloorCodesign(req) => {
            req.to_input(&settings.limits, max_time)?;
            one()
        }
        Request::FloorSweep(req, _) => {
            super::floor_sweep::plan_floor_sweep(&req, request, settings)?;
            one()
        }
        Request::Stability(_)
        | Request::Mati(_)
        | Request::Rayleigh(_)
        | Request::Estimate(_)
        | Request::FloorStability(_) => one(),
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
    serde_json::to_value(crate::api::jobs::JobProgressDto::from(progress)).unwrap_or(Value::Null)
}

/// Runs `task` (`{path, body}`) under the job caps `settings`, with the job's cancellation
/// flag and progress sink `run`: the task's operation answers its body as its route would. A
/// task cancelled before it answers anything is `Cancelled(None)`.
pub fn run_task(
    task: &Value,
    settings: &Settings,
    run: &TaskRun,
    on_solve: Option<&OnSolve<'_>>,
) -> TaskOutcome {
    let path = task["path"].as_str().unwrap_or_default();
    let Some(operation) = Operation::from_path(path) else {
        let e = ApiError::Internal(format!("a task names no operation: {path:?}"));
        return task_outcome(Err(e), false);
    };
    let body = task["body"].to_string();
    let sink = run.progress.clone();
    let stop = Stop {
        cancel: run.cancel.clone(),
        progress: Some(Arc::new(move |p: &Progress| {
            *sink.lock().expect("not poisoned") = Some(progress_json(p));
        })),
    };
    let cx = Context {
        settings,
        stop: &stop,
        on_solve,
    };
    let answered = Request::parse(operation, body.as_bytes())
        .and_then(|request| request.answer(&cx))
        .and_then(|answer| answer.value());
    task_outcome(answered, run.cancel.load(Ordering::Relaxed))
}

/// A task's outcome from its operation's result; `cancelled` says whether the job's flag was set
/// when it ended.
pub fn task_outcome(answered: Result<Value, ApiError>, cancelled: bool) -> TaskOutcome {
    match answered {
        Ok(value) if cancelled => TaskOutcome::Cancelled(Some(value)),
        Ok(value) => TaskOutcome::Succeeded(value),
        Err(ApiError::Busy) if cancelled => TaskOutcome::Cancelled(None),
        Err(e) => {
            if let ApiError::Internal(detail) = &e {
                tracing::error!(detail, "a job task failed inside the service");
            }
            let (problem, _) = e.problem();
            TaskOutcome::Failed(serde_json::to_value(problem).unwrap_or_default())
        }
    }
}

/// A SHA-256 of a submission, to tell a repeated `Idempotency-Key` with the same body from
/// one with another.
pub fn body_hash(kind: &str, request: &Value) -> String {
    let digest = Sha256::digest(format!("{kind}\n{request}").as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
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
