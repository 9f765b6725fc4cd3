//! A validated simulation of the loop (mathematics section 7), before its interval is fixed: what
//! `/v1/simulate` runs at one interval and `/v1/simulate/mati` at many.

use super::batch::LANES;
use super::run::{RateLaw, RunSetup};
use super::search::{MatiSearch, empirical_mati};
use super::simulate::{SimConfig, SimReport, simulate};

use crate::analysis::{
    BoxCertificates, Chain, EvaluationError, RateTransitions, box_certificates, check_lambda_bar,
    evaluate, mati, rate_state_chain, required_lambda_bar, stationary,
};
use crate::control::Control;
use crate::model::{
    Growth, MAX_EXPONENT_NORM, Names, Plant, Policy, Spec, ValidationError, positive,
};

/// Runs when none are asked for.
pub const DEFAULT_RUNS: usize = 1000;
/// Envelope samples when none are asked for.
pub const DEFAULT_SAMPLES: usize = 101;
/// Most envelope samples.
pub const MAX_SAMPLES: usize = 10_000;
/// A run diverges when `||x||_inf` exceeds this times `||x0||_inf`, unless told otherwise.
pub const DEFAULT_DIVERGENCE_FACTOR: f64 = 1e6;
/// Most bisection probes of an empirical MATI search.
pub const MAX_PROBES: usize = 40;
/// Largest seed: the integers every JSON client represents exactly.
pub const MAX_SEED: u64 = (1 << 53) - 1;
/// Bisection probes when none are asked for.
pub const DEFAULT_PROBES: usize = 12;

/// The service's caps on one simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimLimits {
    /// Most `runs x steps` of one simulation (or one probe of a MATI search).
    pub max_steps: u64,
    /// Most runs, whatever their length: memory grows with runs (8 bytes each, for the median
    /// final norm), not with steps.
    pub max_runs: usize,
    /// The setting `max_steps` comes from, named when a simulation exceeds it.
    pub steps_setting: &'static str,
}

impl SimLimits {
    /// No caps (tests and benchmarks).
    pub const UNLIMITED: Self = Self {
        max_steps: u64::MAX,
        max_runs: usize::MAX,
        steps_setting: "no cap",
    };
}

/// What a client asks to simulate, with names already resolved to indices; [`Simulation::new`]
/// checks the rest.
#[derive(Debug, Clone)]
pub struct SimulationInput {
    /// The plant.
    pub plant: Plant,
    /// The rates' names.
    pub rate_names: Names,
    /// The environment states' names, with a channel and policy.
    pub state_names: Option<Names>,
    /// Initial state (default all ones).
    pub x0: Option<Vec<f64>>,
    /// Initial estimate (default zeros).
    pub xhat0: Option<Vec<f64>>,
    /// Initial quantizer half-size (default `||x0 - xhat0||_inf`).
    pub xi0: Option<f64>,
    /// Simulated time per run, seconds.
    pub horizon_s: f64,
    /// Number of runs (default [`DEFAULT_RUNS`]).
    pub runs: Option<usize>,
    /// Seed of the random streams.
    pub seed: u64,
    /// Envelope samples (default [`DEFAULT_SAMPLES`]).
    pub samples: Option<usize>,
    /// Bits per state dimension of each rate.
    pub bits: Vec<u32>,
    /// Each rate's `lambda`, for Theorem 1's condition.
    pub lambdas: Vec<f64>,
    /// How rates are drawn.
    pub law: RateLaw,
    /// Initial rate index.
    pub initial_rate: usize,
    /// Initial environment state index.
    pub initial_state: usize,
    /// Divergence factor (default [`DEFAULT_DIVERGENCE_FACTOR`]).
    pub divergence_factor: Option<f64>,
    /// How the box grows between transmissions.
    pub growth: Growth,
    /// `(zeta, lambda_bar)` for Theorem 1's sufficient MATI.
    pub theorem1: Option<(f64, f64)>,
    /// The service's caps.
    pub limits: SimLimits,
}

/// The long-run values the evaluation engine predicts for a policy.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Stationary probability of each rate.
    pub rate_frequency: Vec<f64>,
    /// Stationary probability of each environment state.
    pub state_frequency: Vec<f64>,
    /// Long-run average cost per transmission.
    pub average_cost: f64,
}

