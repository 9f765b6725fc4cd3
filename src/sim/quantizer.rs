//! The box quantizer of mathematics section 7, in the coordinates of the estimation error.

/// A box centred at `xhat` with half-size `xi` in every coordinate, known to contain `x`: the
/// error `e = x - xhat` lies in `[-xi, xi]^n`.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxQuantizer {
    /// Half-size of the box.
    pub xi: f64,
}

/// Smallest half-size kept: below it the box would underflow to a point and cells to zero width.
pub(super) const MIN_XI: f64 = f64::MIN_POSITIVE;

impl BoxQuantizer {
    /// A transmission of `bits` per coordinate: each coordinate of the box is split into `2^bits`
    /// equal cells, `xhat` moves to the centre of the cell holding `x` and `xi` shrinks by `2^bits`.
    /// Written on the error: the cell of `e` in `[-xi, xi]`, and `e` becomes its offset from that
    /// cell's centre (`xhat` moves by the same amount the other way), so the error is never the
    /// difference of two nearly equal numbers. `bits = 0` changes nothing.
    pub fn transmit(&mut self, e: &mut [f64], bits: u32) {
        if bits == 0 {
            return;
        }
        let cells = (1u64 << bits) as f64;
        let width = 2.0 * self.xi / cells;
        if !(width > 0.0 && width.is_finite()) {
            return;
        }
        for v in e.iter_mut() {
            let cell = ((*v + self.xi) / width).floor().clamp(0.0, cells - 1.0);
            *v = (*v + self.xi) - (cell + 0.5) * width;
        }
        self.xi = (self.xi / cells).max(MIN_XI);
    }

    /// Between transmissions the error obeys `e' = A e`, so the box grows by `exp(L_b T)`
    /// (`growth`).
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
        // x = (0.3, -0.9) in the box of half-size 1 around xhat = 0: the cells of width 0.5 hold
        // them at centres 0.25 and -0.75, which leaves the errors 0.05 and -0.15.
        let mut q = BoxQuantizer { xi: 1.0 };
        let mut e = vec![0.3, -0.9];
        q.transmit(&mut e, 2);
        assert_eq!(q.xi, 0.25);
        assert!(
            (e[0] - 0.05).abs() < 1e-15 && (e[1] + 0.15).abs() < 1e-15,
            "{e:?}"
        );
        let before = e.clone();
        q.transmit(&mut e, 0);
        assert_eq!(e, before);
    }

    #[test]
    fn the_error_stays_in_the_box_however_small_the_box() {
        // A box far below the round-off of any state it could sit around: in error coordinates
        // the error is still inside it after every transmission.
        let mut q = BoxQuantizer { xi: 1e-200 };
        let mut e = vec![0.7e-200, -0.999e-200, 0.123e-200];
        for _ in 0..30 {
            q.transmit(&mut e, 3);
            // A point on a cell's edge lands on the new box's edge, within round-off.
            let edge = q.xi * (1.0 + 1e-12);
            assert!(e.iter().all(|v| v.abs() <= edge), "{e:?} outside {}", q.xi);
        }
    }
}
