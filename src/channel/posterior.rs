//! A channel's posterior given link-log counts: every row a Dirichlet, from which whole channels
//! are drawn, each draw from a stream of its own so that draw `k` of a seed is the same whatever
//! the thread count.

use crate::model::{Channel, Distribution};
use crate::sim::Xoshiro;

/// The posterior of `P(r' | r, s, p)`: Dirichlet(`prior + counts`) for each row.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelPosterior {
    n_rates: usize,
    n_states: usize,
    n_powers: usize,
    /// `alpha[row * n_rates + j]`, rows in the order `(r, s, p)`.
    alpha: Vec<f64>,
    /// The prior's parameter per entry.
    prior: f64,
}

/// A standard normal draw (Box-Muller; one of the pair).
fn normal(rng: &mut Xoshiro) -> f64 {
    let u1 = 1.0 - rng.uniform();
    let u2 = rng.uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A Gamma(`shape`, 1) draw (Marsaglia and Tsang; shapes below 1 boosted by `U^(1/shape)`).
fn gamma(rng: &mut Xoshiro, shape: f64) -> f64 {
    if shape < 1.0 {
        let u = 1.0 - rng.uniform();
        return gamma(rng, shape + 1.0) * u.powf(1.0 / shape);
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = normal(rng);
        let v = 1.0 + c * x;
        if v <= 0.0 {
            continue;
        }
        let v = v * v * v;
        let u = 1.0 - rng.uniform();
        if u.ln() < 0.5 * x * x + d - d * v + d * v.ln() {
            return d * v;
        }
    }
}

impl ChannelPosterior {
    /// The posterior of counts `counts[row * n_rates + j]` under a symmetric Dirichlet prior.
    pub fn new(
        (n_rates, n_states, n_powers): (usize, usize, usize),
        counts: &[u64],
        prior: f64,
    ) -> Self {
        assert_eq!(counts.len(), n_rates * n_states * n_powers * n_rates);
        Self {
            n_rates,
            n_states,
            n_powers,
            alpha: counts.iter().map(|&c| prior + c as f64).collect(),
            prior,
        }
    }

    /// The posterior of a `1/factor` share of the same log (every count divided by `factor`):
    /// the same mean, `factor` times the spread.
    pub fn widened(&self, factor: f64) -> Self {
        Self {
            alpha: self
                .alpha
                .iter()
                .map(|a| self.prior + (a - self.prior) / factor)
                .collect(),
            ..self.clone()
        }
    }

    fn channel(&self, rows: Vec<Vec<f64>>) -> Channel {
        let rows = rows
            .into_iter()
            .map(|p| Distribution::parse("channel", p).expect("a normalised row is a distribution"))
            .collect();
        Channel::new(self.n_rates, self.n_states, self.n_powers, rows)
    }

    /// The posterior mean.
    pub fn mean(&self) -> Channel {
        let rows = self
            .alpha
            .chunks(self.n_rates)
            .map(|a| {
                let total: f64 = a.iter().sum();
                a.iter().map(|x| x / total).collect()
            })
            .collect();
        self.channel(rows)
    }

    /// Draw `k` of the stream `seed`.
    pub fn draw(&self, seed: u64, k: u64) -> Channel {
        let mut rng = Xoshiro::for_run(seed, k);
        let rows = self
            .alpha
            .chunks(self.n_rates)
            .map(|a| {
                let g: Vec<f64> = a.iter().map(|&x| gamma(&mut rng, x).max(1e-300)).collect();
                let total: f64 = g.iter().sum();
                g.iter().map(|x| x / total).collect()
            })
            .collect();
        self.channel(rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_have_the_posteriors_mean_and_variance() {
        // One row with Dirichlet(3.5, 250.5 - 3.5 + 0.5) ... two targets: Beta(3.5, 250.5).
        let post = ChannelPosterior::new((2, 1, 1), &[3, 250, 100, 100], 0.5);
        let draws: Vec<f64> = (0..20_000)
            .map(|k| post.draw(9, k).next_rate(0, 0, 0)[0])
            .collect();
        let n = draws.len() as f64;
        let mean = draws.iter().sum::<f64>() / n;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let (a, b) = (3.5f64, 250.5f64);
        let (m, v) = (a / (a + b), a * b / ((a + b).powi(2) * (a + b + 1.0)));
        assert!((mean - m).abs() < 4.0 * (v / n).sqrt(), "{mean} vs {m}");
        assert!((var / v - 1.0).abs() < 0.05, "{var} vs {v}");
        // The mean channel is the posterior mean; a draw is the same for the same seed and index.
        assert!((post.mean().next_rate(0, 0, 0)[0] - m).abs() < 1e-15);
        assert_eq!(post.draw(9, 17), post.draw(9, 17));
        assert_ne!(post.draw(9, 17), post.draw(10, 17));
    }
}
