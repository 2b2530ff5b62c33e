//! Prometheus metrics: per-route request counts and latency, and per-task
//! items scored and mean reward.
//!
//! One recorder per process (the `metrics` facade is global), installed on
//! first use so that tests can build many routers in one process.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

use axum::extract::Request;
use axum::middleware::Next;
use axum::response::Response;
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};

/// Requests by route and status code.
pub const REQUESTS_TOTAL: &str = "pigeon_http_requests_total";
/// Request latency by route (a Prometheus histogram).
pub const REQUEST_SECONDS: &str = "pigeon_http_request_duration_seconds";
/// Items scored, by task.
pub const ITEMS_SCORED: &str = "pigeon_items_scored_total";
/// Sum of `overall` over the items scored, by task.
pub const REWARD_SUM: &str = "pigeon_reward_overall_sum";
/// Mean `overall` since start, by task.
pub const REWARD_MEAN: &str = "pigeon_reward_overall_mean";

const LATENCY_BUCKETS: &[f64] = &[
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];

/// How often the recorder's histogram samples are folded into its buckets.
const UPKEEP_EVERY: std::time::Duration = std::time::Duration::from_secs(5);

/// The process-wide Prometheus handle (installs the recorder the first time).
///
/// The recorder keeps every histogram sample until an upkeep folds it into
/// the buckets; a server nobody scrapes grew by about 17 bytes a request
/// (a 10-minute soak: 32 -> 126 MiB), so a thread runs the upkeep every
/// [`UPKEEP_EVERY`].
pub fn prometheus() -> Result<PrometheusHandle, String> {
    static HANDLE: OnceLock<Result<PrometheusHandle, String>> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let handle = PrometheusBuilder::new()
                .set_buckets_for_metric(Matcher::Full(REQUEST_SECONDS.to_string()), LATENCY_BUCKETS)
                .map_err(|e| e.to_string())?
                .install_recorder()
                .map_err(|e| format!("could not install the Prometheus recorder: {e}"))?;
            let upkeep = handle.clone();
            std::thread::Builder::new()
                .name("metrics-upkeep".into())
                .spawn(move || {
                    loop {
                        std::thread::sleep(UPKEEP_EVERY);
                        upkeep.run_upkeep();
                    }
                })
                .map_err(|e| format!("could not start the metrics upkeep thread: {e}"))?;
            Ok(handle)
        })
        .clone()
}

/// Known routes, so that the `route` label has bounded cardinality.
const ROUTES: &[&str] = &[
    "/v1/rewards",
    "/v1/reward",
    "/get_reward",
    "/healthz",
    "/metrics",
    "/openapi.json",
];

fn route_label(path: &str) -> &'static str {
    ROUTES.iter().find(|r| **r == path).copied().unwrap_or("other")
}

/// Middleware counting every request (including limit rejections) by route
/// and status, and recording its latency.
pub async fn track(req: Request, next: Next) -> Response {
    let route = route_label(req.uri().path());
    let started = Instant::now();
    let response = next.run(req).await;
    let status = response.status().as_u16().to_string();
    metrics::counter!(REQUESTS_TOTAL, "route" => route, "status" => status).increment(1);
    metrics::histogram!(REQUEST_SECONDS, "route" => route).record(started.elapsed().as_secs_f64());
    response
}

/// Running totals per task behind the mean-reward gauge.
#[derive(Debug, Default)]
pub struct TaskTotals {
    by_task: Mutex<HashMap<String, (u64, f64)>>,
}

impl TaskTotals {
    /// Add one request's per-task (count, sum of overall) to the metrics.
    pub fn record(&self, batch: &HashMap<&'static str, (u64, f64)>) {
        let Ok(mut totals) = self.by_task.lock() else {
            return;
        };
        for (task, (n, sum)) in batch {
            let task_label = task.to_string();
            metrics::counter!(ITEMS_SCORED, "task" => task_label.clone()).increment(*n);
            metrics::gauge!(REWARD_SUM, "task" => task_label.clone()).increment(*sum);
            let entry = totals.entry(task_label.clone()).or_insert((0, 0.0));
            entry.0 += n;
            entry.1 += sum;
            let mean = if entry.0 == 0 { 0.0 } else { entry.1 / entry.0 as f64 };
            metrics::gauge!(REWARD_MEAN, "task" => task_label).set(mean);
        }
    }
}
