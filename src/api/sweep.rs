//! `POST /v1/sweep`: a co-design request solved at every value of one parameter (or on a grid of
//! two), for several methods and certificates; as JSON, CSV or SVG.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use super::codesign::{MethodDto, ModelDto, OptionsDto, StatusDto};
use super::spec::{CertificateDto, spec_request};
use super::tables::{Table2, table2};
use crate::analysis::CertifiedMatis;
use crate::api::series::StudySeries;
use crate::api::{ApiError, PlotQuery, Tabular, bad_query};
use crate::model::ValidationError;
use crate::render::{Chart, Heatmap, Series, StudyTable, Table, number, render_heatmap};
use crate::solve::Codesign;
use crate::solve::CodesignInput;
use crate::study::StudyAxis;
use crate::study::{Axis, Edit};

/// One parameter of a grid and its values.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepAxisDto {
    /// `lambda_bar`, `interval_s`, `scale.communication`, `scale.control`,
    /// `scale.power.<name>`, or a JSON Pointer to a number of the request
    /// (`/channel/r1/s1/H/r1`).
    pub parameter: String,
    /// For a pointer into a row (a channel or transition entry): the entry of the same row that
    /// absorbs the change, so the row stays a distribution.
    #[serde(default)]
    pub complement: Option<String>,
    /// The values, in order (or give `from`, `to`, `steps`).
    #[serde(default)]
    #[schema(min_items = 1, max_items = 10000)]
    pub values: Option<Vec<f64>>,
    /// First value of an evenly spaced range.
    #[serde(default)]
    pub from: Option<f64>,
    /// Last value of the range.
    #[serde(default)]
    pub to: Option<f64>,
    /// Number of values in the range, both ends included.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 10000)]
    pub steps: Option<usize>,
}

/// What to sweep. One parameter (`parameter` with `values`, or `from`, `to`, `steps`), or a grid
/// of two (`parameters`).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepDto {
    /// The parameter of a one-dimensional sweep; see `SweepAxisDto.parameter`.
    #[serde(default)]
    pub parameter: Option<String>,
    /// The entry of the same row that absorbs a pointer's change.
    #[serde(default)]
    pub complement: Option<String>,
    /// The values.
    #[serde(default)]
    #[schema(min_items = 1, max_items = 10000)]
    pub values: Option<Vec<f64>>,
    /// First value of an evenly spaced range.
    #[serde(default)]
    pub from: Option<f64>,
    /// Last value of the range.
    #[serde(default)]
    pub to: Option<f64>,
    /// Number of values in the range, both ends included.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 10000)]
    pub steps: Option<usize>,
    /// A grid: exactly two parameters, the first outermost (instead of `parameter`).
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub parameters: Option<Vec<SweepAxisDto>>,
    /// The methods, one series each (default: the request's `method`).
    #[serde(default)]
    #[schema(min_items = 1)]
    pub methods: Option<Vec<MethodDto>>,
    /// The certificates to design under, one series each with each method (default: the
    /// request's `stability.certificate`); `almost_sure` is one LP series whatever the methods.
    #[serde(default)]
    #[schema(min_items = 1)]
    pub certificates: Option<Vec<CertificateDto>>,
    /// Time for the whole sweep, milliseconds; points not solved by then end `time_limit`.
    /// Default and most: the service's `SDMC_MAX_TIME_LIMIT_MS` (60000). Each point also has
    /// `options.time_limit_ms`.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 60000)]
    pub time_limit_ms: Option<u64>,
}

spec_request! {
    /// A co-design request (as for `/v1/codesign`) and the `sweep` to run on it.
    #[schema(examples(crate::api::examples::sweep))]
    pub struct SweepRequest {
        /// `joint` (default) or `paper`.
        #[serde(default)]
        pub model: ModelDto,
        /// The method when `sweep.methods` is not given (default `exact`).
        #[serde(default)]
        pub method: Option<MethodDto>,
        /// Limits of each point's solve.
        #[serde(default)]
        pub options: Option<OptionsDto>,
        /// The sweep.
        pub sweep: SweepDto,
        /// What every point (or, with `points: any`, one point) must meet; when it does not, a
        /// 422 `requirement-not-met` with the answer inside.
        #[serde(default)]
        pub require: Option<super::require::StudyRequireDto>,
    }
}

