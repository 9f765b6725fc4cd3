//! `POST /v1/tradeoff`: what each extra millisecond of transmission interval costs. The cost
//! against the interval (or the level) per method and certificate; the almost-sure LP's whole
//! piecewise-linear curve by its exact breakpoints when a plant is given; the Pareto front of
//! communication against control cost by weighting.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::codesign::{MethodDto, ModelDto, OptionsDto, StatusDto};
use super::spec::{CertificateDto, spec_request};
use super::sweep::{
    SeriesDto, StudyResultDto, SweepPointDto, axis_label, mati_chart, pick_series, study_table,
};
use crate::api::series::{StudySeries, wire};
use crate::api::{ApiError, PlotQuery, Tabular, bad_query};
use crate::render::{Chart, Marker, Series, Table, number};
use crate::solve::{Codesign, Curve};

/// What the cost is plotted against.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AgainstDto {
    /// The transmission interval `stability.interval_s`, seconds.
    #[default]
    IntervalS,
    /// The contraction level `stability.lambda_bar`.
    LambdaBar,
}

/// The Pareto front by weighting.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParetoRequestDto {
    /// Number of weights `w = k / (steps + 1)`, `k = 1..steps`: each point minimises
    /// `w * communication + (1 - w) * control` at the request's own stability parameters.
    #[schema(minimum = 1, maximum = 1000)]
    pub steps: usize,
}

/// The trade-off to compute.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TradeoffDto {
    /// `interval_s` (default) or `lambda_bar`.
    #[serde(default)]
    pub against: AgainstDto,
    /// Its values (or give `from`, `to`, `steps`).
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
    /// The methods (default: the request's `method`).
    #[serde(default)]
    #[schema(min_items = 1)]
    pub methods: Option<Vec<MethodDto>>,
    /// The certificates (default: the request's `stability.certificate`).
    #[serde(default)]
    #[schema(min_items = 1)]
    pub certificates: Option<Vec<CertificateDto>>,
    /// The Pareto front of communication against control cost (none unless asked for).
    #[serde(default)]
    pub pareto: Option<ParetoRequestDto>,
    /// Time for the whole study, milliseconds (default and most `SDMC_MAX_TIME_LIMIT_MS`).
    #[serde(default)]
    #[schema(minimum = 1, maximum = 60000)]
    pub time_limit_ms: Option<u64>,
}

spec_request! {
    /// A co-design request (as for `/v1/codesign`) and the `tradeoff` to compute on it.
    #[schema(examples(crate::api::examples::tradeoff))]
    pub struct TradeoffRequest {
        /// `joint` (default) or `paper`.
        #[serde(default)]
        pub model: ModelDto,
        /// The method when `tradeoff.methods` is not given (default `exact`).
        #[serde(default)]
        pub method: Option<MethodDto>,
        /// Limits of each point's solve.
        #[serde(default)]
        pub options: Option<OptionsDto>,
        /// The trade-off.
        pub tradeoff: TradeoffDto,
        /// What every point (or, with `points: any`, one point) must meet; when it does not, a
        /// 422 `requirement-not-met` with the answer inside.
        #[serde(default)]
        pub require: Option<super::require::StudyRequireDto>,
    }
}

impl TradeoffRequest {
    /// The parameter the cost is plotted against.
    pub fn parameter(&self) -> &'static str {
        match self.tradeoff.against {
            AgainstDto::IntervalS => "interval_s",
            AgainstDto::LambdaBar => "lambda_bar",
        }
    }
}

/// A vertex of the almost-sure curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VertexDto {
    /// The interval, seconds.
    pub interval_s: f64,
    /// The least cost of a policy certified almost surely at it.
    pub cost: f64,
    /// Its communication part.
    pub communication: f64,
    /// Its control part.
    pub control: f64,
}

/// The almost-sure LP's cost from interval 0 to the largest certified one: convex and piecewise
/// linear, exact between its vertices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BreakpointsDto {
    /// `optimal` when every vertex was found; `infeasible` when no positive interval can be
    /// certified; `time_limit` or `numerical_error` keep the vertices found.
    pub status: StatusDto,
    /// The start (interval 0), every breakpoint, and the end (the largest certified interval).
    pub vertices: Vec<VertexDto>,
}

impl From<&Curve> for BreakpointsDto {
    fn from(c: &Curve) -> Self {
        Self {
            status: c.status.into(),
            vertices: c
                .vertices
                .iter()
                .map(|v| VertexDto {
                    interval_s: v.interval_s,
                    cost: v.total_cost(),
                    communication: v.cost.0,
                    control: v.cost.1,
                })
                .collect(),
        }
    }
}

/// One weighted design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ParetoPointDto {
    /// The weight `w` on communication (`1 - w` on control).
    pub weight: f64,
    /// How the solve ended.
    pub status: StatusDto,
    /// The policy's communication cost, unweighted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub communication: Option<f64>,
    /// Its control cost, unweighted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<f64>,
}

/// The Pareto front of communication against control cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ParetoDto {
    /// The series the designs use (the request's method and certificate).
    pub series: SeriesDto,
    /// Every weighted design.
    pub points: Vec<ParetoPointDto>,
    /// The indices of the non-dominated points, by increasing communication cost.
    pub front: Vec<usize>,
}

