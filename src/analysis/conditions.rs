//! The stability conditions on `Pbar` (mathematics section 3), as the smallest admissible `lambda_bar`.

use super::RateTransitions;

/// Slack on `required <= lambda_bar` in every verdict on a level: the levels come from stationary
/// distributions solved by LU and from simplex vertices proven against the data to 1e-9, so a
/// policy within this of the level meets it.
pub const LEVEL_TOLERANCE: f64 = 1e-9;

/// Whether a policy that needs level `required` meets `lambda_bar`, within [`LEVEL_TOLERANCE`].
pub fn meets_level(required: f64, lambda_bar: f64) -> bool {
    required <= lambda_bar + LEVEL_TOLERANCE
}

/// Infinity-norm condition (Theorem 1): `sqrt(max_i lambda_i^2 sum_j Pbar[i][j])`, the smallest
/// `lambda_bar` with `lambda_i^2 sum_j Pbar[i][j] <= lambda_bar^2` for every rate `i`. Columns of
/// rates that never occur are left out.
pub fn required_lambda_bar(lambdas: &[f64], pbar: &RateTransitions) -> f64 {
    let mut into = vec![0.0; lambdas.len()];
    for from in 0..pbar.n_rates() {
        if let Some(row) = pbar.row(from) {
            into.iter_mut().zip(row).for_each(|(acc, p)| *acc += p);
        }
    }
    lambdas
        .iter()
        .zip(&into)
        .map(|(l, sum)| l * l * sum)
        .fold(0.0, f64::max)
        .sqrt()
}

/// One-norm condition (Theorem 4): `sqrt(M max_j sum_i lambda_i^2 Pbar[i][j])`, the smallest
/// `lambda_bar` with `sum_i lambda_i^2 Pbar[i][j] <= lambda_bar^2 / M` for every occurring rate `j`.
pub fn required_lambda_bar_one_norm(lambdas: &[f64], pbar: &RateTransitions) -> f64 {
    let m = lambdas.len() as f64;
    let worst = (0..pbar.n_rates())
        .filter_map(|from| pbar.row(from))
        .map(|row| lambdas.iter().zip(row).map(|(l, p)| l * l * p).sum::<f64>())
        .fold(0.0, f64::max);
    (m * worst).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_check_value() {
        // Pbar = [[0.2, 0.2], [0.8, 0.8]] (to, from): both rates go to r1 w.p. 0.2.
        let pbar = RateTransitions::from_rows(vec![Some(vec![0.2, 0.8]), Some(vec![0.2, 0.8])]);
        let inf = required_lambda_bar(&[1.0, 0.5], &pbar);
        assert!((inf - 0.4_f64.sqrt()).abs() < 1e-15);
        assert!((inf - 0.632456).abs() < 1e-6);
        let one = required_lambda_bar_one_norm(&[1.0, 0.5], &pbar);
        assert!((one - 0.8_f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn unvisited_rates_drop_out() {
        let pbar = RateTransitions::from_rows(vec![None, Some(vec![0.0, 1.0])]);
        assert!((required_lambda_bar(&[1.0, 0.5], &pbar) - 0.5).abs() < 1e-15);
        assert!((required_lambda_bar_one_norm(&[1.0, 0.5], &pbar) - 0.5_f64.sqrt()).abs() < 1e-15);
    }
}
