//! Runs of the loop advanced [`LANES`] at a time, structure of arrays: coordinate `j` of the
//! state of every run in the batch sits in one array, so the interval map, the quantizer and
//! the norms are loops over runs that the compiler turns into vector instructions.
//!
//! Each run does exactly the arithmetic of [`run`](super::run::run), in the same order, with its
//! own random stream: a run's result does not depend on the batch it is in, and equals the
//! one-run kernel's bit for bit (tested below). Like it, the runs are carried in the coordinates
//! `(x, e)` of the state and the estimation error; the interval map skips the zero lower-left
//! block of `expm([[A+BK, -BK], [0, A]] T)`.

use std::sync::atomic::{AtomicBool, Ordering};

use super::quantizer::MIN_XI;
use super::rng::Xoshiro;
use super::run::{
    RESCALE_BITS, RateLaw, RunResult, RunSetup, contained_within, next_rate_and_state,
};

/// Runs advanced together.
pub const LANES: usize = 8;

type Lanes = [f64; LANES];

/// Transmissions between two looks at the cancellation flag of [`run_batch`].
const STOP_EVERY: usize = 1024;

/// Runs the loop once for each stream of `rngs` (at most [`LANES`]), in lockstep; `None` when
/// `stop` was set before they ended (it is read every [`STOP_EVERY`] transmissions), so that a
/// cancelled simulation does not wait for a long batch and counts only the runs it finished.
///
/// On x86-64 processors with AVX2 the same code runs compiled for it: twice as many lanes per
/// vector instruction. Without fused multiply-adds (Rust never contracts `a * b + c`), each
/// operation rounds as it does in the baseline build, so the answers are the same bits.
pub fn run_batch(
    setup: &RunSetup,
    rngs: &mut [Xoshiro],
    stop: &AtomicBool,
) -> Option<Vec<RunResult>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { run_batch_avx2(setup, rngs, stop) };
    }
    run_batch_in(setup, rngs, stop)
}

/// [`run_batch_in`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_batch_avx2(
    setup: &RunSetup,
    rngs: &mut [Xoshiro],
    stop: &AtomicBool,
) -> Option<Vec<RunResult>> {
    run_batch_in(setup, rngs, stop)
}

/// One xoshiro256++ stream per lane, advanced in lockstep: the same bits as each lane's
/// [`Xoshiro`], in arrays the compiler keeps in vector registers (the generator needs only
/// additions, shifts and exclusive ors).
struct LaneRng {
    s: [[u64; LANES]; 4],
}

impl LaneRng {
    /// The lanes' streams from `rngs` (lanes past them get a stream of zeros, never read).
    fn new(rngs: &[Xoshiro]) -> Self {
        let mut s = [[0u64; LANES]; 4];
        for (l, rng) in rngs.iter().enumerate() {
            let state = rng.state();
            for (word, lanes) in state.iter().zip(s.iter_mut()) {
                lanes[l] = *word;
            }
        }
        Self { s }
    }

    /// Writes the lanes' streams back to `rngs`.
    fn store(&self, rngs: &mut [Xoshiro]) {
        for (l, rng) in rngs.iter_mut().enumerate() {
            *rng = Xoshiro::from_state(std::array::from_fn(|w| self.s[w][l]));
        }
    }

    /// [`Xoshiro::next_u64`] in every lane.
    #[inline(always)]
    fn next_u64(&mut self) -> [u64; LANES] {
        let [s0, s1, s2, s3] = &mut self.s;
        let mut result = [0u64; LANES];
        for l in 0..LANES {
            let sum = s0[l].wrapping_add(s3[l]);
            result[l] = sum.rotate_left(23).wrapping_add(s0[l]);
            let t = s1[l] << 17;
            s2[l] ^= s0[l];
            s3[l] ^= s1[l];
            s1[l] ^= s2[l];
            s0[l] ^= s3[l];
            s2[l] ^= t;
            s3[l] = s3[l].rotate_left(45);
        }
        result
    }

    /// [`Xoshiro::uniform`] in every lane. The 53-bit integer is converted in two exact halves
    /// through the exponent bits (AVX2 has no 64-bit integer conversion), which gives the same
    /// double as `as f64`.
    #[inline(always)]
    fn uniform(&mut self) -> Lanes {
        let bits = self.next_u64();
        let two52 = f64::from_bits(0x4330_0000_0000_0000);
        let two84 = f64::from_bits(0x4530_0000_0000_0000);
        std::array::from_fn(|l| {
            let v = bits[l] >> 11;
            let lo = f64::from_bits(0x4330_0000_0000_0000 | (v & 0xFFFF_FFFF)) - two52;
            let hi = f64::from_bits(0x4530_0000_0000_0000 | (v >> 32)) - two84;
            (hi + lo) * (1.0 / (1u64 << 53) as f64)
        })
    }