impl SweepRequest {
    /// The sweep's parameters, checked against the request document `doc`.
    pub fn axes(&self, doc: &Value) -> Result<Vec<StudyAxis>, ValidationError> {
        let s = &self.sweep;
        sweep_axes(
            s.parameter.as_deref(),
            s.complement.as_deref(),
            (s.values.as_deref(), s.from, s.to, s.steps),
            s.parameters.as_deref(),
            doc,
        )
    }
}

/// The parameters of a study given under `sweep`: one (`parameter`, its `complement` and its
/// values) or a grid of two (`parameters`), checked against the request document `doc`.
pub fn sweep_axes(
    parameter: Option<&str>,
    complement: Option<&str>,
    values: AxisValues,
    parameters: Option<&[SweepAxisDto]>,
    doc: &Value,
) -> Result<Vec<StudyAxis>, ValidationError> {
    let one_d = parameter.is_some()
        || complement.is_some()
        || values.0.is_some()
        || values.1.is_some()
        || values.2.is_some()
        || values.3.is_some();
    match (parameters, one_d) {
        (Some(_), true) => Err(ValidationError::new(
            "sweep.parameters",
            "give parameter (with its values) or parameters, not both",
        )),
        (Some(list), false) => {
            if list.len() != 2 {
                return Err(ValidationError::new(
                    "sweep.parameters",
                    format!(
                        "a grid has exactly two parameters, got {}; use parameter for one",
                        list.len()
                    ),
                ));
            }
            list.iter()
                .enumerate()
                .map(|(i, a)| {
                    study_axis(
                        &format!("sweep.parameters[{i}]"),
                        &a.parameter,
                        a.complement.as_deref(),
                        (a.values.as_deref(), a.from, a.to, a.steps),
                        doc,
                    )
                })
                .collect()
        }
        (None, _) => {
            let parameter = parameter.ok_or_else(|| {
                ValidationError::new(
                    "sweep.parameter",
                    "is required (or parameters, for a grid of two)",
                )
            })?;
            Ok(vec![study_axis(
                "sweep", parameter, complement, values, doc,
            )?])
        }
    }
}

/// An axis's values as given: `values`, or `from`, `to` and `steps`.
pub type AxisValues<'a> = (Option<&'a [f64]>, Option<f64>, Option<f64>, Option<usize>);

/// One axis given under `field`.
pub fn study_axis(
    field: &str,
    parameter: &str,
    complement: Option<&str>,
    (values, from, to, steps): AxisValues,
    doc: &Value,
) -> Result<StudyAxis, ValidationError> {
    let edit = Edit::parse(&format!("{field}.parameter"), parameter, complement, doc)?;
    let axis = Axis::parse(field, values, from, to, steps)?;
    Ok(StudyAxis {
        name: parameter.to_string(),
        field: field.to_string(),
        edit,
        axis,
    })
}

/// A series of the answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SeriesDto {
    /// Its name: the method, with the certificate when the study has several.
    pub name: String,
    /// The method.
    pub method: MethodDto,
    /// The certificate designed under.
    pub certificate: CertificateDto,
}

impl From<&StudySeries> for SeriesDto {
    fn from(s: &StudySeries) -> Self {
        Self {
            name: s.name.clone(),
            method: s.method,
            certificate: s.certificate,
        }
    }
}

/// The policy's key probabilities: the control policy `P(a | s)` and the power policy
/// `P(p | r)` (the paper's Fig. 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct KeyPolicyDto {
    /// `control[s][a]` = `P(a | s)`.
    pub control: IndexMap<String, IndexMap<String, f64>>,
    /// `power[r][p]` = `P(p | r)`.
    pub power: IndexMap<String, IndexMap<String, f64>>,
}

/// One series' answer at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StudyResultDto {
    /// How the solve ended.
    pub status: StatusDto,
    /// Long-run cost of the returned policy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Its communication part.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub communication: Option<f64>,
    /// Its control part.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<f64>,
    /// Proven lower bound on the method's optimum.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<f64>,
    /// Relative gap.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    /// The level designed for (Theorem 1 certificates).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_bar: Option<f64>,
    /// The interval designed for, seconds, when the request gave one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// Smallest `lambda_bar` the returned policy meets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// The MATI every applicable certificate gives the returned policy, seconds: `theorem1`
    /// (with `L` and `zeta`); with a plant also `theorem1_linear`, `almost_sure`,
    /// `first_moment`, `mean_square`.
    pub mati_s: IndexMap<String, f64>,
    /// The policy's key probabilities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy: Option<KeyPolicyDto>,
}

