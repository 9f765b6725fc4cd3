//! Stationary distribution of a finite Markov chain, with a plain answer when it is not unique.

use thiserror::Error;

use super::chain::Chain;
use crate::linalg::{SparseLu, fill_reducing_order, stationary_system};

/// Why a chain has no single stationary distribution to report.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StationaryError {
    /// The chain has several closed classes; each has its own stationary distribution, and the
    /// long-run behaviour depends on where the chain starts. Classes list state indices.
    #[error("the chain has {} closed classes", .0.len())]
    MultipleClosedClasses(Vec<Vec<usize>>),
    /// The linear solve failed or gave a clearly negative probability.
    #[error("the stationary equations could not be solved accurately")]
    Numerical,
}

/// The unique stationary distribution `pi = pi T` of the row-stochastic chain `t`.
///
/// Uniqueness holds exactly when the chain has one closed communicating class `C`; `pi` is 0
/// off `C`, and on `C` (irreducible) `(I - T_C)' pi = 0` has rank `|C| - 1`: replacing the
/// equation of `C`'s last state by `sum pi = 1` gives a non-singular system. Its matrix is
/// diagonally dominant by columns but for that one row, numbered last, so a sparse LU without
/// pivoting solves it stably in a fill-reducing order (mathematics section 12).
pub fn stationary(t: &Chain) -> Result<Vec<f64>, StationaryError> {
    let mut classes = closed_classes(t);
    if classes.len() > 1 {
        return Err(StationaryError::MultipleClosedClasses(classes));
    }
    let class = classes.pop().ok_or(StationaryError::Numerical)?;
    let on_class = irreducible_stationary(&t.restrict(&class, |_| 1.0))?;
    let mut pi = vec![0.0; t.n()];
    for (y, p) in class.iter().zip(on_class) {
        pi[*y] = p;
    }
    Ok(pi)
}

/// The stationary distribution of the irreducible chain `t`.
fn irreducible_stationary(t: &Chain) -> Result<Vec<f64>, StationaryError> {
    let n = t.n();
    let last = n - 1;
    let columns = stationary_system(n, |y| t.row(y), last);
    let order = fill_reducing_order(n, |y| t.successors(y).collect(), Some(last));
    let lu = SparseLu::factor(&columns, order).map_err(|_| StationaryError::Numerical)?;
    let mut e_last = vec![0.0; n];
    e_last[last] = 1.0;
    let pi = lu.solve(&e_last);
    if pi.iter().any(|p| !p.is_finite() || *p < -1e-9) {
        return Err(StationaryError::Numerical);
    }
    let mut pi: Vec<f64> = pi.iter().map(|p| p.max(0.0)).collect();
    let sum: f64 = pi.iter().sum();
    pi.iter_mut().for_each(|p| *p /= sum);
    Ok(pi)
}

/// The closed communicating classes of the chain (strongly connected components of the graph of
/// positive transitions that no edge leaves), each sorted, in order of their smallest state.
pub fn closed_classes(t: &Chain) -> Vec<Vec<usize>> {
    let n = t.n();
    let succ: Vec<Vec<usize>> = (0..n).map(|i| t.successors(i).collect()).collect();
    let component = strongly_connected(&succ);
    let count = component.iter().max().map_or(0, |c| c + 1);
    let mut leaves = vec![false; count];
    for (i, targets) in succ.iter().enumerate() {
        if targets.iter().any(|&j| component[j] != component[i]) {
            leaves[component[i]] = true;
        }
    }
    let mut classes: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (i, c) in component.iter().enumerate() {
        if !leaves[*c] {
            classes[*c].push(i);
        }
    }
    classes.retain(|c| !c.is_empty());
    classes.sort();
    classes
}

/// Tarjan's algorithm without recursion: the component number of every node.
pub(super) fn strongly_connected(succ: &[Vec<usize>]) -> Vec<usize> {
    const UNSEEN: usize = usize::MAX;
    let n = succ.len();
    let (mut index, mut low, mut component) = (vec![UNSEEN; n], vec![0; n], vec![UNSEEN; n]);
    let (mut on_stack, mut stack) = (vec![false; n], Vec::new());
    let (mut next_index, mut next_component) = (0, 0);
    for root in 0..n {
        if index[root] != UNSEEN {
            continue;
        }
        let mut calls = vec![(root, 0usize)];
        index[root] = next_index;
        low[root] = next_index;
        next_index += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(top) = calls.last_mut() {
            let v = top.0;
            if let Some(&w) = succ[v].get(top.1) {
                top.1 += 1;
                if index[w] == UNSEEN {
                    index[w] = next_index;
                    low[w] = next_index;
                    next_index += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    calls.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            calls.pop();
            if let Some(&(parent, _)) = calls.last() {
                low[parent] = low[parent].min(low[v]);
            }
            if low[v] == index[v] {
                while let Some(w) = stack.pop() {
                    on_stack[w] = false;
                    component[w] = next_component;
                    if w == v {
                        break;
                    }
                }
                next_component += 1;
            }
        }
    }
    component
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn chain(n: usize, entries: &[f64]) -> Chain {
        Chain::from_dense(&DMatrix::from_row_slice(n, n, entries))
    }

    #[test]
    fn two_state_chain() {
        let t = chain(2, &[0.9, 0.1, 0.5, 0.5]);
        let pi = stationary(&t).unwrap();
        assert!((pi[0] - 5.0 / 6.0).abs() < 1e-15 && (pi[1] - 1.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn transient_states_get_no_mass() {
        let t = chain(3, &[0.5, 0.5, 0.0, 0.0, 0.2, 0.8, 0.0, 0.6, 0.4]);
        let pi = stationary(&t).unwrap();
        assert_eq!(pi[0], 0.0);
        assert!((pi[1] - 3.0 / 7.0).abs() < 1e-15);
    }

    #[test]
    fn several_closed_classes_are_reported_not_picked() {
        let t = chain(
            4,
            &[
                1.0, 0.0, 0.0, 0.0, 0.2, 0.3, 0.5, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.5, 0.5,
            ],
        );
        assert_eq!(
            stationary(&t),
            Err(StationaryError::MultipleClosedClasses(vec![
                vec![0],
                vec![2, 3]
            ]))
        );
    }
}
