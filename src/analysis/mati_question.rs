//! The questions `/v1/mati` answers about Theorem 1's bound: the MATI at a level, the largest
//! level an interval allows, or the levels a rate chain needs with the MATI at the first and,
//! for a linear plant, every box-quantizer certificate of the chain.

use nalgebra::DMatrix;

use super::chain::Chain;

use super::{
    BoxCertificates, CertificateReport, LinearLoop, RateTransitions, Regime, StabilityParams,
    StationaryError, box_certificates, check_lambda_bar, lambda_bar_for_interval, mati, regime,
    required_lambda_bar, required_lambda_bar_one_norm,
};
use crate::model::ValidationError;

/// What is asked about the bound with constants `L` and `zeta`.
#[derive(Debug, Clone)]
pub enum MatiQuestion {
    /// The MATI at this level.
    Level(f64),
    /// The largest level whose MATI is at least this interval, seconds.
    Interval(f64),
    /// The levels of a rate chain, started in `initial`.
    Chain {
        /// Each rate's `lambda`.
        lambdas: Vec<f64>,
        /// The chain's transitions.
        pbar: RateTransitions,
        /// The rate it starts in.
        initial: usize,
        /// A linear plant, for the box-quantizer certificates (each rate's `lambda` checked
        /// against its bits).
        linear: Option<LinearLoop>,
    },
}

/// The answer: which fields are set depends on the question.
#[derive(Debug, Clone)]
pub struct MatiAnswer {
    /// The MATI at the level (for a chain, at its required level below 1).
    pub mati_s: Option<f64>,
    /// The level: the one given, or the largest an interval allows.
    pub lambda_bar: Option<f64>,
    /// The interval asked about.
    pub interval_s: Option<f64>,
    /// The chain's infinity-norm level, over the rates reachable from its start.
    pub required_lambda_bar: Option<f64>,
    /// The chain's one-norm level.
    pub required_lambda_bar_one_norm: Option<f64>,
    /// The branch of the formula.
    pub regime: Regime,
    /// With a plant: the chain's box-quantizer certificates, their verdicts, and the
    /// parameters they were judged under.
    pub certificates: Option<(StabilityParams, BoxCertificates, CertificateReport)>,
}

/// Answers `question` about the bound with constants `l` and `zeta` (both positive).
pub fn answer_mati(
    l: f64,
    zeta: f64,
    question: MatiQuestion,
) -> Result<MatiAnswer, ValidationError> {
    let mut out = MatiAnswer {
        mati_s: None,
        lambda_bar: None,
        interval_s: None,
        required_lambda_bar: None,
        required_lambda_bar_one_norm: None,
        regime: regime(l, zeta),
        certificates: None,
    };
    match question {
        MatiQuestion::Level(lb) => {
            let lb = check_lambda_bar("lambda_bar", lb)?;
            out.lambda_bar = Some(lb);
            out.mati_s = Some(mati(lb, l, zeta));
        }
        MatiQuestion::Interval(t) => {
            let lb = lambda_bar_for_interval("interval_s", t, l, zeta)?;
            out.interval_s = Some(t);
            out.lambda_bar = Some(lb);
            out.mati_s = Some(mati(lb, l, zeta));
        }
        MatiQuestion::Chain {
            lambdas,
            pbar: full,
            initial,
            linear,
        } => {
            let pbar = full.clone().from_start(initial);
            let inf = required_lambda_bar(&lambdas, &pbar);
            out.required_lambda_bar = Some(inf);
            out.required_lambda_bar_one_norm = Some(required_lambda_bar_one_norm(&lambdas, &pbar));
            out.mati_s = (inf < 1.0).then(|| mati(inf, l, zeta));
            if let Some(linear) = linear {
                let certificates = chain_certificates(&full, &lambdas, initial, linear.growth_rate)
                    .map_err(|_| {
                        ValidationError::new(
                            "pbar",
                            "the stationary equations of this rate chain could not be solved \
                             accurately",
                        )
                    })?;
                let params = StabilityParams {
                    growth: Some((l, zeta)),
                    linear: Some(linear),
                    ..StabilityParams::default()
                };
                out.certificates = CertificateReport::new(&params, inf, &certificates)
                    .map(|report| (params, certificates, report));
            }
        }
    }
    if out.mati_s.is_some_and(|t| !t.is_finite()) {
        return Err(ValidationError::new(
            "L",
            format!("with L = {l} and zeta = {zeta} the MATI bound overflows"),
        ));
    }
    Ok(out)
}

/// The box-quantizer certificates of the rate chain `pbar` itself (a state per rate).
pub(super) fn chain_certificates(
    pbar: &RateTransitions,
    factors: &[f64],
    initial: usize,
    growth_rate: f64,
) -> Result<BoxCertificates, StationaryError> {
    let m = factors.len();
    let t = Chain::from_dense(&DMatrix::from_fn(m, m, |i, j| {
        pbar.row(i).map_or(0.0, |row| row[j])
    }));
    let rate_of: Vec<usize> = (0..m).collect();
    box_certificates(&t, &rate_of, factors, initial, growth_rate)
}
