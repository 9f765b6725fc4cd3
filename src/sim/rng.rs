//! xoshiro256++ (Blackman & Vigna), seeded by SplitMix64: one independent stream per run, so that
//! results do not depend on how runs are spread over threads.

/// A xoshiro256++ generator.
#[derive(Debug, Clone)]
pub struct Xoshiro([u64; 4]);

impl Xoshiro {
    /// The stream of run `run` under `seed`.
    pub fn for_run(seed: u64, run: u64) -> Self {
        let mut sm = seed ^ run.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut next = || {
            sm = sm.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = sm;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self([next(), next(), next(), next()])
    }

    /// The generator's state, for a kernel that advances several streams in lockstep.
    pub(super) fn state(&self) -> [u64; 4] {
        self.0
    }

    /// The generator with state `s`.
    pub(super) fn from_state(s: [u64; 4]) -> Self {
        Self(s)
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.0;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// An index drawn from `probs` (non-negative, summing to 1): the first `i` with `u` below
    /// `p_0 + ... + p_i`. The partial sums never decrease, so that index is the number of sums
    /// at or below `u`, counted without a branch on `u` (which a processor mispredicts as often
    /// as the outcome is uncertain).
    #[inline]
    pub fn pick(&mut self, probs: &[f64]) -> usize {
        let u = self.uniform();
        let mut acc = 0.0;
        let mut below = 0;
        for p in probs {
            acc += p;
            below += usize::from(u >= acc);
        }
        if below < probs.len() {
            return below;
        }
        // Round-off left the sum just under 1: the last outcome with positive probability.
        probs.iter().rposition(|p| *p > 0.0).unwrap_or(0)
    }

    /// [`Xoshiro::pick`] over a distribution given by its positive entries `(outcome, p)`: the
    /// same outcome for the same draw, since the zeros a dense row adds change no running sum.
    #[inline]
    pub fn pick_sparse(&mut self, support: &[(usize, f64)]) -> usize {
        let u = self.uniform();
        let mut acc = 0.0;
        for &(i, p) in support {
            acc += p;
            if u < acc {
                return i;
            }
        }
        // Round-off left the sum just under 1: the last outcome with positive probability.
        support.last().map_or(0, |e| e.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sparse_pick_draws_what_the_dense_one_does() {
        let dense = [0.0, 0.25, 0.0, 0.0, 0.5, 0.25 - 1e-12, 0.0];
        let support: Vec<(usize, f64)> = dense
            .iter()
            .enumerate()
            .filter(|(_, p)| **p > 0.0)
            .map(|(i, p)| (i, *p))
            .collect();
        let (mut a, mut b) = (Xoshiro::for_run(3, 0), Xoshiro::for_run(3, 0));
        for _ in 0..100_000 {
            assert_eq!(a.pick(&dense), b.pick_sparse(&support));
        }
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..3).map(|_| Xoshiro::for_run(1, 0).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            Xoshiro::for_run(1, 0).next_u64(),
            Xoshiro::for_run(1, 1).next_u64()
        );
    }

    #[test]
    fn pick_follows_the_distribution() {
        let mut rng = Xoshiro::for_run(7, 0);
        let n = 100_000;
        let hits = (0..n).filter(|_| rng.pick(&[0.2, 0.8]) == 0).count();
        let freq = hits as f64 / n as f64;
        assert!(
            (freq - 0.2).abs() < 4.0 * (0.2 * 0.8 / n as f64).sqrt(),
            "{freq}"
        );
    }
}
