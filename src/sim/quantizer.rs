//! The box quantizer of mathematics section 7.

/// A box centred at `xhat` with half-size `xi` in every coordinate, known to contain `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxQuantizer {
    /// Half-size of the box.
    pub xi: f64,
}

/// Smallest half-size kept: below it the box would underflow to a point and cells to zero width.
pub(super) const MIN_XI: f64 = f64::MIN_POSITIVE;

/// The box never shrinks below this many units of round-off of the estimate: an ideal quantizer
/// finer than `f64` can represent would no longer contain `x` as computed.
pub(super) const ROUND_OFF_FLOOR: f64 = 16.0 * f64::EPSILON;

impl BoxQuantizer {
    /// A transmission of `bits` per coordinate: each coordinate of the box is split into `2^bits`
    /// equal cells, `xhat` moves to the centre of the cell holding `x` and `xi` shrinks by `2^bits`.
    /// `bits = 0` changes nothing.
    pub fn transmit(&mut self, x: &[f64], xhat: &mut [f64], bits: u32) {
        if bits == 0 {
            return;
        }
        let cells = (1u64 << bits) as f64;
        let width = 2.0 * self.xi / cells;
        if !(width > 0.0 && width.is_finite()) {
            return;
        }
        for (h, v) in xhat.iter_mut().zip(x) {
            let low = *h - self.xi;
            let cell = ((v - low) / width).floor().clamp(0.0, cells - 1.0);
            *h = low + (cell + 0.5) * width;
        }
        let scale = xhat.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        self.xi = (self.xi / cells).max(ROUND_OFF_FLOOR * scale).max(MIN_XI);
    }

    /// Between transmissions the error `x - xhat` obeys `e' = A e`, so the box grows by
    /// `exp(||A||_inf T)` (`growth`).
    pub fn grow(&mut self, growth: f64) {
        self.xi = (self.xi * growth).max(MIN_XI);
        if !self.xi.is_finite() {
            self.xi = f64::MAX;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bits_pick_the_right_quarter() {
        let mut q = BoxQuantizer { xi: 1.0 };
        let mut xhat = vec![0.0, 0.0];
        q.transmit(&[0.3, -0.9], &mut xhat, 2);
        assert_eq!(xhat, vec![0.25, -0.75]);
        assert_eq!(q.xi, 0.25);
        q.transmit(&[0.3, -0.9], &mut xhat, 0);
        assert_eq!(xhat, vec![0.25, -0.75]);
    }
}
