//! The Beta distribution's quantiles, for the credible intervals of a Dirichlet posterior's
//! entries (each entry's marginal is a Beta).

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, nine terms: about 15 significant digits).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + G + 0.5;
    let sum = C[1..]
        .iter()
        .enumerate()
        .fold(C[0], |acc, (i, c)| acc + c / (x + i as f64 + 1.0));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// One step of the modified Lentz method with numerator `aa`: the updated `c` and `d`, and the
/// factor the fraction's value is multiplied by.
fn lentz_step(c: f64, d: f64, aa: f64) -> (f64, f64, f64) {
    const TINY: f64 = 1e-300;
    let guard = |x: f64| if x.abs() < TINY { TINY } else { x };
    let d = 1.0 / guard(1.0 + aa * d);
    let c = guard(1.0 + aa / c);
    (c, d, c * d)
}

/// The continued fraction of the incomplete beta function (modified Lentz).
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    // The first step, from c = infinity and d = 1: c = 1, d = 1 / (1 - qab x / qap).
    let (mut c, mut d, mut h) = lentz_step(f64::INFINITY, 1.0, -qab * x / qap);
    for m in 1..=500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let even = m * (b - m) * x / ((qam + m2) * (a + m2));
        let (c1, d1, step) = lentz_step(c, d, even);
        h *= step;
        let odd = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        let (c2, d2, step) = lentz_step(c1, d1, odd);
        (c, d) = (c2, d2);
        h *= step;
        if (step - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function `I_x(a, b)`, the Beta(a, b) distribution function.
pub fn beta_cdf(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, 1.0 - x) / b
    }
}

/// The `q`-quantile of Beta(a, b) (`0 < q < 1`, `a, b > 0`): bisection on the distribution
/// function to 1e-13, which is far below any credible interval's width.
pub fn beta_quantile(q: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if beta_cdf(mid, a, b) < q {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(10.5) - 1_133_278.388_948_441_f64.ln()).abs() < 1e-11);
    }

    #[test]
    fn the_distribution_function_has_its_closed_forms() {
        // Beta(1, 1) is uniform; Beta(2, 1) has F(x) = x^2; Beta(1/2, 1/2) is the arcsine law.
        for x in [0.1, 0.37, 0.5, 0.93] {
            assert!((beta_cdf(x, 1.0, 1.0) - x).abs() < 1e-13);
            assert!((beta_cdf(x, 2.0, 1.0) - x * x).abs() < 1e-13);
            let arcsine = 2.0 / std::f64::consts::PI * x.sqrt().asin();
            assert!((beta_cdf(x, 0.5, 0.5) - arcsine).abs() < 1e-12, "{x}");
        }
    }

    #[test]
    fn quantiles_invert_the_distribution_function() {
        // Beta(3.5, 250.5), a Jeffreys posterior after 3 of 253, and the arcsine law: reference
        // values from scipy.stats.beta.ppf.
        assert!((beta_quantile(0.975, 3.5, 250.5) - 0.031_303_147_664_213_13).abs() < 1e-11);
        assert!((beta_quantile(0.025, 0.5, 0.5) - 0.001_541_333_133_436_012).abs() < 1e-11);
        for (q, a, b) in [(0.025, 0.5, 0.5), (0.5, 10.0, 3.0), (0.975, 200.5, 50.5)] {
            let x = beta_quantile(q, a, b);
            assert!((beta_cdf(x, a, b) - q).abs() < 1e-10, "{q} {a} {b}");
        }
    }
}
