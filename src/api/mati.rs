//! `POST /v1/mati`: the MATI bound, its inverse, and the level a given `Pbar` needs.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::certificates::CertificatesDto;
use super::posterior::{PbarPosteriorDto, PosteriorDto};
use super::simulate::RateLawDto;
use super::spec::{GrowthDto, PlantDto, RateDto, check_box_rate_dtos};
use super::tables::{Table2, by_name, distribution};

use crate::analysis::{LinearLoop, MatiAnswer, MatiQuestion, RateTransitions, Regime};
use crate::channel::ChannelPosterior;
use crate::model::{Names, Rate, SizeLimits, ValidationError, positive};

/// `L` (or a `plant`, whose `||A||_inf` it is) and `zeta`, plus exactly one question:
/// `lambda_bar`, `interval_s`, or `rates` with `pbar`.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::mati, crate::api::examples::mati_certificates))]
pub struct MatiRequest {
    /// Assumption 1 constant `L > 0`; with a `plant` and no `L`, the plant's `||A||_inf`.
    #[serde(default, rename = "L")]
    #[schema(exclusive_minimum = 0)]
    pub l: Option<f64>,
    /// Assumption 1 constant `zeta > 0`.
    #[schema(exclusive_minimum = 0)]
    pub zeta: f64,
    /// The MATI at this contraction level, `0 < lambda_bar < 1`.
    #[serde(default)]
    #[schema(exclusive_minimum = 0, exclusive_maximum = 1)]
    pub lambda_bar: Option<f64>,
    /// The largest `lambda_bar` whose MATI is at least this interval, in seconds.
    #[serde(default)]
    #[schema(exclusive_minimum = 0)]
    pub interval_s: Option<f64>,
    /// Rates with their `lambda` (and `bits`, for the certificates of a `plant`); needs `pbar` or
    /// `rate_law`.
    #[serde(default)]
    #[schema(min_items = 1)]
    pub rates: Option<Vec<RateDto>>,
    /// `pbar[from][to]` = `P(R_{k+1} = to | R_k = from)`; every row sums to 1.
    #[serde(default)]
    pub pbar: Option<IndexMap<String, IndexMap<String, f64>>>,
    /// Instead of `pbar`: rates drawn i.i.d. from `rate_law.iid` (every row of `Pbar` is it).
    #[serde(default)]
    pub rate_law: Option<RateLawDto>,
    /// Instead of `pbar`: the chain known from its link log, as rate transitions counted
    /// (`/v1/channels/estimate`'s `rate_counts`). The answer is then the posterior mean's, and
    /// `posterior` gives each certificate's MATI over posterior draws.
    #[serde(default)]
    pub pbar_posterior: Option<PbarPosteriorDto>,
    /// A linear plant, for the certificates of its box-quantizer loop beside Theorem 1 (with
    /// `rates` and `pbar`, `rate_law` or `pbar_posterior`); the rates' `bits` say how far each
    /// packet shrinks the box.
    #[serde(default)]
    pub plant: Option<PlantDto>,
    /// How the box grows (default `norm`), with `plant`.
    #[serde(default)]
    pub growth: Option<GrowthDto>,
    /// The rate the loop starts in (default the first), with `rates`: the levels and the
    /// certificates count the rates the chain reaches from it (a rate it never reaches never
    /// occurs), as `/v1/stability` does.
    #[serde(default)]
    pub initial_rate: Option<String>,
}

/// The branch of the MATI formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub enum RegimeDto {
    /// `zeta > L` (the `atan` branch).
    #[serde(rename = "zeta_above_L")]
    ZetaAboveL,
    /// `zeta = L`.
    #[serde(rename = "zeta_equals_L")]
    ZetaEqualsL,
    /// `zeta < L` (the `atanh` branch).
    #[serde(rename = "zeta_below_L")]
    ZetaBelowL,
}

