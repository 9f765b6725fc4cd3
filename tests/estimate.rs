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
        s = pick(rng, &spec.environment().transition(s, a).to_dense());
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
            for (m, t) in row
                .mean
                .iter()
                .zip(&spec.environment().transition(s, a).to_dense())
            {
                assert!((m - t).abs() < 0.01, "s{s} a{a}: {m} vs {t}");
            }
        }
    }
    // A first-order chain: no order check warns.
    assert!(posterior.order.iter().all(|c| !c.first_order_worse));
}

/// The worked policy on the channel estimated from `examples/link-log.csv`, with its posterior.
fn posterior_request() -> sdmc_codesign::api::stability::StabilityRequest {
    let text = include_str!("../examples/requests/stability-posterior.json");
    serde_json::from_str(text).unwrap()
}

/// `work` on a pool of `threads` threads.
fn on_threads<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(work)
}

fn posterior_of(
    req: &sdmc_codesign::api::stability::StabilityRequest,
    threads: usize,
) -> sdmc_codesign::analysis::PosteriorCertificates {
    use sdmc_codesign::model::SizeLimits;
    let spec = req.to_spec(&SizeLimits::default()).unwrap();
    let params = req.stability_params().unwrap();
    let policy = req.policy.to_policy(&spec).unwrap();
    let initial = req.initial(&spec).unwrap();
    let (posterior, samples, seed) = req
        .channel_posterior
        .as_ref()
        .unwrap()
        .to_posterior(&spec, 1)
        .unwrap();
    on_threads(threads, || {
        sdmc_codesign::analysis::posterior_certificates(
            &spec,
            &policy,
            initial,
            &params,
            &posterior,
            (samples, seed),
        )
    })
}

/// The same seed gives the same posterior certificates on one thread and on several; with a
/// thousand times the data the posterior concentrates on the estimate, and the certificates'
/// quantiles on the point answer's MATIs.
#[test]
fn posterior_certificates_depend_on_the_seed_alone_and_concentrate_with_data() {
    let req = posterior_request();
    let one = posterior_of(&req, 1);
    assert_eq!(one, posterior_of(&req, 2));
    let names: Vec<&str> = one.certificates.iter().map(|c| c.certificate).collect();
    assert_eq!(names, ["almost_sure", "first_moment", "mean_square"]);
    for c in &one.certificates {
        let [q05, q50, q95] = c.quantiles;
        assert!(q05 < q50 && q50 < q95, "{c:?}");
    }
    // The point answer: the policy's certificates on the estimated channel itself.
    let mut more = req.clone();
    let counts = &mut more.channel_posterior.as_mut().unwrap().counts;
    for row in counts
        .values_mut()
        .flat_map(|s| s.values_mut())
        .flat_map(|p| p.values_mut())
    {
        for c in row.values_mut() {
            *c *= 1000;
        }
    }
    let point = [0.016_408_324, 0.013_671_011, 0.011_286_063];
    let wide = posterior_of(&req, 2);
    let narrow = posterior_of(&more, 2);
    for ((w, n), t) in wide
        .certificates
        .iter()
        .zip(&narrow.certificates)
        .zip(point)
    {
        let spread = |q: [f64; 3]| q[2] - q[0];
        assert!(
            spread(n.quantiles) < 0.1 * spread(w.quantiles),
            "{w:?} {n:?}"
        );
        assert!((n.quantiles[1] / t - 1.0).abs() < 2e-3, "{n:?} vs {t}");
    }
}

/// The worked instance's almost-sure co-design at 20 ms with the batch reactor, as a request.
fn almost_sure_request() -> sdmc_codesign::api::codesign::CodesignRequest {
    let text = std::fs::read_to_string("tests/golden/codesign-almost-sure-0.02.json").unwrap();
    let case: serde_json::Value = serde_json::from_str(&text).unwrap();
    serde_json::from_value(case["request"]["body"].clone()).unwrap()
}

/// Over 200 replications, each a 2,000-slot log of the worked instance: the credible design at
/// 0.95 (its design interval picked on 100 draws of the widened posterior) certifies 20 ms under
/// the true channel in at least 95% of them, where the posterior-mean design at 20 ms fails in
/// about two thirds.
#[test]
fn a_credible_design_holds_on_the_true_channel_at_its_credibility() {
    use sdmc_codesign::analysis::{certifies, policy_certificates};
    use sdmc_codesign::channel::ChannelPosterior;
    use sdmc_codesign::control::Control;
    use sdmc_codesign::model::SizeLimits;
    use sdmc_codesign::solve::{Credibility, Requirement, credible_codesign};
    let req = almost_sure_request();
    let truth = req
        .to_input(&SizeLimits::default(), std::time::Duration::from_secs(60))
        .unwrap();
    let Requirement::AlmostSure { growth_rate, .. } = truth.requirement else {
        panic!("an almost-sure design");
    };
    let holds = |design: &sdmc_codesign::solve::Codesign| {
        // No policy (an infeasible design) holds nothing.
        design.policy.as_ref().is_some_and(|p| {
            policy_certificates(&truth.spec, &p.policy, truth.initial, growth_rate)
                .is_ok_and(|c| certifies(c.almost_sure_mati_s, 0.02))
        })
    };
    let mut rng = SplitMix(2026);
    let reps = 200;
    let (mut credible_holds, mut mean_fails) = (0, 0);
    for rep in 0..reps {
        let counts = logged(&truth.spec, 2000, &mut rng);
        let (m, s, p) = (
            truth.spec.n_rates(),
            truth.spec.n_states(),
            truth.spec.n_powers(),
        );
        let posterior = ChannelPosterior::new((m, s, p), &counts.channel, 0.5);
        let mut input = truth.clone();
        input.spec = truth.spec.with_channel(posterior.mean());
        let credibility = Credibility {
            level: 0.95,
            samples: 100,
            seed: rep,
        };
        // A deadline of its own for each replication.
        let control = Control::with_time_limit(std::time::Duration::from_secs(60));
        let design = credible_codesign(&input, &posterior, credibility, &control).unwrap();
        assert!(
            design.met,
            "replication {rep}: {:?}",
            design.design_interval_s
        );
        credible_holds += usize::from(holds(&design.design));
        mean_fails += usize::from(!holds(&input.solve(&control).unwrap()));
    }
    eprintln!(
        "credible design holds in {credible_holds} of {reps}; the posterior-mean design fails in \
         {mean_fails}"
    );
    assert!(credible_holds >= 190, "{credible_holds} of {reps}");
    assert!(mean_fails >= 120, "{mean_fails} of {reps}");
}

