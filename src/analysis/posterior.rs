//! A policy's certificates under a channel known only through its posterior: the distribution of
//! each certificate's MATI over posterior draws, and the share of draws that certify an interval.
//! The same for a rate chain known only through its logged transitions.

use rayon::prelude::*;

use super::mati_question::chain_certificates;
use super::{
    CertifiedMatis, RateTransitions, StabilityParams, certifies, evaluate, policy_certificates,
    required_lambda_bar,
};
use crate::channel::ChannelPosterior;
use crate::model::{Channel, Policy, Spec};

/// Each certificate's MATI over the draws: its 5%, 50% and 95% quantiles.
#[derive(Debug, Clone, PartialEq)]
pub struct MatiQuantiles {
    /// The certificate.
    pub certificate: &'static str,
    /// The 5%, 50% and 95% quantiles, seconds.
    pub quantiles: [f64; 3],
    /// The share of draws whose MATI covers the interval asked about, when there is one.
    pub probability_certified: Option<f64>,
}

/// The posterior view of a policy's certificates.
#[derive(Debug, Clone, PartialEq)]
pub struct PosteriorCertificates {
    /// The draws evaluated.
    pub samples: usize,
    /// Each certificate that applies, in the order of [`CertifiedMatis::named`].
    pub certificates: Vec<MatiQuantiles>,
}

/// The `q`-quantile of `sorted` (linear interpolation between order statistics).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (at - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Every certificate's MATI for `policy` on `spec` with its channel replaced by each of `samples`
/// draws of `posterior` (draw `k` of stream `seed`, the same whatever the thread count), for the
/// certificates that apply on `spec`'s own channel. A draw under which the policy has no single
/// long-run behaviour, or a level of 1 or more, certifies nothing there (MATI 0).
pub fn posterior_certificates(
    spec: &Spec,
    policy: &Policy,
    initial: (usize, usize),
    params: &StabilityParams,
    posterior: &ChannelPosterior,
    (samples, seed): (usize, u64),
) -> PosteriorCertificates {
    // The certificates that apply to the policy on `spec`'s own channel.
    let names: Vec<&'static str> = evaluate(spec, policy, initial)
        .map(|eval| {
            let certificates = params
                .linear
                .and_then(|l| policy_certificates(spec, policy, initial, l.growth_rate).ok());
            CertifiedMatis::new(params, eval.required_lambda_bar, certificates.as_ref())
                .named()
                .into_iter()
                .map(|(n, _)| n)
                .collect()
        })
        .unwrap_or_default();
    let draws: Vec<Vec<f64>> = (0..samples as u64)
        .into_par_iter()
        .map(|k| {
            let drawn = spec.with_channel(posterior.draw(seed, k));
            let Ok(eval) = evaluate(&drawn, policy, initial) else {
                return vec![0.0; names.len()];
            };
            let certificates = params
                .linear
                .and_then(|l| policy_certificates(&drawn, policy, initial, l.growth_rate).ok());
            let matis =
                CertifiedMatis::new(params, eval.required_lambda_bar, certificates.as_ref());
            by_name(&names, &matis)
        })
        .collect();
    summarize(&names, draws, params.interval_s)
}

/// Every certificate's MATI for the rate chain of `lambdas` started in `initial`, with its
/// transitions replaced by each of `samples` draws of `posterior` (a posterior of one state and
/// one power: `P(r' | r)`), for the certificates that apply at the posterior mean. `params`
/// carries `L` and `zeta`, the linear plant (for the box-quantizer certificates) and the interval
/// asked about. A draw whose level is 1 or more certifies nothing (MATI 0).
pub fn posterior_chain_certificates(
    lambdas: &[f64],
    initial: usize,
    params: &StabilityParams,
    posterior: &ChannelPosterior,
    (samples, seed): (usize, u64),
) -> PosteriorCertificates {
    let names: Vec<&'static str> = chain_matis(lambdas, &posterior.mean(), initial, params)
        .named()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    let draws = (0..samples as u64)
        .into_par_iter()
        .map(|k| {
            by_name(
                &names,
                &chain_matis(lambdas, &posterior.draw(seed, k), initial, params),
            )
        })
        .collect();
    summarize(&names, draws, params.interval_s)
}

/// The certificates' MATIs of the rate chain `channel` (one state, one power) started in
/// `initial`, as `/v1/mati` gives them for a chain.
fn chain_matis(
    lambdas: &[f64],
    channel: &Channel,
    initial: usize,
    params: &StabilityParams,
) -> CertifiedMatis {
    let full = RateTransitions::from_rows(
        (0..lambdas.len())
            .map(|r| Some(channel.next_rate(r, 0, 0).to_vec()))
            .collect(),
    );
    let level = required_lambda_bar(lambdas, &full.clone().from_start(initial));
    let certificates = params
        .linear
        .and_then(|l| chain_certificates(&full, lambdas, initial, l.growth_rate).ok());
    CertifiedMatis::new(params, level, certificates.as_ref())
}

/// The MATIs of `names` in `matis`, 0 for one that does not apply in this draw.
fn by_name(names: &[&'static str], matis: &CertifiedMatis) -> Vec<f64> {
    let named = matis.named();
    names
        .iter()
        .map(|n| named.iter().find(|(m, _)| m == n).map_or(0.0, |(_, t)| *t))
        .collect()
}

/// The quantiles of each certificate's MATI over `draws` (`draws[k][i]`: certificate `i` in draw
/// `k`), and the share of draws that certify `interval_s`.
fn summarize(
    names: &[&'static str],
    draws: Vec<Vec<f64>>,
    interval_s: Option<f64>,
) -> PosteriorCertificates {
    let samples = draws.len();
    let certificates = names
        .iter()
        .enumerate()
        .map(|(i, &certificate)| {
            let mut values: Vec<f64> = draws.iter().map(|d| d[i]).collect();
            values.sort_by(f64::total_cmp);
            MatiQuantiles {
                certificate,
                quantiles: [0.05, 0.5, 0.95].map(|q| quantile(&values, q)),
                probability_certified: interval_s.map(|t| {
                    values.iter().filter(|&&m| certifies(m, t)).count() as f64 / samples as f64
                }),
            }
        })
        .collect();
    PosteriorCertificates {
        samples,
        certificates,
    }
}
