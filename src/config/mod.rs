//! Service settings: one typed struct, loaded once from the environment (`SDMC_*`) and flags.

use std::net::SocketAddr;

use crate::model::SizeLimits;

mod tokens;

pub use tokens::Tokens;

/// A setting the service cannot run with: the variable at fault and what is wrong, in words
/// that name it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct SettingsError {
    /// The environment variable (`SDMC_MAX_CONCURRENT`; `SDMC_MAX_*` for the size limits).
    pub variable: String,
    /// What is wrong.
    pub message: String,
}

impl SettingsError {
    /// An error of `variable`.
    pub fn new(variable: &str, message: impl Into<String>) -> Self {
        Self {
            variable: variable.to_string(),
            message: message.into(),
        }
    }
}

/// Everything the service can be configured with. Each field documents its default and the
/// environment variable that sets it.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Address to listen on. Default `127.0.0.1:8080`; `SDMC_ADDR` or `serve --addr`.
    pub addr: SocketAddr,
    /// Largest accepted request body, in bytes. Default 16 MiB (a 40 x 40 floor is 1.4 MB of JSON); `SDMC_BODY_LIMIT_BYTES`.
    pub body_limit_bytes: usize,
    /// Largest link log streamed to `/v1/channels/estimate` as CSV, bytes: it is read line by
    /// line, never held whole. Default 1 GiB; `SDMC_LOG_LIMIT_BYTES`.
    pub log_limit_bytes: usize,
    /// Computations run at once, each on a thread of its own; more wait `queue_wait_ms`, then
    /// are answered 503. Default: the number of cores; `SDMC_MAX_CONCURRENT`.
    pub max_concurrent: usize,
    /// Origins allowed by CORS, exact matches such as `https://dashboard.plant.example`. Default
    /// none; `SDMC_CORS_ORIGINS`, comma separated.
    pub cors_origins: Vec<String>,
    /// Instance size caps. `SDMC_MAX_RATES` (16), `SDMC_MAX_STATES` (2000), `SDMC_MAX_ACTIONS` (16),
    /// `SDMC_MAX_POWERS` (16), `SDMC_MAX_OCCUPATION` (100,000).
    pub limits: SizeLimits,
    /// Largest `options.time_limit_ms` a co-design request may ask for. Default 60000;
    /// `SDMC_MAX_TIME_LIMIT_MS`.
    pub max_time_limit_ms: u64,
    /// Largest `runs x steps` one simulation (or one probe of the MATI search) may ask for.
    /// Default 50,000,000; `SDMC_MAX_SIM_STEPS`.
    pub max_sim_steps: u64,
    /// What `max_time_limit_ms` is for a job: a job exists for long work. Default 100 times
    /// `SDMC_MAX_TIME_LIMIT_MS` (6,000,000: 100 minutes); `SDMC_MAX_JOB_TIME_LIMIT_MS`.
    pub max_job_time_limit_ms: u64,
    /// What `max_sim_steps` is for a job. Default 100 times `SDMC_MAX_SIM_STEPS`
    /// (5,000,000,000); `SDMC_MAX_JOB_SIM_STEPS`.
    pub max_job_sim_steps: u64,
    /// True in the settings of a job's work ([`Settings::for_jobs`]): `max_time_limit_ms` and
    /// `max_sim_steps` are then the job caps, and errors name those.
    pub job_caps: bool,
    /// Most runs of one simulation, whatever their length. Default 1,000,000; `SDMC_MAX_RUNS`.
    pub max_sim_runs: usize,
    /// How long a request waits for a computation slot before its 503. Default 2000 ms;
    /// `SDMC_QUEUE_WAIT_MS` (0: answer 503 at once).
    pub queue_wait_ms: u64,
    /// Most computations one client runs at once (a token's name when tokens are configured,
    /// else the peer's IP address); past it the client's request waits up to
    /// `SDMC_QUEUE_WAIT_MS` like any other, then gets a 503. Default 0: no cap, so that one
    /// client may use every slot; `SDMC_MAX_SOLVES_PER_CLIENT` (set it below
    /// `SDMC_MAX_CONCURRENT` to keep a slot for others).
    pub max_solves_per_client: usize,
    /// Most open connections; past it the service stops accepting until one closes. Default
    /// 1024, below common descriptor limits; `SDMC_MAX_CONNECTIONS`.
    pub max_connections: usize,
    /// Time a client has to send a request's headers, which also closes a keep-alive connection
    /// left idle that long. Default 10000 ms; `SDMC_HEADER_TIMEOUT_MS`.
    pub header_timeout_ms: u64,
    /// Time a client has to send a request's body. Default 30000 ms; `SDMC_BODY_TIMEOUT_MS`.
    pub body_timeout_ms: u64,
    /// Time a response may wait on a client that reads none of it before the connection is
    /// closed. Default 30000 ms; `SDMC_WRITE_TIMEOUT_MS`.
    pub write_timeout_ms: u64,
    /// After SIGTERM: how long the service goes on accepting and serving, with `/readyz`
    /// answering 503 draining, before it stops accepting (time for a load balancer to notice).
    /// Default 0; `SDMC_DRAIN_MS`.
    pub drain_ms: u64,
    /// After SIGTERM (and the drain): the most time given to requests in flight before the
    /// process exits. Default 10000 ms; `SDMC_SHUTDOWN_GRACE_MS`.
    pub shutdown_grace_ms: u64,
    /// Bearer tokens: when any is configured, every route but health, readiness and the docs
    /// needs one. `SDMC_API_TOKENS_FILE` (`name:token` lines, kept as hashes) or
    /// `SDMC_API_TOKENS` (`name:token[,name:token...]`). Default none.
    pub api_tokens: Tokens,
    /// Requests per second allowed to each token (0: unlimited). Default 0;
    /// `SDMC_RATE_LIMIT_PER_S`.
    pub rate_limit_per_s: u32,
    /// Burst allowed above the rate. Default the rate; `SDMC_RATE_BURST`.
    pub rate_burst: u32,
    /// Log lines as JSON instead of text. Default false; `SDMC_LOG_JSON=1`. The level comes from
    /// `RUST_LOG` (default `info`).
    pub log_json: bool,
    /// The job store: `sqlite://PATH` (the file is created when missing) or `postgres://...`
    /// for a fleet of replicas. Default `sqlite://` + `SDMC_DATA_DIR/jobs.db`;
    /// `SDMC_DATABASE_URL`.
    pub database_url: Option<String>,
    /// Connections this replica opens to the job store at most (on SQLite for reads, with one
    /// more for every change: the database's single writer). Default 0: 4 for SQLite, 8 for
    /// PostgreSQL; `SDMC_DATABASE_POOL`.
    pub database_pool: usize,
    /// Folder of the default SQLite job store, created when missing. Default `data`;
    /// `SDMC_DATA_DIR`.
    pub data_dir: String,
    /// How long an ended job's result is kept, seconds. Default 86400; `SDMC_JOB_TTL`.
    pub job_ttl_s: u64,
    /// Most jobs waiting or running at once; past it a submission gets a 503. Default 1000;
    /// `SDMC_MAX_OPEN_JOBS`.
    pub max_open_jobs: usize,
    /// Job tasks this replica runs at once, beside the synchronous routes' slots. Default 1;
    /// `SDMC_JOB_WORKERS`.
    pub job_workers: usize,
    /// How long a task's lease lasts unrenewed: a task whose replica died is taken up by another
    /// this long after. Default 5000 ms; `SDMC_JOB_LEASE_MS`.
    pub job_lease_ms: u64,
    /// Claims of one task before it fails (a task whose replica keeps dying). Default 3;
    /// `SDMC_JOB_MAX_ATTEMPTS`.
    pub job_max_attempts: u32,
    /// The name this replica holds leases under. Default the host name and process id;
    /// `SDMC_REPLICA_ID`.
    pub replica_id: String,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            body_limit_bytes: 16 << 20,
            log_limit_bytes: 1 << 30,
            max_concurrent: std::thread::available_parallelism().map_or(2, |n| n.get()),
            cors_origins: Vec::new(),
            limits: SizeLimits::default(),
            max_time_limit_ms: 60_000,
            max_sim_steps: 50_000_000,
            max_job_time_limit_ms: 6_000_000,
            max_job_sim_steps: 5_000_000_000,
            job_caps: false,
            max_sim_runs: 1_000_000,
            queue_wait_ms: 2_000,
            max_solves_per_client: 0,
            max_connections: 1024,
            header_timeout_ms: 10_000,
            body_timeout_ms: 30_000,
            write_timeout_ms: 30_000,
            drain_ms: 0,
            shutdown_grace_ms: 10_000,
            api_tokens: Tokens::default(),
            rate_limit_per_s: 0,
            rate_burst: 0,
            log_json: false,
            database_url: None,
            data_dir: "data".into(),
            job_ttl_s: 86_400,
            max_open_jobs: 1000,
            database_pool: 0,
            job_workers: 1,
            job_lease_ms: 5_000,
            job_max_attempts: 3,
            replica_id: default_replica_id(),
        }
    }
}