/// The batch reactor's MATI question over the rate chain logged in `examples/link-log.csv`.
fn chain_posterior_request() -> sdmc_codesign::api::mati::MatiRequest {
    let text = include_str!("../examples/requests/mati-posterior.json");
    serde_json::from_str(text).unwrap()
}

fn chain_posterior_of(
    req: &sdmc_codesign::api::mati::MatiRequest,
    threads: usize,
) -> sdmc_codesign::analysis::PosteriorCertificates {
    use sdmc_codesign::analysis::{MatiQuestion, StabilityParams, posterior_chain_certificates};
    let (l, zeta, question, names) = req
        .question(&sdmc_codesign::model::SizeLimits::default())
        .unwrap();
    let MatiQuestion::Chain {
        lambdas,
        initial,
        linear,
        ..
    } = question
    else {
        panic!("a rate chain question");
    };
    let (posterior, draws, interval_s) = req.posterior(&names.unwrap()).unwrap().unwrap();
    let params = StabilityParams {
        growth: Some((l, zeta)),
        linear,
        interval_s,
        ..StabilityParams::default()
    };
    on_threads(threads, || {
        posterior_chain_certificates(&lambdas, initial, &params, &posterior, draws)
    })
}

/// A logged rate chain's certificates: the same for the same seed on one thread and on
/// several, `probability_certified` at a certificate's posterior median is one half, and a
/// chain logged for a million transitions concentrates on the chain itself: the i.i.d. law
/// 0.2/0.8 of `mati-certificates-iid`, whose recorded certificates the medians meet.
#[test]
fn a_logged_rate_chains_certificates_concentrate_on_the_chain_it_was_logged_from() {
    let req = chain_posterior_request();
    let one = chain_posterior_of(&req, 1);
    assert_eq!(one, chain_posterior_of(&req, 2));
    let names: Vec<&str> = one.certificates.iter().map(|c| c.certificate).collect();
    assert_eq!(names, ["almost_sure", "first_moment", "mean_square"]);
    for c in &one.certificates {
        let [q05, q50, q95] = c.quantiles;
        assert!(q05 < q50 && q50 < q95, "{c:?}");
    }
    let mut at_median = req.clone();
    let median = one.certificates[0].quantiles[1];
    at_median.pbar_posterior.as_mut().unwrap().interval_s = Some(median);
    let half = chain_posterior_of(&at_median, 2).certificates[0]
        .probability_certified
        .unwrap();
    assert!((half - 0.5).abs() <= 0.002, "{half}");

    let mut iid = req.clone();
    let posterior = iid.pbar_posterior.as_mut().unwrap();
    for row in posterior.counts.values_mut() {
        *row = [("r1".to_string(), 200_000), ("r2".to_string(), 800_000)].into();
    }
    let golden = std::fs::read_to_string("tests/golden/mati-certificates-iid.json").unwrap();
    let golden: serde_json::Value = serde_json::from_str(&golden).unwrap();
    let recorded = &golden["response"]["body"]["certificates"]["mati_s"];
    let narrow = chain_posterior_of(&iid, 2);
    for c in &narrow.certificates {
        let [q05, q50, q95] = c.quantiles;
        let t = recorded[c.certificate].as_f64().unwrap();
        assert!((q50 / t - 1.0).abs() < 1e-3, "{c:?} vs {t}");
        assert!(q95 - q05 < 0.01 * t, "{c:?}");
    }
}

/// `rate_counts` is the logged rate chain: `counts.channel` summed over state and power, one
/// transition per pair of consecutive slots of a trace.
#[tokio::test]
async fn the_rate_counts_are_the_channel_counts_summed_over_state_and_power() {
    let text = include_str!("../examples/requests/estimate.json");
    let body: serde_json::Value = serde_json::from_str(text).unwrap();
    let reply = support::post_json(support::default_app(), "/v1/channels/estimate", &body).await;
    assert_eq!(reply.status, 200, "{}", reply.text);
    let b = &reply.body;
    let mut total = 0;
    for (from, row) in b["rate_counts"].as_object().unwrap() {
        for (to, n) in row.as_object().unwrap() {
            let summed: u64 = b["counts"]["channel"][from]
                .as_object()
                .unwrap()
                .values()
                .flat_map(|by_power| by_power.as_object().unwrap().values())
                .map(|row| row[to].as_u64().unwrap())
                .sum();
            assert_eq!(n.as_u64().unwrap(), summed, "{from} -> {to}");
            total += summed;
        }
    }
    let transitions = b["logged_slots"].as_u64().unwrap() - b["traces"].as_u64().unwrap();
    assert_eq!(total, transitions);
}
