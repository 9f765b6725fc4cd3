//! The MATI bound of Theorem 1 (mathematics section 2) and its inverse.

/// How `zeta` compares with `L`; it picks the branch of the MATI formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    /// `zeta > L`: the `atan` branch.
    ZetaAboveL,
    /// `zeta = L`: the rational branch.
    ZetaEqualsL,
    /// `zeta < L`: the `atanh` branch.
    ZetaBelowL,
}

impl Regime {
    /// The snake_case name used in responses.
    pub fn as_str(self) -> &'static str {
        match self {
            Regime::ZetaAboveL => "zeta_above_L",
            Regime::ZetaEqualsL => "zeta_equals_L",
            Regime::ZetaBelowL => "zeta_below_L",
        }
    }
}

/// The branch of the formula that `(l, zeta)` falls in.
pub fn regime(l: f64, zeta: f64) -> Regime {
    if zeta > l {
        Regime::ZetaAboveL
    } else if zeta < l {
        Regime::ZetaBelowL
    } else {
        Regime::ZetaEqualsL
    }
}

/// Below this `|x| = |g^2 - 1| c^2` the power series replaces `atan`/`atanh`, which would lose
/// digits to cancellation near `zeta = L`.
const SERIES_BELOW: f64 = 1e-3;

/// MATI bound `T(lambda_bar)` in seconds (Theorem 1) for `0 <= lambda_bar <= 1`, `l > 0`,
/// `zeta > 0`.
///
/// With `g = zeta / L`, `c = (1 - lb) / (2 lb / (1 + lb) (g - 1) + 1 + lb)` and `eta = sqrt|g^2 - 1|`,
/// `T = c f(x) / L` where `x = (g^2 - 1) c^2` and `f(x) = atan(sqrt x) / sqrt x` for `x > 0`,
/// `atanh(sqrt -x) / sqrt -x` for `x < 0`. Both are `sum_k (-x)^k / (2k + 1)`, so the three branches
/// of the paper join continuously at `zeta = L`; near it the series is used.
pub fn mati(lambda_bar: f64, l: f64, zeta: f64) -> f64 {
    let g = zeta / l;
    let c =
        (1.0 - lambda_bar) / (2.0 * lambda_bar / (1.0 + lambda_bar) * (g - 1.0) + 1.0 + lambda_bar);
    let x = (g - 1.0) * (g + 1.0) * c * c;
    c * atan_ratio(x) / l
}

/// `sum_k (-x)^k / (2k + 1)`: `atan(y)/y` at `x = y^2`, `atanh(y)/y` at `x = -y^2`.
fn atan_ratio(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let (mut sum, mut power, mut k) = (0.0, 1.0_f64, 0.0);
        while power.abs() > 1e-18 {
            sum += power / (2.0 * k + 1.0);
            power *= -x;
            k += 1.0;
        }
        sum
    } else if x > 0.0 {
        let y = x.sqrt();
        y.atan() / y
    } else {
        let y = (-x).sqrt();
        y.atanh() / y
    }
}

/// The largest `lambda_bar` in (0, 1) whose MATI is at least `interval_s`, or `None` when even
/// `lambda_bar -> 0` gives a shorter MATI. `T` is strictly decreasing in `lambda_bar`, so bisection
/// finds it; the value returned satisfies `mati(value) >= interval_s`.
pub fn largest_lambda_bar(interval_s: f64, l: f64, zeta: f64) -> Option<f64> {
    if interval_s.is_nan() || interval_s <= 0.0 || mati(0.0, l, zeta) <= interval_s {
        return None;
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if mati(mid, l, zeta) >= interval_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo > 0.0).then_some(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 17.887;
    const ZETA: f64 = 26.5415;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn spec_check_values() {
        assert!(rel(mati(0.64, L, ZETA), 0.00985085) < 1e-6);
        assert!(rel(mati(0.6325, L, ZETA), 0.0101007) < 1e-5);
    }

    /// Integrates `phi' = -2 L phi - zeta (phi^2 + 1)` from `1/lb` down to `lb` by RK4.
    fn ode_time(lb: f64, l: f64, zeta: f64) -> f64 {
        let f = |phi: f64| -2.0 * l * phi - zeta * (phi * phi + 1.0);
        let (mut phi, mut t, h) = (1.0 / lb, 0.0, 1e-6 / (l + zeta));
        loop {
            let k1 = f(phi);
            let k2 = f(phi + 0.5 * h * k1);
            let k3 = f(phi + 0.5 * h * k2);
            let k4 = f(phi + h * k3);
            let next = phi + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if next <= lb {
                return t + h * (phi - lb) / (phi - next);
            }
            phi = next;
            t += h;
        }
    }

    #[test]
    fn matches_the_defining_ode_in_every_regime() {
        for (l, zeta, lb) in [
            (L, ZETA, 0.64),
            (2.0, 1.0, 0.3),
            (1.0, 1.0, 0.8),
            (3.0, 7.0, 0.95),
        ] {
            let closed = mati(lb, l, zeta);
            let ode = ode_time(lb, l, zeta);
            assert!(
                rel(closed, ode) < 1e-6,
                "L={l} zeta={zeta} lb={lb}: {closed} vs {ode}"
            );
        }
    }

    #[test]
    fn branches_join_continuously_at_zeta_equals_l() {
        let at = mati(0.5, 10.0, 10.0);
        assert!(rel(at, (1.0 / 10.0) * (0.5 / 1.5)) < 1e-15);
        for zeta in [10.0 * (1.0 + 1e-9), 10.0 * (1.0 - 1e-9)] {
            assert!(rel(mati(0.5, 10.0, zeta), at) < 1e-8);
        }
        // Either side of the switch to the series.
        for g in [1.0 + 1e-4, 1.0 + 3e-3, 1.0 - 1e-4, 1.0 - 3e-3] {
            assert!(rel(mati(0.5, 10.0, 10.0 * g), ode_time(0.5, 10.0, 10.0 * g)) < 1e-6);
        }
    }

    #[test]
    fn regime_follows_the_sign_of_zeta_minus_l() {
        assert_eq!(regime(L, ZETA), Regime::ZetaAboveL);
        assert_eq!(regime(2.0, 2.0), Regime::ZetaEqualsL);
        assert_eq!(regime(2.0, 1.0).as_str(), "zeta_below_L");
    }

    #[test]
    fn inverse_finds_the_largest_admissible_level() {
        let lb = largest_lambda_bar(0.00985085, L, ZETA).unwrap();
        assert!((lb - 0.64).abs() < 1e-6, "{lb}");
        assert!(mati(lb, L, ZETA) >= 0.00985085);
        assert!(mati(lb + 1e-12, L, ZETA) < 0.00985085 + 1e-14);
        assert_eq!(largest_lambda_bar(1.0, L, ZETA), None);
    }
}
