//! `POST /v1/mati`: the MATI bound, its inverse, and the level a given `Pbar` needs.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::spec::RateDto;
use super::tables::{Table2, by_name, distribution};
use crate::analysis::{
    RateTransitions, Regime, check_lambda_bar, lambda_bar_for_interval, mati, regime,
    required_lambda_bar, required_lambda_bar_one_norm,
};
use crate::model::{Names, Rate, SizeLimits, ValidationError, positive};

/// `L` and `zeta`, plus exactly one question: `lambda_bar`, `interval_s`, or `rates` with `pbar`.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MatiRequest {
    /// Assumption 1 constant `L > 0`.
    #[serde(rename = "L")]
    pub l: f64,
    /// Assumption 1 constant `zeta > 0`.
    pub zeta: f64,
    /// The MATI at this contraction level, `0 < lambda_bar < 1`.
    #[serde(default)]
    pub lambda_bar: Option<f64>,
    /// The largest `lambda_bar` whose MATI is at least this interval, in seconds.
    #[serde(default)]
    pub interval_s: Option<f64>,
    /// Rates with their `lambda` (other rate fields are accepted and ignored); needs `pbar`.
    #[serde(default)]
    pub rates: Option<Vec<RateDto>>,
    /// `pbar[from][to]` = `P(R_{k+1} = to | R_k = from)`; every row sums to 1.
    #[serde(default)]
    pub pbar: Option<IndexMap<String, IndexMap<String, f64>>>,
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
    /// Smallest `lambda_bar` meeting the infinity-norm condition (Theorem 1) for `pbar`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar: Option<f64>,
    /// Smallest `lambda_bar` meeting the one-norm condition (Theorem 4) for `pbar`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_lambda_bar_one_norm: Option<f64>,
    /// Branch of the MATI formula.
    pub regime: RegimeDto,
}

impl MatiRequest {
    /// Answers the question the request asks.
    pub fn answer(&self, limits: &SizeLimits) -> Result<MatiResponse, ValidationError> {
        let l = positive("L", self.l)?;
        let zeta = positive("zeta", self.zeta)?;
        let mut out = MatiResponse {
            mati_s: None,
            lambda_bar: None,
            interval_s: None,
            required_lambda_bar: None,
            required_lambda_bar_one_norm: None,
            regime: regime(l, zeta).into(),
        };
        match (self.lambda_bar, self.interval_s, &self.rates, &self.pbar) {
            (Some(lb), None, None, None) => {
                let lb = check_lambda_bar("lambda_bar", lb)?;
                out.lambda_bar = Some(lb);
                out.mati_s = Some(mati(lb, l, zeta));
            }
            (None, Some(t), None, None) => {
                positive("interval_s", t)?;
                let lb = lambda_bar_for_interval("interval_s", t, l, zeta)?;
                out.interval_s = Some(t);
                out.lambda_bar = Some(lb);
                out.mati_s = Some(mati(lb, l, zeta));
            }
            (None, None, Some(rates), Some(pbar)) => {
                limits.check(rates.len(), 1, 1, 1)?;
                let (lambdas, pbar) = rates_and_pbar(rates, pbar)?;
                let inf = required_lambda_bar(&lambdas, &pbar);
                out.required_lambda_bar = Some(inf);
                out.required_lambda_bar_one_norm =
                    Some(required_lambda_bar_one_norm(&lambdas, &pbar));
                out.mati_s = (inf < 1.0).then(|| mati(inf, l, zeta));
            }
            (None, None, Some(_), None) => {
                return Err(ValidationError::new("pbar", "is required with rates"));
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
        }
        Ok(out)
    }
}

fn rates_and_pbar(
    rates: &[RateDto],
    pbar: &Table2,
) -> Result<(Vec<f64>, RateTransitions), ValidationError> {
    let names = Names::parse("rates", rates.iter().map(|r| r.name.clone()).collect())?;
    let lambdas = rates
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Rate::parse(&format!("rates[{i}]"), r.lambda, r.bits, r.cost).map(|r| r.lambda)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rows = by_name("pbar", pbar, &names, "rate")?
        .into_iter()
        .enumerate()
        .map(|(j, row)| {
            distribution(&format!("pbar.{}", names.name(j)), row, &names, "rate")
                .map(|d| Some(d.probs().to_vec()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((lambdas, RateTransitions::from_rows(rows)))
}