/// A validated simulation. Private fields: only [`Simulation::new`] makes one.
#[derive(Debug, Clone)]
pub struct Simulation {
    plant: Plant,
    rate_names: Names,
    state_names: Option<Names>,
    x0: Vec<f64>,
    xhat0: Vec<f64>,
    xi0: f64,
    horizon_s: f64,
    config: SimConfig,
    samples: usize,
    bits: Vec<u32>,
    lambdas: Vec<f64>,
    law: RateLaw,
    initial_rate: usize,
    initial_state: usize,
    divergence_threshold: f64,
    growth: Growth,
    prediction: Option<Result<Prediction, EvaluationError>>,
    sufficient_mati_s: Option<f64>,
    max_steps: u64,
    steps_setting: &'static str,
}

fn vector(
    field: &str,
    v: Option<Vec<f64>>,
    n: usize,
    default: f64,
) -> Result<Vec<f64>, ValidationError> {
    match v {
        None => Ok(vec![default; n]),
        Some(v) if v.len() != n => Err(ValidationError::new(
            field,
            format!("must have {n} entries, got {}", v.len()),
        )),
        Some(v) => match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(ValidationError::new(field, format!("{x} is not finite"))),
            None => Ok(v),
        },
    }
}

fn predict(law: &RateLaw, initial: (usize, usize)) -> Option<Result<Prediction, EvaluationError>> {
    let RateLaw::Channel { spec, policy } = law else {
        return None;
    };
    Some(evaluate(spec, policy, initial).map(|e| {
        let (m, ns) = (spec.n_rates(), spec.n_states());
        Prediction {
            rate_frequency: (0..m)
                .map(|r| e.stationary[r * ns..(r + 1) * ns].iter().sum())
                .collect(),
            state_frequency: (0..ns)
                .map(|s| (0..m).map(|r| e.stationary[r * ns + s]).sum())
                .collect(),
            average_cost: e.total_cost(),
        }
    }))
}

/// Most multiply-adds (transitions of the chain, step after step) spent on the transient of [`mean_bits_from`]; past it the chain
/// is taken as stationary (its transient has long decayed on chains small enough to matter).
const TRANSIENT_WORK: usize = 50_000_000;

/// `(1/K) sum_{k<K} E[bits(R_k)]` for the (rate, state) chain of `policy` started at `initial`:
/// the stationary mean plus the decaying transient `sum_k (d_k - pi) bits`.
fn mean_bits_from(
    spec: &Spec,
    policy: &Policy,
    bits: &[u32],
    initial: (usize, usize),
    k: usize,
) -> Option<f64> {
    let ns = spec.n_states();
    let chain = rate_state_chain(spec, policy);
    let pi = stationary(&chain).ok()?;
    let n = pi.len();
    let f: Vec<f64> = (0..n).map(|y| f64::from(bits[y / ns])).collect();
    let long_run: f64 = pi.iter().zip(&f).map(|(p, b)| p * b).sum();
    let mut d = vec![0.0; n];
    d[initial.0 * ns + initial.1] = 1.0;
    let mut transient = 0.0;
    let steps = k.min(TRANSIENT_WORK / chain.nnz().max(1));
    for _ in 0..steps {
        let gap: f64 = d.iter().zip(&pi).map(|(a, b)| (a - b).abs()).sum();
        if gap < 1e-14 {
            break;
        }
        transient += d
            .iter()
            .zip(&pi)
            .zip(&f)
            .map(|((a, p), b)| (a - p) * b)
            .sum::<f64>();
        d = chain.step(&d);
    }
    Some(long_run + transient / k as f64)
}

