use super::box_certificates::{theorem1_linear_level, theorem1_linear_mati};
use super::mati::{largest_lambda_bar, mati};
use crate::model::{Growth, Plant, Rate, ValidationError, positive};

/// Which stability certificate a request designs for or asks about (mathematics sections 2 and 9).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Certificate {
    /// Theorem 1 for nonlinear plants: a level `lambda_bar` and its MATI with `L`, `zeta`.
    #[default]
    Theorem1,
    /// Theorem 1 for a linear plant, `zeta -> 0`: MATI `ln(1/lambda_bar) / L_b`.
    Theorem1Linear,
    /// Almost-sure stability of the box-quantizer loop: `T_as = sum_r pi(r) ln(1/lambda_r) / L_b`.
    AlmostSure,
    /// Stability of `E[xi]`: `T_1 = ln(1/rho(D_1 P)) / L_b` (evaluation only).
    FirstMoment,
    /// Stability of `E[xi^2]`: `T_2 = ln(1/rho(D_2 P)) / (2 L_b)` (evaluation only).
    MeanSquare,
}

impl Certificate {
    /// The name used in requests.
    pub fn name(self) -> &'static str {
        match self {
            Certificate::Theorem1 => "theorem1",
            Certificate::Theorem1Linear => "theorem1_linear",
            Certificate::AlmostSure => "almost_sure",
            Certificate::FirstMoment => "first_moment",
            Certificate::MeanSquare => "mean_square",
        }
    }
}

/// A linear plant's constants, for the certificates that need one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearLoop {
    /// `||A||_inf`.
    pub l_inf: f64,
    /// `mu_inf(A)`, the log-norm.
    pub log_norm: f64,
    /// Which growth rate the box (and so the certificates) use.
    pub growth: Growth,
    /// `L_b`: `l_inf` or `log_norm`, by `growth`; always `> 0`.
    pub growth_rate: f64,
    /// The largest real part of the eigenvalues of `A + BK` (negative: Hurwitz).
    pub closed_loop_abscissa: f64,
}

impl LinearLoop {
    /// The constants of `plant`, which must stabilise its loop (`A + BK` Hurwitz), with the box
    /// growing at `growth`; `field` names the growth in errors.
    pub fn new(plant: &Plant, growth: Growth, field: &str) -> Result<Self, ValidationError> {
        plant.check_stabilising()?;
        let closed_loop_abscissa = plant
            .slowest_closed_loop_eigenvalue()
            .map_or(f64::NAN, |(re, _)| re);
        let growth_rate = plant.growth_rate(growth);
        if growth_rate.is_nan() || growth_rate <= 0.0 {
            return Err(ValidationError::new(
                field,
                format!(
                    "the box's growth rate must be positive, got {growth_rate}: with it the box \
                     never grows, so no interval needs a certificate"
                ),
            ));
        }
        Ok(Self {
            l_inf: plant.a_inf_norm(),
            log_norm: plant.log_norm_inf(),
            growth,
            growth_rate,
            closed_loop_abscissa,
        })
    }
}

/// Checks that each rate's `lambda` is at least `2^-bits`, the factor by which a packet of that
/// rate really shrinks the box: a smaller `lambda` would certify more than the loop does.
pub fn check_box_rates(rates: &[Rate]) -> Result<(), ValidationError> {
    for (i, rate) in rates.iter().enumerate() {
        let shrink = 0.5f64.powi(rate.bits as i32);
        if rate.lambda < shrink {
            return Err(ValidationError::new(
                format!("rates[{i}].lambda"),
                format!(
                    "must be at least 2^-bits = {shrink} (bits = {}) for a certificate of the box \
                     quantizer, which shrinks the box by that factor and no more; got {}",
                    rate.bits, rate.lambda
                ),
            ));
        }
    }
    Ok(())
}