impl StudyResultDto {
    /// The result of `out`, solved on `input`, whose policy each certificate gives `matis`.
    pub fn new(input: &CodesignInput, out: &Codesign, matis: Option<&CertifiedMatis>) -> Self {
        let spec = &input.spec;
        let (rates, states, actions, powers) = spec.names();
        Self {
            status: out.status.into(),
            cost: out.total_cost(),
            communication: out.cost.map(|c| c.0),
            control: out.cost.map(|c| c.1),
            lower_bound: out.lower_bound,
            gap: out.gap,
            lambda_bar: out.lambda_bar,
            interval_s: out.interval_s.or(input.params.interval_s),
            required_lambda_bar: out.required_lambda_bar,
            mati_s: matis
                .map(|m| {
                    m.named()
                        .into_iter()
                        .map(|(n, t)| (n.to_string(), t))
                        .collect()
                })
                .unwrap_or_default(),
            policy: out.policy.as_ref().map(|p| KeyPolicyDto {
                control: table2(states, actions, &p.control),
                power: table2(rates, powers, &p.power),
            }),
        }
    }
}

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepPointDto {
    /// The parameters' values, in the order of `parameters`.
    pub values: Vec<f64>,
    /// One result per series, in the order of `series`.
    pub results: Vec<StudyResultDto>,
}

/// The answer of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepResponse {
    /// The parameters swept, as given.
    pub parameters: Vec<String>,
    /// The series: one per method and certificate.
    pub series: Vec<SeriesDto>,
    /// Every point, the first parameter outermost on a grid.
    pub points: Vec<SweepPointDto>,
    /// Wall-clock time of the whole sweep, milliseconds.
    pub elapsed_ms: f64,
}

impl SweepResponse {
    /// The answer of the sweep of `axes` and `series`, solved as `planned`.
    pub fn new(
        axes: &[StudyAxis],
        series: &[StudySeries],
        planned: &crate::study::Planned,
        solved: &[Codesign],
        matis: &[Option<CertifiedMatis>],
        elapsed: std::time::Duration,
    ) -> Self {
        let points = study_points(axes, series, planned, solved, matis);
        Self {
            parameters: axes.iter().map(|a| a.name.clone()).collect(),
            series: series.iter().map(SeriesDto::from).collect(),
            points,
            elapsed_ms: elapsed.as_secs_f64() * 1e3,
        }
    }
}

/// The points of a study, each with one result per series.
pub fn study_points(
    axes: &[StudyAxis],
    series: &[StudySeries],
    planned: &crate::study::Planned,
    solved: &[Codesign],
    matis: &[Option<CertifiedMatis>],
) -> Vec<SweepPointDto> {
    let n = series.len();
    planned
        .points
        .iter()
        .enumerate()
        .map(|(p, idx)| SweepPointDto {
            values: idx
                .iter()
                .zip(axes)
                .map(|(&j, a)| a.axis.values()[j])
                .collect(),
            results: (p * n..(p + 1) * n)
                .map(|i| StudyResultDto::new(&planned.inputs[i], &solved[i], matis[i].as_ref()))
                .collect(),
        })
        .collect()
}