impl Settings {
    /// Defaults overridden by the `SDMC_*` variables that `var` returns.
    pub fn from_env_with(var: impl Fn(&str) -> Option<String>) -> Result<Self, SettingsError> {
        let mut s = Self::default();
        let number = |name: &str, default: usize| -> Result<usize, SettingsError> {
            match var(name) {
                None => Ok(default),
                Some(v) => v.trim().parse().map_err(|_| {
                    SettingsError::new(
                        name,
                        format!("{name} must be a non-negative integer, got {v:?}"),
                    )
                }),
            }
        };
        if let Some(addr) = var("SDMC_ADDR") {
            s.addr = parse_addr(&addr).map_err(|e| SettingsError::new("SDMC_ADDR", e))?;
        }
        s.body_limit_bytes = number("SDMC_BODY_LIMIT_BYTES", s.body_limit_bytes)?;
        s.log_limit_bytes = number("SDMC_LOG_LIMIT_BYTES", s.log_limit_bytes)?;
        s.max_concurrent = number("SDMC_MAX_CONCURRENT", s.max_concurrent)?;
        s.limits = SizeLimits {
            max_rates: number("SDMC_MAX_RATES", s.limits.max_rates)?,
            max_states: number("SDMC_MAX_STATES", s.limits.max_states)?,
            max_actions: number("SDMC_MAX_ACTIONS", s.limits.max_actions)?,
            max_powers: number("SDMC_MAX_POWERS", s.limits.max_powers)?,
            max_occupation: number("SDMC_MAX_OCCUPATION", s.limits.max_occupation)?,
        };
        s.max_time_limit_ms =
            number("SDMC_MAX_TIME_LIMIT_MS", s.max_time_limit_ms as usize)? as u64;
        s.max_sim_steps = number("SDMC_MAX_SIM_STEPS", s.max_sim_steps as usize)? as u64;
        s.max_job_time_limit_ms = number(
            "SDMC_MAX_JOB_TIME_LIMIT_MS",
            s.max_time_limit_ms.saturating_mul(100) as usize,
        )? as u64;
        s.max_job_sim_steps = number(
            "SDMC_MAX_JOB_SIM_STEPS",
            s.max_sim_steps.saturating_mul(100) as usize,
        )? as u64;
        s.max_sim_runs = number("SDMC_MAX_RUNS", s.max_sim_runs)?;
        s.max_connections = number("SDMC_MAX_CONNECTIONS", s.max_connections)?;
        s.queue_wait_ms = number("SDMC_QUEUE_WAIT_MS", s.queue_wait_ms as usize)? as u64;
        s.max_solves_per_client = number("SDMC_MAX_SOLVES_PER_CLIENT", s.max_solves_per_client)?;
        s.header_timeout_ms =
            number("SDMC_HEADER_TIMEOUT_MS", s.header_timeout_ms as usize)? as u64;
        s.body_timeout_ms = number("SDMC_BODY_TIMEOUT_MS", s.body_timeout_ms as usize)? as u64;
        s.write_timeout_ms = number("SDMC_WRITE_TIMEOUT_MS", s.write_timeout_ms as usize)? as u64;
        s.drain_ms = number("SDMC_DRAIN_MS", s.drain_ms as usize)? as u64;
        s.shutdown_grace_ms =
            number("SDMC_SHUTDOWN_GRACE_MS", s.shutdown_grace_ms as usize)? as u64;
        s.api_tokens = match (var("SDMC_API_TOKENS_FILE"), var("SDMC_API_TOKENS")) {
            (Some(_), Some(_)) => {
                return Err(SettingsError::new(
                    "SDMC_API_TOKENS",
                    "give SDMC_API_TOKENS_FILE or SDMC_API_TOKENS, not both",
                ));
            }
            (Some(path), None) => {
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    SettingsError::new(
                        "SDMC_API_TOKENS_FILE",
                        format!("SDMC_API_TOKENS_FILE {path}: {e}"),
                    )
                })?;
                Tokens::parse(&text, "SDMC_API_TOKENS_FILE")
                    .map_err(|e| SettingsError::new("SDMC_API_TOKENS_FILE", e))?
            }
            (None, Some(value)) => Tokens::parse(&value, "SDMC_API_TOKENS")
                .map_err(|e| SettingsError::new("SDMC_API_TOKENS", e))?,
            (None, None) => Tokens::default(),
        };
        s.rate_limit_per_s = u32::try_from(number("SDMC_RATE_LIMIT_PER_S", 0)?).map_err(|_| {
            SettingsError::new(
                "SDMC_RATE_LIMIT_PER_S",
                "SDMC_RATE_LIMIT_PER_S is too large",
            )
        })?;
        s.rate_burst = u32::try_from(number("SDMC_RATE_BURST", s.rate_limit_per_s as usize)?)
            .map_err(|_| SettingsError::new("SDMC_RATE_BURST", "SDMC_RATE_BURST is too large"))?;
        if let Some(origins) = var("SDMC_CORS_ORIGINS") {
            s.cors_origins = origins
                .split(',')
                .map(str::trim)
                .filter(|o| !o.is_empty())
                .map(String::from)
                .collect();
        }
        s.log_json = matches!(var("SDMC_LOG_JSON").as_deref(), Some("1" | "true"));
        s.database_url = var("SDMC_DATABASE_URL").filter(|v| !v.trim().is_empty());
        if let Some(dir) = var("SDMC_DATA_DIR") {
            s.data_dir = dir;
        }
        s.job_ttl_s = number("SDMC_JOB_TTL", s.job_ttl_s as usize)? as u64;
        s.max_open_jobs = number("SDMC_MAX_OPEN_JOBS", s.max_open_jobs)?;
        s.database_pool = number("SDMC_DATABASE_POOL", s.database_pool)?;
        s.job_workers = number("SDMC_JOB_WORKERS", s.job_workers)?;
        s.job_lease_ms = number("SDMC_JOB_LEASE_MS", s.job_lease_ms as usize)? as u64;
        s.job_max_attempts = u32::try_from(number(
            "SDMC_JOB_MAX_ATTEMPTS",
            s.job_max_attempts as usize,
        )?)
        .map_err(|_| {
            SettingsError::new(
                "SDMC_JOB_MAX_ATTEMPTS",
                "SDMC_JOB_MAX_ATTEMPTS is too large",
            )
        })?;
        if let Some(id) = var("SDMC_REPLICA_ID") {
            s.replica_id = id;
        }
        s.validate()?;
        Ok(s)
    }

    /// The settings a job's work runs under: the job caps in place of the synchronous ones.
    /// A job is checked against them when it is submitted, so that its 202 is a promise.
    pub fn for_jobs(&self) -> Settings {
        Settings {
            max_time_limit_ms: self.max_job_time_limit_ms,
            max_sim_steps: self.max_job_sim_steps,
            job_caps: true,
            ..self.clone()
        }
    }

    /// The setting that caps `options.time_limit_ms` here, for error messages.
    pub fn time_limit_setting(&self) -> &'static str {
        if self.job_caps {
            "SDMC_MAX_JOB_TIME_LIMIT_MS"
        } else {
            "SDMC_MAX_TIME_LIMIT_MS"
        }
    }

    /// The caps on one simulation.
    pub fn sim_limits(&self) -> crate::sim::SimLimits {
        crate::sim::SimLimits {
            max_steps: self.max_sim_steps,
            max_runs: self.max_sim_runs,
            steps_setting: if self.job_caps {
                "SDMC_MAX_JOB_SIM_STEPS"
            } else {
                "SDMC_MAX_SIM_STEPS"
            },
        }
    }

    /// Defaults overridden by the process environment.
    pub fn from_env() -> Result<Self, SettingsError> {
        Self::from_env_with(|name| std::env::var(name).ok())
    }

    /// Checks the settings for values the service cannot run with.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if self.body_limit_bytes == 0 {
            return Err(SettingsError::new(
                "SDMC_BODY_LIMIT_BYTES",
                "SDMC_BODY_LIMIT_BYTES must be at least 1",
            ));
        }
        if self.max_sim_steps == 0 {
            return Err(SettingsError::new(
                "SDMC_MAX_SIM_STEPS",
                "SDMC_MAX_SIM_STEPS must be at least 1",
            ));
        }
        if self.max_sim_runs == 0 {
            return Err(SettingsError::new(
                "SDMC_MAX_RUNS",
                "SDMC_MAX_RUNS must be at least 1",
            ));
        }
        for (value, name) in [
            (self.max_connections as u64, "SDMC_MAX_CONNECTIONS"),
            (self.header_timeout_ms, "SDMC_HEADER_TIMEOUT_MS"),
            (self.body_timeout_ms, "SDMC_BODY_TIMEOUT_MS"),
            (self.write_timeout_ms, "SDMC_WRITE_TIMEOUT_MS"),
        ] {
            if value == 0 {
                return Err(SettingsError::new(
                    name,
                    format!("{name} must be at least 1"),
                ));
            }
        }
        if self.max_time_limit_ms == 0 {
            return Err(SettingsError::new(
                "SDMC_MAX_TIME_LIMIT_MS",
                "SDMC_MAX_TIME_LIMIT_MS must be at least 1",
            ));
        }
        if self.max_job_time_limit_ms < self.max_time_limit_ms {
            return Err(SettingsError::new(
                "SDMC_MAX_JOB_TIME_LIMIT_MS",
                "SDMC_MAX_JOB_TIME_LIMIT_MS must be at least SDMC_MAX_TIME_LIMIT_MS",
            ));
        }
        if self.max_job_sim_steps < self.max_sim_steps {
            return Err(SettingsError::new(
                "SDMC_MAX_JOB_SIM_STEPS",
                "SDMC_MAX_JOB_SIM_STEPS must be at least SDMC_MAX_SIM_STEPS",
            ));
        }
        if self.database_pool > 1000 {
            return Err(SettingsError::new(
                "SDMC_DATABASE_POOL",
                "SDMC_DATABASE_POOL must be at most 1000 connections",
            ));
        }
        if self.max_concurrent == 0 {
            return Err(SettingsError::new(
                "SDMC_MAX_CONCURRENT",
                "SDMC_MAX_CONCURRENT must be at least 1",
            ));
        }
        for (value, name) in [
            (self.job_workers as u64, "SDMC_JOB_WORKERS"),
            (self.job_lease_ms, "SDMC_JOB_LEASE_MS"),
            (u64::from(self.job_max_attempts), "SDMC_JOB_MAX_ATTEMPTS"),
            (self.job_ttl_s, "SDMC_JOB_TTL"),
        ] {
            if value == 0 {
                return Err(SettingsError::new(
                    name,
                    format!("{name} must be at least 1"),
                ));
            }
        }
        if self.job_lease_ms < 200 {
            return Err(SettingsError::new(
                "SDMC_JOB_LEASE_MS",
                "SDMC_JOB_LEASE_MS must be at least 200 (leases are renewed every 40 ms)",
            ));
        }
        for origin in &self.cors_origins {
            if !origin.bytes().all(|b| b.is_ascii_graphic()) || !origin.contains("://") {
                return Err(SettingsError::new(
                    "SDMC_CORS_ORIGINS",
                    format!(
                        "SDMC_CORS_ORIGINS: {origin:?} is not an origin like https://host:port"
                    ),
                ));
            }
        }
        self.limits
            .validate()
            .map_err(|e| SettingsError::new("SDMC_MAX_*", e))
    }
}

