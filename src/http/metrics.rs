//! `GET /metrics`: Prometheus text exposition of requests, solves, computation slots and jobs.

use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use prometheus::{
    Encoder, HistogramOpts, HistogramVec, IntCounterVec, IntGauge, IntGaugeVec, Opts, Registry,
    TextEncoder,
};

use super::AppState;

/// The service's metrics.
pub struct Metrics {
    registry: Registry,
    requests: IntCounterVec,
    latency: HistogramVec,
    solves: HistogramVec,
    slots_in_use: IntGauge,
    jobs: IntGaugeVec,
    tasks_queued: IntGauge,
    task_attempts: IntGauge,
    store_up: IntGauge,
}

impl std::fmt::Debug for Metrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Metrics").finish_non_exhaustive()
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

/// Latency buckets, seconds: 100 µs to a minute.
const BUCKETS: [f64; 14] = [
    1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 0.1, 0.25, 1.0, 5.0, 15.0, 60.0,
];

impl Metrics {
    /// Every metric, registered and at zero.
    pub fn new() -> Self {
        let registry = Registry::new();
        let requests = IntCounterVec::new(
            Opts::new(
                "sdmc_http_requests_total",
                "HTTP requests answered, by route and status",
            ),
            &["route", "method", "status"],
        )
        .expect("valid metric");
        let latency = HistogramVec::new(
            HistogramOpts::new(
                "sdmc_http_request_duration_seconds",
                "Time to answer an HTTP request, by route",
            )
            .buckets(BUCKETS.to_vec()),
            &["route"],
        )
        .expect("valid metric");
        let solves = HistogramVec::new(
            HistogramOpts::new(
                "sdmc_solve_duration_seconds",
                "Co-design solve time, by method and status",
            )
            .buckets(BUCKETS.to_vec()),
            &["method", "status"],
        )
        .expect("valid metric");
        let slots_in_use = IntGauge::new(
            "sdmc_computation_slots_in_use",
            "Computation slots of the synchronous routes in use",
        )
        .expect("valid metric");
        let jobs = IntGaugeVec::new(
            Opts::new("sdmc_jobs", "Jobs in the store, by state"),
            &["state"],
        )
        .expect("valid metric");
        let tasks_queued = IntGauge::new(
            "sdmc_job_tasks_queued",
            "Job tasks waiting to be claimed (the queue depth)",
        )
        .expect("valid metric");
        let task_attempts = IntGauge::new(
            "sdmc_job_task_attempts",
            "Claims of the stored tasks so far (a task claimed again after its replica died counts twice)",
        )
        .expect("valid metric");
        let store_up = IntGauge::new("sdmc_job_store_up", "1 when the job store answers")
            .expect("valid metric");
        for m in [
            Box::new(requests.clone()) as Box<dyn prometheus::core::Collector>,
            Box::new(latency.clone()),
            Box::new(solves.clone()),
            Box::new(slots_in_use.clone()),
            Box::new(jobs.clone()),
            Box::new(tasks_queued.clone()),
            Box::new(task_attempts.clone()),
            Box::new(store_up.clone()),
        ] {
            registry.register(m).expect("each metric registered once");
        }
        Self {
            registry,
            requests,
            latency,
            solves,
            slots_in_use,
            jobs,
            tasks_queued,
            task_attempts,
            store_up,
        }
    }

    /// Counts a co-design solve.
    pub fn observe_solve(&self, method: &str, status: &str, elapsed: Duration) {
        self.solves
            .with_label_values(&[method, status])
            .observe(elapsed.as_secs_f64());
    }

    /// The text exposition, with the gauges read now.
    pub async fn render(&self, state: &AppState) -> String {
        let slots = state.slots.busy();
        self.slots_in_use.set(slots as i64);
        let counts = match state.jobs.worker() {
            Ok(w) => w.store().counts().await.ok(),
            Err(_) => None,
        };
        self.store_up.set(i64::from(counts.is_some()));
        if let Some((by_state, queued, attempts)) = counts {
            for s in ["queued", "running", "succeeded", "failed", "cancelled"] {
                let n = by_state.iter().find(|(k, _)| k == s).map_or(0, |(_, n)| *n);
                self.jobs.with_label_values(&[s]).set(n);
            }
            self.tasks_queued.set(queued);
            self.task_attempts.set(attempts);
        }
        let mut out = Vec::new();
        TextEncoder::new()
            .encode(&self.registry.gather(), &mut out)
            .expect("text encoding cannot fail");
        String::from_utf8(out).expect("the exposition is UTF-8")
    }
}

/// Counts and times each request by its route's template.
pub async fn track(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = req.method().as_str().to_string();
    let started = Instant::now();
    let response = next.run(req).await;
    let m = &state.metrics;
    m.requests
        .with_label_values(&[route.as_str(), method.as_str(), response.status().as_str()])
        .inc();
    m.latency
        .with_label_values(&[route.as_str()])
        .observe(started.elapsed().as_secs_f64());
    response
}
