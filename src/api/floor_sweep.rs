//! `POST /v1/floor/sweep`: a floor co-design solved at every value of one number of the request
//! (a JSON Pointer into `loops[i]` or the environment), or on a grid of two; as JSON, CSV or SVG.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::codesign::{OptionsDto, StatusDto};
use super::floor::{FloorLoopDto, FloorMethodDto};
use super::spec::EnvironmentDto;
use super::sweep::{SweepAxisDto, axis_label, cost_heatmap, pick_named, policy_lines};
use super::tables::{Table2, table2};
use crate::api::{ApiError, PlotQuery, Tabular, bad_query};
use crate::model::Distribution;
use crate::render::{Chart, Series, Table, number};
use crate::solve::{Floor, FloorDesign};

/// What a floor's sweep varies: one number of the request (`parameter` with `values`, or
/// `from`, `to`, `steps`), or a grid of two (`parameters`), and the methods to solve each
/// point by.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FloorSweepDto {
    /// A JSON Pointer to a number of the request: `/loops/0/stability/interval_s`,
    /// `/loops/1/weight`, `/loops/0/channel/r1/s1/H/r1` (with `complement`),
    /// `/environment/cost/s1/go`.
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
    #[schema(min_items = 1, max_items = 2)]
    pub methods: Option<Vec<FloorMethodDto>>,
    /// Time for the whole sweep, milliseconds; points not solved by then end `time_limit`.
    /// Default and most: the service's `SDMC_MAX_TIME_LIMIT_MS` (60000). Each point also has
    /// `options.time_limit_ms`.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 60000)]
    pub time_limit_ms: Option<u64>,
}

/// A floor co-design request (as for `/v1/floor/codesign`) and the `sweep` to run on it.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::floor_sweep))]
pub struct FloorSweepRequest {
    /// The environment every loop shares.
    pub environment: EnvironmentDto,
    /// The loops.
    #[schema(min_items = 1)]
    pub loops: Vec<FloorLoopDto>,
    /// The method when `sweep.methods` is not given (default `exact`).
    #[serde(default)]
    pub method: Option<FloorMethodDto>,
    /// Limits of each point's solve.
    #[serde(default)]
    pub options: Option<OptionsDto>,
    /// The state the environment starts in (default the first).
    #[serde(default)]
    pub initial_state: Option<String>,
    /// The sweep.
    pub sweep: FloorSweepDto,
}

/// A series of a floor's sweep: one method.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorSeriesDto {
    /// Its name: the method's.
    pub name: String,
    /// The method.
    pub method: FloorMethodDto,
}

/// What one point's design gives one loop.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorStudyLoopDto {
    /// The loop's name.
    pub name: String,
    /// Its long-run communication cost per transmission (unweighted).
    pub communication_cost: f64,
    /// `weight * communication_cost`: its share of the floor's cost.
    pub weighted_cost: f64,
    /// The almost-sure MATI of its rate frequencies, seconds.
    pub mati_s: f64,
    /// The interval it was designed for, seconds (with `maximize_interval`, the largest found).
    pub interval_s: f64,
}

/// One series' answer at one point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorStudyResultDto {
    /// How the solve ended.
    pub status: StatusDto,
    /// The design's long-run cost: control plus every loop's weighted communication.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Its control cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_cost: Option<f64>,
    /// A proven lower bound on every decentralised design's cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<f64>,
    /// `(cost - lower_bound) / cost`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    /// Whether every loop's re-evaluation from the returned policies passed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verified: Option<bool>,
    /// The environment policy, `control[s][a]` = `pi(a | s)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<indexmap::IndexMap<String, indexmap::IndexMap<String, f64>>>,
    /// Per loop, in the request's order (with a policy).
    pub loops: Vec<FloorStudyLoopDto>,
    /// Branch-and-bound nodes whose program was solved.
    pub nodes: u64,
}

impl FloorStudyResultDto {
    /// The result of `design`, solved on `floor`.
    pub fn new(floor: &Floor, design: &FloorDesign) -> Self {
        let env = floor.environment();
        Self {
            status: design.status.into(),
            cost: design.cost,
            control_cost: design.control_cost,
            lower_bound: design.lower_bound,
            gap: design.gap,
            verified: design.verified(),
            control: design.policy.as_ref().map(|p| {
                let dense: Vec<f64> = p
                    .environment
                    .iter()
                    .flat_map(Distribution::to_dense)
                    .collect();
                table2(env.states(), env.actions(), &dense)
            }),
            loops: floor
                .loops
                .iter()
                .zip(&design.loops)
                .enumerate()
                .map(|(i, (l, d))| FloorStudyLoopDto {
                    name: l.name.clone(),
                    communication_cost: d.communication_cost,
                    weighted_cost: l.weight * d.communication_cost,
                    mati_s: d.mati_s,
                    interval_s: design
                        .largest_interval
                        .filter(|b| b.loop_index == i)
                        .map_or(l.interval_s, |b| b.interval_s),
                })
                .collect(),
            nodes: design.nodes,
        }
    }
}

/// One point of a floor's sweep.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorSweepPointDto {
    /// The parameters' values, in the order of `parameters`.
    pub values: Vec<f64>,
    /// One result per series, in the order of `series`.
    pub results: Vec<FloorStudyResultDto>,
}

/// The answer of a floor's sweep.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FloorSweepResponse {
    /// The parameters swept, as given.
    pub parameters: Vec<String>,
    /// The series: one per method.
    pub series: Vec<FloorSeriesDto>,
    /// The floor's loops, in the request's order.
    pub loops: Vec<String>,
    /// Every point, the first parameter outermost on a grid.
    pub points: Vec<FloorSweepPointDto>,
    /// Wall-clock time of the whole sweep, milliseconds.
    pub elapsed_ms: f64,
}

