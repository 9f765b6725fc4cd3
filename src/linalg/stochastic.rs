//! The linear system of a stochastic matrix's long run, whose LU gives both the stationary
//! distribution and a policy's average-cost evaluation (mathematics section 12).

use super::Sparse;

/// By columns, the matrix `A'` where `A` is `I - P` with its column `last` replaced by ones, for
/// the `n x n` row-stochastic `P` given by its rows' positive entries (`row(y)`):
/// - `A' pi = e_last` is `pi (I - P) = 0` but for the equation of `last`, which reads
///   `sum pi = 1`: the stationary distribution, when `last` is recurrent;
/// - `A (h, g) = c` is `h + g 1 = c + P h` with `h_last = 0` (the unknown in `last`'s place is
///   the gain `g`): the bias and gain of the cost `c`.
///
/// Column `y` is row `y` of `A`; `A'` is diagonally dominant by columns but for the row of
/// `last`, so that numbered last it factors stably without pivoting.
pub fn stationary_system<'a>(
    n: usize,
    row: impl Fn(usize) -> &'a [(usize, f64)],
    last: usize,
) -> Sparse {
    let mut columns = Sparse::with_capacity(n, 8 * n);
    for y in 0..n {
        let mut diagonal = if y == last { 0.0 } else { 1.0 };
        for &(j, p) in row(y) {
            if j == y {
                diagonal -= p;
            } else if j != last {
                columns.push(j, -p);
            }
        }
        if y != last {
            columns.push(y, diagonal);
        }
        columns.push(last, 1.0);
        columns.end_line();
    }
    columns
}