impl Simulation {
    /// Checks `input`: vector lengths, a box that contains `x0`, positive horizon, runs, samples
    /// and divergence factor, and the Theorem 1 constants.
    pub fn new(input: SimulationInput) -> Result<Self, ValidationError> {
        let n = input.plant.dim();
        let x0 = vector("x0", input.x0, n, 1.0)?;
        let xhat0 = vector("xhat0", input.xhat0, n, 0.0)?;
        let gap = x0
            .iter()
            .zip(&xhat0)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let xi0 = match input.xi0 {
            None => gap.max(f64::MIN_POSITIVE),
            Some(xi) if !(xi.is_finite() && xi >= gap && xi > 0.0) => {
                return Err(ValidationError::new(
                    "xi0",
                    format!(
                        "must be finite, positive and at least ||x0 - xhat0||_inf = {gap} so that the box contains x0, got {xi}"
                    ),
                ));
            }
            Some(xi) => xi,
        };
        positive("horizon_s", input.horizon_s)?;
        if input.seed > MAX_SEED {
            return Err(ValidationError::new(
                "seed",
                format!("must lie in [0, 2^53 - 1 = {MAX_SEED}], got {}", input.seed),
            ));
        }
        let runs = input.runs.unwrap_or(DEFAULT_RUNS);
        if runs == 0 {
            return Err(ValidationError::new("runs", "must be at least 1"));
        }
        if runs > input.limits.max_runs {
            return Err(ValidationError::new(
                "runs",
                format!(
                    "{runs} exceeds this service's limit of {} runs (SDMC_MAX_RUNS)",
                    input.limits.max_runs
                ),
            ));
        }
        let samples = input.samples.unwrap_or(DEFAULT_SAMPLES);
        if !(2..=MAX_SAMPLES).contains(&samples) {
            return Err(ValidationError::new(
                "samples",
                format!("must lie in [2, {MAX_SAMPLES}], got {samples}"),
            ));
        }
        let divergence_factor = input.divergence_factor.unwrap_or(DEFAULT_DIVERGENCE_FACTOR);
        positive("divergence_factor", divergence_factor)?;
        let sufficient_mati_s = match input.theorem1 {
            None => None,
            Some((zeta, lb)) => {
                positive("zeta", zeta)?;
                check_lambda_bar("lambda_bar", lb)?;
                let l = input.plant.a_inf_norm();
                (l > 0.0).then(|| mati(lb, l, zeta))
            }
        };
        let x0_norm = x0.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        Ok(Self {
            prediction: predict(&input.law, (input.initial_rate, input.initial_state)),
            plant: input.plant,
            rate_names: input.rate_names,
            state_names: input.state_names,
            x0,
            xhat0,
            xi0,
            horizon_s: input.horizon_s,
            config: SimConfig {
                runs,
                seed: input.seed,
            },
            samples,
            bits: input.bits,
            lambdas: input.lambdas,
            law: input.law,
            initial_rate: input.initial_rate,
            initial_state: input.initial_state,
            divergence_threshold: divergence_factor * x0_norm.max(f64::MIN_POSITIVE),
            growth: input.growth,
            sufficient_mati_s,
            max_steps: input.limits.max_steps,
            steps_setting: input.limits.steps_setting,
        })
    }

    /// The setup of runs at transmission interval `interval_s`, checked against the step cap;
    /// `field` names the interval in errors.
    pub fn at(&self, field: &str, interval_s: f64) -> Result<RunSetup, ValidationError> {
        self.check_work(field, interval_s, 1)?;
        let steps = (self.horizon_s / interval_s).round().max(1.0);
        let steps = steps as usize;
        let mut sample_steps: Vec<usize> = (0..self.samples)
            .map(|i| ((i as f64) * steps as f64 / (self.samples - 1) as f64).round() as usize)
            .collect();
        sample_steps.dedup();
        Ok(RunSetup {
            n: self.plant.dim(),
            interval_s,
            phi: self.plant.transition(interval_s).ok_or_else(|| {
                ValidationError::new(
                    field,
                    format!(
                        "the plant moves too fast for an interval of {interval_s} s: the norm of \
                         [[A, BK], [0, A + BK]] T exceeds {MAX_EXPONENT_NORM}, and its \
                         exponential overflows; shorten the interval"
                    ),
                )
            })?,
            growth: (self.growth_rate() * interval_s).exp(),
            bits: self.bits.clone(),
            law: self.law.clone(),
            x0: self.x0.clone(),
            xhat0: self.xhat0.clone(),
            xi0: self.xi0,
            steps,
            sample_steps,
            divergence_threshold: self.divergence_threshold,
            initial_rate: self.initial_rate,
            initial_state: self.initial_state,
        })
    }

    /// Runs the simulation at `interval_s`.
    pub fn run(
        &self,
        interval_s: f64,
        control: &Control,
    ) -> Result<(RunSetup, SimReport), ValidationError> {
        let setup = self.at("interval_s", interval_s)?;
        let report = simulate(&setup, self.config, control);
        Ok((setup, report))
    }

    /// How much a transmission of this plant costs, in transmissions of a 4-state plant: a step
    /// advances `(x, xhat)` by a `2n x 2n` matrix, so the cost grows with `n^2`.
    fn step_weight(&self) -> f64 {
        (self.plant.dim() as f64 / 4.0).powi(2).max(1.0)
    }