    /// [`Xoshiro::pick`] from the one law `probs` in every lane.
    #[inline(always)]
    fn pick(&mut self, probs: &[f64], fallback: usize) -> [usize; LANES] {
        let u = self.uniform();
        let mut acc = 0.0;
        let mut below = [0usize; LANES];
        for p in probs {
            acc += p;
            for l in 0..LANES {
                below[l] += usize::from(u[l] >= acc);
            }
        }
        below.map(|b| if b < probs.len() { b } else { fallback })
    }
}

/// Each lane's powers of two, as `run`'s `Rescale` keeps them for one run.
struct Scales {
    x_exponent: [i32; LANES],
    x_factor: Lanes,
    e_exponent: [i32; LANES],
    coupling: Lanes,
}

impl Scales {
    fn new() -> Self {
        Self {
            x_exponent: [0; LANES],
            x_factor: [1.0; LANES],
            e_exponent: [0; LANES],
            coupling: [1.0; LANES],
        }
    }

    /// The actual value of lane `l`'s stored state `v`: `run`'s `Rescale::state`, since the
    /// factor is 1 while the exponent is 0 and a product with 1 is exact.
    #[inline(always)]
    fn state(&self, l: usize, v: f64) -> f64 {
        v * self.x_factor[l]
    }
}

/// The state dimension `n` of a batch's plant: a constant for the small plants most loops
/// have, so that the compiler unrolls every loop over coordinates (the interval map's rows
/// above all) and drops their bounds checks; the setup's own for larger ones.
trait Dim: Copy {
    fn n(self) -> usize;
}

#[derive(Clone, Copy)]
struct Fixed<const N: usize>;

impl<const N: usize> Dim for Fixed<N> {
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
}

#[derive(Clone, Copy)]
struct Any(usize);

impl Dim for Any {
    #[inline(always)]
    fn n(self) -> usize {
        self.0
    }
}

/// The kernel of [`run_batch`], inlined into each build of it, for the plant's dimension.
#[inline(always)]
fn run_batch_in(
    setup: &RunSetup,
    rngs: &mut [Xoshiro],
    stop: &AtomicBool,
) -> Option<Vec<RunResult>> {
    match setup.n {
        1 => run_lanes(Fixed::<1>, setup, rngs, stop),
        2 => run_lanes(Fixed::<2>, setup, rngs, stop),
        3 => run_lanes(Fixed::<3>, setup, rngs, stop),
        4 => run_lanes(Fixed::<4>, setup, rngs, stop),
        5 => run_lanes(Fixed::<5>, setup, rngs, stop),
        6 => run_lanes(Fixed::<6>, setup, rngs, stop),
        n => run_lanes(Any(n), setup, rngs, stop),
    }
}

