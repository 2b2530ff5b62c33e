//! Admission control for the scoring routes: a bounded number of requests are
//! scored at once, a bounded number more wait in a FIFO queue, and anything
//! beyond that is refused at once with 503 + `Retry-After`.
//!
//! Why queue rather than shed: verl and OpenRLHF fire one request per sample
//! with hundreds to thousands in flight at once; refusing them would turn a
//! short burst into retries and failed steps. The queue bound keeps memory
//! bounded when a trainer misbehaves.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use axum::extract::{Request, State};
use axum::http::StatusCode;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;

use super::error::{ApiError, ErrorCode};

/// Shared admission state, cloned into the middleware.
#[derive(Debug, Clone)]
pub struct Admission {
    permits: Arc<Semaphore>,
    waiting: Arc<AtomicUsize>,
    max_queued: usize,
    retry_after_secs: u64,
}

impl Admission {
    /// `max_in_flight` requests are processed at once, `max_queued` wait.
    pub fn new(max_in_flight: usize, max_queued: usize, retry_after_secs: u64) -> Self {
        // Register both gauges (at their current value) so /metrics shows them from the start.
        metrics::gauge!(IN_FLIGHT).increment(0.0);
        metrics::gauge!(QUEUED).increment(0.0);
        Self {
            permits: Arc::new(Semaphore::new(max_in_flight.max(1))),
            waiting: Arc::new(AtomicUsize::new(0)),
            max_queued,
            retry_after_secs,
        }
    }

    /// Requests currently waiting for a slot.
    pub fn queued(&self) -> usize {
        self.waiting.load(Ordering::Relaxed)
    }
}

/// Scoring requests being processed (a gauge).
pub const IN_FLIGHT: &str = "pigeon_requests_in_flight";
/// Scoring requests waiting for a slot (a gauge).
pub const QUEUED: &str = "pigeon_requests_queued";

/// Decrements the waiting count when a queued request gets its slot or its
/// client goes away.
struct WaitingGuard<'a>(&'a AtomicUsize);

impl Drop for WaitingGuard<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
        metrics::gauge!(QUEUED).decrement(1.0);
    }
}

/// Keeps the in-flight gauge right even if the handler's future is dropped.
struct InFlightGuard;

impl Drop for InFlightGuard {
    fn drop(&mut self) {
        metrics::gauge!(IN_FLIGHT).decrement(1.0);
    }
}

/// The middleware: run `next` once a slot is free, or answer 503.
pub async fn admit(State(adm): State<Admission>, req: Request, next: Next) -> Response {
    let permit = match adm.permits.clone().try_acquire_owned() {
        Ok(permit) => permit,
        Err(_) => {
            if adm.waiting.fetch_add(1, Ordering::Relaxed) >= adm.max_queued {
                adm.waiting.fetch_sub(1, Ordering::Relaxed);
                return ApiError::overloaded(adm.retry_after_secs).into_response();
            }
            metrics::gauge!(QUEUED).increment(1.0);
            let _waiting = WaitingGuard(&adm.waiting);
            match adm.permits.clone().acquire_owned().await {
                Ok(permit) => permit,
                Err(_) => {
                    return ApiError::new(
                        StatusCode::SERVICE_UNAVAILABLE,
                        ErrorCode::Overloaded,
                        "server is shutting down",
                    )
                    .into_response();
                }
            }
        }
    };
    metrics::gauge!(IN_FLIGHT).increment(1.0);
    let in_flight = InFlightGuard;
    let response = next.run(req).await;
    drop(in_flight);
    drop(permit);
    response
}
