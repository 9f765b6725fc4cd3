//! The runner of the planning studies (`/v1/sweep`, `/v1/tradeoff`): one co-design request per
//! point and series, each made from the study's own request by its [`Edit`]s, each validated as
//! `/v1/codesign` would validate it before any is solved, then all solved in parallel inside
//! the study's one computation slot (rayon, no more threads than cores).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde_json::Value;

use crate::analysis::CertifiedMatis;
use crate::api::ApiError;
use crate::api::codesign::{CodesignRequest, MethodDto};
use crate::api::mati_sweep::{MAX_MATI_POINTS, MatiSweepPointDto, MatiSweepResponse};
use crate::api::series::{StudySeries, study_series, wire};
use crate::api::simulate::{SimulateMatiRequest, SimulateMatiSweepRequest};
use crate::api::spec::CertificateDto;
use crate::api::sweep::{SweepRequest, study_axis};
use crate::api::tradeoff::{BreakpointsDto, ParetoDto, TradeoffRequest};
use crate::config::Settings;
use crate::control::Control;
use crate::model::ValidationError;
use crate::model::positive;
use crate::sim::DEFAULT_PROBES;
use crate::solve::{Codesign, CodesignInput, DefaultEngine, almost_sure_tradeoff};
use crate::study::{Axis, Edit};
use crate::study::{Planned, StudyAxis, grid};

/// Most co-design solves (points times series) one study may ask for.
pub const MAX_SOLVES: usize = 10_000;

/// The study's request document without the study itself and its `require` (a point is a
/// co-design request, judged with the study).
pub fn base_document(doc: &Value, study_key: &str) -> Value {
    let mut base = doc.clone();
    if let Value::Object(map) = &mut base {
        map.shift_remove(study_key);
        map.shift_remove("require");
    }
    base
}