impl From<Regime> for RegimeDto {
    fn from(r: Regime) -> Self {
        match r {
            Regime::ZetaAboveL => RegimeDto::ZetaAboveL,
            Regime::ZetaEqualsL => RegimeDto::ZetaEqualsL,
            Regime::ZetaBelowL => RegimeDto::ZetaBelowL,
        }
    }
}

/// The answer. Which fields are present depends on the question asked.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct MatiResponse {
    /// MATI bound in seconds at `lambda_bar` (for `pbar`: at `required_lambda_bar`; absent when
    /// that is 1 or more, since no positive interval is certified then).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_s: Option<f64>,
    /// The contraction level: the one given, or the largest admissible for `interval_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_bar: Option<f64>,
    /// The interval asked about, in seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// Smallest `lambda_bar` meeting the infinity-norm condition (Theorem 1) for `pbar`, over
    /// the rates reachable from `initial_rate`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// Smallest `lambda_bar` meeting the one-norm condition (Theorem 4) for `pbar`, over the
    /// rates reachable from `initial_rate`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar_one_norm: Option<f64>,
    /// Branch of the MATI formula.
    pub regime: RegimeDto,
    /// With `plant`: every certificate's MATI for this rate chain, side by side, on the closed
    /// classes reachable from the initial rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificates: Option<CertificatesDto>,
    /// With `pbar_posterior`: each certificate's MATI over the posterior draws of the chain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub posterior: Option<PosteriorDto>,
}

impl MatiRequest {
    /// The question the request asks: the constants `L` and `zeta`, the question, and the
    /// names of its rates (for a rate chain).
    pub fn question(
        &self,
        limits: &SizeLimits,
    ) -> Result<(f64, f64, MatiQuestion, Option<Names>), ValidationError> {
        let growth = self.growth.unwrap_or_default().into();
        let linear = self
            .plant
            .as_ref()
            .map(|p| LinearLoop::new(&p.to_plant()?, growth, "growth"))
            .transpose()?;
        let l = match (self.l, linear) {
            (Some(l), _) => positive("L", l)?,
            (None, Some(linear)) => linear.l_inf,
            (None, None) => {
                return Err(ValidationError::new(
                    "L",
                    "is missing: give L, or a plant whose ||A||_inf is L",
                ));
            }
        };
        let zeta = positive("zeta", self.zeta)?;
        let pbar = match (&self.pbar, &self.rate_law, &self.pbar_posterior) {
            (Some(_), Some(_), _) => {
                return Err(ValidationError::new(
                    "rate_law",
                    "give pbar or rate_law, not both",
                ));
            }
            (Some(_), None, Some(_)) | (None, Some(_), Some(_)) => {
                return Err(ValidationError::new(
                    "pbar_posterior",
                    "give one of pbar, rate_law and pbar_posterior: each is the rate chain",
                ));
            }
            (Some(p), None, None) => Some(Chain::Pbar(p)),
            (None, Some(law), None) => Some(Chain::Iid(&law.iid)),
            (None, None, Some(posterior)) => Some(Chain::Posterior(posterior)),
            (None, None, None) => None,
        };
        if self.plant.is_some() && (self.rates.is_none() || pbar.is_none()) {
            return Err(ValidationError::new(
                "plant",
                "is used with rates and pbar (or rate_law, or pbar_posterior): the certificates \
                 of a linear plant are about a rate chain",
            ));
        }
        if self.initial_rate.is_some() && self.rates.is_none() {
            return Err(ValidationError::new(
                "initial_rate",
                "is used with rates and pbar (or rate_law, or pbar_posterior): it is where the \
                 rate chain starts",
            ));
        }
        let mut names = None;
        let question = match (self.lambda_bar, self.interval_s, &self.rates, pbar) {
            (Some(lb), None, None, None) => MatiQuestion::Level(lb),
            (None, Some(t), None, None) => MatiQuestion::Interval(positive("interval_s", t)?),
            (None, None, Some(rates), Some(chain)) => {
                limits.check(rates.len(), 1, 1, 1)?;
                let (parsed, rate_names, pbar) = rates_and_pbar(rates, chain)?;
                let initial = match &self.initial_rate {
                    None => 0,
                    Some(name) => rate_names.index_of(name).ok_or_else(|| {
                        ValidationError::new("initial_rate", format!("unknown rate {name:?}"))
                    })?,
                };
                if linear.is_some() {
                    check_box_rate_dtos(rates, &parsed)?;
                }
                names = Some(rate_names);
                MatiQuestion::Chain {
                    lambdas: parsed.iter().map(|r| r.lambda).collect(),
                    pbar,
                    initial,
                    linear,
                }
            }
            (None, None, Some(_), None) => {
                return Err(ValidationError::new(
                    "pbar",
                    "is required with rates (or rate_law, or pbar_posterior)",
                ));
            }
            (None, None, None, Some(_)) => {
                return Err(ValidationError::new("rates", "is required with pbar"));
            }
            _ => {
                return Err(ValidationError::new(
                    "lambda_bar",
                    "give exactly one of lambda_bar, interval_s, or rates with pbar",
                ));
            }
        };
        Ok((l, zeta, question, names))
    }

