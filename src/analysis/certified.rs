//! Every certificate's verdict on one policy, side by side: the MATI each certificate gives it,
//! whether each covers the interval asked about, and each closed class's own MATI and Lyapunov
//! exponent. The wire format only renames what is computed here.

use super::{BoxCertificates, StabilityParams, certifies, theorem1_linear_mati};

/// The MATI each certificate gives a policy, seconds; `None` where a certificate does not
/// apply (`theorem1` without `zeta`, `theorem1_linear` without a plant or at a level of 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertifiedMatis {
    /// Theorem 1 at the policy's level, with `L` and `zeta`.
    pub theorem1: Option<f64>,
    /// Theorem 1 for the linear plant (`zeta -> 0`).
    pub theorem1_linear: Option<f64>,
    /// The box-quantizer certificates: almost sure, first moment, mean square.
    pub boxed: Option<[f64; 3]>,
}

/// The box-quantizer certificates' names, in the order of [`CertifiedMatis::boxed`].
pub const BOX_CERTIFICATES: [&str; 3] = ["almost_sure", "first_moment", "mean_square"];

impl CertifiedMatis {
    /// The MATIs of a policy that needs level `level` under `params`, with the box-quantizer
    /// certificates of its chain when they are known.
    pub fn new(
        params: &StabilityParams,
        level: f64,
        certificates: Option<&BoxCertificates>,
    ) -> Self {
        let theorem1_linear = params
            .linear
            .filter(|_| level < 1.0)
            .map(|l| theorem1_linear_mati(level, l.growth_rate));
        Self {
            theorem1: params.mati_at(level),
            theorem1_linear,
            boxed: certificates.map(|c| {
                [
                    c.almost_sure_mati_s,
                    c.first_moment_mati_s,
                    c.mean_square_mati_s,
                ]
            }),
        }
    }

    /// Every applicable certificate's MATI by name, finite ones only.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        let boxed = self
            .boxed
            .into_iter()
            .flat_map(|b| BOX_CERTIFICATES.into_iter().zip(b.map(Some)));
        [
            ("theorem1", self.theorem1),
            ("theorem1_linear", self.theorem1_linear),
        ]
        .into_iter()
        .chain(boxed)
        .filter_map(|(name, t)| t.filter(|t| t.is_finite()).map(|t| (name, t)))
        .collect()
    }
}

/// Whether each certificate covers an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CertifiedAt {
    /// Theorem 1, where it applies.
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

/// A closed class's own verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassVerdict {
    /// Its almost-sure MATI, seconds.
    pub mati_s: f64,
    /// The box's Lyapunov exponent per transmission at the interval asked about.
    pub lyapunov_exponent: Option<f64>,
}

/// The certificates of a linear plant's box-quantizer loop for one policy.
#[derive(Debug, Clone, PartialEq)]
pub struct CertificateReport {
    /// Each certificate's MATI (the box's always known).
    pub matis: CertifiedMatis,
    /// The box certificates' MATIs: almost sure, first moment, mean square.
    pub boxed: [f64; 3],
    /// Whether each covers `params.interval_s`, when there is one.
    pub certified: Option<CertifiedAt>,
    /// Each closed class of `certificates.classes`, in order.
    pub classes: Vec<ClassVerdict>,
}

impl CertificateReport {
    /// The report for a policy that needs `level`, under `params`; `None` without a plant.
    pub fn new(
        params: &StabilityParams,
        level: f64,
        certificates: &BoxCertificates,
    ) -> Option<Self> {
        let l_b = params.linear?.growth_rate;
        let matis = CertifiedMatis::new(params, level, Some(certificates));
        let boxed = matis.boxed.unwrap_or([0.0; 3]);
        let certified = params.interval_s.map(|t| CertifiedAt {
            theorem1: matis.theorem1.map(|m| certifies(m, t)),
            theorem1_linear: matis.theorem1_linear.is_some_and(|m| certifies(m, t)),
            almost_sure: certifies(boxed[0], t),
            first_moment: certifies(boxed[1], t),
            mean_square: certifies(boxed[2], t),
        });
        let classes = certificates
            .classes
            .iter()
            .map(|c| ClassVerdict {
                mati_s: c.mati_s(l_b),
                lyapunov_exponent: params.interval_s.map(|t| c.exponent(l_b, t)),
            })
            .collect();
        Some(Self {
            matis,
            boxed,
            certified,
            classes,
        })
    }
}

/// A policy's evaluation judged at the level the request asks about: whether it meets it in
/// each norm, and Theorem 1's MATI there and at the policy's own level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelVerdict {
    /// Whether the infinity-norm condition holds at the level asked about.
    pub satisfied: Option<bool>,
    /// Whether the one-norm condition holds there.
    pub satisfied_one_norm: Option<bool>,
    /// Theorem 1's MATI at the level asked about.
    pub mati_s: Option<f64>,
    /// Theorem 1's MATI at the policy's required level.
    pub mati_at_required_s: Option<f64>,
}

impl LevelVerdict {
    /// The verdict on `eval` under `params` (whose `lambda_bar` is the level asked about).
    pub fn new(params: &StabilityParams, eval: &super::Evaluation) -> Self {
        let lambda_bar = params.lambda_bar;
        Self {
            satisfied: lambda_bar.map(|lb| eval.satisfies(lb)),
            satisfied_one_norm: lambda_bar.map(|lb| eval.satisfies_one_norm(lb)),
            mati_s: lambda_bar.and_then(|lb| params.mati_at(lb)),
            mati_at_required_s: params.mati_at(eval.required_lambda_bar),
        }
    }
}
