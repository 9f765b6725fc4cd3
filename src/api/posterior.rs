//! `channel_posterior`: the counts `/v1/channels/estimate` returns, given back with a policy so
//! that its certificates carry their credibility: each certificate's MATI over posterior draws.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::estimate::{Counts4, PriorDto};
use super::tables::by_name;
use crate::analysis::PosteriorCertificates;
use crate::channel::ChannelPosterior;
use crate::model::{Names, Spec, ValidationError};
use crate::solve::{Credibility, CredibleDesign};

/// Most posterior draws one request may ask for.
pub const MAX_SAMPLES: usize = 100_000;

/// Most `samples x n^3` (`n` the policy chain's states, rates times states): the dense solves
/// the draws cost.
const MAX_WORK: f64 = 2e10;

/// The channel's posterior, as link-log counts and a prior.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ChannelPosteriorDto {
    /// `counts[from][state][power][to]`: the transitions counted, as `/v1/channels/estimate`
    /// returns them in `counts.channel` (absent entries 0).
    #[schema(value_type = Object)]
    pub counts: Counts4,
    /// The prior the counts update (default Jeffreys, 0.5 per entry).
    #[serde(default)]
    pub prior: Option<PriorDto>,
    /// Posterior draws to evaluate (default 1000, at most 100,000).
    #[serde(default)]
    #[schema(minimum = 1, maximum = 100000)]
    pub samples: Option<usize>,
    /// The draws' seed (default 0): the same seed gives the same answer, whatever the threads.
    #[serde(default)]
    pub seed: Option<u64>,
    /// `/v1/codesign` only: the share of posterior draws, in (0, 1), in which the designed
    /// policy must certify `stability.interval_s` (certificate `almost_sure`).
    #[serde(default)]
    #[schema(exclusive_minimum = 0, exclusive_maximum = 1)]
    pub credibility: Option<f64>,
}

impl ChannelPosteriorDto {
    /// The posterior over `spec`'s channel, the number of draws and the seed, for work that
    /// evaluates the draws `passes` times.
    pub fn to_posterior(
        &self,
        spec: &Spec,
        passes: usize,
    ) -> Result<(ChannelPosterior, usize, u64), ValidationError> {
        let (rates, states, _, powers) = spec.names();
        let (m, ns, np) = (rates.len(), states.len(), powers.len());
        let (samples, prior) = draws_and_prior(
            "channel_posterior",
            (self.samples, self.prior),
            m * ns,
            passes,
        )?;
        let mut counts = vec![0u64; m * ns * np * m];
        let field = "channel_posterior.counts";
        for (r, by_state) in by_name(field, &self.counts, rates, "rate")?
            .into_iter()
            .enumerate()
        {
            let Some(by_state) = by_state else { continue };
            let at = format!("{field}.{}", rates.name(r));
            for (s, by_power) in by_name(&at, by_state, states, "state")?
                .into_iter()
                .enumerate()
            {
                let Some(by_power) = by_power else { continue };
                let at = format!("{at}.{}", states.name(s));
                for (p, row) in by_name(&at, by_power, powers, "power")?
                    .into_iter()
                    .enumerate()
                {
                    let Some(row) = row else { continue };
                    let at = format!("{at}.{}", powers.name(p));
                    for (j, c) in by_name(&at, row, rates, "rate")?.into_iter().enumerate() {
                        counts[((r * ns + s) * np + p) * m + j] = c.copied().unwrap_or(0);
                    }
                }
            }
        }
        Ok((
            ChannelPosterior::new((m, ns, np), &counts, prior),
            samples,
            self.seed.unwrap_or(0),
        ))
    }
}

/// The number of draws (default 1000) and the prior's parameter (default Jeffreys) of the
/// posterior block at `field`, for work that evaluates the draws of an `n`-state chain `passes`
/// times.
fn draws_and_prior(
    field: &str,
    (samples, prior): (Option<usize>, Option<PriorDto>),
    n: usize,
    passes: usize,
) -> Result<(usize, f64), ValidationError> {
    let samples = samples.unwrap_or(1000);
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(ValidationError::new(
            format!("{field}.samples"),
            format!("must be between 1 and {MAX_SAMPLES}, got {samples}"),
        ));
    }
    if (samples * passes) as f64 * (n as f64).powi(3) > MAX_WORK {
        return Err(ValidationError::new(
            format!("{field}.samples"),
            format!(
                "{samples} draws of a {n} x {n} chain are more work than this service does in \
                 one request: ask for fewer"
            ),
        ));
    }
    let prior = prior.unwrap_or_default().dirichlet;
    if !(prior.is_finite() && prior > 0.0) {
        return Err(ValidationError::new(
            format!("{field}.prior.dirichlet"),
            format!("must be a positive number, got {prior}"),
        ));
    }
    Ok((samples, prior))
}