    /// With `pbar_posterior`: the chain's posterior over the rates `names`, its draws and seed,
    /// and the interval asked about.
    pub fn posterior(
        &self,
        names: &Names,
    ) -> Result<Option<(ChannelPosterior, (usize, u64), Option<f64>)>, ValidationError> {
        let Some(dto) = &self.pbar_posterior else {
            return Ok(None);
        };
        let (posterior, samples, seed) = dto.to_posterior(names)?;
        let interval_s = dto
            .interval_s
            .map(|t| positive("pbar_posterior.interval_s", t))
            .transpose()?;
        Ok(Some((posterior, (samples, seed), interval_s)))
    }
}

impl MatiResponse {
    /// The answer `a`, its rates named `names` (for a rate chain).
    pub fn new(a: &MatiAnswer, names: Option<&Names>) -> Self {
        Self {
            mati_s: a.mati_s,
            lambda_bar: a.lambda_bar,
            interval_s: a.interval_s,
            required_lambda_bar: a.required_lambda_bar,
            required_lambda_bar_one_norm: a.required_lambda_bar_one_norm,
            regime: a.regime.into(),
            certificates: a.certificates.as_ref().zip(names).and_then(
                |((params, certificates, report), names)| {
                    CertificatesDto::new(params, certificates, report, (names, None))
                },
            ),
            posterior: None,
        }
    }
}

/// Where the rate chain comes from.
#[derive(Clone, Copy)]
enum Chain<'a> {
    /// `pbar[from][to]`.
    Pbar(&'a Table2),
    /// Every row the same law.
    Iid(&'a IndexMap<String, f64>),
    /// The posterior mean of logged transitions.
    Posterior(&'a PbarPosteriorDto),
}

fn rates_and_pbar(
    rates: &[RateDto],
    chain: Chain<'_>,
) -> Result<(Vec<Rate>, Names, RateTransitions), ValidationError> {
    let names = Names::parse("rates", rates.iter().map(|r| r.name.clone()).collect())?;
    let parsed = RateDto::parse_all(rates)?;
    let rows = match chain {
        Chain::Pbar(pbar) => by_name("pbar", pbar, &names, "rate")?
            .into_iter()
            .enumerate()
            .map(|(j, row)| {
                distribution(&format!("pbar.{}", names.name(j)), row, &names, "rate")
                    .map(|d| Some(d.to_dense()))
            })
            .collect::<Result<Vec<_>, _>>()?,
        Chain::Iid(law) => {
            let law = distribution("rate_law.iid", Some(law), &names, "rate")?;
            vec![Some(law.to_dense()); names.len()]
        }
        Chain::Posterior(dto) => {
            let mean = dto.to_posterior(&names)?.0.mean();
            (0..names.len())
                .map(|r| Some(mean.next_rate(r, 0, 0).to_vec()))
                .collect()
        }
    };
    Ok((parsed, names, RateTransitions::from_rows(rows)))
}
