//! The runner of the planning studies (`/v1/sweep`, `/v1/tradeoff`): one co-design request per
//! point and series, each made from the study's own request by its [`Edit`]s, each validated as
//! `/v1/codesign` would validate it before any is solved, then all solved in parallel inside
//! the study's one computation slot (rayon, no more threads than cores).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use indexmap::IndexMap;
use rayon::prelude::*;
use serde_json::Value;

use super::ApiError;
use super::dto::codesign::{CodesignInput, CodesignRequest, MethodDto};
use super::dto::spec::CertificateDto;
use crate::analysis::{policy_certificates, theorem1_linear_mati};
use crate::config::Settings;
use crate::control::Control;
use crate::model::ValidationError;
use crate::solve::Codesign;
use crate::study::{Axis, Edit};

/// Most co-design solves (points times series) one study may ask for.
pub const MAX_SOLVES: usize = 10_000;

/// One curve of a study: a method under a certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySeries {
    /// `exact`, or `exact/theorem1_linear` when the study has several certificates.
    pub name: String,
    /// The method.
    pub method: MethodDto,
    /// The certificate designed under.
    pub certificate: CertificateDto,
}

/// A parameter of a study with its values.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyAxis {
    /// The parameter as the request names it.
    pub name: String,
    /// Where the request gives it (`sweep`, `sweep.parameters[1]`).
    pub field: String,
    /// What it changes.
    pub edit: Edit,
    /// Its values.
    pub axis: Axis,
}

/// The name `value` has on the wire (a snake_case enum's string).
pub fn wire<T: serde::Serialize>(value: T) -> String {
    wire_name(value)
}

fn wire_name<T: serde::Serialize>(value: T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The series of a study: every method under every certificate, the methods and certificates
/// defaulting to the request's own. An almost-sure design is one LP whatever the method, so it
/// is one series.
pub fn study_series(
    field: &str,
    methods: Option<&[MethodDto]>,
    certificates: Option<&[CertificateDto]>,
    base: &CodesignRequest,
) -> Result<Vec<StudySeries>, ValidationError> {
    let base_certificate = base
        .stability
        .as_ref()
        .and_then(|s| s.certificate)
        .unwrap_or_default();
    let methods = match methods {
        Some([]) => return Err(ValidationError::new(format!("{field}.methods"), "is empty")),
        Some(m) => m.to_vec(),
        None => vec![base.method.unwrap_or_default()],
    };
    let certificates = match certificates {
        Some([]) => {
            return Err(ValidationError::new(
                format!("{field}.certificates"),
                "is empty",
            ));
        }
        Some(c) => c.to_vec(),
        None => vec![base_certificate],
    };
    for (i, c) in certificates.iter().enumerate() {
        if matches!(c, CertificateDto::FirstMoment | CertificateDto::MeanSquare) {
            return Err(ValidationError::new(
                format!("{field}.certificates[{i}]"),
                format!(
                    "{} certifies a policy but cannot be designed under: give theorem1, \
                     theorem1_linear or almost_sure (every result reports its MATI anyway)",
                    wire_name(c)
                ),
            ));
        }
    }
    let several = certificates.len() > 1;
    let mut out: Vec<StudySeries> = Vec::new();
    for &certificate in &certificates {
        let methods = if certificate == CertificateDto::AlmostSure {
            vec![MethodDto::Lp]
        } else {
            methods.clone()
        };
        for method in methods {
            let name = match (certificate, several) {
                (CertificateDto::AlmostSure, _) => wire_name(certificate),
                (_, false) => wire_name(method),
                (_, true) => format!("{}/{}", wire_name(method), wire_name(certificate)),
            };
            if !out.iter().any(|s| s.name == name) {
                out.push(StudySeries {
                    name,
                    method,
                    certificate,
                });
            }
        }
    }
    Ok(out)
}

/// Every point of the grid of `axes` (the first outermost), as indices into each axis.
pub fn grid(axes: &[StudyAxis]) -> Vec<Vec<usize>> {
    let mut points = vec![vec![]];
    for a in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..a.axis.len()).map(move |j| {
                    let mut q = p.clone();
                    q.push(j);
                    q
                })
            })
            .collect();
    }
    points
}

/// The validated requests of a study.
pub struct Planned {
    /// Each point's indices into the axes.
    pub points: Vec<Vec<usize>>,
    /// The inputs, point by point, series by series within a point.
    pub inputs: Vec<CodesignInput>,
}

