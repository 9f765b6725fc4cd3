//! Jobs over the operations: what each kind of job validates before it is queued, which tasks
//! it splits into, how a task runs (its operation, called directly) and how the tasks' answers
//! make the job's.
//!
//! A task is `{path, body}`: the route of the operation that answers it and the body to send
//! (the route names the operation, so that tasks stored by any version of the service still
//! run). A task's work takes the job's cancellation flag and reports progress to it, so a
//! cancelled co-design answers with its incumbent.

use std::ops::Range;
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
use crate::jobs::{NewJob, NewTask, TaskOutcome, TaskRun, single_task};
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

/// Validates `request` as its route would, without solving, and splits it into tasks: a
/// sweep's points in chunks, one task for anything else. Errors name fields under `prefix` (`request`
/// for `POST /v1/jobs`, nothing for `Prefer: respond-async`).
pub fn plan_job(
    kind: &str,
    request: &Value,
    settings: &Settings,
    prefix: &str,
) -> Result<Vec<NewTask>, ApiError> {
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
    let one = || {
        Ok(vec![NewTask::single(
            json!({"path": operation.path(), "body": request}),
        )])
    };
    let checked: Result<Vec<NewTask>, ApiError> = (|| match Request::parse(operation, &bytes)? {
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

/// Most co-design solves (points times series) one task of a sweep carries: about a quarter of
/// a second of one core's work at the worked instance's size, so that what a task costs the job
/// path (its claim, its lease and its answer, a few milliseconds) is small beside its work.
pub const SWEEP_TASK_SOLVES: usize = 256;

/// Fewest tasks a sweep with as many points is split into, so that the replicas of a fleet share
/// even a small sweep and its progress moves in steps.
pub const SWEEP_MIN_TASKS: usize = 16;

/// A sweep's tasks, after every point is validated as `/v1/sweep` validates it: the sweep
/// narrowed to one block of its grid each (see [`grid_blocks`]), in grid order, so that the
/// tasks' points joined are the sweep's.
fn sweep_tasks(
    req: &SweepRequest,
    doc: &Value,
    settings: &Settings,
) -> Result<Vec<NewTask>, ApiError> {
    let base = base_document(doc, "sweep");
    let axes = req.axes(&base)?;
    let (series, _, planned) = plan_study(&base, &axes, &sweep_study(req), settings)?;
    let per_task = (SWEEP_TASK_SOLVES / series.len().max(1))
        .min(planned.points.len().div_ceil(SWEEP_MIN_TASKS))
        .max(1);
    let lens: Vec<usize> = axes.iter().map(|a| a.axis.len()).collect();
    let narrow = |axis: &mut Value, values: &[f64]| {
        if let Value::Object(map) = axis {
            for key in ["from", "to", "steps"] {
                map.shift_remove(key);
            }
            map.insert("values".into(), json!(values));
        }
    };
    Ok(grid_blocks(&lens, per_task)
        .into_iter()
        .map(|block| {
            let mut body = doc.clone();
            if let Value::Object(map) = &mut body {
                map.shift_remove("require");
            }
            let sweep = &mut body["sweep"];
            for (k, range) in block.iter().enumerate() {
                let values = &axes[k].axis.values()[range.clone()];
                if sweep.get("parameters").is_some() {
                    narrow(&mut sweep["parameters"][k], values);
                } else {
                    narrow(sweep, values);
                }
            }
            NewTask {
                request: json!({"path": "/v1/sweep", "body": body}),
                points: block.iter().map(ExactSizeIterator::len).product::<usize>() as i64,
            }
        })
        .collect())
}

/// The grid of axes of lengths `lens` (the first outermost) in blocks of at most `size` points
/// (at least one), each a range of every axis, in grid order: the axes inside the outermost
/// axis whose inner block fits are whole, that axis is cut into ranges, the axes outside it
/// take one value at a time. Each block is a grid of its own, so a sweep narrowed to it answers
/// its points, and the blocks' points joined in order are the grid's.
pub fn grid_blocks(lens: &[usize], size: usize) -> Vec<Vec<Range<usize>>> {
    if lens.contains(&0) {
        return vec![];
    }
    let size = size.max(1);
    let inner = |k: usize| lens[k + 1..].iter().product::<usize>();
    let Some(cut) = (0..lens.len()).find(|&k| inner(k) <= size) else {
        return vec![vec![]];
    };
    let step = (size / inner(cut)).max(1);
    let mut blocks: Vec<Vec<Range<usize>>> = vec![vec![]];
    for (k, &len) in lens.iter().enumerate() {
        let ranges: Vec<Range<usize>> = match k.cmp(&cut) {
            std::cmp::Ordering::Less => (0..len).map(|i| i..i + 1).collect(),
            std::cmp::Ordering::Equal => (0..len)
                .step_by(step)
                .map(|a| a..(a + step).min(len))
                .collect(),
            std::cmp::Ordering::Greater => std::iter::once(0..len).collect(),
        };
        blocks = blocks
            .into_iter()
            .flat_map(|b| {
                ranges.iter().map(move |r| {
                    let mut b = b.clone();
                    b.push(r.clone());
                    b
                })
            })
            .collect();
    }
    blocks
}

/// The job's answer from its tasks' outcomes, in order: a sweep's points joined (its
/// `elapsed_ms` the tasks' times summed), anything else its one task's answer.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocks' points, joined in order, are the grid's points in grid order, each block
    /// holds at most `size` points (one point when even a single value of the innermost axis
    /// is more), and a block is as large as the cut allows.
    /// The points of the grid of `ranges`, the first outermost.
    fn points_of(ranges: &[Range<usize>]) -> Vec<Vec<usize>> {
        ranges.iter().fold(vec![vec![]], |points, r| {
            points
                .iter()
                .flat_map(|p| {
                    r.clone().map(move |i| {
                        let mut q: Vec<usize> = p.clone();
                        q.push(i);
                        q
                    })
                })
                .collect()
        })
    }

    #[test]
    fn grid_blocks_cover_the_grid_in_order() {
        for lens in [
            vec![1],
            vec![7],
            vec![10_000],
            vec![3, 7],
            vec![7, 3],
            vec![2, 5000],
        ] {
            let whole: Vec<Range<usize>> = lens.iter().map(|&n| 0..n).collect();
            let grid = points_of(&whole);
            for size in [1, 2, 3, 5, 6, 7, 8, 20, 21, 22, 128, 10_000, 20_000] {
                let blocks = grid_blocks(&lens, size);
                let mut joined = Vec::new();
                for block in &blocks {
                    let n: usize = block.iter().map(ExactSizeIterator::len).product();
                    assert!(n >= 1 && n <= size, "{lens:?} {size} {block:?}");
                    joined.extend(points_of(block));
                }
                assert_eq!(joined, grid, "{lens:?} in blocks of {size}");
                let points = grid.len();
                let fewest = points.div_ceil(size);
                let inner: usize = lens[1..].iter().product();
                if size >= inner || lens.len() == 1 {
                    // Cut on the outermost axis: as few blocks as ranges of it allow.
                    let step = (size / inner).max(1).min(lens[0]);
                    assert_eq!(blocks.len(), lens[0].div_ceil(step), "{lens:?} {size}");
                    assert!(blocks.len() >= fewest);
                }
            }
        }
        // No axes: the one empty point; an empty axis: no points.
        assert_eq!(grid_blocks(&[], 4), vec![Vec::<Range<usize>>::new()]);
        assert_eq!(grid_blocks(&[3, 0], 4), Vec::<Vec<Range<usize>>>::new());
    }
}
