//! Many runs in parallel (one random stream each), summarised without storing trajectories.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::batch::{LANES, run_batch};
use super::rng::Xoshiro;
use super::run::{RunResult, RunSetup};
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

/// Scalars kept from each run of a chunk, combined in run order so that sums do not depend on
/// threads.
struct RunScalars {
    diverged: bool,
    final_norm: f64,
    rate_counts: Vec<u64>,
    state_counts: Vec<u64>,
    transmissions: u64,
    cost_sum: f64,
    box_exponent: f64,
    contained: bool,
}

/// A mean and variance accumulated one value at a time (Welford), in a fixed order.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: f64,
    mean: f64,
    m2: f64,
}

impl Moments {
    fn add(&mut self, v: f64) {
        self.n += 1.0;
        let delta = v - self.mean;
        self.mean += delta / self.n;
        self.m2 += delta * (v - self.mean);
    }

    fn estimate(&self) -> Estimate {
        let n = self.n.max(1.0);
        let var = self.m2 / (self.n - 1.0).max(1.0);
        Estimate {
            mean: self.mean,
            standard_error: (var / n).sqrt(),
        }
    }
}

/// What the runs add up to, kept per run only where the answer needs it: the final norms, for
/// their median (8 bytes a run).
struct Totals {
    runs: usize,
    diverged: usize,
    final_norms: Vec<f64>,
    rate_frequency: Vec<Moments>,
    state_frequency: Vec<Moments>,
    average_cost: Moments,
    box_exponent: Moments,
    contained: bool,
}

impl Totals {
    fn add(&mut self, r: &RunScalars) {
        let t = r.transmissions.max(1) as f64;
        self.runs += 1;
        if r.diverged {
            self.diverged += 1;
        } else {
            self.final_norms.push(r.final_norm);
        }
        for (m, c) in self.rate_frequency.iter_mut().zip(&r.rate_counts) {
            m.add(*c as f64 / t);
        }
        for (m, c) in self.state_frequency.iter_mut().zip(&r.state_counts) {
            m.add(*c as f64 / t);
        }
        self.average_cost.add(r.cost_sum / t);
        self.box_exponent.add(r.box_exponent);
        self.contained &= r.contained;
    }
}

/// Runs simulated in parallel at a time: the per-run scalars of one chunk are all that is held
/// beyond the totals, so memory does not grow with `runs`.
const CHUNK: usize = 4096;

/// Runs `config.runs` simulations of `setup` in parallel, `CHUNK` at a time.
pub fn simulate(setup: &RunSetup, config: SimConfig, control: &Control) -> SimReport {
    let n = setup.n;
    let samples = setup.sample_steps.len();
    let n_states = setup.n_states();
    let done = AtomicU64::new(0);
    let mut acc = Acc::new(samples, n);
    let mut totals = Totals {
        runs: 0,
        diverged: 0,
        final_norms: Vec::new(),
        rate_frequency: vec![Moments::default(); setup.bits.len()],
        state_frequency: vec![Moments::default(); n_states],
        average_cost: Moments::default(),
        box_exponent: Moments::default(),
        contained: true,
    };
    let ln_growth = setup.growth.ln();
    for start in (0..config.runs).step_by(CHUNK) {
        let end = (start + CHUNK).min(config.runs);
        let (chunk_acc, mut scalars): (Acc, Vec<(usize, RunScalars)>) = (start..end)
            .step_by(LANES)
            .collect::<Vec<_>>()
            .into_par_iter()
            .flat_map_iter(|first| {
                let last = (first + LANES).min(end);
                if control.is_cancelled() {
                    return Vec::new();
                }
                let mut rngs: Vec<Xoshiro> = (first..last)
                    .map(|i| Xoshiro::for_run(config.seed, i as u64))
                    .collect();
                let Some(results) = run_batch(setup, &mut rngs, control.cancel_flag()) else {
                    return Vec::new();
                };
                let before = done.fetch_add(results.len() as u64, Ordering::Relaxed);
                let finished = before + results.len() as u64;
                if finished / 64 > before / 64 {
                    control.report(&Progress::Runs {
                        done: finished,
                        total: config.runs as u64,
                        elapsed: control.elapsed(),
                    });
                }
                (first..last).zip(results).collect()
            })
            .fold(
                || (Acc::new(samples, n), Vec::new()),
                |(acc, mut list), (i, r)| {
                    let t = r.transmissions.max(1) as f64;
                    let bits: f64 = r
                        .rate_counts
                        .iter()
                        .zip(&setup.bits)
                        .map(|(c, b)| *c as f64 * f64::from(*b))
                        .sum();
                    let acc = acc.add(&r, n);
                    list.push((
                        i,
                        RunScalars {
                            diverged: r.diverged,
                            final_norm: r.final_norm,
                            box_exponent: ln_growth - std::f64::consts::LN_2 * bits / t,
                            rate_counts: r.rate_counts,
                            state_counts: r.state_counts,
                            transmissions: r.transmissions,
                            cost_sum: r.cost_sum,
                            contained: r.contained,
                        },
                    ));
                    (acc, list)
                },
            )
            .reduce(
                || (Acc::new(samples, n), Vec::new()),
                |(a, mut la), (b, lb)| {
                    la.extend(lb);
                    (a.merge(b), la)
                },
            );
        acc = acc.merge(chunk_acc);
        scalars.sort_by_key(|(i, _)| *i);
        for (_, r) in &scalars {
            totals.add(r);
        }
        if control.is_cancelled() {
            break;
        }
    }
    totals.final_norms.sort_by(f64::total_cmp);
    SimReport {
        envelope: acc.envelope,
        diverged_runs: totals.diverged,
        runs: totals.runs,
        final_norms: totals.final_norms,
        rate_frequency: totals
            .rate_frequency
            .iter()
            .map(Moments::estimate)
            .collect(),
        state_frequency: totals
            .state_frequency
            .iter()
            .map(Moments::estimate)
            .collect(),
        average_cost: totals.average_cost.estimate(),
        box_exponent: totals.box_exponent.estimate(),
        contained: totals.contained,
        cancelled: totals.runs < config.runs,
    }
}
