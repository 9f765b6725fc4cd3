//! The Pareto front of points that minimise two objectives.

/// The indices of the points no other point dominates (at most as large in both objectives and
/// smaller in one), by increasing first objective; of equal points the first is kept. Points
/// with a non-finite objective are left out.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    order.sort_by(|&i, &j| {
        points[i]
            .0
            .total_cmp(&points[j].0)
            .then(points[i].1.total_cmp(&points[j].1))
            .then(i.cmp(&j))
    });
    let mut front = Vec::new();
    let mut best_second = f64::INFINITY;
    for i in order {
        if points[i].1 < best_second {
            best_second = points[i].1;
            front.push(i);
        }
    }
    front
}

/// Designs weighted `w` on communication and `1 - w` on control, each with its weighted costs
/// `(w c, (1 - w) c_m)` (`None` where a design has none): each design's own costs `(c, c_m)`,
/// and the indices of the non-dominated ones by increasing communication cost.
pub fn weighted_front(
    weights: &[f64],
    weighted: &[Option<(f64, f64)>],
) -> (Vec<Option<(f64, f64)>>, Vec<usize>) {
    let own: Vec<Option<(f64, f64)>> = weights
        .iter()
        .zip(weighted)
        .map(|(&w, c)| c.map(|(c, m)| (c / w, m / (1.0 - w))))
        .collect();
    let pairs: Vec<(f64, f64)> = own
        .iter()
        .map(|c| c.unwrap_or((f64::NAN, f64::NAN)))
        .collect();
    let front = pareto_front(&pairs);
    (own, front)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_only_the_non_dominated() {
        let pts = [
            (1.0, 5.0),
            (2.0, 3.0),
            (2.0, 4.0),
            (3.0, 3.0),
            (4.0, 1.0),
            (1.0, 5.0),
        ];
        assert_eq!(pareto_front(&pts), vec![0, 1, 4]);
        assert_eq!(pareto_front(&[(f64::NAN, 1.0)]), Vec::<usize>::new());
    }
}
