//! Rows of a policy where the design has no mass: steered into the states that have it, so
//! that a default rule does not make a closed class the design never saw.

/// For each unsettled state, the choice that enters the settled states with the largest
/// probability, settled in rounds outward from them (each round settles every state that can
/// enter the states settled before it). `moves(y, c)` lists `(next state, probability)`.
/// Returns the steered `(state, choice)` pairs; states that cannot reach the settled ones keep
/// their rows.
pub fn steer(
    settled: &mut [bool],
    choices: usize,
    moves: impl Fn(usize, usize) -> Vec<(usize, f64)>,
) -> Vec<(usize, usize)> {
    let mut steered = Vec::new();
    loop {
        let round: Vec<(usize, usize)> = (0..settled.len())
            .filter(|&y| !settled[y])
            .filter_map(|y| {
                let entering = |c: usize| -> f64 {
                    moves(y, c)
                        .iter()
                        .filter(|(z, _)| settled[*z])
                        .map(|(_, p)| p)
                        .sum()
                };
                let (best, e) = (0..choices)
                    .map(|c| (c, entering(c)))
                    .fold((0, 0.0), |acc, (c, e)| if e > acc.1 { (c, e) } else { acc });
                (e > 0.0).then_some((y, best))
            })
            .collect();
        if round.is_empty() {
            return steered;
        }
        for &(y, _) in &round {
            settled[y] = true;
        }
        steered.extend(round);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chain_is_steered_back_toward_its_settled_end() {
        // States 0..4 on a line, 0 settled; choice 0 steps left, choice 1 stays.
        let mut settled = vec![true, false, false, false];
        let steered = steer(&mut settled, 2, |y, c| {
            if c == 0 {
                vec![(y.saturating_sub(1), 1.0)]
            } else {
                vec![(y, 1.0)]
            }
        });
        assert_eq!(steered, vec![(1, 0), (2, 0), (3, 0)]);
        assert!(settled.iter().all(|s| *s));
    }
}
