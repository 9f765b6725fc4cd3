use super::environment::Environment;
use super::error::{ValidationError, cost as check_cost, positive};
use super::{Distribution, Names};

/// Largest number of bits per state dimension a packet may carry (the quantizer splits each
/// coordinate into `2^bits` cells).
pub const MAX_BITS: u32 = 30;

/// One channel data rate `r_i` (mathematics section 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Rate {
    /// Error-growth factor `lambda_i > 0` at a transmission with this rate (Assumption 1).
    pub lambda: f64,
    /// Bits per state dimension a packet carries at this rate (used by the simulator).
    pub bits: u32,
    /// Cost of a transmission at this rate, `>= 0`.
    pub cost: f64,
}

impl Rate {
    /// Checks a rate found at `field`.
    pub fn parse(field: &str, lambda: f64, bits: u32, cost: f64) -> Result<Self, ValidationError> {
        positive(&format!("{field}.lambda"), lambda)?;
        check_cost(&format!("{field}.cost"), cost)?;
        if bits > MAX_BITS {
            return Err(ValidationError::new(
                format!("{field}.bits"),
                format!("must be at most {MAX_BITS}, got {bits}"),
            ));
        }
        Ok(Self { lambda, bits, cost })
    }
}

/// One transmission power level of `Omega_p`.
#[derive(Debug, Clone, PartialEq)]
pub struct Power {
    /// Cost of transmitting at this power, `>= 0`.
    pub cost: f64,
}

impl Power {
    /// Checks a power level found at `field`.
    pub fn parse(field: &str, cost: f64) -> Result<Self, ValidationError> {
        check_cost(&format!("{field}.cost"), cost)?;
        Ok(Self { cost })
    }
}

/// The SD-MC channel `P(r' | r, s, p)` (Definition 1), one distribution over the next rate for
/// each current rate, environment state and power.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    n_rates: usize,
    n_states: usize,
    n_powers: usize,
    /// The rows, dense (there are at most a few dozen rates), one after the other.
    probs: Vec<f64>,
}

impl Channel {
    /// `rows[(r * n_states + s) * n_powers + p]` is `P(. | r, s, p)`, a distribution over the
    /// `n_rates` next rates.
    ///
    /// # Panics
    /// When the number or the length of the rows does not match the dimensions; callers build the
    /// rows from those dimensions.
    pub fn new(n_rates: usize, n_states: usize, n_powers: usize, rows: Vec<Distribution>) -> Self {
        assert_eq!(rows.len(), n_rates * n_states * n_powers, "channel rows");
        assert!(
            rows.iter().all(|d| d.len() == n_rates),
            "channel row length"
        );
        Self {
            n_rates,
            n_states,
            n_powers,
            probs: rows.iter().flat_map(Distribution::to_dense).collect(),
        }
    }

    /// `P(. | r, s, p)` over the next rate.
    pub fn next_rate(&self, r: usize, s: usize, p: usize) -> &[f64] {
        let row = (r * self.n_states + s) * self.n_powers + p;
        &self.probs[row * self.n_rates..(row + 1) * self.n_rates]
    }

    /// Number of rates.
    pub fn n_rates(&self) -> usize {
        self.n_rates
    }
}

/// A complete, validated co-design instance: rates, powers, environment MDP, channel and costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    rate_names: Names,
    rates: Vec<Rate>,
    power_names: Names,
    powers: Vec<Power>,
    environment: Environment,
    channel: Channel,
    /// `c(r, s, p)`, the full communication cost, indexed like the channel rows.
    comm_cost: Vec<f64>,
}

impl Spec {
    /// Assembles a spec. `extra_comm_cost[(r * S + s) * P + p]` is the optional per-(rate, state,
    /// power) term of `c(r, s, p) = rates[r].cost + powers[p].cost + comm_cost[r][s][p]`.
    ///
    /// # Panics
    /// When the parts disagree on their dimensions.
    pub fn new(
        rate_names: Names,
        rates: Vec<Rate>,
        power_names: Names,
        powers: Vec<Power>,
        environment: Environment,
        channel: Channel,
        extra_comm_cost: Vec<f64>,
    ) -> Self {
        let (m, s, p) = (rates.len(), environment.n_states(), powers.len());
        assert_eq!(rate_names.len(), m, "rate names");
        assert_eq!(power_names.len(), p, "power names");
        assert_eq!(channel.n_rates, m, "channel rates");
        assert_eq!(channel.n_states, s, "channel states");
        assert_eq!(channel.n_powers, p, "channel powers");
        assert_eq!(extra_comm_cost.len(), m * s * p, "communication costs");
        let comm_cost = extra_comm_cost
            .iter()
            .enumerate()
            .map(|(i, extra)| rates[i / (s * p)].cost + powers[i % p].cost + extra)
            .collect();
        Self {
            rate_names,
            rates,
            power_names,
            powers,
            environment,
            channel,
            comm_cost,
        }
    }

    /// The same instance over another channel of the same sizes (a posterior draw, say).
    ///
    /// # Panics
    /// When the channel's sizes differ.
    pub fn with_channel(&self, channel: Channel) -> Self {
        assert_eq!(
            (channel.n_rates, channel.n_states, channel.n_powers),
            (
                self.channel.n_rates,
                self.channel.n_states,
                self.channel.n_powers
            ),
            "channel sizes"
        );
        Self {
            channel,
            ..self.clone()
        }
    }

    /// `(rates, states, actions, powers)`: the sizes every occupation index is built from.
    pub fn dims(&self) -> (usize, usize, usize, usize) {
        (
            self.n_rates(),
            self.n_states(),
            self.n_actions(),
            self.n_powers(),
        )
    }

    /// The names of `(rates, states, actions, powers)`, in the order of [`Spec::dims`]: the keys
    /// of every name-keyed table.
    pub fn names(&self) -> (&Names, &Names, &Names, &Names) {
        (
            &self.rate_names,
            self.environment.states(),
            self.environment.actions(),
            &self.power_names,
        )
    }

    /// Number of rates `M`.
    pub fn n_rates(&self) -> usize {
        self.rates.len()
    }
    /// Number of environment states.
    pub fn n_states(&self) -> usize {
        self.environment.n_states()
    }
    /// Number of environment actions.
    pub fn n_actions(&self) -> usize {
        self.environment.n_actions()
    }
    /// Number of power levels.
    pub fn n_powers(&self) -> usize {
        self.powers.len()
    }
    /// The rates, in the order given.
    pub fn rates(&self) -> &[Rate] {
        &self.rates
    }
    /// The rates' names.
    pub fn rate_names(&self) -> &Names {
        &self.rate_names
    }
    /// The powers' names.
    pub fn power_names(&self) -> &Names {
        &self.power_names
    }
    /// The environment MDP.
    pub fn environment(&self) -> &Environment {
        &self.environment
    }
    /// The channel.
    pub fn channel(&self) -> &Channel {
        &self.channel
    }
    /// Error-growth factors `lambda_i`, by rate.
    pub fn lambdas(&self) -> Vec<f64> {
        self.rates.iter().map(|r| r.lambda).collect()
    }
    /// Communication cost `c(r, s, p)`.
    pub fn comm_cost(&self, r: usize, s: usize, p: usize) -> f64 {
        self.comm_cost[(r * self.n_states() + s) * self.n_powers() + p]
    }
    /// Control cost `c_m(s, a)`.
    pub fn control_cost(&self, s: usize, a: usize) -> f64 {
        self.environment.cost(s, a)
    }
}