/// The stability parameters of a request (mathematics section 1): the contraction level `lambda_bar` of
/// Theorem 1, given directly or as the largest level whose MATI covers a required interval, and
/// the Assumption 1 constants `L`, `zeta` that turn a level into a MATI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StabilityParams {
    /// Contraction level, `0 < lambda_bar < 1`, given or derived from `interval_s`.
    pub lambda_bar: Option<f64>,
    /// The required transmission interval in seconds, when the level was derived from it.
    pub interval_s: Option<f64>,
    /// Assumption 1 constants `(L, zeta)`, both `> 0`.
    pub growth: Option<(f64, f64)>,
    /// The certificate asked for.
    pub certificate: Certificate,
    /// The linear plant's constants, when a plant is given.
    pub linear: Option<LinearLoop>,
    /// For an almost-sure design: find the largest certified interval.
    pub maximize_interval: bool,
}

/// The stability fields of a request, as given.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StabilityFields {
    /// `lambda_bar`.
    pub lambda_bar: Option<f64>,
    /// `interval_s`.
    pub interval_s: Option<f64>,
    /// `L`.
    pub l: Option<f64>,
    /// `zeta`.
    pub zeta: Option<f64>,
    /// `certificate`.
    pub certificate: Certificate,
    /// `maximize_interval`.
    pub maximize_interval: bool,
}