impl FloorSweepResponse {
    fn pick(&self, query: &PlotQuery) -> Result<usize, ApiError> {
        let names: Vec<&str> = self.series.iter().map(|s| s.name.as_str()).collect();
        pick_named(&names, query)
    }

    /// The line of `f` over the points of series `k`, where it has a value.
    fn line(&self, k: usize, f: impl Fn(&FloorStudyResultDto) -> Option<f64>) -> Vec<(f64, f64)> {
        self.points
            .iter()
            .filter_map(|p| f(&p.results[k]).map(|y| (p.values[0], y)))
            .collect()
    }
}

fn svg(chart: Chart) -> Result<String, ApiError> {
    Ok(chart.to_svg()?)
}

impl Tabular for FloorSweepResponse {
    fn table(&self, _: &PlotQuery) -> Result<Table, ApiError> {
        let mut header: Vec<String> = self.parameters.clone();
        let mut rows: Vec<Vec<String>> = self
            .points
            .iter()
            .map(|p| p.values.iter().map(|v| number(Some(*v))).collect())
            .collect();
        for (k, s) in self.series.iter().enumerate() {
            let mut probs: Vec<(String, String)> = Vec::new();
            for p in &self.points {
                for (row, entries) in p.results[k].control.iter().flatten() {
                    for col in entries.keys() {
                        let key = (row.clone(), col.clone());
                        if !probs.contains(&key) {
                            probs.push(key);
                        }
                    }
                }
            }
            let n = &s.name;
            header.extend(
                [
                    "status",
                    "cost",
                    "control_cost",
                    "lower_bound",
                    "gap",
                    "verified",
                    "nodes",
                ]
                .iter()
                .map(|f| format!("{n}.{f}")),
            );
            for l in &self.loops {
                for f in [
                    "communication_cost",
                    "weighted_cost",
                    "mati_s",
                    "interval_s",
                ] {
                    header.push(format!("{n}.{l}.{f}"));
                }
            }
            header.extend(
                probs
                    .iter()
                    .map(|(r, c)| format!("{n}.policy.control.{r}.{c}")),
            );
            for (row, p) in rows.iter_mut().zip(&self.points) {
                let r = &p.results[k];
                row.push(crate::api::series::wire(r.status));
                for v in [r.cost, r.control_cost, r.lower_bound, r.gap] {
                    row.push(number(v));
                }
                row.push(r.verified.map(|v| v.to_string()).unwrap_or_default());
                row.push(r.nodes.to_string());
                for name in &self.loops {
                    let l = r.loops.iter().find(|l| &l.name == name);
                    row.push(number(l.map(|l| l.communication_cost)));
                    row.push(number(l.map(|l| l.weighted_cost)));
                    row.push(number(l.map(|l| l.mati_s)));
                    row.push(number(l.map(|l| l.interval_s)));
                }
                row.extend(probs.iter().map(|(rr, c)| {
                    number(r.control.as_ref().and_then(|t| t.get(rr)?.get(c).copied()))
                }));
            }
        }
        let mut table = Table::new(header);
        for row in rows {
            table.push(row);
        }
        Ok(table)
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
            let k = self.pick(query)?;
            return cost_heatmap(
                format!("Floor cost ({})", self.series[k].name),
                &self.parameters,
                self.points
                    .iter()
                    .map(|p| (p.values[0], p.values[1], p.results[k].cost)),
            );
        }
        let x_label = axis_label(&self.parameters[0]);
        match plot {
            "cost" => svg(Chart {
                title: format!("Floor cost against {}", self.parameters[0]),
                x_label,
                y_label: "long-run cost per transmission".into(),
                log_y: false,
                series: self
                    .series
                    .iter()
                    .enumerate()
                    .map(|(k, s)| Series::new(s.name.clone(), self.line(k, |r| r.cost)))
                    .collect(),
            }),
            "mati" => {
                let k = self.pick(query)?;
                let of = |name: &str, f: fn(&FloorStudyLoopDto) -> f64| {
                    let name = name.to_string();
                    self.line(k, move |r| r.loops.iter().find(|l| l.name == name).map(f))
                };
                svg(Chart {
                    title: format!("Certified MATI of each loop ({})", self.series[k].name),
                    x_label,
                    y_label: "MATI (s)".into(),
                    log_y: false,
                    series: self
                        .loops
                        .iter()
                        .map(|l| Series::new(l.clone(), of(l, |d| d.mati_s)))
                        .collect(),
                })
            }
            "policy" => {
                let k = self.pick(query)?;
                let x: Vec<f64> = self.points.iter().map(|p| p.values[0]).collect();
                let tables: Vec<Option<&Table2>> = self
                    .points
                    .iter()
                    .map(|p| p.results[k].control.as_ref())
                    .collect();
                svg(Chart {
                    title: format!(
                        "Environment policy against {} ({})",
                        self.parameters[0], self.series[k].name
                    ),
                    x_label,
                    y_label: "probability".into(),
                    log_y: false,
                    series: policy_lines("", &x, &tables),
                })
            }
            other => Err(bad_query(
                "plot",
                format!("unknown plot {other:?}; a floor's sweep draws cost, mati or policy"),
            )),
        }
    }
}

/// The loops' names, by position, for the answer.
pub fn loop_names(req: &FloorSweepRequest) -> Vec<String> {
    req.loops.iter().map(|l| l.name.clone()).collect()
}
