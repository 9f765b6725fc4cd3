//! The link-log estimator against logs drawn from a known channel: the worked instance's SD-MC
//! and environment under a logging policy that tries every action and power at random.

mod support;

use sdmc_codesign::channel::{LinkCounts, LogShape, Slot, TraceCursor};
use sdmc_codesign::model::Spec;
use support::SplitMix;

/// An index drawn from `probs`.
fn pick(rng: &mut SplitMix, probs: &[f64]) -> usize {
    let u = rng.uniform();
    let mut acc = 0.0;
    for (i, p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.len() - 1
}

/// The shape of the worked instance's log, actions logged.
fn shape(spec: &Spec) -> LogShape {
    LogShape {
        rates: spec.n_rates(),
        states: spec.n_states(),
        actions: Some(spec.n_actions()),
        powers: spec.n_powers(),
    }
}

/// The counts of one trace of `slots` slots of `spec`'s loop under a uniform logging policy.
fn logged(spec: &Spec, slots: usize, rng: &mut SplitMix) -> LinkCounts {
    let mut counts = LinkCounts::new(shape(spec));
    let mut cursor = TraceCursor::default();
    let (mut r, mut s) = (0, 0);
    for _ in 0..slots {
        let a = (rng.uniform() * spec.n_actions() as f64) as usize;
        let p = (rng.uniform() * spec.n_powers() as f64) as usize;
        counts.push(
            &mut cursor,
            Slot {
                state: s,
                action: Some(a),
                power: p,
                rate: r,
            },
        );
        r = pick(rng, spec.channel().next_rate(r, s, p));
        s = pick(rng, spec.environment().next_state(s, a));
    }
    counts
}

fn worked() -> Spec {
    support::instances::parse(&support::worked_instance())
}

/// Over 200 traces of 2,000 slots, the 95% credible intervals (Jeffreys prior) cover the true
/// channel entries in 93-97% of cases.
#[test]
fn credible_intervals_cover_the_true_channel_at_their_credibility() {
    let spec = worked();
    let mut rng = SplitMix(24);
    let (mut covered, mut total) = (0usize, 0usize);
    for _ in 0..200 {
        let counts = logged(&spec, 2000, &mut rng);
        let posterior = counts.posterior(0.5, 0.95);
        for r in 0..spec.n_rates() {
            for s in 0..spec.n_states() {
                for p in 0..spec.n_powers() {
                    let row = &posterior.channel[counts.shape.channel_row(r, s, p)];
                    assert!(row.slots > 100, "every row is logged often");
                    for (j, &truth) in spec.channel().next_rate(r, s, p).iter().enumerate() {
                        let (lo, hi) = row.intervals[j];
                        covered += usize::from(lo <= truth && truth <= hi);
                        total += 1;
                    }
                }
            }
        }
    }
    let coverage = covered as f64 / total as f64;
    assert!(
        (0.93..=0.97).contains(&coverage),
        "coverage {coverage} of {total}"
    );
}

/// The largest error of the posterior means falls as `1 / sqrt(n)`: ten times the slots, about
/// `sqrt(10)` = 3.16 times smaller (averaged over 10 logs at each length).
#[test]
fn the_error_of_the_means_falls_as_one_over_root_n() {
    let spec = worked();
    let mut rng = SplitMix(7);
    let error_at = |slots: usize, rng: &mut SplitMix| {
        let mut sum = 0.0;
        for _ in 0..10 {
            let counts = logged(&spec, slots, rng);
            let posterior = counts.posterior(0.5, 0.95);
            let mut worst = 0.0f64;
            for r in 0..spec.n_rates() {
                for s in 0..spec.n_states() {
                    for p in 0..spec.n_powers() {
                        let row = &posterior.channel[counts.shape.channel_row(r, s, p)];
                        let truth = spec.channel().next_rate(r, s, p);
                        for (m, t) in row.mean.iter().zip(truth) {
                            worst = worst.max((m - t).abs());
                        }
                    }
                }
            }
            sum += worst;
        }
        sum / 10.0
    };
    let errors: Vec<f64> = [2_000, 20_000, 200_000]
        .into_iter()
        .map(|n| error_at(n, &mut rng))
        .collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((2.0..=5.0).contains(&ratio), "{errors:?}: ratio {ratio}");
    }
    assert!(errors[2] < 0.01, "{errors:?}");
}

/// The environment's transitions are estimated with the channel when actions are logged.
#[test]
fn the_environment_is_estimated_from_the_logged_actions() {
    let spec = worked();
    let counts = logged(&spec, 200_000, &mut SplitMix(3));
    let posterior = counts.posterior(0.5, 0.95);
    let env = posterior.environment.expect("actions are logged");
    for s in 0..spec.n_states() {
        for a in 0..spec.n_actions() {
            let row = &env[s * spec.n_actions() + a];
            for (m, t) in row.mean.iter().zip(spec.environment().next_state(s, a)) {
                assert!((m - t).abs() < 0.01, "s{s} a{a}: {m} vs {t}");
            }
        }
    }
    // A first-order chain: no order check warns.
    assert!(posterior.order.iter().all(|c| !c.first_order_worse));
}
