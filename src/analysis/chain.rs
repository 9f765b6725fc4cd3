use nalgebra::DMatrix;

use crate::model::{Policy, Spec};

/// Transition matrix of the (rate, state) chain under `policy`, row-stochastic, state index
/// `r * S + s`: `T[(r,s)][(r',s')] = sum_{a,p} P(a,p | r,s) P(r' | r,s,p) q(s' | s,a)`.
pub fn rate_state_chain(spec: &Spec, policy: &Policy) -> DMatrix<f64> {
    let (m, ns, na, np) = spec.dims();
    let env = spec.environment();
    let channel = spec.channel();
    let mut t = DMatrix::zeros(m * ns, m * ns);
    for r in 0..m {
        for s in 0..ns {
            let from = r * ns + s;
            for a in 0..na {
                let next_state = env.next_state(s, a);
                for p in 0..np {
                    let mu = policy.prob(r, s, a, p);
                    if mu == 0.0 {
                        continue;
                    }
                    for (r2, pr) in channel.next_rate(r, s, p).iter().enumerate() {
                        if *pr == 0.0 {
                            continue;
                        }
                        for (s2, ps) in next_state.iter().enumerate() {
                            t[(from, r2 * ns + s2)] += mu * pr * ps;
                        }
                    }
                }
            }
        }
    }
    t
}