/// A study's results as a table: each point's `parameters` (`values`), then for each series its
/// status, costs, bounds, levels, every certificate's MATI and the key probabilities found in
/// any result, in one column order for every series.
pub fn study_table(
    parameters: Vec<String>,
    values: &[&[f64]],
    series: &[SeriesDto],
    rows: &[&[StudyResultDto]],
) -> StudyTable {
    let points = values
        .iter()
        .map(|v| v.iter().map(|x| number(Some(*x))).collect())
        .collect();
    let mut table = StudyTable::new(parameters, points);
    type Field = fn(&StudyResultDto) -> Option<f64>;
    let fixed: [(&str, Field); 8] = [
        ("cost", |r| r.cost),
        ("communication", |r| r.communication),
        ("control", |r| r.control),
        ("lower_bound", |r| r.lower_bound),
        ("gap", |r| r.gap),
        ("lambda_bar", |r| r.lambda_bar),
        ("interval_s", |r| r.interval_s),
        ("required_lambda_bar", |r| r.required_lambda_bar),
    ];
    table.declare("status");
    for (name, _) in &fixed {
        table.declare(name);
    }
    // Every certificate and every key probability of any series, in the order first met, so
    // that each series lists them in the same order.
    let mut matis: Vec<&String> = Vec::new();
    let mut probs: Vec<(&str, &String, &String)> = Vec::new();
    for r in rows.iter().flat_map(|r| r.iter()) {
        for key in r.mati_s.keys() {
            if !matis.contains(&key) {
                matis.push(key);
            }
        }
        if let Some(p) = &r.policy {
            for (t, entries) in [("control", &p.control), ("power", &p.power)] {
                for (row, cols) in entries {
                    for col in cols.keys() {
                        if !probs.contains(&(t, row, col)) {
                            probs.push((t, row, col));
                        }
                    }
                }
            }
        }
    }
    for m in &matis {
        table.declare(&format!("mati_s.{m}"));
    }
    for (t, row, col) in &probs {
        table.declare(&format!("policy.{t}.{row}.{col}"));
    }
    for (k, s) in series.iter().enumerate() {
        let results: Vec<&StudyResultDto> = rows.iter().map(|r| &r[k]).collect();
        let column = |f: &dyn Fn(&StudyResultDto) -> Option<f64>| -> Vec<String> {
            results.iter().map(|r| number(f(r))).collect()
        };
        table.set(
            &s.name,
            "status",
            results
                .iter()
                .map(|r| crate::api::series::wire(r.status))
                .collect(),
        );
        for (name, f) in &fixed {
            table.set(&s.name, name, column(f));
        }
        for m in &matis {
            let q = format!("mati_s.{m}");
            table.set(&s.name, &q, column(&|r| r.mati_s.get(*m).copied()));
        }
        for &(t, row, col) in &probs {
            let q = format!("policy.{t}.{row}.{col}");
            let of = |r: &StudyResultDto| {
                let p = r.policy.as_ref()?;
                let entries = if t == "control" { &p.control } else { &p.power };
                entries.get(row)?.get(col).copied()
            };
            table.set(&s.name, &q, column(&of));
        }
    }
    table
}

pub use super::parameter_label::axis_label;

/// The index of the series `query.series` names (the first by default).
pub fn pick_series(series: &[SeriesDto], query: &PlotQuery) -> Result<usize, ApiError> {
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
    pick_named(&names, query)
}

/// The index of the name `query.series` gives among `names` (the first by default).
pub fn pick_named(names: &[&str], query: &PlotQuery) -> Result<usize, ApiError> {
    match &query.series {
        None => Ok(0),
        Some(name) => names.iter().position(|s| s == name).ok_or_else(|| {
            bad_query(
                "series",
                format!(
                    "unknown series {name:?}; this answer has {}",
                    names.join(", ")
                ),
            )
        }),
    }
}

/// Every certificate's MATI of series `k`'s policies against a one-parameter study's values.
pub fn mati_chart(
    series: &[SeriesDto],
    points: &[SweepPointDto],
    k: usize,
    x_label: String,
) -> Chart {
    let mut names: Vec<&String> = Vec::new();
    for p in points {
        for c in p.results[k].mati_s.keys() {
            if !names.contains(&c) {
                names.push(c);
            }
        }
    }
    Chart {
        title: format!("Certified MATI of the {} policy", series[k].name),
        x_label,
        y_label: "MATI (s)".into(),
        log_y: false,
        series: names
            .into_iter()
            .map(|c| {
                let values = points
                    .iter()
                    .map(|p| (p.values[0], p.results[k].mati_s.get(c).copied()));
                Series::with_gaps(c.clone(), values)
            })
            .collect(),
    }
}

/// `P(first | row)` lines for every row of a probability table but its last column, which is
/// one minus the others: with two choices a row is one line.
pub fn policy_lines(prefix: &str, x: &[f64], tables: &[Option<&Table2>]) -> Vec<Series> {
    let mut lines: IndexMap<String, Vec<(f64, f64)>> = IndexMap::new();
    for (xv, table) in x.iter().zip(tables) {
        let Some(table) = table else { continue };
        for (row, entries) in table.iter() {
            let n = entries.len();
            for (col, p) in entries.iter().take(n.saturating_sub(1).max(1)) {
                lines
                    .entry(format!("{prefix}P({col} | {row})"))
                    .or_default()
                    .push((*xv, *p));
            }
        }
    }
    lines
        .into_iter()
        .map(|(name, pts)| Series::new(name, pts))
        .collect()
}

fn svg(chart: Chart) -> Result<String, ApiError> {
    Ok(chart.to_svg()?)
}

