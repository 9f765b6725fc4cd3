//! One Monte Carlo run of the loop (mathematics section 7).

#[cfg(test)]
use super::quantizer::BoxQuantizer;
use super::rng::Xoshiro;
use crate::model::{Policy, Spec};

/// How the rate of each transmission is drawn.
#[derive(Debug, Clone)]
pub enum RateLaw {
    /// The SD-MC channel under a policy: `(p, a)` from the policy given `(R_k, s_k)`, then
    /// `R_{k+1} ~ P(. | R_k, s_k, p)` and `s_{k+1} ~ q(. | s_k, a)`.
    Channel {
        /// The instance.
        spec: Box<Spec>,
        /// The policy.
        policy: Box<Policy>,
    },
    /// Each rate drawn afresh from this distribution (the paper's Fig. 3).
    Iid(Vec<f64>),
}

/// Everything a run needs, shared read-only by all runs.
#[derive(Debug, Clone)]
pub struct RunSetup {
    /// State dimension `n`.
    pub n: usize,
    /// The transmission interval `T`, seconds.
    pub interval_s: f64,
    /// `expm([[A+BK, -BK], [0, A]] T)`, row-major `2n x 2n`: it advances `(x, e)`, `e = x -
    /// xhat`, and its lower-left block is zero.
    pub phi: Vec<f64>,
    /// `exp(L_b T)`, the growth of the quantizer box over an interval.
    pub growth: f64,
    /// Bits per state dimension of each rate.
    pub bits: Vec<u32>,
    /// How rates are drawn.
    pub law: RateLaw,
    /// Initial plant state.
    pub x0: Vec<f64>,
    /// Initial estimate.
    pub xhat0: Vec<f64>,
    /// Initial half-size of the quantizer box (contains `x0`).
    pub xi0: f64,
    /// Transmissions per run.
    pub steps: usize,
    /// Steps (0..=steps) at which `x` is sampled, ascending.
    pub sample_steps: Vec<usize>,
    /// A run diverges when `||x||_inf` exceeds this or stops being finite.
    pub divergence_threshold: f64,
    /// Initial rate index.
    pub initial_rate: usize,
    /// Initial environment state index.
    pub initial_state: usize,
}

impl RunSetup {
    /// Environment states the runs count (1 under an i.i.d. rate law).
    pub fn n_states(&self) -> usize {
        match &self.law {
            RateLaw::Channel { spec, .. } => spec.n_states(),
            RateLaw::Iid(_) => 1,
        }
    }

    /// The sample times, seconds.
    pub fn sample_times(&self) -> Vec<f64> {
        self.sample_steps
            .iter()
            .map(|k| *k as f64 * self.interval_s)
            .collect()
    }
}

/// What one run saw.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// `||x||_inf` at each sample (NaN once diverged).
    pub norms: Vec<f64>,
    /// `x` at each sample, `sample * n + i` (NaN once diverged).
    pub states: Vec<f64>,
    /// Whether the run diverged.
    pub diverged: bool,
    /// `||x||_inf` at the end (infinite when diverged).
    pub final_norm: f64,
    /// Transmissions at each rate.
    pub rate_counts: Vec<u64>,
    /// Transmissions in each environment state.
    pub state_counts: Vec<u64>,
    /// Sum of `c(R_k, s_k, p_k) + c_m(s_k, a_k)`.
    pub cost_sum: f64,
    /// Transmissions made.
    pub transmissions: u64,
    /// Whether the quantizer box held `x` at every transmission (up to round-off).
    pub contained: bool,
}

impl RunResult {
    /// A run of `setup` before its first transmission: nothing sampled, nothing counted.
    pub fn empty(setup: &RunSetup) -> Self {
        Self {
            norms: vec![f64::NAN; setup.sample_steps.len()],
            states: vec![f64::NAN; setup.sample_steps.len() * setup.n],
            diverged: false,
            final_norm: f64::INFINITY,
            rate_counts: vec![0; setup.bits.len()],
            state_counts: vec![0; setup.n_states()],
            cost_sum: 0.0,
            transmissions: 0,
            contained: true,
        }
    }
}

