//! Many runs in parallel (one random stream each), summarised without storing trajectories.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::rng::Xoshiro;
use super::run::{RunResult, RunSetup, run};
use crate::control::{Control, Progress};

/// Number of runs and the seed of their streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimConfig {
    /// Number of runs.
    pub runs: usize,
    /// Seed; run `i` uses stream `(seed, i)`.
    pub seed: u64,
}

/// The max and min over runs at each sample, of `||x||_inf` and of each component of `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    /// Largest `||x||_inf` over the runs not yet diverged.
    pub max: Vec<f64>,
    /// Smallest `||x||_inf`.
    pub min: Vec<f64>,
    /// Largest `x_i`, `[i][sample]`.
    pub component_max: Vec<Vec<f64>>,
    /// Smallest `x_i`, `[i][sample]`.
    pub component_min: Vec<Vec<f64>>,
}

/// Mean and standard error over runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Mean of the per-run values.
    pub mean: f64,
    /// Standard deviation of the per-run values over `sqrt(runs)`.
    pub standard_error: f64,
}

/// The summary of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReport {
    /// The envelopes.
    pub envelope: Envelope,
    /// Runs that diverged.
    pub diverged_runs: usize,
    /// Runs simulated (fewer than asked when cancelled).
    pub runs: usize,
    /// `||x||_inf` at the end of the runs that did not diverge, sorted.
    pub final_norms: Vec<f64>,
    /// Per-rate share of transmissions.
    pub rate_frequency: Vec<Estimate>,
    /// Per-state share of transmissions.
    pub state_frequency: Vec<Estimate>,
    /// Average cost per transmission.
    pub average_cost: Estimate,
    /// The box's Lyapunov exponent per transmission, `ln(xi_K / xi_0) / K` over each run's `K`
    /// transmissions: `ln(growth) - ln 2 * (mean bits per packet)`, exactly (the box's floor
    /// against underflow is not counted).
    pub box_exponent: Estimate,
    /// Whether the quantizer box held `x` at every transmission of every run.
    pub contained: bool,
    /// Whether the simulation was cancelled before all runs were done.
    pub cancelled: bool,
}

struct Acc {
    envelope: Envelope,
}

impl Acc {
    fn new(samples: usize, n: usize) -> Self {
        Self {
            envelope: Envelope {
                max: vec![f64::NAN; samples],
                min: vec![f64::NAN; samples],
                component_max: vec![vec![f64::NAN; samples]; n],
                component_min: vec![vec![f64::NAN; samples]; n],
            },
        }
    }

    fn add(mut self, r: &RunResult, n: usize) -> Self {
        let e = &mut self.envelope;
        for (k, v) in r.norms.iter().enumerate() {
            e.max[k] = e.max[k].max(*v);
            e.min[k] = e.min[k].min(*v);
            for i in 0..n {
                let x = r.states[k * n + i];
                e.component_max[i][k] = e.component_max[i][k].max(x);
                e.component_min[i][k] = e.component_min[i][k].min(x);
            }
        }
        self
    }

    fn merge(mut self, other: Acc) -> Self {
        let (a, b) = (&mut self.envelope, other.envelope);
        let both = |x: &mut Vec<f64>, y: Vec<f64>, f: fn(f64, f64) -> f64| {
            x.iter_mut().zip(y).for_each(|(p, q)| *p = f(*p, q));
        };
        both(&mut a.max, b.max, f64::max);
        both(&mut a.min, b.min, f64::min);
        for (x, y) in a.component_max.iter_mut().zip(b.component_max) {
            both(x, y, f64::max);
        }
        for (x, y) in a.component_min.iter_mut().zip(b.component_min) {
            both(x, y, f64::min);
        }
        self
    }
}

impl SimReport {
    /// `(min, median, max)` of the final `||x||_inf` of the runs that did not diverge.
    pub fn final_norm_summary(&self) -> Option<(f64, f64, f64)> {
        let norms = &self.final_norms;
        (!norms.is_empty()).then(|| (norms[0], norms[norms.len() / 2], norms[norms.len() - 1]))
    }
}

/// Scalars kept from each run, combined in run order so that sums do not depend on threads.
struct RunScalars {
    diverged: bool,
    final_norm: f64,
    rate_share: Vec<f64>,
    state_share: Vec<f64>,
    average_cost: f64,
    box_exponent: f64,
    contained: bool,
}

fn estimate(values: impl Iterator<Item = f64> + Clone) -> Estimate {
    let n = values.clone().count().max(1) as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    Estimate {
        mean,
        standard_error: (var / n).sqrt(),
    }
}

/// Runs `config.runs` simulations of `setup` in parallel.
pub fn simulate(setup: &RunSetup, config: SimConfig, control: &Control) -> SimReport {
    let n = setup.n;
    let samples = setup.sample_steps.len();
    let done = AtomicU64::new(0);
    let (acc, mut scalars): (Acc, Vec<(usize, RunScalars)>) = (0..config.runs)
        .into_par_iter()
        .filter_map(|i| {
            if control.is_cancelled() {
                return None;
            }
            let mut rng = Xoshiro::for_run(config.seed, i as u64);
            let result = run(setup, &mut rng);
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            if finished.is_multiple_of(64) {
                control.report(&Progress::Runs {
                    done: finished,
                    total: config.runs as u64,
                    elapsed: control.elapsed(),
                });
            }
            Some((i, result))
        })
        .fold(
            || (Acc::new(samples, n), Vec::new()),
            |(acc, mut list), (i, r)| {
                let t = r.transmissions.max(1) as f64;
                list.push((
                    i,
                    RunScalars {
                        diverged: r.diverged,
                        final_norm: r.final_norm,
                        rate_share: r.rate_counts.iter().map(|c| *c as f64 / t).collect(),
                        state_share: r.state_counts.iter().map(|c| *c as f64 / t).collect(),
                        average_cost: r.cost_sum / t,
                        box_exponent: setup.growth.ln()
                            - std::f64::consts::LN_2
                                * r.rate_counts
                                    .iter()
                                    .zip(&setup.bits)
                                    .map(|(c, b)| *c as f64 * f64::from(*b))
                                    .sum::<f64>()
                                / t,
                        contained: r.contained,
                    },
                ));
                (acc.add(&r, n), list)
            },
        )
        .reduce(
            || (Acc::new(samples, n), Vec::new()),
            |(a, mut la), (b, lb)| {
                la.extend(lb);
                (a.merge(b), la)
            },
        );
    scalars.sort_by_key(|(i, _)| *i);
    let runs: Vec<&RunScalars> = scalars.iter().map(|(_, s)| s).collect();
    let mut final_norms: Vec<f64> = runs
        .iter()
        .filter(|r| !r.diverged)
        .map(|r| r.final_norm)
        .collect();
    final_norms.sort_by(f64::total_cmp);
    let n_rates = setup.bits.len();
    let n_states = runs.first().map_or(0, |r| r.state_share.len());
    SimReport {
        envelope: acc.envelope,
        diverged_runs: runs.iter().filter(|r| r.diverged).count(),
        runs: runs.len(),
        final_norms,
        rate_frequency: (0..n_rates)
            .map(|k| estimate(runs.iter().map(move |r| r.rate_share[k])))
            .collect(),
        state_frequency: (0..n_states)
            .map(|k| estimate(runs.iter().map(move |r| r.state_share[k])))
            .collect(),
        average_cost: estimate(runs.iter().map(|r| r.average_cost)),
        box_exponent: estimate(runs.iter().map(|r| r.box_exponent)),
        contained: runs.iter().all(|r| r.contained),
        cancelled: runs.len() < config.runs,
    }
}
