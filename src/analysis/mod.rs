//! Stability analysis: the MATI bound of Theorem 1, the rate transition matrix `Pbar` of a
//! policy, the infinity- and one-norm stability conditions, and the long-run evaluation of a
//! policy (stationary distribution, costs).
//!
//! Loops run over indices: the kernels index several parallel arrays (rates, states, actions,
//! powers) at once, which iterators would only obscure.
#![allow(clippy::needless_range_loop)]

mod box_certificates;
mod certified;
mod chain;
mod conditions;
mod evaluate;
mod mati;
mod mati_question;
mod params;
mod pbar;
mod perron;
mod posterior;
mod stationary;

pub use box_certificates::{
    BoxCertificates, ClassCertificate, box_certificates, certifies, policy_certificates,
    reachable_from, theorem1_linear_level, theorem1_linear_mati,
};
pub use certified::{
    BOX_CERTIFICATES, CertificateReport, CertifiedAt, CertifiedMatis, ClassVerdict, LevelVerdict,
};
pub use chain::{Chain, rate_state_chain};
pub use conditions::{
    LEVEL_TOLERANCE, meets_level, required_lambda_bar, required_lambda_bar_one_norm,
};
pub use evaluate::{Evaluation, EvaluationError, evaluate};
pub use mati::{Regime, largest_lambda_bar, mati, regime};
pub use mati_question::{MatiAnswer, MatiQuestion, answer_mati};
pub use params::{
    Certificate, LinearLoop, StabilityFields, StabilityParams, check_box_rates, check_lambda_bar,
    lambda_bar_for_interval,
};
pub use pbar::RateTransitions;
pub use posterior::{
    MatiQuantiles, PosteriorCertificates, posterior_certificates, posterior_chain_certificates,
};
pub use stationary::{StationaryError, closed_classes, stationary};
