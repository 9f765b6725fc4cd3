//! A study's results as a table, in either layout: wide (one row per point, a column per
//! series and quantity, as a spreadsheet reads it) or long (one row per point, series and
//! quantity, as pandas or R read tidy data).

use super::csv::Table;

/// How a study's table is laid out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Layout {
    /// One row per point: the point's parameters, then `series.quantity` columns.
    #[default]
    Wide,
    /// One row per value: `point, <parameters>, series, quantity, value`.
    Long,
}

/// A study's points (their parameters) and, for each series, its quantities at every point.
///
/// Quantities are kept in the order they are first added, across all series, so that every
/// series lists its columns in the same order; a quantity a series never has a value for is
/// left out of that series.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyTable {
    parameters: Vec<String>,
    points: Vec<Vec<String>>,
    series: Vec<String>,
    quantities: Vec<String>,
    /// `values[series][quantity][point]`, empty where absent.
    values: Vec<Vec<Vec<String>>>,
}

impl StudyTable {
    /// A table of these parameters over these points (each point's parameter fields).
    pub fn new(parameters: Vec<String>, points: Vec<Vec<String>>) -> Self {
        Self {
            parameters,
            points,
            ..Self::default()
        }
    }

    /// Sets `quantity` of `series` at every point (`fields`, one per point, empty where absent).
    pub fn set(&mut self, series: &str, quantity: &str, fields: Vec<String>) {
        let s = self.index_of_series(series);
        let q = self.index_of_quantity(quantity);
        let mut fields = fields;
        fields.resize(self.points.len(), String::new());
        self.values[s][q] = fields;
    }

    /// Declares `quantity` (its place in the column order) before any series sets it.
    pub fn declare(&mut self, quantity: &str) {
        self.index_of_quantity(quantity);
    }

    /// The place of `quantity` in the column order, given it at the end if it has none yet.
    fn index_of_quantity(&mut self, quantity: &str) -> usize {
        match self.quantities.iter().position(|x| x == quantity) {
            Some(q) => q,
            None => {
                self.quantities.push(quantity.to_string());
                for v in &mut self.values {
                    v.push(Vec::new());
                }
                self.quantities.len() - 1
            }
        }
    }

    fn index_of_series(&mut self, series: &str) -> usize {
        match self.series.iter().position(|x| x == series) {
            Some(s) => s,
            None => {
                self.series.push(series.to_string());
                self.values.push(vec![Vec::new(); self.quantities.len()]);
                self.series.len() - 1
            }
        }
    }

    /// The (series, quantity) columns that hold a value somewhere, series by series.
    fn columns(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.series.len()).flat_map(move |s| {
            (0..self.quantities.len())
                .filter(move |&q| self.values[s][q].iter().any(|f| !f.is_empty()))
                .map(move |q| (s, q))
        })
    }

    /// The table in `layout`.
    pub fn to_table(&self, layout: Layout) -> Table {
        match layout {
            Layout::Wide => self.wide(),
            Layout::Long => self.long(),
        }
    }

    fn wide(&self) -> Table {
        let columns: Vec<(usize, usize)> = self.columns().collect();
        let header = self.parameters.iter().cloned().chain(
            columns
                .iter()
                .map(|&(s, q)| format!("{}.{}", self.series[s], self.quantities[q])),
        );
        let mut table = Table::new(header.collect());
        for (i, point) in self.points.iter().enumerate() {
            let values = columns.iter().map(|&(s, q)| self.values[s][q][i].clone());
            table.push(point.iter().cloned().chain(values).collect());
        }
        table
    }

    fn long(&self) -> Table {
        let header = std::iter::once("point".to_string())
            .chain(self.parameters.iter().cloned())
            .chain(["series", "quantity", "value"].map(String::from));
        let mut table = Table::new(header.collect());
        let columns: Vec<(usize, usize)> = self.columns().collect();
        for (i, point) in self.points.iter().enumerate() {
            for &(s, q) in &columns {
                let value = &self.values[s][q][i];
                if value.is_empty() {
                    continue;
                }
                let row = std::iter::once((i + 1).to_string())
                    .chain(point.iter().cloned())
                    .chain([
                        self.series[s].clone(),
                        self.quantities[q].clone(),
                        value.clone(),
                    ]);
                table.push(row.collect());
            }
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// Two series that met their quantities in different orders: both list them in one order,
    /// a quantity empty everywhere is no column, and the long layout has a row per value.
    fn study() -> StudyTable {
        let mut t = StudyTable::new(strings(&["w"]), vec![strings(&["0.5"]), strings(&["1.0"])]);
        t.declare("status");
        t.set("exact", "status", strings(&["optimal", "infeasible"]));
        t.set("exact", "cost", strings(&["1.25", ""]));
        t.set("exact", "gap", strings(&["", ""]));
        t.set("lp", "mati_s.a", strings(&["0.1", "0.2"]));
        t.set("lp", "cost", strings(&["1.5", "1.75"]));
        t.set("lp", "status", strings(&["optimal", "optimal"]));
        t
    }

    #[test]
    fn wide_columns_keep_one_order_and_drop_empty_ones() {
        let csv = study().to_table(Layout::Wide).to_csv();
        assert_eq!(
            csv,
            "w,exact.status,exact.cost,lp.status,lp.cost,lp.mati_s.a\r\n\
             0.5,optimal,1.25,optimal,1.5,0.1\r\n\
             1.0,infeasible,,optimal,1.75,0.2\r\n"
        );
    }

    #[test]
    fn long_rows_are_one_per_value() {
        let csv = study().to_table(Layout::Long).to_csv();
        assert_eq!(
            csv,
            "point,w,series,quantity,value\r\n\
             1,0.5,exact,status,optimal\r\n\
             1,0.5,exact,cost,1.25\r\n\
             1,0.5,lp,status,optimal\r\n\
             1,0.5,lp,cost,1.5\r\n\
             1,0.5,lp,mati_s.a,0.1\r\n\
             2,1.0,exact,status,infeasible\r\n\
             2,1.0,lp,status,optimal\r\n\
             2,1.0,lp,cost,1.75\r\n\
             2,1.0,lp,mati_s.a,0.2\r\n"
        );
    }
}