/// The kernel for plants of dimension `dim`.
#[inline(always)]
fn run_lanes(
    dim: impl Dim,
    setup: &RunSetup,
    rngs: &mut [Xoshiro],
    stop: &AtomicBool,
) -> Option<Vec<RunResult>> {
    assert!(rngs.len() <= LANES, "a batch holds at most {LANES} runs");
    assert_eq!(dim.n(), setup.n);
    let m = rngs.len();
    let n = dim.n();
    let mut out: Vec<RunResult> = (0..m).map(|_| RunResult::empty(setup)).collect();
    // Lanes past `m` carry zeros, which stay zeros, and are never read.
    let mut z: Vec<Lanes> = vec![[0.0; LANES]; 2 * n];
    for l in 0..m {
        for i in 0..n {
            z[i][l] = setup.x0[i];
            z[n + i][l] = setup.x0[i] - setup.xhat0[i];
        }
    }
    let mut next: Vec<Lanes> = vec![[0.0; LANES]; 2 * n];
    let mut xi: Lanes = [setup.xi0; LANES];
    let mut scales = Scales::new();
    let mut live = [false; LANES];
    live[..m].fill(true);
    let mut rate = [setup.initial_rate; LANES];
    let mut state = [setup.initial_state; LANES];
    let mut sample = 0;
    let mut lanes = LaneRng::new(rngs);
    // The counts of each rate and state, lane by lane, kept here (not in each run's `Vec`s)
    // so that counting is a store per lane.
    let mut rate_counts = vec![[0u64; LANES]; setup.bits.len()];
    let mut state_counts = vec![[0u64; LANES]; setup.n_states()];
    // The cells per coordinate of a packet at each rate, 1 for a packet without bits.
    let cells_of_rate: Vec<f64> = setup.bits.iter().map(|b| (1u64 << b) as f64).collect();
    let iid_fallback = match &setup.law {
        RateLaw::Iid(probs) => probs.iter().rposition(|p| *p > 0.0).unwrap_or(0),
        RateLaw::Channel { .. } => 0,
    };
    for k in 0..=setup.steps {
        if k % STOP_EVERY == STOP_EVERY - 1 && stop.load(Ordering::Relaxed) {
            return None;
        }
        while sample < setup.sample_steps.len() && setup.sample_steps[sample] == k {
            let norm = norms(&z[..n]);
            for l in (0..m).filter(|l| live[*l]) {
                out[l].norms[sample] = scales.state(l, norm[l]);
                for i in 0..n {
                    out[l].states[sample * n + i] = scales.state(l, z[i][l]);
                }
            }
            sample += 1;
        }
        if k == setup.steps {
            let norm = norms(&z[..n]);
            for l in (0..m).filter(|l| live[*l]) {
                out[l].final_norm = scales.state(l, norm[l]);
            }
            break;
        }
        // Transmission k: the packet at rate R_k updates the estimate, the cost accrues, and the
        // channel and environment move on.
        transmit(
            &mut z[n..2 * n],
            &mut xi,
            &rate,
            &live,
            &cells_of_rate,
            &mut out,
        );
        for l in 0..LANES {
            rate_counts[rate[l]][l] += 1;
            state_counts[state[l]][l] += 1;
        }
        match &setup.law {
            // One law for every lane: the draws in lockstep.
            RateLaw::Iid(probs) => {
                // Lanes past `m` draw too, and are never read.
                rate = lanes.pick(probs, iid_fallback);
            }
            RateLaw::Channel { .. } => {
                for l in 0..m {
                    (rate[l], state[l]) = next_rate_and_state(
                        setup,
                        (rate[l], state[l]),
                        &mut rngs[l],
                        &mut out[l].cost_sum,
                    );
                }
            }
        }
        // Between transmissions: (x, e) advance exactly, the box grows.
        advance(
            &setup.phi[..4 * n * n],
            n,
            &scales.coupling,
            &z[..2 * n],
            &mut next[..2 * n],
        );
        std::mem::swap(&mut z, &mut next);
        for x in xi.iter_mut() {
            let grown = (*x * setup.growth).max(MIN_XI);
            *x = if grown.is_finite() { grown } else { f64::MAX };
        }
        let norm = keep_normal(&mut z[..2 * n], n, &mut xi, &mut scales, &live);
        let lost: [bool; LANES] = std::array::from_fn(|l| {
            let norm = scales.state(l, norm[l]);
            live[l] & (norm.is_nan() | (norm > setup.divergence_threshold))
        });
        if !lost.contains(&true) {
            continue;
        }
        for l in 0..m {
            if lost[l] {
                out[l].diverged = true;
                live[l] = false;
                // The plant is lost; the rate and state chain runs on to the horizon. Zeros
                // keep the lane's arithmetic cheap and finite.
                for zj in z.iter_mut() {
                    zj[l] = 0.0;
                }
            }
        }
    }
    if matches!(setup.law, RateLaw::Iid(_)) {
        lanes.store(rngs);
    }
    for (l, o) in out.iter_mut().enumerate() {
        o.rate_counts = rate_counts.iter().map(|c| c[l]).collect();
        o.state_counts = state_counts.iter().map(|c| c[l]).collect();
        o.transmissions = setup.steps as u64;
    }
    Some(out)
}

/// `||v||_inf` of every lane, folded as `run` folds it.
#[inline(always)]
fn norms(v: &[Lanes]) -> Lanes {
    let mut norm = [0.0_f64; LANES];
    for vi in v {
        for l in 0..LANES {
            norm[l] = norm[l].max(vi[l].abs());
        }
    }
    norm
}

/// `next = phi z`, each row's sums from their first terms on as `run` sums them: the state's
/// rows as the sum over the state plus `coupling` times the sum over the error, the error's rows
/// over the error alone.
#[inline(always)]
fn advance(phi: &[f64], n: usize, coupling: &Lanes, z: &[Lanes], next: &mut [Lanes]) {
    let width = 2 * n;
    let dot = |row: &[f64], zs: &[Lanes]| -> Lanes {
        let mut acc = [0.0; LANES];
        for l in 0..LANES {
            acc[l] = row[0] * zs[0][l];
        }
        for j in 1..row.len() {
            let (a, zj) = (row[j], &zs[j]);
            for l in 0..LANES {
                acc[l] += a * zj[l];
            }
        }
        acc
    };
    let (x, e) = z.split_at(n);
    for i in 0..width {
        let row = &phi[i * width..(i + 1) * width];
        next[i] = if i < n {
            let from_x = dot(&row[..n], x);
            let from_e = dot(&row[n..], e);
            std::array::from_fn(|l| from_x[l] + coupling[l] * from_e[l])
        } else {
            dot(&row[n..], e)
        };
    }
}