/// The study's request document without the study itself.
pub fn base_document(doc: &Value, study_key: &str) -> Value {
    let mut base = doc.clone();
    if let Value::Object(map) = &mut base {
        map.shift_remove(study_key);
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
        map.insert("method".into(), Value::String(wire_name(s.method)));
        let stability = map
            .entry("stability")
            .or_insert_with(|| Value::Object(Default::default()));
        if let Value::Object(st) = stability {
            st.insert(
                "certificate".into(),
                Value::String(wire_name(s.certificate)),
            );
        }
    }
    for (k, (j, a)) in axes.iter().enumerate() {
        a.edit
            .apply(&mut doc, a.axis.values()[*j])
            .map_err(|e| (Some(k), e.to_string()))?;
    }
    let bytes = serde_json::to_vec(&doc).map_err(|e| (None, e.to_string()))?;
    let req: CodesignRequest = super::parse(&bytes).map_err(|e| (None, error_text(&e)))?;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    req.to_input(&settings.limits, max_time)
        .map_err(|e| (None, format!("{}: {}", e.field, e.message)))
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

/// Validates every point and series of the study. A failure is a 422 on the value at fault:
/// the axis whose value alone breaks the request, else the last axis of the point.
pub fn plan(
    base: &Value,
    axes: &[StudyAxis],
    series: &[StudySeries],
    settings: &Settings,
    field: &str,
) -> Result<Planned, ApiError> {
    let points = grid(axes);
    let solves = points.len().saturating_mul(series.len());
    if solves > MAX_SOLVES {
        return Err(ValidationError::new(
            field,
            format!(
                "too many points: {} points x {} series = {solves} solves, at most {MAX_SOLVES}",
                points.len(),
                series.len()
            ),
        )
        .into());
    }
    let jobs: Vec<(usize, usize)> = (0..points.len())
        .flat_map(|p| (0..series.len()).map(move |s| (p, s)))
        .collect();
    let results: Vec<_> = jobs
        .par_iter()
        .map(|&(p, s)| {
            let at: Vec<(usize, &StudyAxis)> = points[p].iter().copied().zip(axes).collect();
            point_request(base, &at, Some(&series[s]), settings)
        })
        .collect();
    let mut inputs = Vec::with_capacity(results.len());
    for ((p, s), result) in jobs.iter().zip(results) {
        match result {
            Ok(input) => inputs.push(input),
            Err((axis, message)) => {
                let point = &points[*p];
                let blamed = axis.unwrap_or_else(|| {
                    // The first axis whose value alone breaks the request, else the last.
                    (0..axes.len())
                        .find(|&k| {
                            point_request(
                                base,
                                &[(point[k], &axes[k])],
                                Some(&series[*s]),
                                settings,
                            )
                            .is_err()
                        })
                        .unwrap_or(axes.len() - 1)
                });
                let a = &axes[blamed];
                return Err(ValidationError::new(
                    format!("{}.values[{}]", a.field, point[blamed]),
                    format!(
                        "at {} (series {}): {message}",
                        describe(axes, point),
                        series[*s].name
                    ),
                )
                .into());
            }
        }
    }
    Ok(Planned { points, inputs })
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
                kind: super::ProblemType::UnsupportedMethod,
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
    super::parse(&bytes)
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
    /// The study's deadline.
    pub deadline: Instant,
}

/// Plans and solves the co-design study `study` over `axes` on the request document `base`.
pub fn run_study(
    base: &Value,
    axes: &[StudyAxis],
    study: &StudyRequest,
    settings: &Settings,
    cancel: &Arc<AtomicBool>,
) -> Result<Solved, ApiError> {
    let field = study.field;
    let series = study_series(
        field,
        study.methods,
        study.certificates,
        &base_request(base)?,
    )?;
    let deadline = study_deadline(field, study.time_limit_ms, settings)?;
    let planned = plan(base, axes, &series, settings, field)?;
    let answers = solve_all(&planned, cancel, deadline, field)?;
    Ok(Solved {
        series,
        planned,
        answers,
        deadline,
    })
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
            format!("must be between 1 and {max} (SDMC_MAX_TIME_LIMIT_MS), got {ms}"),
        ));
    }
    Ok(crate::control::deadline_after(
        Instant::now(),
        Duration::from_millis(ms),
    ))
}

/// The MATI every certificate gives the returned policy, seconds: `theorem1` (with `L` and
/// `zeta`), and with a plant `theorem1_linear`, `almost_sure`, `first_moment`, `mean_square`.
pub fn certified_matis(input: &CodesignInput, out: &Codesign) -> IndexMap<String, f64> {
    let mut matis = IndexMap::new();
    let Some(level) = out.required_lambda_bar else {
        return matis;
    };
    if let Some(t) = input.params.mati_at(level) {
        matis.insert("theorem1".into(), t);
    }
    if let Some(linear) = input.params.linear {
        if level < 1.0 {
            matis.insert(
                "theorem1_linear".into(),
                theorem1_linear_mati(level, linear.growth_rate),
            );
        }
        let certificates = out.policy.as_ref().and_then(|p| {
            policy_certificates(&input.spec, &p.policy, input.initial, linear.growth_rate).ok()
        });
        if let Some(c) = certificates {
            matis.insert("almost_sure".into(), c.almost_sure_mati_s);
            matis.insert("first_moment".into(), c.first_moment_mati_s);
            matis.insert("mean_square".into(), c.mean_square_mati_s);
        }
    }
    matis.retain(|_, t| t.is_finite());
    matis
}
