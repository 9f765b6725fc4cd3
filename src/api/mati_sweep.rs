//! `POST /v1/simulate/mati/sweep`: the empirical MATI against every certificate's sufficient one
//! across channel conditions (the paper's Fig. 4), as JSON, CSV or SVG.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::simulate::SimulateMatiResponse;
use super::sweep::axis_label;
use crate::api::series::wire;
use crate::api::{ApiError, PlotQuery, Tabular, bad_query};
use crate::render::{Chart, Marker, Series, Table, number};
use crate::sim::{MatiSearch, Simulation};

/// Most points of one MATI sweep: each is a whole search.
pub const MAX_MATI_POINTS: usize = 64;

/// The search at one value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MatiSweepPointDto {
    /// The parameter's value.
    pub value: f64,
    /// The smallest `lambda_bar` the rate chain meets at this value (Theorem 1's condition).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// Each certificate's sufficient MATI at this value, seconds: `theorem1` at
    /// `required_lambda_bar` (with `zeta`), and the box-quantizer loop's `almost_sure`,
    /// `first_moment` and `mean_square`, with the box's own factors `2^-bits`.
    pub sufficient_mati_s: IndexMap<String, f64>,
    /// The empirical search, as `/v1/simulate/mati` answers it.
    pub search: SimulateMatiResponse,
}

impl MatiSweepPointDto {
    /// The point at `value` of `sim`, searched as `search`, with the chain's required level and
    /// every certificate's sufficient MATI.
    pub fn new(
        value: f64,
        sim: &Simulation,
        search: &MatiSearch,
        required_lambda_bar: Option<f64>,
        sufficient: &[(&str, f64)],
    ) -> Self {
        Self {
            value,
            required_lambda_bar,
            sufficient_mati_s: sufficient
                .iter()
                .map(|&(n, t)| (n.to_string(), t))
                .collect(),
            search: SimulateMatiResponse::new(sim, search),
        }
    }
}

/// The answer of a MATI sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MatiSweepResponse {
    /// The parameter swept, as given.
    pub parameter: String,
    /// Every point, in the order of the values.
    pub points: Vec<MatiSweepPointDto>,
}

impl MatiSweepResponse {
    fn certificates(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for p in &self.points {
            for c in p.sufficient_mati_s.keys() {
                if !names.contains(c) {
                    names.push(c.clone());
                }
            }
        }
        names
    }
}

impl Tabular for MatiSweepResponse {
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        query.wide_only()?;
        let certificates = self.certificates();
        let header = [
            self.parameter.as_str(),
            "status",
            "empirical_mati_s",
            "required_lambda_bar",
        ]
        .map(String::from)
        .into_iter()
        .chain(
            certificates
                .iter()
                .map(|c| format!("sufficient_mati_s.{c}")),
        )
        .collect();
        let mut table = Table::new(header);
        for p in &self.points {
            let mut row = vec![
                number(Some(p.value)),
                wire(p.search.status),
                number(p.search.empirical_mati_s),
                number(p.required_lambda_bar),
            ];
            row.extend(
                certificates
                    .iter()
                    .map(|c| number(p.sufficient_mati_s.get(c).copied())),
            );
            table.push(row);
        }
        Ok(table)
    }

    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError> {
        if let Some(plot) = query.plot.as_deref().filter(|p| *p != "mati") {
            return Err(bad_query(
                "plot",
                format!("unknown plot {plot:?}; a MATI sweep draws mati"),
            ));
        }
        let mut series = vec![Series {
            marker: Marker::LineAndPoints,
            ..Series::new(
                "empirical (Monte Carlo)",
                self.points
                    .iter()
                    .filter_map(|p| p.search.empirical_mati_s.map(|m| (p.value, m)))
                    .collect(),
            )
        }];
        for c in self.certificates() {
            let values = self
                .points
                .iter()
                .map(|p| (p.value, p.sufficient_mati_s.get(&c).copied()));
            series.push(Series::with_gaps(format!("sufficient: {c}"), values));
        }
        Chart {
            title: "Sufficient against empirical MATI".into(),
            x_label: axis_label(&self.parameter),
            y_label: "MATI (s)".into(),
            log_y: true,
            series,
        }
        .to_svg()
        .map_err(ApiError::from)
    }
}
