//! Exact stability certificates for a linear plant whose loop runs the box quantizer
//! (mathematics section 9). Under a stationary policy `(R_k, s_k)` is a finite Markov chain and the
//! box's half-size obeys `xi_{k+1} = exp(L_b T) lambda_{R_k} xi_k`, so
//! - almost surely, `(1/k) ln xi_k -> L_b T - sum_r pi_C(r) ln(1/lambda_r)` on the closed class `C`
//!   the chain ends in: the loop is stable almost surely iff this is negative on every closed class
//!   reachable from the initial state, which gives `T_as = min_C sum_r pi_C(r) ln(1/lambda_r) / L_b`;
//! - the `m`-th moment of `xi` decays iff `exp(m L_b T) rho(D_m P) < 1`, with `D_m` the diagonal of
//!   `lambda_r^m` over the chain's states, which gives `T_m = ln(1 / rho(D_m P)) / (m L_b)`.

use super::chain::{Chain, rate_state_chain};
use super::evaluate::EvaluationError;
use super::stationary::{StationaryError, closed_classes, stationary};
use crate::model::{Policy, Spec};

/// A closed class of the chain that the initial state reaches, and the contraction it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassCertificate {
    /// The chain's states in the class, ascending.
    pub states: Vec<usize>,
    /// Stationary probability of each rate within the class.
    pub rate_frequency: Vec<f64>,
    /// `sum_r pi_C(r) ln(1/lambda_r)`: how much the box shrinks per transmission, on average
    /// in logarithm, before it grows by `L_b T`.
    pub log_contraction: f64,
}

impl ClassCertificate {
    /// The class's almost-sure MATI `log_contraction / L_b`, seconds.
    pub fn mati_s(&self, growth_rate: f64) -> f64 {
        (self.log_contraction / growth_rate).max(0.0)
    }

    /// The Lyapunov exponent of the box per transmission at interval `interval_s`:
    /// `L_b T - log_contraction` (negative: the box shrinks to 0 almost surely).
    pub fn exponent(&self, growth_rate: f64, interval_s: f64) -> f64 {
        growth_rate * interval_s - self.log_contraction
    }
}

/// Every certificate of the box-quantizer loop for one policy and one initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxCertificates {
    /// `L_b`, the box's growth rate, per second.
    pub growth_rate: f64,
    /// The closed classes reachable from the initial state.
    pub classes: Vec<ClassCertificate>,
    /// `T_as`, the least of the classes' almost-sure MATIs, seconds.
    pub almost_sure_mati_s: f64,
    /// `T_1`: the largest interval at which `E[xi_k]` decays, seconds.
    pub first_moment_mati_s: f64,
    /// `T_2`: the largest interval at which `E[xi_k^2]` decays, seconds.
    pub mean_square_mati_s: f64,
}

/// The certificates of the chain `t` (row-stochastic) whose state `y` transmits at rate
/// `rate_of[y]`, started in `initial`; `lambdas[r]` is the box's factor at a transmission with
/// rate `r` and `growth_rate` is `L_b > 0`.
pub fn box_certificates(
    t: &Chain,
    rate_of: &[usize],
    lambdas: &[f64],
    initial: usize,
    growth_rate: f64,
) -> Result<BoxCertificates, StationaryError> {
    let reachable = reachable_from(t, initial);
    let classes = closed_classes(t)
        .into_iter()
        .filter(|class| reachable[class[0]])
        .map(|states| class_certificate(t, states, rate_of, lambdas))
        .collect::<Result<Vec<_>, _>>()?;
    let almost_sure_mati_s = classes
        .iter()
        .map(|c| c.mati_s(growth_rate))
        .fold(f64::INFINITY, f64::min);
    let moment = |m: i32| {
        let rho = spectral_radius(t, &reachable, |y| lambdas[rate_of[y]].powi(m));
        if rho > 0.0 {
            (rho.recip().ln() / (f64::from(m) * growth_rate)).max(0.0)
        } else {
            f64::INFINITY
        }
    };
    Ok(BoxCertificates {
        growth_rate,
        almost_sure_mati_s,
        first_moment_mati_s: moment(1),
        mean_square_mati_s: moment(2),
        classes,
    })
}

fn class_certificate(
    t: &Chain,
    states: Vec<usize>,
    rate_of: &[usize],
    lambdas: &[f64],
) -> Result<ClassCertificate, StationaryError> {
    let pi = stationary(&t.restrict(&states, |_| 1.0))?;
    let mut rate_frequency = vec![0.0; lambdas.len()];
    for (y, p) in states.iter().zip(&pi) {
        rate_frequency[rate_of[*y]] += p;
    }
    let log_contraction = rate_frequency
        .iter()
        .zip(lambdas)
        .map(|(p, l)| p * l.recip().ln())
        .sum();
    Ok(ClassCertificate {
        states,
        rate_frequency,
        log_contraction,
    })
}

/// Which states the chain can reach from `initial` (itself included).
pub fn reachable_from(t: &Chain, initial: usize) -> Vec<bool> {
    let mut seen = vec![false; t.n()];
    let mut stack = vec![initial];
    seen[initial] = true;
    while let Some(y) = stack.pop() {
        for z in t.successors(y) {
            if !seen[z] {
                seen[z] = true;
                stack.push(z);
            }
        }
    }
    seen
}

