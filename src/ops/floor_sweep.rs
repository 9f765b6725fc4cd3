//! The runner of a floor's sweep (`/v1/floor/sweep`): one floor co-design per point and method,
//! each made from the sweep's own request by its JSON Pointer edits and validated as
//! `/v1/floor/codesign` would validate it before any is solved; then all solved in parallel
//! inside the sweep's one computation slot.
//!
//! A floor is far larger than a single loop's spec, so the validated floors are not kept: each
//! point's floor is built again when it is solved, and dropped once its answer is read.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde_json::Value;

use super::study::{base_document, check_points, edited, study_deadline, study_grid};
use crate::api::ApiError;
use crate::api::floor::{FloorCodesignRequest, FloorMethodDto};
use crate::api::floor_sweep::{
    FloorSeriesDto, FloorStudyResultDto, FloorSweepPointDto, FloorSweepRequest, FloorSweepResponse,
};
use crate::api::series::wire;
use crate::api::sweep::sweep_axes;
use crate::config::Settings;
use crate::control::Control;
use crate::model::ValidationError;
use crate::solve::{DefaultEngine, Floor, FloorMethod, SolveOptions, floor_codesign};
use crate::study::{Edit, StudyAxis};

/// A floor's sweep, validated: its axes, series, points and deadline, and the document its
/// points are made from.
pub struct FloorSweepPlan {
    /// The parameters.
    pub axes: Vec<StudyAxis>,
    /// One series per method.
    pub series: Vec<FloorSeriesDto>,
    /// Each point's indices into the axes.
    pub points: Vec<Vec<usize>>,
    /// The sweep's deadline.
    pub deadline: Instant,
    base: Value,
}

type Point = (Floor, FloorMethod, SolveOptions);

impl FloorSweepPlan {
    /// Point `at` of series `s`, validated.
    fn point(
        &self,
        at: &[(usize, &StudyAxis)],
        s: usize,
        settings: &Settings,
    ) -> Result<Point, (Option<usize>, String)> {
        let mut doc = self.base.clone();
        if let Value::Object(map) = &mut doc {
            map.insert("method".into(), Value::String(wire(self.series[s].method)));
        }
        let req: FloorCodesignRequest = edited(doc, at)?;
        let max_time = Duration::from_millis(settings.max_time_limit_ms);
        req.to_input(&settings.limits, max_time)
            .map_err(|e| (None, format!("{}: {}", e.field, e.message)))
    }
}

/// Validates the sweep of `req`, read from the document `doc`: its parameters (JSON Pointers
/// only: a floor has no single `interval_s` or cost scale), its methods, its time limit and
/// every point.
pub fn plan_floor_sweep(
    req: &FloorSweepRequest,
    doc: &Value,
    settings: &Settings,
) -> Result<FloorSweepPlan, ApiError> {
    let s = &req.sweep;
    let base = base_document(doc, "sweep");
    let axes = sweep_axes(
        s.parameter.as_deref(),
        s.complement.as_deref(),
        (s.values.as_deref(), s.from, s.to, s.steps),
        s.parameters.as_deref(),
        &base,
    )?;
    for a in &axes {
        if !matches!(a.edit, Edit::Pointer { .. }) {
            return Err(ValidationError::new(
                format!("{}.parameter", a.field),
                format!(
                    "{:?} names a single loop's parameter: a floor's sweep takes a JSON Pointer \
                     such as /loops/0/stability/interval_s",
                    a.name
                ),
            )
            .into());
        }
    }
    let series = floor_series(s.methods.as_deref(), req.method.unwrap_or_default())?;
    let deadline = study_deadline("sweep", s.time_limit_ms, settings)?;
    let points = study_grid(&axes, series.len(), "sweep")?;
    let plan = FloorSweepPlan {
        axes,
        series,
        points,
        deadline,
        base,
    };
    let names: Vec<&str> = plan.series.iter().map(|s| s.name.as_str()).collect();
    check_points(&plan.axes, &plan.points, &names, |at, s| {
        plan.point(at, s, settings).map(drop)
    })?;
    Ok(plan)
}

fn floor_series(
    methods: Option<&[FloorMethodDto]>,
    default: FloorMethodDto,
) -> Result<Vec<FloorSeriesDto>, ValidationError> {
    let methods = match methods {
        Some([]) => return Err(ValidationError::new("sweep.methods", "is empty")),
        Some(m) => m.to_vec(),
        None => vec![default],
    };
    for (i, m) in methods.iter().enumerate() {
        if methods[..i].contains(m) {
            return Err(ValidationError::new(
                format!("sweep.methods[{i}]"),
                format!("{} is given twice: each method is one series", wire(*m)),
            ));
        }
    }
    Ok(methods
        .into_iter()
        .map(|method| FloorSeriesDto {
            name: wire(method),
            method,
        })
        .collect())
}

/// Solves every point of `plan` in parallel, each under its own time limit and all before the
/// sweep's deadline; a cancelled sweep stops its solves.
pub fn solve_floor_sweep(
    plan: &FloorSweepPlan,
    names: Vec<String>,
    settings: &Settings,
    cancel: &Arc<AtomicBool>,
    started: Instant,
) -> Result<FloorSweepResponse, ApiError> {
    let n = plan.series.len();
    let jobs: Vec<(usize, usize)> = (0..plan.points.len())
        .flat_map(|p| (0..n).map(move |s| (p, s)))
        .collect();
    let results = jobs
        .par_iter()
        .map(|&(p, s)| {
            let at: Vec<(usize, &StudyAxis)> =
                plan.points[p].iter().copied().zip(&plan.axes).collect();
            let (floor, method, options) =
                plan.point(&at, s, settings).map_err(|(_, message)| {
                    ApiError::Internal(format!("a planned point: {message}"))
                })?;
            let left = plan.deadline.saturating_duration_since(Instant::now());
            let control = Control::new(cancel.clone(), options.time_limit.min(left));
            let design = floor_codesign(
                &floor,
                method,
                &options,
                &control,
                &DefaultEngine::default(),
            );
            Ok(FloorStudyResultDto::new(&floor, &design))
        })
        .collect::<Result<Vec<_>, ApiError>>()?;
    let mut results = results.into_iter();
    let points = plan
        .points
        .iter()
        .map(|idx| FloorSweepPointDto {
            values: idx
                .iter()
                .zip(&plan.axes)
                .map(|(&j, a)| a.axis.values()[j])
                .collect(),
            results: results.by_ref().take(n).collect(),
        })
        .collect();
    Ok(FloorSweepResponse {
        parameters: plan.axes.iter().map(|a| a.name.clone()).collect(),
        series: plan.series.clone(),
        loops: names,
        points,
        elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
    })
}
