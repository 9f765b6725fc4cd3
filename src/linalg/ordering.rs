//! A fill-reducing symmetric ordering for the LU of a sparse matrix: reverse Cuthill-McKee on
//! the pattern of `A + A'`, with the dense lines (a dispatch to a station that every state can
//! jump to, say) kept out of the bands and numbered last.
//!
//! Reverse Cuthill-McKee numbers each connected part breadth first from a far node, so every
//! entry lies near the diagonal: an LU without pivoting fills only within that band. A line
//! with far more entries than the rest would tie every level of the search together and widen
//! the band to the whole matrix; numbered last, it fills only its own row and column.

use std::collections::VecDeque;

/// The order `q` (new position to original index) of the `n x n` matrix whose pattern is given
/// by `lines` (its rows or its columns; the ordering symmetrises it), with `last` numbered last
/// where given.
pub fn fill_reducing_order(
    n: usize,
    lines: impl Fn(usize) -> Vec<usize>,
    last: Option<usize>,
) -> Vec<usize> {
    let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in lines(i) {
            if i != j {
                adjacent[i].push(j);
                adjacent[j].push(i);
            }
        }
    }
    for list in &mut adjacent {
        list.sort_unstable();
        list.dedup();
    }
    let dense_degree = dense_degree(n);
    let deferred: Vec<bool> = (0..n)
        .map(|i| Some(i) == last || adjacent[i].len() > dense_degree)
        .collect();
    let degree = |i: usize| adjacent[i].iter().filter(|&&j| !deferred[j]).count();
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for seed in 0..n {
        if placed[seed] || deferred[seed] {
            continue;
        }
        let start = far_node(seed, &adjacent, &deferred);
        let mut queue = VecDeque::from([start]);
        placed[start] = true;
        let part_start = order.len();
        while let Some(i) = queue.pop_front() {
            order.push(i);
            let mut next: Vec<usize> = adjacent[i]
                .iter()
                .copied()
                .filter(|&j| !placed[j] && !deferred[j])
                .collect();
            next.sort_by_key(|&j| (degree(j), j));
            for j in next {
                placed[j] = true;
                queue.push_back(j);
            }
        }
        order[part_start..].reverse();
    }
    let mut tail: Vec<usize> = (0..n).filter(|&i| deferred[i] && Some(i) != last).collect();
    tail.sort_by_key(|&i| (adjacent[i].len(), i));
    order.extend(tail);
    order.extend(last);
    order
}

/// Lines with more neighbours than this are dense: ten times the square root of the size, and
/// never fewer than 32, so that small matrices keep their natural order.
fn dense_degree(n: usize) -> usize {
    ((10.0 * (n as f64).sqrt()) as usize).max(32)
}

/// A node far from `seed` in its part (the last one met by a breadth-first search, repeated
/// while the depth grows): a pseudo-peripheral start for Cuthill-McKee.
fn far_node(seed: usize, adjacent: &[Vec<usize>], deferred: &[bool]) -> usize {
    let mut start = seed;
    let mut depth = 0;
    for _ in 0..8 {
        let (far, far_depth) = deepest(start, adjacent, deferred);
        if far_depth <= depth {
            break;
        }
        start = far;
        depth = far_depth;
    }
    start
}

/// The last node of the deepest level of a breadth-first search from `start`, and that depth.
fn deepest(start: usize, adjacent: &[Vec<usize>], deferred: &[bool]) -> (usize, usize) {
    let mut level = vec![usize::MAX; adjacent.len()];
    level[start] = 0;
    let mut queue = VecDeque::from([start]);
    let mut last = (start, 0);
    while let Some(i) = queue.pop_front() {
        last = (i, level[i]);
        for &j in &adjacent[i] {
            if level[j] == usize::MAX && !deferred[j] {
                level[j] = level[i] + 1;
                queue.push_back(j);
            }
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path numbered out of order comes back as a path (each neighbour next to the other).
    #[test]
    fn a_shuffled_path_gets_bandwidth_one() {
        // The path 2 - 0 - 3 - 4 - 1 - 5, given by each node's successor.
        let path = [2usize, 0, 3, 4, 1, 5];
        let lines = |i: usize| {
            path.windows(2)
                .filter(|w| w[0] == i)
                .map(|w| w[1])
                .collect::<Vec<_>>()
        };
        let order = fill_reducing_order(6, lines, None);
        let mut position = [0; 6];
        for (k, &i) in order.iter().enumerate() {
            position[i] = k;
        }
        for w in path.windows(2) {
            assert_eq!(position[w[0]].abs_diff(position[w[1]]), 1, "{order:?}");
        }
    }

    /// A hub joined to every node goes last, behind the one asked for; every node appears once.
    #[test]
    fn dense_lines_and_the_named_one_go_last() {
        let n = 200;
        // A ring 0..199 plus node 7 joined to all.
        let lines = |i: usize| {
            let mut out = vec![(i + 1) % n];
            if i == 7 {
                out.extend(0..n);
            }
            out
        };
        let order = fill_reducing_order(n, lines, Some(3));
        assert_eq!(order[n - 1], 3);
        assert_eq!(order[n - 2], 7);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n).collect::<Vec<_>>());
    }
}