#[cfg(test)]
fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Runs the loop once with the random stream `rng`: the plain statement of one run, which the
/// batch kernel ([`run_batch`](super::batch::run_batch)) must equal bit for bit.
///
/// The run is carried in the coordinates `(x, e)`, `e = x - xhat` ([`RunSetup::phi`]): the
/// quantizer refines the error itself, so an error far below the state's round-off (a box that
/// shrinks faster than the state decays) stays exact instead of being lost in `x - xhat`.
#[cfg(test)]
pub fn run(setup: &RunSetup, rng: &mut Xoshiro) -> RunResult {
    let n = setup.n;
    let mut out = RunResult::empty(setup);
    let error0: Vec<f64> = setup
        .x0
        .iter()
        .zip(&setup.xhat0)
        .map(|(x, h)| x - h)
        .collect();
    let mut z = [setup.x0.clone(), error0].concat();
    let mut next = vec![0.0; 2 * n];
    let mut quantizer = BoxQuantizer { xi: setup.xi0 };
    let mut rescale = Rescale::new();
    let (mut r, mut s) = (setup.initial_rate, setup.initial_state);
    let mut sample = 0;
    for k in 0..=setup.steps {
        if out.diverged {
            // The plant is lost, but the rate and state chain runs on to the horizon, so that
            // its frequencies, cost and the box's exponent are measured over every run's whole
            // horizon rather than a window that ends when the run is unlucky.
            if k == setup.steps {
                break;
            }
            out.rate_counts[r] += 1;
            out.state_counts[s] += 1;
            out.transmissions += 1;
            (r, s) = next_rate_and_state(setup, (r, s), rng, &mut out.cost_sum);
            continue;
        }
        let (x, e) = z.split_at_mut(n);
        while sample < setup.sample_steps.len() && setup.sample_steps[sample] == k {
            out.norms[sample] = rescale.state(inf_norm(x));
            for (slot, v) in out.states[sample * n..(sample + 1) * n]
                .iter_mut()
                .zip(x.iter())
            {
                *slot = rescale.state(*v);
            }
            sample += 1;
        }
        if k == setup.steps {
            out.final_norm = rescale.state(inf_norm(x));
            break;
        }
        // Transmission k: the packet at rate R_k updates the estimate, the cost accrues, and the
        // channel and environment move on.
        let before = quantizer.xi;
        quantizer.transmit(e, setup.bits[r]);
        if inf_norm(e) > contained_within(quantizer.xi, before) && quantizer.xi < f64::MAX {
            out.contained = false;
        }
        out.rate_counts[r] += 1;
        out.state_counts[s] += 1;
        out.transmissions += 1;
        (r, s) = next_rate_and_state(setup, (r, s), rng, &mut out.cost_sum);
        // Between transmissions: (x, e) advance exactly, the box grows.
        for i in 0..n {
            let row = &setup.phi[i * 2 * n..(i + 1) * 2 * n];
            let from_x = dot(&row[..n], &z[..n]);
            let from_e = dot(&row[n..], &z[n..]);
            next[i] = from_x + rescale.coupling * from_e;
        }
        for i in n..2 * n {
            next[i] = dot(&setup.phi[i * 2 * n + n..(i + 1) * 2 * n], &z[n..]);
        }
        std::mem::swap(&mut z, &mut next);
        quantizer.grow(setup.growth);
        rescale.keep_normal(&mut z, &mut quantizer);
        let norm = rescale.state(inf_norm(&z[..n]));
        if norm.is_nan() || norm > setup.divergence_threshold {
            out.diverged = true;
        }
    }
    out
}

/// `sum a_j b_j`, summed from the first term on.
#[cfg(test)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = a[0] * b[0];
    for j in 1..a.len() {
        acc += a[j] * b[j];
    }
    acc
}

