//! The SD-MC and the environment's transitions estimated from link logs.
//!
//! A log is a set of traces, each a time-ordered list of slots `(s_k, a_k, p_k, r_k)`: the state,
//! the action (when logged), the power and the rate of one transmission. As the loop does (SPEC
//! section 7), consecutive slots are a draw of `r_{k+1} ~ P(. | r_k, s_k, p_k)` and
//! `s_{k+1} ~ q(. | s_k, a_k)`. Each row's counts `n` with a symmetric Dirichlet prior `alpha`
//! give the posterior Dirichlet(`alpha + n`): its mean is the estimate, and each entry's
//! marginal, Beta(`alpha + n_j`, `K alpha + N - alpha - n_j`), its equal-tailed credible interval.
//! A first- against second-order fit per `(s, p)` says whether the rate's memory is longer than
//! one slot.

use super::beta::beta_quantile;

/// One logged slot, its names resolved to indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// The environment's state.
    pub state: usize,
    /// Its action, when actions are logged.
    pub action: Option<usize>,
    /// The transmission power.
    pub power: usize,
    /// The rate of the transmission.
    pub rate: usize,
}

/// The sizes of what is logged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogShape {
    /// Rates.
    pub rates: usize,
    /// Environment states.
    pub states: usize,
    /// Actions, when they are logged.
    pub actions: Option<usize>,
    /// Powers.
    pub powers: usize,
}

impl LogShape {
    /// The index of the channel row `(r, s, p)`.
    pub fn channel_row(&self, r: usize, s: usize, p: usize) -> usize {
        (r * self.states + s) * self.powers + p
    }
}

/// Where a trace stands while its slots stream in: the last two slots' rates and the last
/// slot, which is all the counts need.
#[derive(Debug, Clone, Default)]
pub struct TraceCursor {
    last: Option<Slot>,
    rate_before_last: Option<usize>,
    /// Slots seen so far.
    pub slots: u64,
}

/// Transition counts of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCounts {
    /// The sizes.
    pub shape: LogShape,
    /// `n[r][s][p][r']`, flattened.
    pub channel: Vec<u64>,
    /// `n[s][a][s']`, flattened, when actions are logged.
    pub environment: Option<Vec<u64>>,
    /// `n[r_prev][r][s][p][r']`, flattened: the second-order counts of the order check.
    second_order: Vec<u64>,
    /// Slots counted.
    pub slots: u64,
}

impl LinkCounts {
    /// No counts yet.
    pub fn new(shape: LogShape) -> Self {
        let m = shape.rates;
        let rows = m * shape.states * shape.powers;
        Self {
            shape,
            channel: vec![0; rows * m],
            environment: shape
                .actions
                .map(|a| vec![0; shape.states * a * shape.states]),
            second_order: vec![0; m * rows * m],
            slots: 0,
        }
    }

    /// Counts `slot`, the next of the trace `cursor` follows.
    pub fn push(&mut self, cursor: &mut TraceCursor, slot: Slot) {
        let shape = self.shape;
        let m = shape.rates;
        if let Some(prev) = cursor.last {
            let row = shape.channel_row(prev.rate, prev.state, prev.power);
            self.channel[row * m + slot.rate] += 1;
            if let (Some(env), Some(a), Some(na)) =
                (&mut self.environment, prev.action, shape.actions)
            {
                env[(prev.state * na + a) * shape.states + slot.state] += 1;
            }
            if let Some(r0) = cursor.rate_before_last {
                let rows = m * shape.states * shape.powers;
                self.second_order[(r0 * rows + row) * m + slot.rate] += 1;
            }
            cursor.rate_before_last = Some(prev.rate);
        }
        cursor.last = Some(slot);
        cursor.slots += 1;
        self.slots += 1;
    }

    /// The counts of channel row `(r, s, p)`, by next rate.
    pub fn channel_row(&self, r: usize, s: usize, p: usize) -> &[u64] {
        let m = self.shape.rates;
        let row = self.shape.channel_row(r, s, p);
        &self.channel[row * m..(row + 1) * m]
    }

    /// The counts of environment row `(s, a)`, by next state.
    pub fn environment_row(&self, s: usize, a: usize) -> Option<&[u64]> {
        let (env, na) = (self.environment.as_ref()?, self.shape.actions?);
        let ns = self.shape.states;
        let row = s * na + a;
        Some(&env[row * ns..(row + 1) * ns])
    }
}

