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
use crate::render::{Chart, Series, StudyTable, Table, number};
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FloorSeriesDto {
    /// Its name: the method's.
    pub name: String,
    /// The method.
    pub method: FloorMethodDto,
}

/// What one point's design gives one loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FloorSweepPointDto {
    /// The parameters' values, in the order of `parameters`.
    pub values: Vec<f64>,
    /// One result per series, in the order of `series`.
    pub results: Vec<FloorStudyResultDto>,
}

/// The answer of a floor's sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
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

    /// The series `name` of `f` over the points of series `k`: a point where it has a value, a
    /// cross where it has none.
    fn line(
        &self,
        name: &str,
        k: usize,
        f: impl Fn(&FloorStudyResultDto) -> Option<f64>,
    ) -> Series {
        let values = self.points.iter().map(|p| (p.values[0], f(&p.results[k])));
        Series::with_gaps(name, values)
    }
}

fn svg(chart: Chart) -> Result<String, ApiError> {
    Ok(chart.to_svg()?)
}

impl Tabular for FloorSweepResponse {
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        let layout = query.layout()?;
        let points = self
            .points
            .iter()
            .map(|p| p.values.iter().map(|v| number(Some(*v))).collect())
            .collect();
        let mut table = StudyTable::new(self.parameters.clone(), points);
        for q in ["status", "cost", "control_cost", "lower_bound", "gap"] {
            table.declare(q);
        }
        // Every key probability of any series, so that each series lists them in one order.
        let mut probs: Vec<(&String, &String)> = Vec::new();
        for p in &self.points {
            for r in &p.results {
                for (row, entries) in r.control.iter().flatten() {
                    for col in entries.keys() {
                        if !probs.contains(&(row, col)) {
                            probs.push((row, col));
                        }
                    }
                }
            }
        }
        for (k, s) in self.series.iter().enumerate() {
            let n = &s.name;
            let results: Vec<&FloorStudyResultDto> =
                self.points.iter().map(|p| &p.results[k]).collect();
            let column = |f: &dyn Fn(&FloorStudyResultDto) -> String| -> Vec<String> {
                results.iter().map(|r| f(r)).collect()
            };
            table.set(n, "status", column(&|r| crate::api::series::wire(r.status)));
            table.set(n, "cost", column(&|r| number(r.cost)));
            table.set(n, "control_cost", column(&|r| number(r.control_cost)));
            table.set(n, "lower_bound", column(&|r| number(r.lower_bound)));
            table.set(n, "gap", column(&|r| number(r.gap)));
            let verified = |r: &FloorStudyResultDto| r.verified.map(|v| v.to_string());
            table.set(n, "verified", column(&|r| verified(r).unwrap_or_default()));
            table.set(n, "nodes", column(&|r| r.nodes.to_string()));
            for name in &self.loops {
                type Of = fn(&FloorStudyLoopDto) -> f64;
                let fields: [(&str, Of); 4] = [
                    ("communication_cost", |l| l.communication_cost),
                    ("weighted_cost", |l| l.weighted_cost),
                    ("mati_s", |l| l.mati_s),
                    ("interval_s", |l| l.interval_s),
                ];
                for (f, of) in fields {
                    let value = |r: &FloorStudyResultDto| {
                        number(r.loops.iter().find(|l| &l.name == name).map(of))
                    };
                    table.set(n, &format!("{name}.{f}"), column(&value));
                }
            }
            for &(row, col) in &probs {
                let value = |r: &FloorStudyResultDto| {
                    number(
                        r.control
                            .as_ref()
                            .and_then(|t| t.get(row)?.get(col).copied()),
                    )
                };
                table.set(n, &format!("policy.control.{row}.{col}"), column(&value));
            }
        }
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
                title: format!("Floor cost against {}", axis_label(&self.parameters[0])),
                x_label,
                y_label: "long-run cost per transmission".into(),
                log_y: false,
                series: self
                    .series
                    .iter()
                    .enumerate()
                    .map(|(k, s)| self.line(&s.name, k, |r| r.cost))
                    .collect(),
            }),
            "mati" => {
                let k = self.pick(query)?;
                let of = |name: &str, f: fn(&FloorStudyLoopDto) -> f64| {
                    self.line(name, k, |r| r.loops.iter().find(|l| l.name == name).map(f))
                };
                svg(Chart {
                    title: format!("Certified MATI of each loop ({})", self.series[k].name),
                    x_label,
                    y_label: "MATI (s)".into(),
                    log_y: false,
                    series: self.loops.iter().map(|l| of(l, |d| d.mati_s)).collect(),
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
                        axis_label(&self.parameters[0]),
                        self.series[k].name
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