/// The most `||e||_inf` may be after a transmission for the box `xi` (refined from `before`) to
/// contain `x`: `xi` with a relative 1e-9, and the round-off of placing `e` in a cell of the
/// box before, `4 eps` of it.
#[inline(always)]
pub(super) fn contained_within(xi: f64, before: f64) -> f64 {
    xi * (1.0 + 1e-9) + 4.0 * f64::EPSILON * before
}

/// The loop is linear and the quantizer scale-invariant, so the state `x` and the pair of the
/// error and the box `(e, xi)` may each be stored times a power of two of its own: when one
/// falls below `2^-RESCALE_BITS` it is multiplied by `2^RESCALE_BITS` (exactly) and the factor
/// is kept aside. The arithmetic then never meets subnormal numbers, which are some 30 times
/// slower on common CPUs and lose precision, and the box's floor against underflow never acts on
/// an error that is merely small; only the reported values can be that small. The error enters
/// the state's equation times `coupling`, the ratio of the two factors. The state is rescaled
/// only while its factor stays at or above the error's, so that `coupling <= 1`: an error that
/// has become negligible next to the state contributes nothing rather than overflowing.
pub(super) const RESCALE_BITS: i32 = 600;

/// The powers of two `x` and `(e, xi)` are stored at.
#[cfg(test)]
struct Rescale {
    /// Actual states are the stored ones times `2^x_exponent` (never positive).
    x_exponent: i32,
    /// `2^x_exponent`, possibly 0 once it underflows.
    x_factor: f64,
    /// Actual errors and boxes are the stored ones times `2^e_exponent` (never positive).
    e_exponent: i32,
    /// `2^(e_exponent - x_exponent)`, at most 1.
    coupling: f64,
}

#[cfg(test)]
impl Rescale {
    fn new() -> Self {
        Self {
            x_exponent: 0,
            x_factor: 1.0,
            e_exponent: 0,
            coupling: 1.0,
        }
    }

    /// Rescales the error and the box when they have become tiny, and the state when it has.
    fn keep_normal(&mut self, z: &mut [f64], quantizer: &mut BoxQuantizer) {
        let tiny = 2f64.powi(-RESCALE_BITS);
        let up = 2f64.powi(RESCALE_BITS);
        let n = z.len() / 2;
        let (x, e) = z.split_at_mut(n);
        if quantizer.xi < tiny && e.iter().all(|v| v.abs() < tiny) {
            e.iter_mut().for_each(|v| *v *= up);
            quantizer.xi *= up;
            self.e_exponent -= RESCALE_BITS;
        }
        if inf_norm(x) < tiny && self.x_exponent - RESCALE_BITS >= self.e_exponent {
            x.iter_mut().for_each(|v| *v *= up);
            self.x_exponent -= RESCALE_BITS;
        }
        self.x_factor = 2f64.powi(self.x_exponent.max(-2000));
        self.coupling = 2f64.powi((self.e_exponent - self.x_exponent).max(-2000));
    }

    /// The actual value of a stored state.
    fn state(&self, stored: f64) -> f64 {
        if self.x_exponent == 0 {
            stored
        } else {
            stored * self.x_factor
        }
    }
}

/// The draws of transmission `k` at `(r, s)`: power and action from the policy (their cost added
/// to `cost_sum`), then the next rate and state.
#[inline]
pub(super) fn next_rate_and_state(
    setup: &RunSetup,
    (r, s): (usize, usize),
    rng: &mut Xoshiro,
    cost_sum: &mut f64,
) -> (usize, usize) {
    match &setup.law {
        RateLaw::Channel { spec, policy } => {
            let np = spec.n_powers();
            let choice = rng.pick(policy.row(r, s));
            let (a, p) = (choice / np, choice % np);
            *cost_sum += spec.comm_cost(r, s, p) + spec.control_cost(s, a);
            let r2 = rng.pick(spec.channel().next_rate(r, s, p));
            (r2, rng.pick_sparse(spec.environment().successors(s, a)))
        }
        RateLaw::Iid(probs) => (rng.pick(probs), s),
    }
}
