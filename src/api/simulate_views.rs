//! The simulation answers as tables and charts: `/v1/simulate`'s envelopes over time (the
//! paper's Fig. 3) and `/v1/simulate/mati`'s probes.

use super::simulate::{ProbeDto, SimulateMatiResponse, SimulateResponse};
use crate::api::{ApiError, PlotQuery, Tabular, bad_query};
use crate::render::{Chart, Marker, Series, Table, number};

fn only_plot(query: &PlotQuery, name: &str, route: &str) -> Result<(), ApiError> {
    match query.plot.as_deref() {
        None => Ok(()),
        Some(p) if p == name => Ok(()),
        Some(p) => Err(bad_query(
            "plot",
            format!("unknown plot {p:?}; {route} draws {name}"),
        )),
    }
}

impl Tabular for SimulateResponse {
    /// One row per sample time: `||x||_inf`'s max and min, then each component's.
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        query.wide_only()?;
        let n = self.envelope.components.len();
        let header = ["time_s", "max_norm", "min_norm"]
            .map(String::from)
            .into_iter()
            .chain((0..n).flat_map(|i| [format!("x{}_max", i + 1), format!("x{}_min", i + 1)]))
            .collect();
        let mut table = Table::new(header);
        for (k, t) in self.time_s.iter().enumerate() {
            let mut row = vec![
                number(Some(*t)),
                number(self.envelope.max[k]),
                number(self.envelope.min[k]),
            ];
            for c in &self.envelope.components {
                row.push(number(c.max[k]));
                row.push(number(c.min[k]));
            }
            table.push(row);
        }
        Ok(table)
    }

    /// The max and min of `||x||_inf` over the runs, on a log axis (Fig. 3).
    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError> {
        only_plot(query, "envelope", "/v1/simulate")?;
        let line = |name: &str, values: &[Option<f64>]| Series {
            marker: Marker::Line,
            ..Series::new(
                name,
                self.time_s
                    .iter()
                    .zip(values)
                    .filter_map(|(t, v)| v.map(|v| (*t, v)))
                    .collect(),
            )
        };
        Chart {
            title: format!(
                "Envelope of |x| over {} runs at T = {} s ({} diverged)",
                self.runs, self.interval_s, self.diverged_runs
            ),
            x_label: "time (s)".into(),
            y_label: "||x||_inf (log scale)".into(),
            log_y: true,
            series: vec![
                line("max over runs", &self.envelope.max),
                line("min over runs", &self.envelope.min),
            ],
        }
        .to_svg()
        .map_err(ApiError::from)
    }
}

impl SimulateMatiResponse {
    /// The probes by interval, the order the table and the chart show them in, each with its
    /// place in the search (from 0).
    fn probes_by_interval(&self) -> Vec<(usize, &ProbeDto)> {
        let mut probes: Vec<(usize, &ProbeDto)> = self.probes.iter().enumerate().collect();
        probes.sort_by(|a, b| a.1.interval_s.total_cmp(&b.1.interval_s));
        probes
    }
}

impl Tabular for SimulateMatiResponse {
    /// One row per probe, by interval (as a chart or a spreadsheet reads them), with `probe`
    /// its place in the search's order, from 1.
    fn table(&self, query: &PlotQuery) -> Result<Table, ApiError> {
        query.wide_only()?;
        let mut table = Table::new(
            ["interval_s", "diverged_fraction", "probe"]
                .map(String::from)
                .to_vec(),
        );
        for (k, p) in self.probes_by_interval() {
            table.push(vec![
                number(Some(p.interval_s)),
                number(Some(p.diverged_fraction)),
                (k + 1).to_string(),
            ]);
        }
        Ok(table)
    }

    /// The share of diverged runs at each probe, with the empirical and the sufficient MATI
    /// marked.
    fn chart(&self, query: &PlotQuery) -> Result<String, ApiError> {
        only_plot(query, "probes", "/v1/simulate/mati")?;
        let probes: Vec<(f64, f64)> = self
            .probes_by_interval()
            .into_iter()
            .map(|(_, p)| (p.interval_s, p.diverged_fraction))
            .collect();
        let mark = |name: String, t: f64| Series {
            marker: Marker::Line,
            ..Series::new(name, vec![(t, 0.0), (t, 1.0)])
        };
        let mut series = vec![Series {
            marker: Marker::Points,
            ..Series::new("probes", probes)
        }];
        if let Some(t) = self.empirical_mati_s {
            series.push(mark(format!("empirical MATI {t:.4} s"), t));
        }
        if let Some(t) = self.sufficient_mati_s {
            series.push(mark(format!("Theorem 1 MATI {t:.4} s"), t));
        }
        Chart {
            title: "Empirical MATI search".into(),
            x_label: "transmission interval (s)".into(),
            y_label: "share of runs that diverged".into(),
            log_y: false,
            series,
        }
        .to_svg()
        .map_err(ApiError::from)
    }
}
