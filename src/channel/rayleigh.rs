//! Finite-state Markov model of a Rayleigh-fading channel (mathematics section 6, the paper's Example 1,
//! after Zhang & Kassam).

use crate::model::{ValidationError, positive};

/// Radio physics of one link. Rates, states and powers are given by index; the caller keeps their
/// names.
#[derive(Debug, Clone, PartialEq)]
pub struct RayleighParams {
    /// Lower SNR threshold of each rate (linear, not dB), strictly ascending, the first 0.
    pub snr_thresholds: Vec<f64>,
    /// Shadowing factor `phi(s)` in (0, 1] of each environment state.
    pub shadowing: Vec<f64>,
    /// Transmission power of each level, in watts.
    pub watts: Vec<f64>,
    /// Noise power spectral density `N0`, in W/Hz.
    pub noise_psd_w_per_hz: f64,
    /// Received signal bandwidth `B`, in Hz.
    pub bandwidth_hz: f64,
    /// Maximum Doppler frequency `f_D`, in Hz.
    pub doppler_hz: f64,
    /// Duration of one packet `T_p`, in seconds.
    pub packet_time_s: f64,
}

/// The derived channel.
#[derive(Debug, Clone, PartialEq)]
pub struct RayleighChannel {
    /// `P(. | r, s, p)` over the next rate at `(r * S + s) * P + p`.
    pub rows: Vec<Vec<f64>>,
    /// Mean SNR `gbar = p phi(s) / (N0 B)` at `s * P + p` (linear).
    pub mean_snr: Vec<f64>,
}

impl RayleighParams {
    fn validate(&self) -> Result<(), ValidationError> {
        let t = &self.snr_thresholds;
        if t.is_empty() || t[0] != 0.0 {
            return Err(ValidationError::new(
                "rates[0].snr_threshold",
                format!("the first threshold must be 0, got {:?}", t.first()),
            ));
        }
        for i in 1..t.len() {
            if !t[i].is_finite() || t[i] <= t[i - 1] {
                return Err(ValidationError::new(
                    format!("rates[{i}].snr_threshold"),
                    format!(
                        "thresholds must be finite and strictly ascending, got {} after {}",
                        t[i],
                        t[i - 1]
                    ),
                ));
            }
        }
        for (s, phi) in self.shadowing.iter().enumerate() {
            if !(*phi > 0.0 && *phi <= 1.0) {
                return Err(ValidationError::new(
                    format!("states[{s}].shadowing"),
                    format!("must lie in (0, 1], got {phi}"),
                ));
            }
        }
        for (p, w) in self.watts.iter().enumerate() {
            positive(&format!("powers[{p}].watts"), *w)?;
        }
        positive("noise_psd_w_per_hz", self.noise_psd_w_per_hz)?;
        positive("bandwidth_hz", self.bandwidth_hz)?;
        if !self.doppler_hz.is_finite() || self.doppler_hz < 0.0 {
            return Err(ValidationError::new(
                "doppler_hz",
                format!("must be a finite number >= 0, got {}", self.doppler_hz),
            ));
        }
        positive("packet_time_s", self.packet_time_s)?;
        Ok(())
    }
}

