//! `POST /v1/channels/rayleigh`: an SD-MC channel derived from radio physics.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::tables::{table2, table4};
use crate::channel::{RayleighChannel, RayleighParams};
use crate::model::{Names, SizeLimits, ValidationError};

/// A rate and the lower SNR threshold of its interval.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SnrRateDto {
    /// Rate name.
    pub name: String,
    /// Lower SNR threshold (linear, not dB); ascending, the first 0.
    pub snr_threshold: f64,
}

/// An environment state and its shadowing.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ShadowedStateDto {
    /// State name.
    pub name: String,
    /// Shadowing factor `phi(s)` in (0, 1]: 1 is line of sight.
    pub shadowing: f64,
}

/// A power level in watts.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WattsPowerDto {
    /// Power name.
    pub name: String,
    /// Transmission power in watts, `> 0`.
    pub watts: f64,
}

/// Radio physics of the link: Rayleigh fading over SNR thresholds, shadowing per environment
/// state, transmit powers in watts, noise, bandwidth, Doppler spread and packet time.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(examples(crate::api::examples::rayleigh))]
pub struct RayleighRequest {
    /// Rates with their SNR thresholds.
    #[schema(min_items = 1)]
    pub rates: Vec<SnrRateDto>,
    /// Environment states with their shadowing.
    #[schema(min_items = 1)]
    pub states: Vec<ShadowedStateDto>,
    /// Power levels.
    #[schema(min_items = 1)]
    pub powers: Vec<WattsPowerDto>,
    /// Noise power spectral density `N0` in W/Hz.
    pub noise_psd_w_per_hz: f64,
    /// Received signal bandwidth `B` in Hz.
    pub bandwidth_hz: f64,
    /// Maximum Doppler frequency `f_D` in Hz.
    pub doppler_hz: f64,
    /// One packet's duration `T_p` in seconds.
    pub packet_time_s: f64,
}

/// The derived channel, pasteable as the `channel` of the other endpoints.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct RayleighResponse {
    /// `channel[from][state][power][to]` = `P(to | from, state, power)`.
    pub channel: IndexMap<String, IndexMap<String, IndexMap<String, IndexMap<String, f64>>>>,
    /// `mean_snr[state][power]` = `p phi(s) / (N0 B)` (linear).
    pub mean_snr: IndexMap<String, IndexMap<String, f64>>,
}

/// Validated names and physics of a request.
pub struct RayleighInput {
    rates: Names,
    states: Names,
    powers: Names,
    /// The physics, by index.
    pub params: RayleighParams,
}

impl RayleighRequest {
    /// Checks names and sizes; the physics is checked by the channel model.
    pub fn to_input(&self, limits: &SizeLimits) -> Result<RayleighInput, ValidationError> {
        limits.check(self.rates.len(), self.states.len(), 1, self.powers.len())?;
        Ok(RayleighInput {
            rates: Names::parse("rates", self.rates.iter().map(|r| r.name.clone()).collect())?,
            states: Names::parse(
                "states",
                self.states.iter().map(|s| s.name.clone()).collect(),
            )?,
            powers: Names::parse(
                "powers",
                self.powers.iter().map(|p| p.name.clone()).collect(),
            )?,
            params: RayleighParams {
                snr_thresholds: self.rates.iter().map(|r| r.snr_threshold).collect(),
                shadowing: self.states.iter().map(|s| s.shadowing).collect(),
                watts: self.powers.iter().map(|p| p.watts).collect(),
                noise_psd_w_per_hz: self.noise_psd_w_per_hz,
                bandwidth_hz: self.bandwidth_hz,
                doppler_hz: self.doppler_hz,
                packet_time_s: self.packet_time_s,
            },
        })
    }
}

impl RayleighInput {
    /// The response for the derived channel.
    pub fn response(&self, out: &RayleighChannel) -> RayleighResponse {
        let rows: Vec<f64> = out.rows.iter().flatten().copied().collect();
        let channel = table4(&self.rates, &self.states, &self.powers, &self.rates, &rows);
        let mean_snr = table2(&self.states, &self.powers, &out.mean_snr);
        RayleighResponse { channel, mean_snr }
    }
}
