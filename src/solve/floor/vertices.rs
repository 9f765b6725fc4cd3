//! A box of environment policies at one state, `l(a) <= pi(a | s) <= u(a)` on the simplex, and
//! the vertices of that polytope: a loop's occupation at the state is a conic combination of
//! them (mathematics section 13).

/// Boxes narrower than this are not split: every policy in them is the same to round-off.
pub const MIN_WIDTH: f64 = 1e-9;

/// Most environment actions the exact method takes: a box's vertices are found among
/// `2^(A-1) A` candidates (192 at 6 actions), at every node.
pub const MAX_EXACT_ACTIONS: usize = 6;

/// Bounds on `pi(. | s)` at one state, kept consistent with `sum_a pi(a | s) = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionBox {
    /// `l(a)`.
    pub lower: Vec<f64>,
    /// `u(a)`.
    pub upper: Vec<f64>,
}

impl ActionBox {
    /// The whole simplex over `n` actions.
    pub fn simplex(n: usize) -> Self {
        Self {
            lower: vec![0.0; n],
            upper: vec![1.0; n],
        }
    }

    /// Whether the box is one policy (every width below [`MIN_WIDTH`]).
    pub fn is_point(&self) -> bool {
        self.lower
            .iter()
            .zip(&self.upper)
            .all(|(l, u)| u - l <= MIN_WIDTH)
    }

    /// Each bound tightened by the others through the unit sum: `l(a) >= 1 - sum_{b != a} u(b)`
    /// and `u(a) <= 1 - sum_{b != a} l(b)`; `None` when no policy is left.
    pub fn tightened(mut self) -> Option<Self> {
        let (sum_l, sum_u): (f64, f64) = (self.lower.iter().sum(), self.upper.iter().sum());
        if sum_l > 1.0 + 1e-12 || sum_u < 1.0 - 1e-12 {
            return None;
        }
        for a in 0..self.lower.len() {
            let (l, u) = (self.lower[a], self.upper[a]);
            self.lower[a] = l.max(1.0 - (sum_u - u)).min(u);
            self.upper[a] = u.min(1.0 - (sum_l - l)).max(self.lower[a]);
        }
        Some(self)
    }

    /// The two halves of the box split at `pi(a | s) = at`.
    pub fn split(&self, a: usize, at: f64) -> [Option<Self>; 2] {
        let mut low = self.clone();
        low.upper[a] = at;
        let mut high = self.clone();
        high.lower[a] = at;
        [low.tightened(), high.tightened()]
    }

    /// The vertices of `{pi : l <= pi <= u, sum pi = 1}`: every point with all coordinates but
    /// one at a bound and that one fixed by the sum, within its bounds; without repeats.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        let n = self.lower.len();
        if self.is_point() || n == 1 {
            let sum: f64 = self.lower.iter().sum();
            return vec![self.lower.iter().map(|l| l / sum).collect()];
        }
        if self.lower.iter().all(|l| *l == 0.0) && self.upper.iter().all(|u| *u == 1.0) {
            // The whole simplex: its corners, without the 2^(n-1) n candidates.
            return (0..n)
                .map(|a| (0..n).map(|b| if a == b { 1.0 } else { 0.0 }).collect())
                .collect();
        }
        let mut out: Vec<Vec<f64>> = Vec::new();
        for free in 0..n {
            for mask in 0..(1usize << (n - 1)) {
                let mut v = vec![0.0; n];
                let mut bit = 0;
                for (a, x) in v.iter_mut().enumerate() {
                    if a != free {
                        *x = if mask >> bit & 1 == 1 {
                            self.upper[a]
                        } else {
                            self.lower[a]
                        };
                        bit += 1;
                    }
                }
                let rest: f64 = v.iter().sum();
                let x = 1.0 - rest;
                if x < self.lower[free] - 1e-12 || x > self.upper[free] + 1e-12 {
                    continue;
                }
                v[free] = x.clamp(self.lower[free], self.upper[free]);
                if !out
                    .iter()
                    .any(|w| w.iter().zip(&v).all(|(p, q)| (p - q).abs() <= 1e-12))
                {
                    out.push(v);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_simplex_has_the_unit_vectors_for_vertices() {
        let v = ActionBox::simplex(3).vertices();
        assert_eq!(v.len(), 3);
        for (a, vertex) in v.iter().enumerate() {
            assert!(vertex.contains(&1.0), "{a}: {vertex:?}");
        }
    }

    #[test]
    fn a_cut_triangle_is_a_hexagon_and_each_vertex_sums_to_one() {
        let bx = ActionBox {
            lower: vec![0.1, 0.2, 0.1],
            upper: vec![0.5, 0.6, 0.5],
        }
        .tightened()
        .unwrap();
        let v = bx.vertices();
        assert_eq!(v.len(), 6, "{v:?}");
        for vertex in &v {
            assert!((vertex.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for a in 0..3 {
                assert!(vertex[a] >= bx.lower[a] && vertex[a] <= bx.upper[a]);
            }
        }
    }

    #[test]
    fn splitting_two_actions_leaves_segments() {
        let [low, high] = ActionBox::simplex(2).split(0, 0.3);
        let (low, high) = (low.unwrap(), high.unwrap());
        // pi(a0) <= 0.3 forces pi(a1) >= 0.7.
        assert_eq!(low.lower, vec![0.0, 0.7]);
        assert_eq!(high.upper, vec![1.0, 0.7]);
        assert_eq!(low.vertices().len(), 2);
        let point = ActionBox {
            lower: vec![0.25, 0.75],
            upper: vec![0.25, 0.75],
        };
        assert!(point.is_point());
        assert_eq!(point.vertices(), vec![vec![0.25, 0.75]]);
    }
}
