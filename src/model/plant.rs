//! The linear plant `x' = A x + B u` with state feedback `u = K xhat`, and the growth rates of its
//! estimation error `e' = A e` that the certificates for linear plants use (mathematics section 9).

use nalgebra::DMatrix;

use super::{ValidationError, eigenvalues};

/// The growth rate `L_b` of the quantizer's box between transmissions: `xi` grows by
/// `exp(L_b T)` over an interval `T`. Any `L_b >= mu_inf(A)` keeps the box around `x`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Growth {
    /// `||A||_inf`, the largest absolute row sum (the paper's quantizer).
    #[default]
    Norm,
    /// `mu_inf(A) = max_i (a_ii + sum_{j != i} |a_ij|)`, the log-norm: the least rate that keeps
    /// the box around `x`.
    LogNorm,
}

/// Largest `||M T||_1` whose exponential is computed: `e^700` is near the largest `f64`.
pub const MAX_EXPONENT_NORM: f64 = 700.0;

/// Largest state dimension accepted.
pub const MAX_STATE_DIM: usize = 32;

/// A validated plant: `A` (n x n), `B` (n x m), `K` (m x n).
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Feedback gain.
    pub k: DMatrix<f64>,
}

fn matrix(
    field: &str,
    rows: &[Vec<f64>],
    cols: Option<usize>,
) -> Result<DMatrix<f64>, ValidationError> {
    let r = rows.len();
    let c = cols.or_else(|| rows.first().map(Vec::len)).unwrap_or(0);
    if r == 0 || c == 0 {
        return Err(ValidationError::new(
            field,
            "must be a non-empty matrix (rows of numbers)",
        ));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != c {
            return Err(ValidationError::new(
                format!("{field}[{i}]"),
                format!("has {} entries, expected {c}", row.len()),
            ));
        }
        if let Some(v) = row.iter().find(|v| !v.is_finite()) {
            return Err(ValidationError::new(
                format!("{field}[{i}]"),
                format!("{v} is not finite"),
            ));
        }
    }
    Ok(DMatrix::from_fn(r, c, |i, j| rows[i][j]))
}