/// Derives the SD-MC channel from radio physics.
///
/// With thresholds `G_1 = 0 < ... < G_M`, `G_{M+1} = inf`, level-crossing rates
/// `N_i = sqrt(2 pi G_i / gbar) f_D exp(-G_i / gbar)` and interval probabilities
/// `pi_i = exp(-G_i / gbar) - exp(-G_{i+1} / gbar)`, rate `i` moves up with probability
/// `N_{i+1} T_p / pi_i` and down with `N_i T_p / pi_i`. Both ratios are evaluated after dividing
/// out `exp(-G_i / gbar)`, with `expm1`, so that a weak link cannot underflow into 0/0.
/// A negative self-transition means `T_p` is too long for that state and power: an error.
pub fn rayleigh_channel(params: &RayleighParams) -> Result<RayleighChannel, ValidationError> {
    params.validate()?;
    let g = &params.snr_thresholds;
    let m = g.len();
    let mut rows = Vec::new();
    let mut mean_snr = Vec::new();
    for (s, phi) in params.shadowing.iter().enumerate() {
        for (p, watts) in params.watts.iter().enumerate() {
            let gbar = watts * phi / (params.noise_psd_w_per_hz * params.bandwidth_hz);
            if !gbar.is_finite() {
                return Err(ValidationError::new(
                    format!("powers[{p}].watts"),
                    format!("the mean SNR at state {s} overflows"),
                ));
            }
            mean_snr.push(gbar);
            let crossing = |threshold: f64| {
                (2.0 * std::f64::consts::PI * threshold / gbar).sqrt()
                    * params.doppler_hz
                    * params.packet_time_s
            };
            for r in 0..m {
                let width = g.get(r + 1).map(|upper| (upper - g[r]) / gbar);
                // N_{i+1} T_p / pi_i = crossing(G_{i+1}) / expm1(width).
                let up = width.map_or(0.0, |w| crossing(g[r + 1]) / w.exp_m1());
                // N_i T_p / pi_i = crossing(G_i) / (1 - exp(-width)).
                let down = match width {
                    Some(w) => crossing(g[r]) / -(-w).exp_m1(),
                    None => crossing(g[r]),
                };
                let up = if up.is_finite() { up } else { f64::INFINITY };
                let stay = 1.0 - up - down;
                if stay.is_nan() || stay < -1e-12 {
                    return Err(ValidationError::new(
                        "packet_time_s",
                        format!(
                            "too long for state {s}, power {p}: the self-transition of rate {r} \
                             would be {stay} (up {up}, down {down}); shorten packet_time_s or \
                             lower doppler_hz"
                        ),
                    ));
                }
                let mut row = vec![0.0; m];
                row[r] = stay.max(0.0);
                if r + 1 < m {
                    row[r + 1] = up;
                }
                if r > 0 {
                    row[r - 1] = down;
                }
                rows.push(row);
            }
        }
    }
    // Reorder from (s, p, r) to the channel's (r, s, p) layout.
    let (ns, np) = (params.shadowing.len(), params.watts.len());
    let rows = (0..m * ns * np)
        .map(|i| {
            let (r, sp) = (i / (ns * np), i % (ns * np));
            rows[sp * m + r].clone()
        })
        .collect();
    Ok(RayleighChannel { rows, mean_snr })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RayleighParams {
        RayleighParams {
            snr_thresholds: vec![0.0, 2.0, 8.0],
            shadowing: vec![1.0, 0.2],
            watts: vec![0.1, 1.0],
            noise_psd_w_per_hz: 1e-9,
            bandwidth_hz: 1e7,
            doppler_hz: 10.0,
            packet_time_s: 1e-3,
        }
    }

    #[test]
    fn matches_the_textbook_formulas() {
        let p = params();
        let out = rayleigh_channel(&p).unwrap();
        // State 1, power 0: gbar = 0.1 * 0.2 / 0.01 = 2.
        let gbar = out.mean_snr[2];
        assert!((gbar - 2.0).abs() < 1e-12);
        let n = |g: f64| (2.0 * std::f64::consts::PI * g / gbar).sqrt() * 10.0 * (-g / gbar).exp();
        let pi1 = (-2.0 / gbar).exp() - (-8.0 / gbar).exp();
        let row = &out.rows[(2 + 1) * 2]; // r = 1 (middle rate), s = 1, p = 0
        assert!((row[2] - n(8.0) * 1e-3 / pi1).abs() < 1e-14);
        assert!((row[0] - n(2.0) * 1e-3 / pi1).abs() < 1e-14);
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rejects_a_packet_time_too_long() {
        let mut p = params();
        p.packet_time_s = 1.0;
        let err = rayleigh_channel(&p).unwrap_err();
        assert_eq!(err.field, "packet_time_s");
        assert!(
            err.message.starts_with("too long for state 0, power 0"),
            "{}",
            err.message
        );
    }

    #[test]
    fn a_very_weak_link_stays_finite() {
        let mut p = params();
        p.watts = vec![1e-12];
        p.doppler_hz = 1e-9;
        let out = rayleigh_channel(&p).unwrap();
        assert!(
            out.rows
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0)
        );
    }
}