    /// Checks that `repeats` simulations at `interval_s` stay within the cap (`SDMC_MAX_SIM_STEPS`)
    /// transmissions (weighted by the plant's size); `field` names the interval in errors.
    ///
    /// Runs count in groups of [`LANES`]: the kernel advances that many in lockstep, so a lone
    /// run of `N` transmissions takes as long as `LANES` runs of `N` (measured: one run of
    /// 5 x 10^7 took 11.3 s where 5,000 runs of 10^4 took 1.7 s); counted so, the cap bounds the
    /// time whatever the shape.
    pub fn check_work(
        &self,
        field: &str,
        interval_s: f64,
        repeats: usize,
    ) -> Result<(), ValidationError> {
        positive(field, interval_s)?;
        let steps = (self.horizon_s / interval_s).round().max(1.0);
        let weight = self.step_weight();
        let runs = self.config.runs;
        let billed = runs.div_ceil(LANES) * LANES;
        let total = steps * billed as f64 * weight * repeats as f64;
        if total <= self.max_steps as f64 {
            return Ok(());
        }
        let counted = if billed > runs {
            format!("{runs} (counted as {billed}: runs go {LANES} at a time)")
        } else {
            runs.to_string()
        };
        let mut product = if repeats > 1 {
            format!("probes x runs x steps = {repeats} x {counted} x {steps}")
        } else {
            format!("runs x steps = {counted} x {steps}")
        };
        if weight > 1.0 {
            product = format!(
                "{product}, times {weight} for a state of dimension {}",
                self.plant.dim()
            );
        }
        Err(ValidationError::new(
            field,
            format!(
                "{product} exceeds this service's limit of {} simulated transmissions ({}); lengthen the interval, shorten horizon_s or use fewer runs",
                self.max_steps, self.steps_setting
            ),
        ))
    }

    /// The empirical MATI: bisection over `[lo_s, hi_s]` with `probes` simulations (default
    /// [`DEFAULT_PROBES`]) for the largest interval at which at most `tolerance` of the runs
    /// diverge (default 0: none).
    pub fn empirical_mati(
        &self,
        (lo_s, hi_s): (f64, f64),
        tolerance: Option<f64>,
        probes: Option<usize>,
        control: &Control,
    ) -> Result<MatiSearch, ValidationError> {
        let (tolerance, probes) = self.check_search((lo_s, hi_s), tolerance, probes)?;
        empirical_mati(
            |t| self.at("lo_s", t),
            (lo_s, hi_s),
            tolerance,
            probes,
            self.config,
            control,
        )
    }

    /// Checks an empirical MATI search as [`Simulation::empirical_mati`] does before it runs:
    /// the bracket, the tolerance, the probes and the whole search's work; its tolerance and
    /// probes with their defaults.
    pub fn check_search(
        &self,
        (lo_s, hi_s): (f64, f64),
        tolerance: Option<f64>,
        probes: Option<usize>,
    ) -> Result<(f64, usize), ValidationError> {
        let (tolerance, probes) = (tolerance.unwrap_or(0.0), probes.unwrap_or(DEFAULT_PROBES));
        positive("lo_s", lo_s)?;
        if !(hi_s.is_finite() && hi_s > lo_s) {
            return Err(ValidationError::new(
                "hi_s",
                format!("must be finite and above lo_s = {lo_s}, got {hi_s}"),
            ));
        }
        if !(0.0..1.0).contains(&tolerance) {
            return Err(ValidationError::new(
                "tolerance",
                format!("must lie in [0, 1), got {tolerance}"),
            ));
        }
        if !(2..=MAX_PROBES).contains(&probes) {
            return Err(ValidationError::new(
                "probes",
                format!("must lie in [2, {MAX_PROBES}], got {probes}"),
            ));
        }
        // The cap applies to the whole search, every probe counted at the shortest interval.
        self.check_work("lo_s", lo_s, probes)?;
        Ok((tolerance, probes))
    }

    /// The rates' names.
    pub fn rate_names(&self) -> &Names {
        &self.rate_names
    }

    /// The environment states' names, with a channel and policy.
    pub fn state_names(&self) -> Option<&Names> {
        self.state_names.as_ref()
    }

    /// Number of runs.
    pub fn runs(&self) -> usize {
        self.config.runs
    }

    /// `||A||_inf`, the `L` of Assumption 1 for this plant.
    pub fn l(&self) -> f64 {
        self.plant.a_inf_norm()
    }

    /// How the box grows.
    pub fn growth(&self) -> Growth {
        self.growth
    }

    /// `L_b`, the box's growth rate per second.
    pub fn growth_rate(&self) -> f64 {
        self.plant.growth_rate(self.growth)
    }

