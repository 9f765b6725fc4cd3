//! A co-design that holds on the real link with a stated credibility, when the channel is known
//! only through its posterior: the cheapest almost-sure design, at the posterior mean, for the
//! shortest design interval `T' >= T` whose policy certifies `T` on at least that share of the
//! draws of the posterior widened [`JUDGING_WIDENING`] times.
//!
//! Judged on the posterior itself, a policy designed at its mean is over-trusted: the design
//! leans on the rows whose estimates happen to look good, and the draws are centred on those
//! same estimates. On the worked instance such a design at 0.95 held on the true link in 88.5%
//! of 200 logs; judged on the posterior of half the log (twice its spread), in 98%.

use rayon::prelude::*;

use super::{Codesign, CodesignInput, IntervalTarget, Requirement, SolveError};
use crate::analysis::{certifies, policy_certificates};
use crate::channel::ChannelPosterior;
use crate::control::Control;
use crate::model::Policy;

/// How a credible design is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Credibility {
    /// The share of posterior draws the policy must certify the interval in, in (0, 1).
    pub level: f64,
    /// Draws to pick the design interval on; as many fresh ones judge the result.
    pub samples: usize,
    /// The draws' seed.
    pub seed: u64,
}

/// A credible design and how credible it is.
#[derive(Debug, Clone)]
pub struct CredibleDesign {
    /// The design, at `design_interval_s` on the posterior mean (the request's channel).
    pub design: Codesign,
    /// The interval the design is made for, `T' >= T`.
    pub design_interval_s: f64,
    /// The share of the draws `T'` was picked on that certify `T`.
    pub on_design_draws: f64,
    /// The share of fresh draws that certify `T`: the credibility reached.
    pub reached: f64,
    /// For contrast, the share of the same fresh draws in which the posterior-mean design at `T`
    /// itself certifies `T`.
    pub mean_design: f64,
    /// Whether the credibility was reached on the design draws (else the design is the one at
    /// the largest interval the posterior mean certifies, the most credible there is).
    pub met: bool,
}

/// The judging draws come from the posterior of `1 / JUDGING_WIDENING` of the log: 2 is the
/// posterior of half the log, with twice the spread (an empirical correction for the design's
/// tuning to its own estimate, checked on the worked instance in `tests/estimate.rs`).
pub const JUDGING_WIDENING: f64 = 2.0;

/// Most bisection steps on the design interval (it stops at 0.1% of the interval).
const STEPS: usize = 40;

/// The share of draws `range` of `posterior` under which `policy` certifies `interval_s`
/// almost surely, from the loop's start.
fn share(
    input: &CodesignInput,
    policy: Option<&Policy>,
    posterior: &ChannelPosterior,
    (seed, range): (u64, std::ops::Range<u64>),
    (growth_rate, interval_s): (f64, f64),
) -> f64 {
    let Some(policy) = policy else {
        return 0.0;
    };
    let n = (range.end - range.start) as f64;
    let certified = range
        .into_par_iter()
        .filter(|&k| {
            let drawn = input.spec.with_channel(posterior.draw(seed, k));
            policy_certificates(&drawn, policy, input.initial, growth_rate)
                .is_ok_and(|c| certifies(c.almost_sure_mati_s, interval_s))
        })
        .count();
    certified as f64 / n
}

/// The credible design of `input` (an almost-sure design for an interval, at the posterior mean),
/// under `posterior`, judged on its widened draws.
pub fn credible_codesign(
    input: &CodesignInput,
    posterior: &ChannelPosterior,
    credibility: Credibility,
    control: &Control,
) -> Result<CredibleDesign, SolveError> {
    let Requirement::AlmostSure {
        growth_rate,
        target: IntervalTarget::Interval(interval),
        initial,
    } = input.requirement
    else {
        unreachable!("a credible design is an almost-sure design for an interval");
    };
    let at = |target: IntervalTarget| -> Result<Codesign, SolveError> {
        let one = CodesignInput {
            requirement: Requirement::AlmostSure {
                growth_rate,
                target,
                initial,
            },
            ..input.clone()
        };
        one.solve(control)
    };
    let posterior = &posterior.widened(JUDGING_WIDENING);
    let samples = credibility.samples as u64;
    let design_draws = (credibility.seed, 0..samples);
    let fresh = || (credibility.seed, samples..2 * samples);
    let policy = |d: &Codesign| d.policy.as_ref().map(|p| p.policy.clone());
    let judge = |d: &Codesign, draws| {
        share(
            input,
            policy(d).as_ref(),
            posterior,
            draws,
            (growth_rate, interval),
        )
    };
    let mean_design = at(IntervalTarget::Interval(interval))?;
    let mean_share = judge(&mean_design, design_draws.clone());
    let (design, design_interval_s, on_design_draws, met) = if mean_share >= credibility.level {
        (mean_design.clone(), interval, mean_share, true)
    } else {
        let largest = at(IntervalTarget::Largest)?;
        let top = largest.interval_s.unwrap_or(interval);
        let top_share = judge(&largest, design_draws.clone());
        if top <= interval || top_share < credibility.level {
            (largest, top, top_share, false)
        } else {
            // The shortest design interval whose design is credible: bisection on [T, T_max].
            let (mut lo, mut hi) = (interval, top);
            let (mut best, mut best_share) = (largest, top_share);
            for _ in 0..STEPS {
                if hi - lo <= 1e-3 * hi || control.is_cancelled() || control.is_expired() {
                    break;
                }
                let mid = 0.5 * (lo + hi);
                let d = at(IntervalTarget::Interval(mid))?;
                let s = judge(&d, design_draws.clone());
                if s >= credibility.level {
                    (hi, best, best_share) = (mid, d, s);
                } else {
                    lo = mid;
                }
            }
            (best, hi, best_share, true)
        }
    };
    Ok(CredibleDesign {
        reached: judge(&design, fresh()),
        mean_design: judge(&mean_design, fresh()),
        design,
        design_interval_s,
        on_design_draws,
        met,
    })
}
