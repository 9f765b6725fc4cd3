//! The constraint rows `A v + s = b` of a clarabel problem, assembled one row at a time.

use clarabel::algebra::CscMatrix;

/// Rows of `A` (as triplets) and their right-hand sides `b`.
#[derive(Debug, Default)]
pub(crate) struct ConicRows {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    /// Right-hand sides, one per row.
    pub b: Vec<f64>,
}

impl ConicRows {
    /// Appends the row `sum coef * v[col]` with right-hand side `rhs`.
    pub fn push(&mut self, terms: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        let row = self.b.len();
        for (col, coef) in terms {
            self.rows.push(row);
            self.cols.push(col);
            self.vals.push(coef);
        }
        self.b.push(rhs);
    }

    /// Rows so far.
    pub fn len(&self) -> usize {
        self.b.len()
    }

    /// `A` with `n_cols` columns, and `b`.
    pub fn into_parts(self, n_cols: usize) -> (CscMatrix<f64>, Vec<f64>) {
        let m = self.b.len();
        (
            CscMatrix::new_from_triplets(m, n_cols, self.rows, self.cols, self.vals),
            self.b,
        )
    }
}