/// `rho(D P)` restricted to the states in `keep`, with `D = diag(weight(y))`.
fn spectral_radius(t: &Chain, keep: &[bool], weight: impl Fn(usize) -> f64) -> f64 {
    let states: Vec<usize> = (0..t.n()).filter(|&y| keep[y]).collect();
    super::perron::spectral_radius(&t.restrict(&states, weight))
}

/// The certificates of `policy` on `spec`, for a loop starting in `initial = (rate, state)` whose
/// box grows at `growth_rate`.
pub fn policy_certificates(
    spec: &Spec,
    policy: &Policy,
    initial: (usize, usize),
    growth_rate: f64,
) -> Result<BoxCertificates, EvaluationError> {
    let ns = spec.n_states();
    let chain = rate_state_chain(spec, policy);
    let rate_of: Vec<usize> = (0..chain.n()).map(|y| y / ns).collect();
    let start = initial.0 * ns + initial.1;
    box_certificates(&chain, &rate_of, &spec.lambdas(), start, growth_rate)
        .map_err(|_| EvaluationError::Numerical)
}

/// Whether a certificate with MATI `mati_s` covers `interval_s`: `T <= MATI`, with the relative
/// slack of the LP feasibility the MATIs of designed policies are met to.
pub fn certifies(mati_s: f64, interval_s: f64) -> bool {
    interval_s <= mati_s * (1.0 + 1e-9)
}

/// `ln(1/lambda_bar) / L`: Theorem 1's MATI for a linear plant in the limit `zeta -> 0`, where
/// Assumption 1 holds for every `zeta > 0` (mathematics section 9).
pub fn theorem1_linear_mati(lambda_bar: f64, l: f64) -> f64 {
    (lambda_bar.recip().ln() / l).max(0.0)
}

/// The level `exp(-L T)` whose linear Theorem 1 MATI is exactly `interval_s`.
pub fn theorem1_linear_level(interval_s: f64, l: f64) -> f64 {
    (-l * interval_s).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// The i.i.d. law `P(r1) = 0.2`, bits (0, 2): a chain on the two rates whose rows are the law.
    fn iid() -> (Chain, Vec<usize>, Vec<f64>) {
        let t = Chain::from_dense(&DMatrix::from_row_slice(2, 2, &[0.2, 0.8, 0.2, 0.8]));
        (t, vec![0, 1], vec![1.0, 0.25])
    }

    #[test]
    fn check_values_of_the_iid_batch_reactor() {
        let (t, rate_of, lambdas) = iid();
        let c = box_certificates(&t, &rate_of, &lambdas, 0, 17.887).unwrap();
        // The check values are printed to 7 decimals: equal within half a unit of the last.
        let close = |a: f64, b: f64| (a - b).abs() <= 5e-8;
        assert!(close(c.almost_sure_mati_s, 0.0620023), "{c:?}");
        assert!(close(c.first_moment_mati_s, 0.0512266), "{c:?}");
        assert!(close(c.mean_square_mati_s, 0.0387514), "{c:?}");
        let log_norm = box_certificates(&t, &rate_of, &lambdas, 0, 13.9787).unwrap();
        assert!(
            close(log_norm.almost_sure_mati_s, 0.0793375),
            "{log_norm:?}"
        );
        assert!(close(theorem1_linear_mati(0.64, 17.887), 0.0249504));
        assert!(
            (theorem1_linear_mati(theorem1_linear_level(0.02, 17.887), 17.887) - 0.02).abs()
                < 1e-15
        );
    }

    #[test]
    fn only_reachable_classes_count() {
        // State 0 is transient and leads to 1 (rate r2, absorbing) or 2 (rate r1, absorbing);
        // from state 1 only the first class is reachable.
        let t = Chain::from_dense(&DMatrix::from_row_slice(
            3,
            3,
            &[0.0, 0.5, 0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        ));
        let (rate_of, lambdas) = (vec![0, 1, 0], vec![1.0, 0.5]);
        let from0 = box_certificates(&t, &rate_of, &lambdas, 0, 10.0).unwrap();
        assert_eq!(from0.classes.len(), 2);
        // The class that never shrinks the box certifies nothing.
        assert_eq!(from0.almost_sure_mati_s, 0.0);
        let from1 = box_certificates(&t, &rate_of, &lambdas, 1, 10.0).unwrap();
        assert_eq!(from1.classes.len(), 1);
        assert!((from1.almost_sure_mati_s - 2f64.ln() / 10.0).abs() < 1e-15);
        assert!((from1.classes[0].exponent(10.0, 0.1) - (1.0 - 2f64.ln())).abs() < 1e-15);
    }

    #[test]
    fn moments_never_exceed_the_almost_sure_mati() {
        let (t, rate_of, lambdas) = iid();
        let c = box_certificates(&t, &rate_of, &lambdas, 1, 17.887).unwrap();
        assert!(c.mean_square_mati_s <= c.first_moment_mati_s);
        assert!(c.first_moment_mati_s <= c.almost_sure_mati_s);
    }
}