impl ParetoDto {
    /// The designs `solved` at `weights`, with their own costs `own` and the indices of the
    /// non-dominated ones `front` ([`crate::study::weighted_front`]).
    pub fn new(
        series: &StudySeries,
        weights: &[f64],
        solved: &[Codesign],
        own: &[Option<(f64, f64)>],
        front: Vec<usize>,
    ) -> Self {
        let points = weights
            .iter()
            .zip(solved)
            .zip(own)
            .map(|((&w, out), c)| ParetoPointDto {
                weight: w,
                status: out.status.into(),
                communication: c.map(|c| c.0),
                control: c.map(|c| c.1),
            })
            .collect();
        Self {
            series: series.into(),
            front,
            points,
        }
    }
}

/// The answer of a trade-off study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TradeoffResponse {
    /// `interval_s` or `lambda_bar`.
    pub against: AgainstDto,
    /// The series: one per method and certificate.
    pub series: Vec<SeriesDto>,
    /// The cost at every value, per series (`values` holds the one value).
    pub points: Vec<SweepPointDto>,
    /// With a plant: the almost-sure LP's exact curve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub breakpoints: Option<BreakpointsDto>,
    /// When asked for: the Pareto front.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pareto: Option<ParetoDto>,
    /// Wall-clock time of the study, milliseconds.
    pub elapsed_ms: f64,
}

impl TradeoffResponse {
    fn parameter(&self) -> &'static str {
        match self.against {
            AgainstDto::IntervalS => "interval_s",
            AgainstDto::LambdaBar => "lambda_bar",
        }
    }
}

impl Tabular for TradeoffResponse {
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        match query.plot.as_deref().unwrap_or("cost") {
            "cost" => {
                let layout = query.layout()?;
                let rows: Vec<&[StudyResultDto]> =
                    self.points.iter().map(|p| p.results.as_slice()).collect();
                let values: Vec<&[f64]> = self.points.iter().map(|p| p.values.as_slice()).collect();
                let parameters = vec![self.parameter().to_string()];
                Ok(study_table(parameters, &values, &self.series, &rows).to_table(layout))
            }
            "breakpoints" => {
                query.wide_only()?;
                let b = self.breakpoints.as_ref().ok_or_else(no_breakpoints)?;
                let mut table = Table::new(
                    ["interval_s", "cost", "communication", "control"]
                        .map(String::from)
                        .to_vec(),
                );
                for v in &b.vertices {
                    table.push(
                        [v.interval_s, v.cost, v.communication, v.control]
                            .map(|x| number(Some(x)))
                            .to_vec(),
                    );
                }
                Ok(table)
            }
            "pareto" => {
                query.wide_only()?;
                let p = self.pareto.as_ref().ok_or_else(no_pareto)?;
                let mut table = Table::new(
                    ["weight", "status", "communication", "control", "on_front"]
                        .map(String::from)
                        .to_vec(),
                );
                for (i, q) in p.points.iter().enumerate() {
                    table.push(vec![
                        number(Some(q.weight)),
                        wire(q.status),
                        number(q.communication),
                        number(q.control),
                        p.front.contains(&i).to_string(),
                    ]);
                }
                Ok(table)
            }
            other => Err(unknown_plot(other)),
        }
    }

    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError> {
        let chart = match query.plot.as_deref().unwrap_or("cost") {
            "cost" => {
                let mut series: Vec<Series> = Vec::new();
                if let Some(b) = &self.breakpoints
                    && self.against == AgainstDto::IntervalS
                {
                    let points = b.vertices.iter().map(|v| (v.interval_s, v.cost)).collect();
                    series.push(Series {
                        marker: Marker::Line,
                        fill_above: true,
                        ..Series::new("almost_sure LP, exact curve", points)
                    });
                }
                for (k, s) in self.series.iter().enumerate() {
                    let values = self.points.iter().map(|p| (p.values[0], p.results[k].cost));
                    series.push(Series::with_gaps(s.name.clone(), values));
                }
                Chart {
                    title: if self.breakpoints.is_some() {
                        format!(
                            "Optimal cost against {} (shaded: feasible almost surely)",
                            self.parameter()
                        )
                    } else {
                        format!("Optimal cost against {}", self.parameter())
                    },
                    x_label: axis_label(self.parameter()),
                    y_label: "long-run cost per transmission".into(),
                    log_y: false,
                    series,
                }
            }
            "pareto" => {
                let p = self.pareto.as_ref().ok_or_else(no_pareto)?;
                let all = p
                    .points
                    .iter()
                    .filter_map(|q| q.communication.zip(q.control))
                    .collect();
                let front = p
                    .front
                    .iter()
                    .filter_map(|&i| p.points[i].communication.zip(p.points[i].control))
                    .collect();
                Chart {
                    title: format!("Communication against control cost ({})", p.series.name),
                    x_label: "communication cost per transmission".into(),
                    y_label: "control cost per transmission".into(),
                    log_y: false,
                    series: vec![
                        Series {
                            marker: Marker::Points,
                            ..Series::new("weighted designs", all)
                        },
                        Series {
                            marker: Marker::Line,
                            ..Series::new("Pareto front", front)
                        },
                    ],
                }
            }
            "mati" => mati_chart(
                &self.series,
                &self.points,
                pick_series(&self.series, query)?,
                axis_label(self.parameter()),
            ),
            other => return Err(unknown_plot(other)),
        };
        Ok(chart.to_svg()?)
    }
}

fn unknown_plot(other: &str) -> ApiError {
    bad_query(
        "plot",
        format!("unknown plot {other:?}; a trade-off has cost, breakpoints (CSV), pareto or mati"),
    )
}

fn no_breakpoints() -> ApiError {
    bad_query(
        "plot",
        "this answer has no breakpoints: they need a plant (the almost-sure certificate)".into(),
    )
}

fn no_pareto() -> ApiError {
    bad_query(
        "plot",
        "this answer has no Pareto front: ask for one with tradeoff.pareto".into(),
    )
}
