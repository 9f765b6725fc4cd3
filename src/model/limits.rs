use super::ValidationError;

/// Caps on the size of an instance, so that no request can ask for unbounded work or memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SizeLimits {
    /// Most channel rates (default 16).
    pub max_rates: usize,
    /// Most environment states (default 2000).
    pub max_states: usize,
    /// Most environment actions (default 16).
    pub max_actions: usize,
    /// Most power levels (default 16).
    pub max_powers: usize,
    /// Most occupation variables `rates x states x actions x powers` (default 100,000: a 40 x 40 floor with 3 rates, 5 moves and 3 powers has 72,000).
    pub max_occupation: usize,
}

impl Default for SizeLimits {
    fn default() -> Self {
        Self {
            max_rates: 16,
            max_states: 2000,
            max_actions: 16,
            max_powers: 16,
            max_occupation: 100_000,
        }
    }
}

impl SizeLimits {
    /// Checks the dimensions of an instance before any of its tables are read.
    pub fn check(
        &self,
        rates: usize,
        states: usize,
        actions: usize,
        powers: usize,
    ) -> Result<(), ValidationError> {
        let caps = [
            ("rates", rates, self.max_rates),
            ("environment.states", states, self.max_states),
            ("environment.actions", actions, self.max_actions),
            ("powers", powers, self.max_powers),
        ];
        for (field, count, cap) in caps {
            if count > cap {
                return Err(ValidationError::new(
                    field,
                    format!("{count} entries exceed this service's limit of {cap}"),
                ));
            }
        }
        let occupation = rates * states * actions * powers;
        if occupation > self.max_occupation {
            return Err(ValidationError::new(
                "rates",
                format!(
                    "rates x states x actions x powers = {occupation} occupation variables exceed \
                     this service's limit of {}",
                    self.max_occupation
                ),
            ));
        }
        Ok(())
    }

    /// Checks the settings themselves: every cap at least 1.
    pub fn validate(&self) -> Result<(), String> {
        let caps = [
            self.max_rates,
            self.max_states,
            self.max_actions,
            self.max_powers,
            self.max_occupation,
        ];
        if caps.contains(&0) {
            return Err("every size limit must be at least 1".into());
        }
        Ok(())
    }
}