fn describe(axes: &[StudyAxis], point: &[usize]) -> String {
    axes.iter()
        .zip(point)
        .map(|(a, &j)| format!("{} = {}", a.name, a.axis.values()[j]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The request of one point and series.
fn point_request(
    base: &Value,
    axes: &[(usize, &StudyAxis)],
    series: Option<&StudySeries>,
    settings: &Settings,
) -> Result<CodesignInput, (Option<usize>, String)> {
    let mut doc = base.clone();
    if let (Some(s), Value::Object(map)) = (series, &mut doc) {
        map.insert("method".into(), Value::String(wire(s.method)));
        let stability = map
            .entry("stability")
            .or_insert_with(|| Value::Object(Default::default()));
        if let Value::Object(st) = stability {
            st.insert("certificate".into(), Value::String(wire(s.certificate)));
        }
    }
    let req: CodesignRequest = edited(doc, axes)?;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    req.to_input(&settings.limits, max_time)
        .map_err(|e| (None, format!("{}: {}", e.field, e.message)))
}

/// `doc` with each axis at its value, read as the request `T` is read from a body; a failure
/// says which axis's edit failed (`None`: the request as a whole) and why.
pub fn edited<T: serde::de::DeserializeOwned>(
    mut doc: Value,
    axes: &[(usize, &StudyAxis)],
) -> Result<T, (Option<usize>, String)> {
    for (k, (j, a)) in axes.iter().enumerate() {
        a.edit
            .apply(&mut doc, a.axis.values()[*j])
            .map_err(|e| (Some(k), e.to_string()))?;
    }
    let bytes = serde_json::to_vec(&doc).map_err(|e| (None, e.to_string()))?;
    crate::api::parse(&bytes).map_err(|e| (None, error_text(&e)))
}

/// A problem as one line of text, for the message of a point that fails.
pub fn error_text(e: &ApiError) -> String {
    match e {
        ApiError::InvalidField(v) => format!("{}: {}", v.field, v.message),
        ApiError::InvalidBody { field, message } => match field {
            Some(f) => format!("{f}: {message}"),
            None => message.clone(),
        },
        other => format!("{other:?}"),
    }
}

/// Every point of the grid of `axes`, when its points times `n_series` are at most
/// [`MAX_SOLVES`] solves; else a 422 at `field`.
pub fn study_grid(
    axes: &[StudyAxis],
    n_series: usize,
    field: &str,
) -> Result<Vec<Vec<usize>>, ValidationError> {
    let points = grid(axes);
    let solves = points.len().saturating_mul(n_series);
    if solves > MAX_SOLVES {
        return Err(ValidationError::new(
            field,
            format!(
                "too many points: {} points x {n_series} series = {solves} solves, at most \
                 {MAX_SOLVES}",
                points.len(),
            ),
        ));
    }
    Ok(points)
}

/// Validates every point and series of the study. A failure is a 422 on the value at fault:
/// the axis whose value alone breaks the request, else the last axis of the point.
pub fn plan(
    base: &Value,
    axes: &[StudyAxis],
    series: &[StudySeries],
    settings: &Settings,
    field: &str,
) -> Result<Planned, ApiError> {
    let points = study_grid(axes, series.len(), field)?;
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
    let inputs = check_points(axes, &points, &names, |at, s| {
        point_request(base, at, Some(&series[s]), settings)
    })?;
    Ok(Planned { points, inputs })
}

/// What `build` makes of every point of `points` and every series (named `series`), in
/// parallel, point by point and series by series within a point. A failure is a 422 on the
/// value at fault: the axis whose value alone breaks the request, else the last axis of the
/// point.
pub fn check_points<T: Send>(
    axes: &[StudyAxis],
    points: &[Vec<usize>],
    series: &[&str],
    build: impl Fn(&[(usize, &StudyAxis)], usize) -> Result<T, (Option<usize>, String)> + Sync,
) -> Result<Vec<T>, ApiError> {
    let at =
        |point: &[usize]| -> Vec<(usize, &StudyAxis)> { point.iter().copied().zip(axes).collect() };
    let jobs: Vec<(usize, usize)> = (0..points.len())
        .flat_map(|p| (0..series.len()).map(move |s| (p, s)))
        .collect();
    let results: Vec<_> = jobs
        .par_iter()
        .map(|&(p, s)| build(&at(&points[p]), s))
        .collect();
    let mut built = Vec::with_capacity(results.len());
    for ((p, s), result) in jobs.iter().zip(results) {
        match result {
            Ok(t) => built.push(t),
            Err((axis, message)) => {
                let point = &points[*p];
                let blamed = axis.unwrap_or_else(|| {
                    // The first axis whose value alone breaks the request, else the last.
                    (0..axes.len())
                        .find(|&k| build(&[(point[k], &axes[k])], *s).is_err())
                        .unwrap_or(axes.len() - 1)
                });
                let a = &axes[blamed];
                return Err(ValidationError::new(
                    format!("{}.values[{}]", a.field, point[blamed]),
                    format!(
                        "at {} (series {}): {message}",
                        describe(axes, point),
                        series[*s]
                    ),
                )
                .into());
            }
        }
    }
    Ok(built)
}

/// Solves every planned input in parallel, each under its own time limit and all before
/// `deadline`; a cancelled study stops its solves.
pub fn solve_all(
    planned: &Planned,
    cancel: &Arc<AtomicBool>,
    deadline: Instant,
    field: &str,
) -> Result<Vec<Codesign>, ApiError> {
    planned
        .inputs
        .par_iter()
        .map(|input| {
            let left = deadline.saturating_duration_since(Instant::now());
            let control = Control::new(cancel.clone(), input.options.time_limit.min(left));
            input.solve(&control).map_err(|e| ApiError::Unanswerable {
                kind: crate::api::ProblemType::UnsupportedMethod,
                detail: format!("{field}.methods: {e}"),
                field: Some(format!("{field}.methods")),
            })
        })
        .collect()
}

/// The co-design request a study's document makes without the study: what its series default
/// to.
pub fn base_request(base: &Value) -> Result<CodesignRequest, ApiError> {
    let bytes = serde_json::to_vec(base).map_err(|e| ApiError::Internal(e.to_string()))?;
    let req: CodesignRequest = crate::api::parse(&bytes)?;
    if req.channel_posterior.is_some() {
        return Err(ValidationError::new(
            "channel_posterior",
            "is used by /v1/codesign alone: a study solves each point at the request's channel",
        )
        .into());
    }
    Ok(req)
}

/// What a co-design study asks for besides its axes.
pub struct StudyRequest<'a> {
    /// Where the study is given (`sweep`, `tradeoff`).
    pub field: &'a str,
    /// Its methods, when given.
    pub methods: Option<&'a [MethodDto]>,
    /// Its certificates, when given.
    pub certificates: Option<&'a [CertificateDto]>,
    /// Its time limit, when given.
    pub time_limit_ms: Option<u64>,
}

/// A co-design study solved: its series, its validated points and their answers, and the
/// deadline it ran under.
pub struct Solved {
    /// The series.
    pub series: Vec<StudySeries>,
    /// The validated points.
    pub planned: Planned,
    /// Their answers, in the order of `planned.inputs`.
    pub answers: Vec<Codesign>,
    /// The MATI each certificate gives each answer's policy.
    pub matis: Vec<Option<CertifiedMatis>>,
    /// The study's deadline.
    pub deadline: Instant,
}

/// Validates the co-design study `study` over `axes` on the request document `base`, as
/// [`run_study`] does before it solves anything: its series, its time limit and every point.
pub fn plan_study(
    base: &Value,
    axes: &[StudyAxis],
    study: &StudyRequest,
    settings: &Settings,
) -> Result<(Vec<StudySeries>, Instant, Planned), ApiError> {
    let field = study.field;
    let series = study_series(
        field,
        study.methods,
        study.certificates,
        &base_request(base)?,
    )?;
    let deadline = study_deadline(field, study.time_limit_ms, settings)?;
    let planned = plan(base, axes, &series, settings, field)?;
    Ok((series, deadline, planned))
}

/// Plans and solves the co-design study `study` over `axes` on the request document `base`.
pub fn run_study(
    base: &Value,
    axes: &[StudyAxis],
    study: &StudyRequest,
    settings: &Settings,
    cancel: &Arc<AtomicBool>,
) -> Result<Solved, ApiError> {
    let (series, deadline, planned) = plan_study(base, axes, study, settings)?;
    let answers = solve_all(&planned, cancel, deadline, study.field)?;
    let matis = planned
        .inputs
        .par_iter()
        .zip(&answers)
        .map(|(input, out)| input.certified(out))
        .collect();
    Ok(Solved {
        series,
        planned,
        answers,
        matis,
        deadline,
    })
}

/// The one axis of a trade-off (`interval_s` or `lambda_bar`), on its base document `base`.
pub fn tradeoff_axis(req: &TradeoffRequest, base: &Value) -> Result<StudyAxis, ValidationError> {
    let t = &req.tradeoff;
    study_axis(
        "tradeoff",
        req.parameter(),
        None,
        (t.values.as_deref(), t.from, t.to, t.steps),
        base,
    )
}

/// What a sweep asks for besides its axes.
pub fn sweep_study(req: &SweepRequest) -> StudyRequest<'_> {
    let s = &req.sweep;
    StudyRequest {
        field: "sweep",
        methods: s.methods.as_deref(),
        certificates: s.certificates.as_deref(),
        time_limit_ms: s.time_limit_ms,
    }
}

/// What a trade-off asks for besides its axis.
pub fn tradeoff_study(req: &TradeoffRequest) -> StudyRequest<'_> {
    let t = &req.tradeoff;
    StudyRequest {
        field: "tradeoff",
        methods: t.methods.as_deref(),
        certificates: t.certificates.as_deref(),
        time_limit_ms: t.time_limit_ms,
    }
}