/// [`BoxQuantizer::transmit`](super::BoxQuantizer::transmit) on the error `e` of every live
/// lane, and the containment check of `run`.
#[inline(always)]
fn transmit(
    e: &mut [Lanes],
    xi: &mut Lanes,
    rate: &[usize; LANES],
    live: &[bool; LANES],
    cells_of_rate: &[f64],
    out: &mut [RunResult],
) {
    let before: Lanes = *xi;
    let cells: Lanes = std::array::from_fn(|l| if live[l] { cells_of_rate[rate[l]] } else { 1.0 });
    let width: Lanes = std::array::from_fn(|l| 2.0 * xi[l] / cells[l]);
    // 1.0 where the lane's box is refined, 0.0 where it is left as it is.
    let update: Lanes = std::array::from_fn(|l| {
        let refined = (cells[l] > 1.0) & (width[l] > 0.0) & width[l].is_finite();
        if refined { 1.0 } else { 0.0 }
    });
    if update.iter().any(|u| *u > 0.0) {
        let top: Lanes = std::array::from_fn(|l| cells[l] - 1.0);
        for v in e.iter_mut() {
            // Whole-lane steps on local arrays, which the compiler keeps in vector registers.
            let value: Lanes = *v;
            let shifted: Lanes = std::array::from_fn(|l| value[l] + before[l]);
            let at: Lanes = std::array::from_fn(|l| shifted[l] / width[l]);
            let cell: Lanes = std::array::from_fn(|l| floor_within(at[l], top[l]));
            *v = std::array::from_fn(|l| {
                let moved = shifted[l] - (cell[l] + 0.5) * width[l];
                if update[l] > 0.5 { moved } else { value[l] }
            });
        }
        for l in 0..LANES {
            let shrunk = (xi[l] / cells[l]).max(MIN_XI);
            xi[l] = if update[l] > 0.5 { shrunk } else { xi[l] };
        }
    }
    let error = norms(e);
    let escaped: [bool; LANES] = std::array::from_fn(|l| {
        live[l] & (error[l] > contained_within(xi[l], before[l])) & (xi[l] < f64::MAX)
    });
    if escaped.contains(&true) {
        for (o, escaped) in out.iter_mut().zip(escaped) {
            o.contained &= !escaped;
        }
    }
}

/// `t.floor().clamp(0.0, top)` for `0 <= top < 2^52`, without a call to `floor`: below
/// `top`, `t` rounded to an integer by adding and taking away `2^52`, less one where that
/// rounded up. NaN gives 0 (a live lane's coordinates are finite).
#[inline(always)]
fn floor_within(t: f64, top: f64) -> f64 {
    const SHIFT: f64 = 4_503_599_627_370_496.0; // 2^52
    let rounded = (t + SHIFT) - SHIFT;
    let floor = if rounded > t { rounded - 1.0 } else { rounded };
    let above_zero = if t > 0.0 { floor } else { 0.0 };
    if t >= top { top } else { above_zero }
}

/// `run`'s rescaling, lane by lane: the error and the box of a lane whose box has become tiny,
/// then the state of a lane whose state has. The state's norms after it, as `run` takes them.
#[inline(always)]
fn keep_normal(
    z: &mut [Lanes],
    n: usize,
    xi: &mut Lanes,
    scales: &mut Scales,
    live: &[bool; LANES],
) -> Lanes {
    let tiny = 2f64.powi(-RESCALE_BITS);
    let up = 2f64.powi(RESCALE_BITS);
    // Both rescalings are rare: the lanes are tested together, and one by one only when one
    // of them may need it.
    let small_box: [bool; LANES] = std::array::from_fn(|l| live[l] & (xi[l] < tiny));
    if small_box.contains(&true) {
        for l in 0..LANES {
            if small_box[l] && z[n..].iter().all(|ej| ej[l].abs() < tiny) {
                z[n..].iter_mut().for_each(|ej| ej[l] *= up);
                xi[l] *= up;
                scales.e_exponent[l] -= RESCALE_BITS;
                scales.coupling[l] = coupling(scales, l);
            }
        }
    }
    let mut norm = norms(&z[..n]);
    let small_state: [bool; LANES] = std::array::from_fn(|l| live[l] & (norm[l] < tiny));
    if small_state.contains(&true) {
        for l in 0..LANES {
            if small_state[l] && scales.x_exponent[l] - RESCALE_BITS >= scales.e_exponent[l] {
                z[..n].iter_mut().for_each(|xj| xj[l] *= up);
                norm[l] *= up;
                scales.x_exponent[l] -= RESCALE_BITS;
                scales.x_factor[l] = 2f64.powi(scales.x_exponent[l].max(-2000));
                scales.coupling[l] = coupling(scales, l);
            }
        }
    }
    norm
}

