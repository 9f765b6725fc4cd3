//! `POST /v1/stability`: long-run evaluation of a given policy.

use indexmap::IndexMap;
use serde::Serialize;
use utoipa::ToSchema;

use super::certificates::CertificatesDto;
use super::policy::PolicyDto;
use super::spec::spec_request;
use super::tables::{Table2, named, table2};
use crate::analysis::{
    BoxCertificates, CertificateReport, Evaluation, LevelVerdict, RateTransitions, StabilityParams,
};
use crate::model::Spec;

spec_request! {
    /// A co-design instance and the policy to evaluate. A `/v1/codesign` request with a
    /// `policy` added is one: its `model`, `method` and `options` are accepted and not used.
    #[schema(examples(crate::api::examples::stability))]
    pub struct StabilityRequest {
        /// The policy to evaluate.
        pub policy: PolicyDto,
        /// Accepted from a pasted `/v1/codesign` request; not used.
        #[serde(default)]
        pub model: Option<super::codesign::ModelDto>,
        /// Accepted from a pasted `/v1/codesign` request; not used.
        #[serde(default)]
        pub method: Option<super::codesign::MethodDto>,
        /// Accepted from a pasted `/v1/codesign` request; not used.
        #[serde(default)]
        pub options: Option<super::codesign::OptionsDto>,
        /// What the evaluation must meet; when it does not, a 422 `requirement-not-met` with
        /// the answer inside.
        #[serde(default)]
        pub require: Option<super::require::StabilityRequireDto>,
        /// The channel's posterior (the counts `/v1/channels/estimate` returns): the answer
        /// then also gives each certificate's MATI over posterior draws, and with
        /// `stability.interval_s` the share of draws that certify it.
        #[serde(default)]
        pub channel_posterior: Option<super::posterior::ChannelPosteriorDto>,
    }
}

/// Long-run averages per transmission.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CostDto {
    /// `E[c(r, s, p)]`.
    pub communication: f64,
    /// `E[c_m(s, a)]`.
    pub control: f64,
    /// Their sum.
    pub total: f64,
}

/// What the policy does in the long run, and whether it meets the stability condition.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StabilityResponse {
    /// `stationary[r][s]`: stationary probability of rate `r` and state `s`.
    pub stationary: IndexMap<String, IndexMap<String, f64>>,
    /// `pbar[from][to]`: the rate transition matrix under the policy in the long run. Rates with
    /// no stationary mass have no row (see `unvisited_rates`).
    pub pbar: IndexMap<String, IndexMap<String, f64>>,
    /// Rates the chain never visits in the long run. Those in `transient_rates` still count in
    /// both conditions; the others never occur from the start and are left out.
    pub unvisited_rates: Vec<String>,
    /// Rates the loop passes through from its start (`initial_rate`, `initial_state`) but leaves
    /// for good. Each counts in both conditions with the largest row, entry by entry, over the
    /// states it is met in, so that the levels hold from the start and not only in the long
    /// run. Absent when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub transient_rates: Vec<String>,
    /// Smallest `lambda_bar` meeting the infinity-norm condition (Theorem 1) from the start.
    pub required_lambda_bar: f64,
    /// Smallest `lambda_bar` meeting the one-norm condition (Theorem 4) from the start.
    pub required_lambda_bar_one_norm: f64,
    /// The contraction level asked about (from `stability`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_bar: Option<f64>,
    /// `required_lambda_bar <= lambda_bar + 1e-9`, when `lambda_bar` is known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub satisfied: Option<bool>,
    /// `required_lambda_bar_one_norm <= lambda_bar + 1e-9`, when `lambda_bar` is known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub satisfied_one_norm: Option<bool>,
    /// MATI bound in seconds at `lambda_bar`, when `L` and `zeta` are known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_s: Option<f64>,
    /// The longest MATI this policy certifies: the bound at `required_lambda_bar`, when `L` and
    /// `zeta` are known and `required_lambda_bar < 1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mati_at_required_s: Option<f64>,
    /// Long-run average costs.
    pub cost: CostDto,
    /// With a `plant`: every certificate's MATI side by side, on the closed classes reachable
    /// from the initial rate and state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificates: Option<CertificatesDto>,
    /// With `channel_posterior`: the certificates over the channel's posterior draws.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub posterior: Option<super::posterior::PosteriorDto>,
}

impl StabilityResponse {
    /// The response for `eval` of a policy on `spec` under `params`.
    pub fn new(
        spec: &Spec,
        params: &StabilityParams,
        eval: &Evaluation,
        verdict: &LevelVerdict,
        certificates: Option<(&BoxCertificates, &CertificateReport)>,
    ) -> Self {
        let (rates, states) = (spec.rate_names(), spec.environment().states());
        let stationary = table2(rates, states, &eval.stationary);
        let lambda_bar = params.lambda_bar;
        Self {
            stationary,
            pbar: pbar_table(spec, &eval.pbar),
            unvisited_rates: (0..rates.len())
                .filter(|&r| eval.pbar.row(r).is_none())
                .map(|r| rates.name(r).to_string())
                .collect(),
            transient_rates: eval
                .transient_rates
                .iter()
                .map(|&r| rates.name(r).to_string())
                .collect(),
            required_lambda_bar: eval.required_lambda_bar,
            required_lambda_bar_one_norm: eval.required_lambda_bar_one_norm,
            lambda_bar,
            satisfied: verdict.satisfied,
            satisfied_one_norm: verdict.satisfied_one_norm,
            mati_s: verdict.mati_s,
            mati_at_required_s: verdict.mati_at_required_s,
            cost: CostDto {
                communication: eval.communication_cost,
                control: eval.control_cost,
                total: eval.total_cost(),
            },
            certificates: certificates.and_then(|(c, report)| {
                CertificatesDto::new(params, c, report, (rates, Some(states)))
            }),
            posterior: None,
        }
    }
}

/// `Pbar` as `{from: {to: p}}`, rows of unvisited rates left out.
pub fn pbar_table(spec: &Spec, pbar: &RateTransitions) -> Table2 {
    let rates = spec.rate_names();
    (0..rates.len())
        .filter_map(|j| {
            pbar.row(j)
                .map(|row| (rates.name(j).to_string(), named(rates, row.to_vec())))
        })
        .collect()
}
