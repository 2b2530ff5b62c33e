//! A closed-loop HTTP load generator for the reward server: many persistent
//! connections, each sending requests back to back for a bounded time and
//! count. Used by `pigeon bench reward --load` and the load test.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use axum::body::Bytes;

/// One prepared request: path and JSON body.
#[derive(Debug, Clone)]
pub struct Shot {
    pub path: &'static str,
    pub body: Bytes,
}

/// What a load run saw.
#[derive(Debug, Clone, Default)]
pub struct LoadReport {
    pub connections: usize,
    pub elapsed: Duration,
    pub ok: u64,
    /// Non-2xx answers and transport errors, by status code (0 = transport error).
    pub failed: BTreeMap<u16, u64>,
    /// First failure message seen, for the test's assertion message.
    pub first_failure: Option<String>,
}

impl LoadReport {
    /// Total failed requests.
    pub fn failures(&self) -> u64 {
        self.failed.values().sum()
    }
}

/// Hold `connections` connections to `base_url` (e.g. `http://127.0.0.1:8000`)
/// for `duration` or until `max_requests` were sent, each connection cycling
/// through `shots`, each request with `token` as its bearer token if given.
pub async fn hold(
    base_url: &str,
    shots: Arc<Vec<Shot>>,
    connections: usize,
    duration: Duration,
    max_requests: u64,
    token: Option<String>,
) -> anyhow::Result<LoadReport> {
    anyhow::ensure!(!shots.is_empty(), "no requests to send");
    let sent = Arc::new(AtomicU64::new(0));
    let started = Instant::now();
    let deadline = started + duration;
    let mut tasks = Vec::with_capacity(connections);
    for c in 0..connections {
        // One client per task with a single pooled connection: `connections`
        // really are distinct TCP connections, kept alive.
        let client = reqwest::Client::builder()
            .pool_max_idle_per_host(1)
            .timeout(Duration::from_secs(60))
            .build()?;
        let shots = shots.clone();
        let sent = sent.clone();
        let token = token.clone();
        let base = base_url.trim_end_matches('/').to_string();
        tasks.push(tokio::spawn(async move {
            let mut ok = 0u64;
            let mut failed: BTreeMap<u16, u64> = BTreeMap::new();
            let mut first_failure = None;
            let mut i = c;
            while Instant::now() < deadline && sent.fetch_add(1, Ordering::Relaxed) < max_requests {
                let shot = &shots[i % shots.len()];
                i += connections;
                let mut request = client
                    .post(format!("{base}{}", shot.path))
                    .header("content-type", "application/json")
                    .body(shot.body.clone());
                if let Some(token) = &token {
                    request = request.bearer_auth(token);
                }
                let result = request.send().await;
                match result {
                    Ok(resp) if resp.status().is_success() => match resp.bytes().await {
                        Ok(_) => ok += 1,
                        Err(e) => {
                            *failed.entry(0).or_default() += 1;
                            first_failure.get_or_insert(format!("{}: reading body: {e}", shot.path));
                        }
                    },
                    Ok(resp) => {
                        let status = resp.status().as_u16();
                        *failed.entry(status).or_default() += 1;
                        let text = resp.text().await.unwrap_or_default();
                        first_failure.get_or_insert(format!("{}: {status} {text}", shot.path));
                    }
                    Err(e) => {
                        *failed.entry(0).or_default() += 1;
                        first_failure.get_or_insert(format!("{}: {e}", shot.path));
                    }
                }
            }
            (ok, failed, first_failure)
        }));
    }
    let mut report = LoadReport {
        connections,
        ..Default::default()
    };
    for task in tasks {
        let (ok, failed, first) = task.await?;
        report.ok += ok;
        for (status, n) in failed {
            *report.failed.entry(status).or_default() += n;
        }
        if report.first_failure.is_none() {
            report.first_failure = first;
        }
    }
    report.elapsed = started.elapsed();
    Ok(report)
}