/// One row's posterior.
#[derive(Debug, Clone, PartialEq)]
pub struct RowEstimate {
    /// Its counts, by target.
    pub counts: Vec<u64>,
    /// The transitions observed from it.
    pub slots: u64,
    /// The posterior mean, by target.
    pub mean: Vec<f64>,
    /// The equal-tailed credible interval of each target's probability.
    pub intervals: Vec<(f64, f64)>,
}

/// The posterior of a row with `counts` under a symmetric Dirichlet prior `alpha`.
pub fn row_posterior(counts: &[u64], alpha: f64, credibility: f64) -> RowEstimate {
    let k = counts.len() as f64;
    let n: u64 = counts.iter().sum();
    let total = k * alpha + n as f64;
    let tail = (1.0 - credibility) / 2.0;
    let mean = counts.iter().map(|&c| (alpha + c as f64) / total).collect();
    let intervals = counts
        .iter()
        .map(|&c| {
            let a = alpha + c as f64;
            let b = total - a;
            (beta_quantile(tail, a, b), beta_quantile(1.0 - tail, a, b))
        })
        .collect();
    RowEstimate {
        counts: counts.to_vec(),
        slots: n,
        mean,
        intervals,
    }
}

/// A fit's log-likelihood, free parameters and Bayesian information criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The maximised log-likelihood.
    pub log_likelihood: f64,
    /// Free parameters: `K - 1` per conditioning row that was observed.
    pub parameters: usize,
    /// `-2 log-likelihood + parameters ln(transitions)`; smaller is better.
    pub bic: f64,
}

/// How much smaller the second-order fit's BIC must be for the first-order model to count as
/// clearly worse: 10, "very strong" evidence on the usual scale of BIC differences.
pub const BIC_MARGIN: f64 = 10.0;

/// The first- against the second-order fit of the rate in one `(s, p)`, on the transitions
/// that have a slot before them in their trace (so both fit the same data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderCheck {
    /// The transitions both fits use.
    pub transitions: u64,
    /// `P(r' | r, s, p)`.
    pub first: Fit,
    /// `P(r' | r_prev, r, s, p)`.
    pub second: Fit,
    /// Whether the second-order BIC is smaller by more than [`BIC_MARGIN`].
    pub first_order_worse: bool,
}

fn fit(rows: &[&[u64]], n: u64) -> Fit {
    let mut ll = 0.0;
    let mut parameters = 0;
    for row in rows {
        let total: u64 = row.iter().sum();
        if total == 0 {
            continue;
        }
        parameters += row.len() - 1;
        for &c in row.iter().filter(|&&c| c > 0) {
            ll += c as f64 * (c as f64 / total as f64).ln();
        }
    }
    let bic = -2.0 * ll + parameters as f64 * (n.max(1) as f64).ln();
    Fit {
        log_likelihood: ll,
        parameters,
        bic,
    }
}

impl LinkCounts {
    /// The order check of `(s, p)`.
    pub fn order_check(&self, s: usize, p: usize) -> OrderCheck {
        let shape = self.shape;
        let m = shape.rates;
        let rows = m * shape.states * shape.powers;
        // Second-order rows (r_prev, r), and the first-order rows they add up to.
        let mut first = vec![vec![0u64; m]; m];
        let mut second: Vec<&[u64]> = Vec::with_capacity(m * m);
        for r0 in 0..m {
            for (r, first_row) in first.iter_mut().enumerate() {
                let row = shape.channel_row(r, s, p);
                let at = (r0 * rows + row) * m;
                let counts = &self.second_order[at..at + m];
                for (f, c) in first_row.iter_mut().zip(counts) {
                    *f += c;
                }
                second.push(counts);
            }
        }
        let n: u64 = first.iter().flatten().sum();
        let first_rows: Vec<&[u64]> = first.iter().map(Vec::as_slice).collect();
        let (first, second) = (fit(&first_rows, n), fit(&second, n));
        OrderCheck {
            transitions: n,
            first,
            second,
            first_order_worse: first.bic - second.bic > BIC_MARGIN,
        }
    }
}