    /// The box's Lyapunov exponent per transmission that the chain predicts for `setup`:
    /// `L_b T - (ln 2 / K) sum_{k<K} E[bits(R_k)]` over the `K` transmissions of a run from the
    /// initial rate and state (the long-run `L_b T - ln 2 sum_r pi(r) bits(r)` plus the start's
    /// transient); absent when the policy's long run is not unique.
    pub fn predicted_box_exponent(&self, setup: &RunSetup) -> Option<f64> {
        let k = setup.steps.max(1);
        let mean_bits = match (&self.law, &self.prediction) {
            (RateLaw::Iid(probs), _) => {
                let long_run: f64 = probs
                    .iter()
                    .zip(&self.bits)
                    .map(|(p, b)| p * f64::from(*b))
                    .sum();
                (f64::from(self.bits[self.initial_rate]) + (k - 1) as f64 * long_run) / k as f64
            }
            (RateLaw::Channel { spec, policy }, Some(Ok(_))) => mean_bits_from(
                spec,
                policy,
                &self.bits,
                (self.initial_rate, self.initial_state),
                k,
            )?,
            _ => return None,
        };
        Some(self.growth_rate() * setup.interval_s - std::f64::consts::LN_2 * mean_bits)
    }

    /// The certificates of the box-quantizer loop this simulation runs (mathematics section 9),
    /// with the box's own factors `2^-bits`: exact for this loop, so they can be set beside its
    /// empirical MATI. Absent when the policy's chain could not be solved.
    pub fn certificates(&self) -> Option<BoxCertificates> {
        let lambdas: Vec<f64> = self.bits.iter().map(|b| 0.5f64.powi(*b as i32)).collect();
        let (chain, rate_of, start) = match &self.law {
            RateLaw::Iid(p) => {
                let m = p.len();
                let row: Vec<(usize, f64)> = p.iter().copied().enumerate().collect();
                let chain = Chain::from_rows(m, vec![row; m]);
                (chain, (0..m).collect::<Vec<_>>(), self.initial_rate)
            }
            RateLaw::Channel { spec, policy } => {
                let ns = spec.n_states();
                let chain = rate_state_chain(spec, policy);
                let rate_of = (0..chain.n()).map(|y| y / ns).collect();
                (chain, rate_of, self.initial_rate * ns + self.initial_state)
            }
        };
        box_certificates(&chain, &rate_of, &lambdas, start, self.growth_rate()).ok()
    }

    /// The smallest `lambda_bar` the rate chain meets (Theorem 1's infinity-norm condition, with
    /// the rates' `lambda`); absent when the policy's long run is not unique.
    pub fn required_lambda_bar(&self) -> Option<f64> {
        match &self.law {
            RateLaw::Iid(p) => {
                let pbar = RateTransitions::from_rows(vec![Some(p.clone()); p.len()])
                    .from_start(self.initial_rate);
                Some(required_lambda_bar(&self.lambdas, &pbar))
            }
            RateLaw::Channel { spec, policy } => {
                evaluate(spec, policy, (self.initial_rate, self.initial_state))
                    .ok()
                    .map(|e| e.required_lambda_bar)
            }
        }
    }

    /// Every certificate's sufficient MATI for this loop, by name, finite ones only: Theorem 1
    /// at the chain's required level (with `zeta`, when that level is below 1 and `L > 0`),
    /// and the box-quantizer certificates with the box's own factors.
    /// Returns them with the chain's required level, which Theorem 1's is taken at.
    pub fn sufficient_matis(&self, zeta: Option<f64>) -> (Option<f64>, Vec<(&'static str, f64)>) {
        let required = self.required_lambda_bar();
        let mut out = Vec::new();
        if let (Some(level), Some(zeta)) = (required, zeta)
            && level < 1.0
            && self.l() > 0.0
        {
            out.push(("theorem1", crate::analysis::mati(level, self.l(), zeta)));
        }
        if let Some(c) = self.certificates() {
            let boxed = [
                c.almost_sure_mati_s,
                c.first_moment_mati_s,
                c.mean_square_mati_s,
            ];
            out.extend(crate::analysis::BOX_CERTIFICATES.into_iter().zip(boxed));
        }
        out.retain(|(_, t)| t.is_finite());
        (required, out)
    }

    /// Theorem 1's sufficient MATI, when `zeta` and `lambda_bar` were given.
    pub fn sufficient_mati_s(&self) -> Option<f64> {
        self.sufficient_mati_s
    }

    /// `empirical / sufficient`, when both are known.
    pub fn ratio_to_sufficient(&self, empirical_mati_s: Option<f64>) -> Option<f64> {
        empirical_mati_s
            .zip(self.sufficient_mati_s)
            .map(|(e, s)| e / s)
    }

    /// What the evaluation engine predicts for the policy (with a channel), or why it cannot.
    pub fn prediction(&self) -> Option<&Result<Prediction, EvaluationError>> {
        self.prediction.as_ref()
    }
}
