use super::mati::{largest_lambda_bar, mati};
use crate::model::{ValidationError, positive};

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
}

impl StabilityParams {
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
        let lambda_bar = match (lambda_bar, interval_s) {
            (Some(_), Some(_)) => {
                return Err(ValidationError::new(
                    format!("{field}.interval_s"),
                    "give lambda_bar or interval_s, not both",
                ));
            }
            (Some(lb), None) => Some(check_lambda_bar(&format!("{field}.lambda_bar"), lb)?),
            (None, Some(t)) => {
                let at = format!("{field}.interval_s");
                positive(&at, t)?;
                let (l, zeta) = growth.ok_or_else(|| {
                    ValidationError::new(&at, "needs L and zeta to turn an interval into a level")
                })?;
                Some(lambda_bar_for_interval(&at, t, l, zeta)?)
            }
            (None, None) => None,
        };
        Ok(Self {
            lambda_bar,
            interval_s,
            growth,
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

fn missing(field: &str, name: &str, given: &str) -> ValidationError {
    ValidationError::new(
        format!("{field}.{name}"),
        format!("is required when {given} is given"),
    )
}