/// `2^(e_exponent - x_exponent)` of lane `l`.
fn coupling(scales: &Scales, l: usize) -> f64 {
    2f64.powi((scales.e_exponent[l] - scales.x_exponent[l]).max(-2000))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::run::{RateLaw, run};

    fn same(a: f64, b: f64) -> bool {
        a == b || (a.is_nan() && b.is_nan())
    }

    fn assert_same(batch: &RunResult, one: &RunResult) {
        assert_eq!(batch.diverged, one.diverged);
        assert_eq!(batch.rate_counts, one.rate_counts);
        assert_eq!(batch.state_counts, one.state_counts);
        assert_eq!(batch.transmissions, one.transmissions);
        assert_eq!(batch.contained, one.contained);
        assert_eq!(batch.cost_sum.to_bits(), one.cost_sum.to_bits());
        assert!(same(batch.final_norm, one.final_norm));
        for (a, b) in batch.norms.iter().zip(&one.norms) {
            assert!(same(*a, *b), "{a} != {b}");
        }
        for (a, b) in batch.states.iter().zip(&one.states) {
            assert!(same(*a, *b), "{a} != {b}");
        }
    }

    /// A 2-dimensional unstable plant with a stabilising gain, i.i.d. rates with 0 and 3 bits.
    fn setup(interval_s: f64, steps: usize) -> RunSetup {
        let plant = crate::model::Plant::parse(
            &[vec![0.5, 1.0], vec![0.0, 0.3]],
            &[vec![0.0], vec![1.0]],
            &[vec![-1.0, -2.0]],
        )
        .unwrap();
        RunSetup {
            n: 2,
            interval_s,
            phi: plant.transition(interval_s).unwrap(),
            growth: (plant.a_inf_norm() * interval_s).exp(),
            bits: vec![0, 3],
            law: RateLaw::Iid(vec![0.3, 0.7]),
            x0: vec![1.0, -0.5],
            xhat0: vec![0.0, 0.0],
            xi0: 1.0,
            steps,
            sample_steps: vec![0, steps / 3, steps / 2, steps],
            divergence_threshold: 1e6,
            initial_rate: 0,
            initial_state: 0,
        }
    }

    /// The batch kernel, in the build the processor picks, in every build it can run, and with
    /// the dimension as a constant and as a variable, against the one-run kernel.
    fn check(setup: &RunSetup, runs: u64) -> Vec<RunResult> {
        let rngs: Vec<Xoshiro> = (0..runs).map(|i| Xoshiro::for_run(9, i)).collect();
        let go = AtomicBool::new(false);
        let batch = run_batch(setup, &mut rngs.clone(), &go).unwrap();
        let mut builds = vec![
            run_batch_in(setup, &mut rngs.clone(), &go).unwrap(),
            run_lanes(Any(setup.n), setup, &mut rngs.clone(), &go).unwrap(),
        ];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2.
            builds.push(unsafe { run_batch_avx2(setup, &mut rngs.clone(), &go) }.unwrap());
        }
        for (i, b) in batch.iter().enumerate() {
            let one = run(setup, &mut Xoshiro::for_run(9, i as u64));
            assert_same(b, &one);
            for build in &builds {
                assert_same(&build[i], &one);
            }
        }
        batch
    }

    #[test]
    fn lanes_equal_the_one_run_kernel_bit_for_bit() {
        // Converging runs that meet the box's round-off floor, and so far (4000 s) that the
        // state is rescaled by 2^600 on the way.
        let batch = check(&setup(0.5, 8000), LANES as u64);
        assert!(batch.iter().all(|r| !r.diverged && r.contained));
        assert!(
            batch.iter().all(|r| r.final_norm < 1e-200),
            "{}",
            batch[0].final_norm
        );
        // A partial batch, and a long interval at which some runs diverge and some do not.
        let batch = check(&setup(1.0, 200), 5);
        let diverged = batch.iter().filter(|r| r.diverged).count();
        assert!(0 < diverged && diverged < 5, "{diverged} of 5 diverged");
    }
}
