//! Eigenvalues of small dense matrices, with an iteration cap: nalgebra's plain
//! `complex_eigenvalues` iterates without bound, which a matrix with huge or non-finite entries
//! can turn into a hang.

use nalgebra::{DMatrix, Schur};

/// QR iterations allowed per row before a matrix's eigenvalues count as not computable.
const ITERATIONS_PER_ROW: usize = 200;

/// The eigenvalues of `m` as `(re, im)`, or `None` when an entry is not finite or the Schur
/// iteration does not converge within its cap.
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<(f64, f64)>> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let cap = ITERATIONS_PER_ROW * m.nrows().max(1);
    let schur = Schur::try_new(m.clone(), f64::EPSILON, cap)?;
    let values: Vec<(f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    values
        .iter()
        .all(|(re, im)| re.is_finite() && im.is_finite())
        .then_some(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotation_and_a_diagonal() {
        let rotation = DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]);
        let mut eig = eigenvalues(&rotation).unwrap();
        eig.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert!((eig[0].1 + 1.0).abs() < 1e-12 && (eig[1].1 - 1.0).abs() < 1e-12);
        let diagonal = DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, -2.0]);
        assert_eq!(eigenvalues(&diagonal).unwrap().len(), 2);
    }

    #[test]
    fn non_finite_entries_have_no_eigenvalues() {
        let m = DMatrix::from_row_slice(2, 2, &[f64::INFINITY, 1.0, 0.0, 1.0]);
        assert_eq!(eigenvalues(&m), None);
    }
}