/// A rate chain's posterior, as logged rate transitions and a prior: `/v1/mati`'s question
/// about a chain known only from its link log.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PbarPosteriorDto {
    /// `counts[from][to]`: the rate transitions counted, as `/v1/channels/estimate` returns
    /// them in `rate_counts` (absent entries 0).
    pub counts: IndexMap<String, IndexMap<String, u64>>,
    /// The prior the counts update (default Jeffreys, 0.5 per entry).
    #[serde(default)]
    pub prior: Option<PriorDto>,
    /// Posterior draws to evaluate (default 1000, at most 100,000).
    #[serde(default)]
    #[schema(minimum = 1, maximum = 100000)]
    pub samples: Option<usize>,
    /// The draws' seed (default 0): the same seed gives the same answer, whatever the threads.
    #[serde(default)]
    pub seed: Option<u64>,
    /// The interval whose probability of being certified to report, seconds.
    #[serde(default)]
    #[schema(exclusive_minimum = 0)]
    pub interval_s: Option<f64>,
}

impl PbarPosteriorDto {
    /// The posterior over the chain of `rates` (a posterior of one state and one power), the
    /// number of draws and the seed.
    pub fn to_posterior(
        &self,
        rates: &Names,
    ) -> Result<(ChannelPosterior, usize, u64), ValidationError> {
        let m = rates.len();
        let (samples, prior) = draws_and_prior("pbar_posterior", (self.samples, self.prior), m, 1)?;
        let mut counts = vec![0u64; m * m];
        let field = "pbar_posterior.counts";
        for (r, row) in by_name(field, &self.counts, rates, "rate")?
            .into_iter()
            .enumerate()
        {
            let Some(row) = row else { continue };
            let at = format!("{field}.{}", rates.name(r));
            for (j, c) in by_name(&at, row, rates, "rate")?.into_iter().enumerate() {
                counts[r * m + j] = c.copied().unwrap_or(0);
            }
        }
        Ok((
            ChannelPosterior::new((m, 1, 1), &counts, prior),
            samples,
            self.seed.unwrap_or(0),
        ))
    }
}

/// A certificate's MATI over the posterior draws.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct MatiQuantilesDto {
    /// 5% quantile, seconds.
    pub q05: f64,
    /// Median, seconds.
    pub q50: f64,
    /// 95% quantile, seconds.
    pub q95: f64,
}

/// The policy's certificates under the channel's posterior.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PosteriorDto {
    /// Draws evaluated.
    pub samples: usize,
    /// Their seed.
    pub seed: u64,
    /// Each certificate's MATI over the draws (0 in a draw that certifies nothing).
    pub mati_s: IndexMap<String, MatiQuantilesDto>,
    /// The interval asked about (`stability.interval_s`; `pbar_posterior.interval_s` for
    /// `/v1/mati`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// The share of draws each certificate certifies `interval_s` in.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probability_certified: Option<IndexMap<String, f64>>,
}

impl PosteriorDto {
    /// The block for `p`, drawn with `seed`, at `interval_s`.
    pub fn new(p: &PosteriorCertificates, seed: u64, interval_s: Option<f64>) -> Self {
        Self {
            samples: p.samples,
            seed,
            mati_s: p
                .certificates
                .iter()
                .map(|c| {
                    let [q05, q50, q95] = c.quantiles;
                    (
                        c.certificate.to_string(),
                        MatiQuantilesDto { q05, q50, q95 },
                    )
                })
                .collect(),
            interval_s,
            probability_certified: interval_s.map(|_| {
                p.certificates
                    .iter()
                    .filter_map(|c| {
                        c.probability_certified
                            .map(|q| (c.certificate.to_string(), q))
                    })
                    .collect()
            }),
        }
    }
}

/// A credible co-design's answer: the design interval it needed and how credible it is.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CredibleDto {
    /// The credibility asked for.
    pub credibility: f64,
    /// The interval to certify, `stability.interval_s`.
    pub interval_s: f64,
    /// The interval the policy was designed for at the posterior mean, `>= interval_s`.
    pub design_interval_s: f64,
    /// The share of the draws the design interval was picked on that certify `interval_s`.
    pub credibility_on_design_draws: f64,
    /// The share of as many fresh draws that certify `interval_s`: the credibility reached.
    pub credibility_reached: f64,
    /// For contrast: the share of the same fresh draws in which the posterior-mean design at
    /// `interval_s` itself certifies it.
    pub posterior_mean_design_credibility: f64,
    /// Whether the credibility was reached; when not, the answer is the design at the largest
    /// interval the posterior mean certifies, the most credible one.
    pub met: bool,
    /// Draws per judgement.
    pub samples: usize,
    /// Their seed.
    pub seed: u64,
}

impl CredibleDto {
    /// The block of `d`, asked for at `interval_s` with `c`.
    pub fn new(d: &CredibleDesign, interval_s: f64, c: &Credibility) -> Self {
        Self {
            credibility: c.level,
            interval_s,
            design_interval_s: d.design_interval_s,
            credibility_on_design_draws: d.on_design_draws,
            credibility_reached: d.reached,
            posterior_mean_design_credibility: d.mean_design,
            met: d.met,
            samples: c.samples,
            seed: c.seed,
        }
    }
}
