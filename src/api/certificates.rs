//! Every certificate's MATI for one policy, side by side: the answer's `certificates` block.

use indexmap::IndexMap;
use serde::Serialize;
use utoipa::ToSchema;

use super::spec::GrowthDto;
use super::tables::named;
use crate::analysis::{BoxCertificates, CertificateReport, LinearLoop, StabilityParams};

/// The MATI each certificate gives the policy, seconds; absent where a certificate does not
/// apply (`theorem1` without `zeta`) or certifies no positive interval.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CertifiedMatiDto {
    /// Theorem 1 at the policy's `required_lambda_bar`, with `L` and `zeta`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theorem1: Option<f64>,
    /// Theorem 1 for the linear plant (`zeta -> 0`): `ln(1/required_lambda_bar) / L_b`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theorem1_linear: Option<f64>,
    /// Almost-sure stability, exact for the box quantizer: the least `T_as` over the closed
    /// classes reachable from the initial rate and state.
    pub almost_sure: f64,
    /// Decay of the box's mean, `T_1`.
    pub first_moment: f64,
    /// Decay of the box's mean square, `T_2`.
    pub mean_square: f64,
}

/// Whether each certificate covers `interval_s`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CertifiedAtDto {
    /// Theorem 1 (with `zeta`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theorem1: Option<bool>,
    /// Theorem 1 for the linear plant.
    pub theorem1_linear: bool,
    /// Almost-sure stability.
    pub almost_sure: bool,
    /// Decay of the mean.
    pub first_moment: bool,
    /// Decay of the mean square.
    pub mean_square: bool,
}

/// A closed class the loop can end in, and the box's Lyapunov exponent there.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ClassExponentDto {
    /// Its states, as `rate/state` (just the rate for a rate chain).
    pub states: Vec<String>,
    /// Long-run share of transmissions at each rate within the class.
    pub rate_frequency: IndexMap<String, f64>,
    /// Its almost-sure MATI, seconds.
    pub mati_s: f64,
    /// At `interval_s`: `lim (1/k) ln xi_k = L_b T - sum_r pi(r) ln(1/lambda_r)`, per transmission;
    /// negative means the box, and with it the error, vanishes almost surely.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_exponent: Option<f64>,
}

/// What the service derives from a linear plant for its certificates.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PlantSummaryDto {
    /// The growth the box (and so the certificates) use.
    pub growth: GrowthDto,
    /// `L_b`, per second: `L_inf` or `log_norm`, by `growth`.
    pub growth_rate: f64,
    /// `||A||_inf`.
    #[serde(rename = "L_inf")]
    pub l_inf: f64,
    /// `mu_inf(A)`, the log-norm of `A`.
    pub log_norm: f64,
    /// The largest real part of the eigenvalues of `A + BK`: negative, since the feedback must
    /// stabilise the loop.
    pub closed_loop_abscissa: f64,
}

impl From<LinearLoop> for PlantSummaryDto {
    fn from(l: LinearLoop) -> Self {
        Self {
            growth: l.growth.into(),
            growth_rate: l.growth_rate,
            l_inf: l.l_inf,
            log_norm: l.log_norm,
            closed_loop_abscissa: l.closed_loop_abscissa,
        }
    }
}

/// The certificates of a linear plant's box-quantizer loop for one policy.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CertificatesDto {
    /// The plant's constants.
    pub plant: PlantSummaryDto,
    /// Each certificate's MATI.
    pub mati_s: CertifiedMatiDto,
    /// The interval asked about (`stability.interval_s`), seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// Whether each certificate covers `interval_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certified: Option<CertifiedAtDto>,
    /// The closed classes reachable from the initial rate and state.
    pub classes: Vec<ClassExponentDto>,
}

impl CertificatesDto {
    /// The block for `certificates` of a policy under `params` (which hold the plant's
    /// constants), with their verdicts `report`; `spec_names` names the chain's rates and, for a
    /// (rate, state) chain, its states.
    pub fn new(
        params: &StabilityParams,
        certificates: &BoxCertificates,
        report: &CertificateReport,
        spec_names: (&crate::model::Names, Option<&crate::model::Names>),
    ) -> Option<Self> {
        let linear = params.linear?;
        let [almost_sure, first_moment, mean_square] = report.boxed;
        let mati_s = CertifiedMatiDto {
            theorem1: report.matis.theorem1,
            theorem1_linear: report.matis.theorem1_linear,
            almost_sure,
            first_moment,
            mean_square,
        };
        let certified = report.certified.map(|c| CertifiedAtDto {
            theorem1: c.theorem1,
            theorem1_linear: c.theorem1_linear,
            almost_sure: c.almost_sure,
            first_moment: c.first_moment,
            mean_square: c.mean_square,
        });
        let (rates, states) = spec_names;
        let ns = states.map_or(1, |s| s.len());
        let classes = certificates
            .classes
            .iter()
            .zip(&report.classes)
            .map(|(c, verdict)| ClassExponentDto {
                states: c
                    .states
                    .iter()
                    .map(|y| match states {
                        Some(s) => format!("{}/{}", rates.name(y / ns), s.name(y % ns)),
                        None => rates.name(*y).to_string(),
                    })
                    .collect(),
                rate_frequency: named(rates, c.rate_frequency.clone()),
                mati_s: verdict.mati_s,
                lyapunov_exponent: verdict.lyapunov_exponent,
            })
            .collect();
        Some(Self {
            plant: linear.into(),
            mati_s,
            interval_s: params.interval_s,
            certified,
            classes,
        })
    }
}