impl Settings {
    /// The job store's URL: `SDMC_DATABASE_URL`, else the SQLite file in `SDMC_DATA_DIR`
    /// (the folder is created here).
    pub fn job_store_url(&self) -> Result<String, SettingsError> {
        if let Some(url) = &self.database_url {
            return Ok(url.clone());
        }
        std::fs::create_dir_all(&self.data_dir).map_err(|e| {
            SettingsError::new(
                "SDMC_DATA_DIR",
                format!("SDMC_DATA_DIR {}: {e}", self.data_dir),
            )
        })?;
        Ok(format!(
            "sqlite://{}/jobs.db",
            self.data_dir.trim_end_matches('/')
        ))
    }
}

/// The host name and the process id.
fn default_replica_id() -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let host = if host.is_empty() {
        "replica".into()
    } else {
        host
    };
    format!("{host}-{}", std::process::id())
}

/// Parses `HOST:PORT`, e.g. `0.0.0.0:8080` or `[::1]:8080`.
pub fn parse_addr(addr: &str) -> Result<SocketAddr, String> {
    addr.trim()
        .parse()
        .map_err(|_| format!("{addr:?} is not an address like 127.0.0.1:8080"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn environment_overrides_defaults() {
        let s = Settings::from_env_with(|name| match name {
            "SDMC_ADDR" => Some("0.0.0.0:9000".into()),
            "SDMC_MAX_STATES" => Some("8".into()),
            "SDMC_CORS_ORIGINS" => Some("http://a.example, http://b.example:3000".into()),
            _ => None,
        })
        .unwrap();
        assert_eq!(s.addr.port(), 9000);
        assert_eq!(s.limits.max_states, 8);
        assert_eq!(
            s.cors_origins,
            ["http://a.example", "http://b.example:3000"]
        );
    }

    #[test]
    fn bad_values_are_named() {
        let err = Settings::from_env_with(|n| (n == "SDMC_MAX_CONCURRENT").then(|| "0".into()));
        assert_eq!(
            err.unwrap_err(),
            SettingsError::new(
                "SDMC_MAX_CONCURRENT",
                "SDMC_MAX_CONCURRENT must be at least 1"
            )
        );
        let err = Settings::from_env_with(|n| (n == "SDMC_MAX_RATES").then(|| "x".into()));
        let err = err.unwrap_err();
        assert_eq!(err.variable, "SDMC_MAX_RATES");
        assert!(err.to_string().starts_with("SDMC_MAX_RATES must be"));
        let err = Settings::from_env_with(|n| (n == "SDMC_DATABASE_POOL").then(|| "1001".into()));
        assert_eq!(
            err.unwrap_err(),
            SettingsError::new(
                "SDMC_DATABASE_POOL",
                "SDMC_DATABASE_POOL must be at most 1000 connections"
            )
        );
        let pooled = Settings::from_env_with(|n| (n == "SDMC_DATABASE_POOL").then(|| "3".into()));
        assert_eq!(pooled.unwrap().database_pool, 3);
    }
}
