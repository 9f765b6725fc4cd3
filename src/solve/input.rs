//! A co-design problem as a client poses it, validated: the instance, what the policy must
//! certify, the model, the method and the limits; and its solve.

use super::{
    Codesign, DefaultEngine, Method, Model, Requirement, SolveError, SolveOptions, design,
};
use crate::analysis::{CertifiedMatis, StabilityParams, policy_certificates};
use crate::control::Control;
use crate::model::Spec;

/// A validated co-design request.
#[derive(Debug, Clone)]
pub struct CodesignInput {
    /// The instance.
    pub spec: Spec,
    /// Its stability parameters, `lambda_bar` resolved.
    pub params: StabilityParams,
    /// What the policy must certify.
    pub requirement: Requirement,
    /// The `(rate, state)` the loop starts in.
    pub initial: (usize, usize),
    /// The model.
    pub model: Model,
    /// The method (`lp` for an almost-sure design).
    pub method: Method,
    /// The limits.
    pub options: SolveOptions,
}

impl CodesignInput {
    /// Solves the validated request under `control` with the service's engine.
    pub fn solve(&self, control: &Control) -> Result<Codesign, SolveError> {
        design(
            &self.spec,
            self.model,
            self.method,
            self.requirement,
            &self.options,
            control,
            &DefaultEngine::default(),
        )
    }
}

impl CodesignInput {
    /// The MATI the request's certificate gives the policy of `out`: at the level designed
    /// for, or the almost-sure certificate's of the returned policy.
    pub fn mati_s(&self, out: &Codesign) -> Option<f64> {
        match out.lambda_bar {
            Some(lb) => self.params.certified_mati_at(lb),
            None => out
                .almost_sure
                .as_ref()
                .and_then(|c| c.certificates.as_ref())
                .map(|c| c.almost_sure_mati_s),
        }
    }

    /// The MATI each certificate gives the policy of `out`: Theorem 1 at its level, and with a
    /// plant the box-quantizer certificates of its chain. `None` without a policy.
    pub fn certified(&self, out: &Codesign) -> Option<CertifiedMatis> {
        let level = out.required_lambda_bar?;
        let certificates = self
            .params
            .linear
            .zip(out.policy.as_ref())
            .and_then(|(l, p)| {
                policy_certificates(&self.spec, &p.policy, self.initial, l.growth_rate).ok()
            });
        Some(CertifiedMatis::new(
            &self.params,
            level,
            certificates.as_ref(),
        ))
    }
}