impl Tabular for SweepResponse {
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        let layout = query.layout()?;
        let rows: Vec<&[StudyResultDto]> =
            self.points.iter().map(|p| p.results.as_slice()).collect();
        let values: Vec<&[f64]> = self.points.iter().map(|p| p.values.as_slice()).collect();
        let table = study_table(self.parameters.clone(), &values, &self.series, &rows);
        Ok(table.to_table(layout))
    }

    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError> {
        let plot = query.plot.as_deref().unwrap_or("cost");
        if self.parameters.len() == 2 {
            if plot != "cost" {
                return Err(bad_query(
                    "plot",
                    format!("a grid is drawn as a heat map of cost; got plot {plot:?}"),
                ));
            }
            return self.heatmap(pick_series(&self.series, query)?);
        }
        let x: Vec<f64> = self.points.iter().map(|p| p.values[0]).collect();
        let x_label = axis_label(&self.parameters[0]);
        let column = |k: usize, f: &dyn Fn(&StudyResultDto) -> Option<f64>| {
            Series::with_gaps(
                self.series[k].name.clone(),
                self.points
                    .iter()
                    .zip(&x)
                    .map(|(p, xv)| (*xv, f(&p.results[k]))),
            )
        };
        match plot {
            "cost" => svg(Chart {
                title: format!("Optimal cost against {}", axis_label(&self.parameters[0])),
                x_label,
                y_label: "long-run cost per transmission".into(),
                log_y: false,
                series: self
                    .series
                    .iter()
                    .enumerate()
                    .map(|(k, _)| column(k, &|r| r.cost))
                    .collect(),
            }),
            "policy" => {
                let chosen: Vec<usize> = match &query.series {
                    Some(_) => vec![pick_series(&self.series, query)?],
                    None => (0..self.series.len()).collect(),
                };
                let mut lines = Vec::new();
                for k in chosen {
                    let prefix = if self.series.len() > 1 {
                        format!("{}: ", self.series[k].name)
                    } else {
                        String::new()
                    };
                    let results: Vec<Option<&KeyPolicyDto>> = self
                        .points
                        .iter()
                        .map(|p| p.results[k].policy.as_ref())
                        .collect();
                    let power: Vec<Option<&Table2>> =
                        results.iter().map(|p| p.map(|p| &p.power)).collect();
                    let control: Vec<Option<&Table2>> =
                        results.iter().map(|p| p.map(|p| &p.control)).collect();
                    lines.extend(policy_lines(&prefix, &x, &power));
                    lines.extend(policy_lines(&prefix, &x, &control));
                }
                svg(Chart {
                    title: format!(
                        "Optimal policies against {}",
                        axis_label(&self.parameters[0])
                    ),
                    x_label,
                    y_label: "probability".into(),
                    log_y: false,
                    series: lines,
                })
            }
            "mati" => svg(mati_chart(
                &self.series,
                &self.points,
                pick_series(&self.series, query)?,
                x_label,
            )),
            other => Err(bad_query(
                "plot",
                format!("unknown plot {other:?}; a sweep draws cost, policy or mati"),
            )),
        }
    }
}

impl SweepResponse {
    fn heatmap(&self, k: usize) -> Result<String, ApiError> {
        cost_heatmap(
            format!("Optimal cost ({})", self.series[k].name),
            &self.parameters,
            self.points
                .iter()
                .map(|p| (p.values[0], p.values[1], p.results[k].cost)),
        )
    }
}

/// A heat map of the cost over a grid of `parameters`, from each point's two values and cost.
pub fn cost_heatmap(
    title: String,
    parameters: &[String],
    points: impl Iterator<Item = (f64, f64, Option<f64>)> + Clone,
) -> Result<String, ApiError> {
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for (y, x, _) in points.clone() {
        if !ys.contains(&y) {
            ys.push(y);
        }
        if !xs.contains(&x) {
            xs.push(x);
        }
    }
    let mut z = vec![vec![None; xs.len()]; ys.len()];
    for (y, x, cost) in points {
        let i = ys.iter().position(|v| *v == y).unwrap_or(0);
        let j = xs.iter().position(|v| *v == x).unwrap_or(0);
        z[i][j] = cost;
    }
    render_heatmap(&Heatmap {
        title,
        x_label: axis_label(&parameters[1]),
        y_label: axis_label(&parameters[0]),
        z_label: "cost".into(),
        x: xs,
        y: ys,
        z,
    })
    .map_err(ApiError::from)
}