/// The deadline of a study given `time_limit_ms` under `field`: at most the service's
/// `SDMC_MAX_TIME_LIMIT_MS`, which is also the default.
pub fn study_deadline(
    field: &str,
    time_limit_ms: Option<u64>,
    settings: &Settings,
) -> Result<Instant, ValidationError> {
    let max = settings.max_time_limit_ms;
    let ms = time_limit_ms.unwrap_or(max);
    if ms == 0 || ms > max {
        return Err(ValidationError::new(
            format!("{field}.time_limit_ms"),
            format!(
                "must be between 1 and {max} ({}), got {ms}",
                settings.time_limit_setting()
            ),
        ));
    }
    Ok(crate::control::deadline_after(
        Instant::now(),
        Duration::from_millis(ms),
    ))
}

/// The almost-sure LP's exact trade-off curve for the first planned input, when its request has a
/// plant; within `deadline`.
pub fn breakpoints(
    planned: &Planned,
    cancel: &Arc<AtomicBool>,
    deadline: Instant,
) -> Option<BreakpointsDto> {
    let input = planned.inputs.first()?;
    let linear = input.params.linear?;
    let left = deadline.saturating_duration_since(Instant::now());
    let curve = almost_sure_tradeoff(
        &input.spec,
        input.model,
        linear.growth_rate,
        &Control::new(cancel.clone(), left),
        &DefaultEngine::default(),
    );
    Some(BreakpointsDto::from(&curve))
}

/// The Pareto front of communication against control cost at the request's own stability
/// parameters, by `steps` weights `k / (steps + 1)`, with its method and certificate.
pub fn pareto(
    base: &Value,
    steps: usize,
    settings: &Settings,
    cancel: &Arc<AtomicBool>,
    deadline: Instant,
) -> Result<ParetoDto, ApiError> {
    let planned = plan_pareto(base, steps, settings)?;
    let own = study_series("tradeoff", None, None, &base_request(base)?)?;
    let weights: Vec<f64> = pareto_weights(steps);
    let weighted = solve_all(&planned, cancel, deadline, "tradeoff")?;
    let costs: Vec<Option<(f64, f64)>> = weighted.iter().map(|out| out.cost).collect();
    let (unweighted, front) = crate::study::weighted_front(&weights, &costs);
    Ok(ParetoDto::new(
        &own[0],
        &weights,
        &weighted,
        &unweighted,
        front,
    ))
}

