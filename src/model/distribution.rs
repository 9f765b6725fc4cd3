use super::error::{ValidationError, non_negative};

/// How far from 1 the sum of a client-supplied distribution may be.
pub const SUM_TOLERANCE: f64 = 1e-9;

/// A probability distribution over `0..len()`: every entry finite and non-negative, the entries
/// summing to 1 within [`SUM_TOLERANCE`]. The fields are private so that no unchecked vector can
/// pose as one. Only the positive entries are kept: a floor's cell leads to a handful of its
/// thousands of cells, and a dense row per (cell, action) would take memory quadratic in the
/// floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    len: usize,
    support: Vec<(usize, f64)>,
}

impl Distribution {
    /// Checks `probs` as the distribution found at `field` of the request.
    pub fn parse(field: &str, probs: Vec<f64>) -> Result<Self, ValidationError> {
        let len = probs.len();
        Self::from_entries(field, len, probs.into_iter().enumerate().collect())
    }

    /// Checks the distribution over `0..len` whose only nonzero candidates are `entries`
    /// (`(outcome, probability)`, ascending by outcome, each outcome once): the same checks and
    /// the same sum as [`Distribution::parse`] of the dense vector, in time linear in the
    /// entries, so that a row naming a few of a floor's thousands of cells costs a few.
    pub fn from_entries(
        field: &str,
        len: usize,
        entries: Vec<(usize, f64)>,
    ) -> Result<Self, ValidationError> {
        for (_, p) in &entries {
            non_negative(field, *p)?;
        }
        let sum: f64 = entries.iter().map(|e| e.1).sum();
        if (sum - 1.0).abs() > SUM_TOLERANCE {
            return Err(ValidationError::new(
                field,
                format!("probabilities must sum to 1 (within {SUM_TOLERANCE:e}), got {sum}"),
            ));
        }
        debug_assert!(entries.windows(2).all(|w| w[0].0 < w[1].0));
        debug_assert!(entries.last().is_none_or(|e| e.0 < len));
        let support = entries.into_iter().filter(|e| e.1 > 0.0).collect();
        Ok(Self { len, support })
    }

    /// The point mass on `index` out of `len` outcomes.
    pub fn point(len: usize, index: usize) -> Self {
        Self {
            len,
            support: vec![(index, 1.0)],
        }
    }

    /// The probabilities, indexed by outcome (zeros included).
    pub fn to_dense(&self) -> Vec<f64> {
        let mut probs = vec![0.0; self.len];
        for &(i, p) in &self.support {
            probs[i] = p;
        }
        probs
    }

    /// The positive probabilities `(outcome, probability)`, by outcome.
    pub fn support(&self) -> &[(usize, f64)] {
        &self.support
    }

    /// Number of outcomes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there are no outcomes (never the case for a parsed distribution).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_sums_within_tolerance() {
        let d = Distribution::parse("x", vec![0.3, 0.7 + 5e-10]).unwrap();
        assert_eq!(d.len(), 2);
    }

    #[test]
    fn entries_give_what_the_dense_row_gives() {
        let dense = vec![0.0, 0.25, 0.0, 0.75, 0.0];
        let sparse = Distribution::from_entries("x", 5, vec![(1, 0.25), (3, 0.75)]).unwrap();
        assert_eq!(sparse, Distribution::parse("x", dense.clone()).unwrap());
        assert_eq!(sparse.to_dense(), dense);
        assert_eq!(sparse.support(), &[(1, 0.25), (3, 0.75)]);
        let short = Distribution::from_entries("x", 5, vec![(0, 0.5), (4, 0.4)]).unwrap_err();
        assert_eq!(
            short.message,
            Distribution::parse("x", vec![0.5, 0.0, 0.0, 0.0, 0.4])
                .unwrap_err()
                .message
        );
    }

    #[test]
    fn rejects_the_papers_misprinted_row() {
        let err = Distribution::parse("channel.r1.s1.L", vec![0.8, 0.1]).unwrap_err();
        assert_eq!(err.field, "channel.r1.s1.L");
        assert!(err.message.contains("got 0.9"), "{}", err.message);
    }

    #[test]
    fn rejects_negative_and_non_finite_entries() {
        assert!(Distribution::parse("x", vec![-0.1, 1.1]).is_err());
        assert!(Distribution::parse("x", vec![f64::NAN, 1.0]).is_err());
        assert!(Distribution::parse("x", vec![f64::INFINITY]).is_err());
    }
}