/// Every row's posterior and every `(s, p)`'s order check.
#[derive(Debug, Clone, PartialEq)]
pub struct LogPosterior {
    /// Channel rows, in the order `(r, s, p)`.
    pub channel: Vec<RowEstimate>,
    /// Environment rows, in the order `(s, a)`, when actions are logged.
    pub environment: Option<Vec<RowEstimate>>,
    /// Order checks, in the order `(s, p)`.
    pub order: Vec<OrderCheck>,
}

impl LinkCounts {
    /// The posterior of every row under the symmetric Dirichlet prior `alpha`, with intervals at
    /// `credibility`.
    pub fn posterior(&self, alpha: f64, credibility: f64) -> LogPosterior {
        let shape = self.shape;
        let m = shape.rates;
        let channel = self
            .channel
            .chunks(m)
            .map(|row| row_posterior(row, alpha, credibility))
            .collect();
        let environment = self.environment.as_ref().map(|env| {
            env.chunks(shape.states)
                .map(|row| row_posterior(row, alpha, credibility))
                .collect()
        });
        let order = (0..shape.states)
            .flat_map(|s| (0..shape.powers).map(move |p| (s, p)))
            .map(|(s, p)| self.order_check(s, p))
            .collect();
        LogPosterior {
            channel,
            environment,
            order,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slot(state: usize, power: usize, rate: usize) -> Slot {
        Slot {
            state,
            action: Some(0),
            power,
            rate,
        }
    }

    #[test]
    fn consecutive_slots_count_one_transition_each() {
        let shape = LogShape {
            rates: 2,
            states: 1,
            actions: Some(1),
            powers: 1,
        };
        let mut counts = LinkCounts::new(shape);
        let mut trace = TraceCursor::default();
        for r in [0, 0, 1, 1, 0] {
            counts.push(&mut trace, slot(0, 0, r));
        }
        assert_eq!(trace.slots, 5);
        assert_eq!(counts.channel_row(0, 0, 0), &[1, 1]);
        assert_eq!(counts.channel_row(1, 0, 0), &[1, 1]);
        assert_eq!(counts.environment_row(0, 0), Some(&[4u64][..]));
        // A second trace starts afresh: its first slot follows nothing.
        let mut other = TraceCursor::default();
        counts.push(&mut other, slot(0, 0, 1));
        assert_eq!(counts.channel_row(1, 0, 0), &[1, 1]);
    }

    #[test]
    fn the_posterior_mean_and_interval_of_a_row() {
        // Jeffreys prior, 3 of 253 to the first target: mean (3.5 / 254), and the interval
        // of Beta(3.5, 250.5) (scipy.stats.beta.ppf gives 0.0313031 at 0.975).
        let row = row_posterior(&[3, 250], 0.5, 0.95);
        assert_eq!(row.slots, 253);
        assert!((row.mean[0] - 3.5 / 254.0).abs() < 1e-15);
        assert!((row.intervals[0].1 - 0.031_303_147_664_213_13).abs() < 1e-11);
        // The two entries of a two-way row: complementary intervals.
        assert!((row.intervals[0].0 + row.intervals[1].1 - 1.0).abs() < 1e-11);
        // An unobserved row is the prior: uniform, the interval of Beta(1/2, 1/2).
        let empty = row_posterior(&[0, 0], 0.5, 0.95);
        assert_eq!(empty.mean, vec![0.5, 0.5]);
        assert!((empty.intervals[0].0 - 0.001_541_333_133_436_012).abs() < 1e-11);
    }

    #[test]
    fn the_order_check_flags_a_rate_with_two_slots_of_memory() {
        let shape = LogShape {
            rates: 2,
            states: 1,
            actions: None,
            powers: 1,
        };
        // A first-order chain fits: the rate alternates 0, 1, 0, 1.
        let mut plain = LinkCounts::new(shape);
        let mut trace = TraceCursor::default();
        for k in 0..400 {
            plain.push(&mut trace, slot(0, 0, k % 2));
        }
        assert!(!plain.order_check(0, 0).first_order_worse);
        // 0, 0, 1, 1, 0, 0, ...: the next rate is the one two slots back, flipped.
        let mut memory = LinkCounts::new(shape);
        let mut trace = TraceCursor::default();
        for k in 0..400 {
            memory.push(&mut trace, slot(0, 0, (k / 2) % 2));
        }
        let check = memory.order_check(0, 0);
        assert_eq!(check.transitions, 398);
        assert!(check.first_order_worse, "{check:?}");
        assert_eq!((check.first.parameters, check.second.parameters), (2, 4));
    }
}