fn pareto_weights(steps: usize) -> Vec<f64> {
    (1..=steps).map(|k| k as f64 / (steps + 1) as f64).collect()
}

/// Validates the Pareto front of `steps` weights on the base document `base`, as [`pareto`]
/// does before it solves anything.
pub fn plan_pareto(base: &Value, steps: usize, settings: &Settings) -> Result<Planned, ApiError> {
    if !(1..=1000).contains(&steps) {
        return Err(ValidationError::new(
            "tradeoff.pareto.steps",
            format!("must be between 1 and 1000, got {steps}"),
        )
        .into());
    }
    let weights = pareto_weights(steps);
    let own = study_series("tradeoff", None, None, &base_request(base)?)?;
    let axis = StudyAxis {
        name: "weight".into(),
        field: "tradeoff.pareto".into(),
        edit: Edit::Weight,
        axis: Axis::parse("tradeoff.pareto", Some(&weights), None, None, None)?,
    };
    let planned = plan(base, &[axis], &own[..1], settings, "tradeoff").map_err(|e| match e {
        ApiError::InvalidField(v) => ValidationError::new(
            "tradeoff.pareto",
            format!(
                "the front is designed at the request's own stability parameters: {}",
                v.message
            ),
        )
        .into(),
        other => other,
    })?;
    Ok(planned)
}

/// The validated points of an empirical MATI sweep: each value with its request and its
/// simulation.
pub struct MatiSweepPlan {
    /// The swept parameter.
    pub axis: StudyAxis,
    /// Each value, its `/v1/simulate/mati` request and the simulation it runs.
    pub runs: Vec<(f64, SimulateMatiRequest, crate::sim::Simulation)>,
}

/// Validates the empirical MATI search of `req` (read from the document `doc`) at every value of
/// its `sweep`, the whole sweep held to the step cap (`SDMC_MAX_SIM_STEPS`), without running it.
pub fn plan_mati_sweep(
    req: &SimulateMatiSweepRequest,
    doc: &Value,
    settings: &Settings,
) -> Result<MatiSweepPlan, ApiError> {
    let s = &req.sweep;
    let base = base_document(doc, "sweep");
    let axis = study_axis(
        "sweep",
        &s.parameter,
        s.complement.as_deref(),
        (s.values.as_deref(), s.from, s.to, s.steps),
        &base,
    )?;
    let n = axis.axis.len();
    if n > MAX_MATI_POINTS {
        return Err(ValidationError::new(
            "sweep",
            format!("too many points: {n}, at most {MAX_MATI_POINTS} searches per sweep"),
        )
        .into());
    }
    let mut runs = Vec::with_capacity(n);
    for (k, &v) in axis.axis.values().iter().enumerate() {
        let at = |message: String| -> ApiError {
            ValidationError::new(
                format!("sweep.values[{k}]"),
                format!("at {} = {v}: {message}", axis.name),
            )
            .into()
        };
        let one: SimulateMatiRequest =
            edited(base.clone(), &[(k, &axis)]).map_err(|(_, message)| at(message))?;
        let sim = one
            .to_simulation(&settings.limits, settings.sim_limits())
            .map_err(|e| at(format!("{}: {}", e.field, e.message)))?;
        runs.push((v, one, sim));
    }
    positive("lo_s", req.lo_s)?;
    let probes = req.probes.unwrap_or(DEFAULT_PROBES);
    runs[0]
        .2
        .check_work("sweep", req.lo_s, probes.saturating_mul(n))?;
    Ok(MatiSweepPlan { axis, runs })
}

/// The empirical MATI search of `req` (read from the document `doc`) at every value of its
/// `sweep`, each point validated before any runs ([`plan_mati_sweep`]).
pub fn mati_sweep(
    req: &SimulateMatiSweepRequest,
    doc: &Value,
    settings: &Settings,
    cancel: Arc<AtomicBool>,
) -> Result<MatiSweepResponse, ApiError> {
    let MatiSweepPlan { axis, runs } = plan_mati_sweep(req, doc, settings)?;
    let control = Control::new(cancel, Duration::MAX);
    let mut points = Vec::with_capacity(runs.len());
    for (v, one, sim) in &runs {
        let search =
            sim.empirical_mati((one.lo_s, one.hi_s), one.tolerance, one.probes, &control)?;
        let (required, sufficient) = sim.sufficient_matis(one.zeta);
        points.push(MatiSweepPointDto::new(
            *v,
            sim,
            &search,
            required,
            &sufficient,
        ));
    }
    Ok(MatiSweepResponse {
        parameter: axis.name.clone(),
        points,
    })
}