impl Plant {
    /// Checks the matrices (row-major) found at `plant.A`, `plant.B`, `plant.K`.
    pub fn parse(a: &[Vec<f64>], b: &[Vec<f64>], k: &[Vec<f64>]) -> Result<Self, ValidationError> {
        let a = matrix("plant.A", a, None)?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(ValidationError::new(
                "plant.A",
                format!("must be square, got {n} x {}", a.ncols()),
            ));
        }
        if n > MAX_STATE_DIM {
            return Err(ValidationError::new(
                "plant.A",
                format!("state dimension {n} exceeds this service's limit of {MAX_STATE_DIM}"),
            ));
        }
        let b = matrix("plant.B", b, None)?;
        if b.nrows() != n {
            return Err(ValidationError::new(
                "plant.B",
                format!("must have {n} rows, got {}", b.nrows()),
            ));
        }
        let k = matrix("plant.K", k, Some(n))?;
        if k.nrows() != b.ncols() {
            return Err(ValidationError::new(
                "plant.K",
                format!(
                    "must have {} rows (the columns of B), got {}",
                    b.ncols(),
                    k.nrows()
                ),
            ));
        }
        Ok(Self { a, b, k })
    }

    /// State dimension `n`.
    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    /// `||A||_inf`, the largest absolute row sum: the `L` of Assumption 1 for this plant.
    pub fn a_inf_norm(&self) -> f64 {
        self.a
            .row_iter()
            .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// `mu_inf(A) = max_i (a_ii + sum_{j != i} |a_ij|)`, the infinity log-norm of `A`:
    /// `||e(t)||_inf <= exp(mu_inf(A) t) ||e(0)||_inf` for `e' = A e`.
    pub fn log_norm_inf(&self) -> f64 {
        (0..self.dim())
            .map(|i| {
                let off: f64 = (0..self.dim())
                    .filter(|&j| j != i)
                    .map(|j| self.a[(i, j)].abs())
                    .sum();
                self.a[(i, i)] + off
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The box growth rate `L_b` of `growth`.
    pub fn growth_rate(&self, growth: Growth) -> f64 {
        match growth {
            Growth::Norm => self.a_inf_norm(),
            Growth::LogNorm => self.log_norm_inf(),
        }
    }

    /// The eigenvalue of `A + BK` with the largest real part, as `(re, im)`; `None` when it
    /// cannot be computed (entries so large that `A + BK` overflows).
    pub fn slowest_closed_loop_eigenvalue(&self) -> Option<(f64, f64)> {
        let closed = &self.a + &self.b * &self.k;
        eigenvalues(&closed)?
            .into_iter()
            .reduce(|best, z| if z.0 > best.0 { z } else { best })
    }

    /// Checks that `A + BK` is Hurwitz (every eigenvalue in the open left half-plane), as the
    /// certificates for linear plants need: with it, a vanishing estimation error brings `x` to 0.
    pub fn check_stabilising(&self) -> Result<(), ValidationError> {
        let Some((re, im)) = self.slowest_closed_loop_eigenvalue() else {
            return Err(ValidationError::new(
                "plant.K",
                "the eigenvalues of A + BK cannot be computed: its entries overflow",
            ));
        };
        if re.is_finite() && re < 0.0 {
            return Ok(());
        }
        Err(ValidationError::new(
            "plant.K",
            format!(
                "A + BK must be Hurwitz so that the loop is stable without quantization, but it has the eigenvalue {re} {sign} {abs}i",
                sign = if im < 0.0 { "-" } else { "+" },
                abs = im.abs()
            ),
        ))
    }

    /// `expm([[A + BK, -BK], [0, A]] T)`, which advances the state and the estimation error
    /// `(x, e)`, `e = x - xhat`, exactly over an interval `T` between transmissions: `x' = A x +
    /// B K xhat = (A + BK) x - BK e` and `e' = A e`. In these coordinates nothing cancels: the
    /// error is carried as itself, not as the difference of two nearly equal vectors, so it stays
    /// accurate however small the box becomes next to the state. Row-major, `2n x 2n`; the
    /// lower-left block is exactly zero (the error does not see the state). `None` when `||M T||_1`
    /// of that block matrix exceeds [`MAX_EXPONENT_NORM`] (or overflows): its exponential would
    /// overflow, and the scaling-and-squaring of an infinite norm would not end.
    pub fn transition(&self, interval_s: f64) -> Option<Vec<f64>> {
        let n = self.dim();
        let bk = &self.b * &self.k;
        let mut block = DMatrix::zeros(2 * n, 2 * n);
        block.view_mut((0, 0), (n, n)).copy_from(&(&self.a + &bk));
        block.view_mut((0, n), (n, n)).copy_from(&(-&bk));
        block.view_mut((n, n), (n, n)).copy_from(&self.a);
        let scaled = block * interval_s;
        let norm = scaled
            .column_iter()
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        if !(norm.is_finite() && norm <= MAX_EXPONENT_NORM) {
            return None;
        }
        let phi = scaled.exp();
        Some(
            (0..2 * n)
                .flat_map(|i| (0..2 * n).map(move |j| (i, j)))
                // The exponential of a block upper-triangular matrix is block upper-triangular;
                // the solve inside Pade's approximant may leave round-off there.
                .map(|(i, j)| if i >= n && j < n { 0.0 } else { phi[(i, j)] })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discretisation_of_a_scalar_loop() {
        // x' = (a + b k) x - b k e; e' = a e.
        let plant = Plant::parse(&[vec![0.5]], &[vec![1.0]], &[vec![-2.0]]).unwrap();
        let phi = plant.transition(0.1).unwrap();
        let (a, bk) = (0.5_f64, -2.0_f64);
        assert!((phi[0] - ((a + bk) * 0.1).exp()).abs() < 1e-14);
        assert_eq!(phi[2], 0.0);
        assert!((phi[3] - (a * 0.1).exp()).abs() < 1e-14);
        // The off-diagonal term: -bk (e^{(a+bk)T} - e^{aT}) / bk.
        let expected = (a * 0.1).exp() - ((a + bk) * 0.1).exp();
        assert!((phi[1] - expected).abs() < 1e-14);
    }

    /// The paper's batch reactor.
    fn batch_reactor() -> Plant {
        Plant::parse(
            &[
                vec![1.38, -0.2077, 6.715, -5.676],
                vec![-0.5814, -4.29, 0.0, 0.675],
                vec![1.067, 4.273, -6.654, 5.893],
                vec![0.048, 4.273, 1.343, -2.104],
            ],
            &[
                vec![0.0, 0.0],
                vec![5.679, 0.0],
                vec![1.136, -3.146],
                vec![1.136, 0.0],
            ],
            &[
                vec![0.6961, 0.8133, 0.5639, -1.8492],
                vec![2.6908, 1.1764, -1.2762, 0.9968],
            ],
        )
        .unwrap()
    }

    #[test]
    fn batch_reactor_growth_rates() {
        let plant = batch_reactor();
        assert!((plant.growth_rate(Growth::Norm) - 17.887).abs() < 1e-12);
        // mathematics section 9: mu_inf(A) = 13.9787 (row 1: 1.38 + 0.2077 + 6.715 + 5.676).
        assert!((plant.growth_rate(Growth::LogNorm) - 13.9787).abs() < 1e-12);
        assert!(plant.check_stabilising().is_ok());
        assert!(plant.slowest_closed_loop_eigenvalue().unwrap().0 < 0.0);
    }

    #[test]
    fn a_non_stabilising_gain_is_named() {
        let plant = Plant::parse(&[vec![0.5]], &[vec![1.0]], &[vec![0.25]]).unwrap();
        let err = plant.check_stabilising().unwrap_err();
        assert_eq!(err.field, "plant.K");
        assert!(
            err.message.contains("eigenvalue 0.75 + 0i"),
            "{}",
            err.message
        );
    }

    #[test]
    fn a_transition_that_would_overflow_is_refused() {
        let plant = Plant::parse(&[vec![1e300]], &[vec![1.0]], &[vec![-2.0]]).unwrap();
        assert_eq!(plant.transition(0.01), None);
        let fast = Plant::parse(&[vec![1e5]], &[vec![1.0]], &[vec![-2e5]]).unwrap();
        assert_eq!(fast.transition(0.01), None);
        assert!(fast.transition(1e-4).is_some());
    }

    #[test]
    fn rejects_mismatched_shapes() {
        let err =
            Plant::parse(&[vec![1.0, 0.0], vec![0.0]], &[vec![1.0]], &[vec![1.0]]).unwrap_err();
        assert_eq!(err.field, "plant.A[1]");
        let err = Plant::parse(&[vec![1.0]], &[vec![1.0], vec![2.0]], &[vec![1.0]]).unwrap_err();
        assert_eq!(err.field, "plant.B");
    }
}