impl StabilityParams {
    /// Checks the parameters found under `field` for `certificate`, with the plant's constants
    /// `linear` when a plant was given; resolves `interval_s` into `lambda_bar` for the Theorem 1
    /// certificates (`theorem1_linear`: `lambda_bar = exp(-L_b T)`).
    pub fn resolve(
        field: &str,
        given: StabilityFields,
        linear: Option<LinearLoop>,
    ) -> Result<Self, ValidationError> {
        let needs_plant = || {
            ValidationError::new(
                "plant",
                format!(
                    "is required by {field}.certificate {}: that certificate is for a linear plant",
                    given.certificate.name()
                ),
            )
        };
        if given.maximize_interval && given.certificate != Certificate::AlmostSure {
            return Err(ValidationError::new(
                format!("{field}.maximize_interval"),
                "needs certificate almost_sure",
            ));
        }
        match given.certificate {
            Certificate::Theorem1 => {
                // A plant stands for L, which is of use only with zeta: without zeta, an L taken
                // from the plant would only be reported as given and then missing its zeta.
                let l = given.l.or_else(|| given.zeta.and(linear.map(|p| p.l_inf)));
                let mut out =
                    Self::parse(field, given.lambda_bar, given.interval_s, l, given.zeta)?;
                out.linear = linear;
                Ok(out)
            }
            Certificate::Theorem1Linear => {
                let linear = linear.ok_or_else(needs_plant)?;
                let lambda_bar =
                    level_or_interval(field, given.lambda_bar, given.interval_s, |_, t| {
                        Ok(theorem1_linear_level(t, linear.growth_rate))
                    })?;
                Ok(Self {
                    lambda_bar,
                    interval_s: given.interval_s,
                    growth: None,
                    certificate: given.certificate,
                    linear: Some(linear),
                    maximize_interval: false,
                })
            }
            Certificate::AlmostSure | Certificate::FirstMoment | Certificate::MeanSquare => {
                let linear = linear.ok_or_else(needs_plant)?;
                if given.lambda_bar.is_some() {
                    return Err(ValidationError::new(
                        format!("{field}.lambda_bar"),
                        format!(
                            "is not used by certificate {}, which certifies intervals: give \
                             interval_s{}",
                            given.certificate.name(),
                            if given.certificate == Certificate::AlmostSure {
                                " or maximize_interval"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
                if given.maximize_interval && given.interval_s.is_some() {
                    return Err(ValidationError::new(
                        format!("{field}.interval_s"),
                        "give interval_s or maximize_interval, not both",
                    ));
                }
                if let Some(t) = given.interval_s {
                    positive(&format!("{field}.interval_s"), t)?;
                }
                Ok(Self {
                    lambda_bar: None,
                    interval_s: given.interval_s,
                    growth: None,
                    certificate: given.certificate,
                    linear: Some(linear),
                    maximize_interval: given.maximize_interval,
                })
            }
        }
    }

    /// The MATI the request's certificate gives at level `lambda_bar` (Theorem 1 and its linear
    /// form), when its constants are known and `lambda_bar < 1`.
    pub fn certified_mati_at(&self, lambda_bar: f64) -> Option<f64> {
        match (self.certificate, self.linear) {
            (Certificate::Theorem1Linear, Some(linear)) => {
                (lambda_bar < 1.0).then(|| theorem1_linear_mati(lambda_bar, linear.growth_rate))
            }
            (Certificate::Theorem1, _) => self.mati_at(lambda_bar),
            _ => None,
        }
    }

    /// Checks the parameters found under `field` and resolves `interval_s` into `lambda_bar`.
    pub fn parse(
        field: &str,
        lambda_bar: Option<f64>,
        interval_s: Option<f64>,
        l: Option<f64>,
        zeta: Option<f64>,
    ) -> Result<Self, ValidationError> {
        let growth = match (l, zeta) {
            (Some(l), Some(zeta)) => Some((
                positive(&format!("{field}.L"), l)?,
                positive(&format!("{field}.zeta"), zeta)?,
            )),
            (None, None) => None,
            (Some(_), None) => return Err(missing(field, "zeta", "L")),
            (None, Some(_)) => return Err(missing(field, "L", "zeta")),
        };
        let lambda_bar = level_or_interval(field, lambda_bar, interval_s, |at, t| {
            let (l, zeta) = growth.ok_or_else(|| {
                ValidationError::new(
                    at,
                    "needs zeta, and L or a plant (whose ||A||_inf is L), to turn an interval \
                     into a level",
                )
            })?;
            lambda_bar_for_interval(at, t, l, zeta)
        })?;
        Ok(Self {
            lambda_bar,
            interval_s,
            growth,
            certificate: Certificate::Theorem1,
            linear: None,
            maximize_interval: false,
        })
    }

    /// The MATI bound at `lambda_bar`, when `L` and `zeta` are known and `lambda_bar < 1`.
    pub fn mati_at(&self, lambda_bar: f64) -> Option<f64> {
        let (l, zeta) = self.growth?;
        (lambda_bar < 1.0).then(|| mati(lambda_bar, l, zeta))
    }
}

/// The largest `lambda_bar` whose MATI is at least `interval_s`, or an error at `field` saying
/// how long an interval can be certified at all.
pub fn lambda_bar_for_interval(
    field: &str,
    interval_s: f64,
    l: f64,
    zeta: f64,
) -> Result<f64, ValidationError> {
    largest_lambda_bar(interval_s, l, zeta).ok_or_else(|| {
        ValidationError::new(
            field,
            format!(
                "no lambda_bar in (0, 1) has a MATI of at least {interval_s} s: with L = {l} and \
                 zeta = {zeta} the bound stays below {} s",
                mati(0.0, l, zeta)
            ),
        )
    })
}

/// Checks a contraction level: `0 < lambda_bar < 1`.
pub fn check_lambda_bar(field: &str, lambda_bar: f64) -> Result<f64, ValidationError> {
    if !(lambda_bar > 0.0 && lambda_bar < 1.0) {
        return Err(ValidationError::new(
            field,
            format!("must satisfy 0 < lambda_bar < 1, got {lambda_bar}"),
        ));
    }
    Ok(lambda_bar)
}

/// The level given under `field` as `lambda_bar`, or derived from `interval_s` by `to_level`
/// (called with the interval's field path); at most one of the two.
fn level_or_interval(
    field: &str,
    lambda_bar: Option<f64>,
    interval_s: Option<f64>,
    to_level: impl FnOnce(&str, f64) -> Result<f64, ValidationError>,
) -> Result<Option<f64>, ValidationError> {
    match (lambda_bar, interval_s) {
        (Some(_), Some(_)) => Err(ValidationError::new(
            format!("{field}.interval_s"),
            "give lambda_bar or interval_s, not both",
        )),
        (Some(lb), None) => Ok(Some(check_lambda_bar(&format!("{field}.lambda_bar"), lb)?)),
        (None, Some(t)) => {
            let at = format!("{field}.interval_s");
            positive(&at, t)?;
            Ok(Some(to_level(&at, t)?))
        }
        (None, None) => Ok(None),
    }
}

fn missing(field: &str, name: &str, given: &str) -> ValidationError {
    ValidationError::new(
        format!("{field}.{name}"),
        format!("is required when {given} is given"),
    )
}
