//! Admission control for the scoring routes: a bounded number of requests are
//! scored at once, a bounded number more wait in a FIFO queue, and anything
//! beyond that is refused at once with 503 + `Retry-After`.
//!
//! Why queue rather than shed: verl and OpenRLHF fire one request per sample
//! with hundreds to thousands in flight at once; refusing them would turn a
//! short burst into retries and failed steps. The queue bound keeps memory
//! bounded when a trainer misbehaves.
//!
//! A request asks for its slot only once its body is in (`body.rs`): a
//! client that stops sending half-way holds its connection until the body
//! deadline, never a slot, so stalled uploaders cannot stall the trainers.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use axum::http::StatusCode;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::error::{ApiError, ErrorCode};

/// Shared admission state, used by the scoring routes' body extractor.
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

    /// `Retry-After` seconds of a 503.
    pub fn retry_after_secs(&self) -> u64 {
        self.retry_after_secs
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

/// A request's slot: held while it is parsed and scored, given back (and
/// the in-flight gauge lowered) when dropped, even if the handler's future is.
#[derive(Debug)]
pub struct Slot {
    _permit: OwnedSemaphorePermit,
}

impl Drop for Slot {
    fn drop(&mut self) {
        metrics::gauge!(IN_FLIGHT).decrement(1.0);
    }
}

impl Admission {
    /// Whether the queue is full now: a request may be refused before its
    /// body is read (it would be refused after).
    pub fn is_full(&self) -> bool {
        self.permits.available_permits() == 0 && self.waiting.load(Ordering::Relaxed) >= self.max_queued
    }

    /// A slot, at once or after waiting in the queue; 503 when the queue is full.
    pub async fn enter(&self) -> Result<Slot, ApiError> {
        let permit = match self.permits.clone().try_acquire_owned() {
            Ok(permit) => permit,
            Err(_) => {
                if self.waiting.fetch_add(1, Ordering::Relaxed) >= self.max_queued {
                    self.waiting.fetch_sub(1, Ordering::Relaxed);
                    return Err(ApiError::overloaded(self.retry_after_secs));
                }
                metrics::gauge!(QUEUED).increment(1.0);
                let _waiting = WaitingGuard(&self.waiting);
                self.permits.clone().acquire_owned().await.map_err(|_| {
                    ApiError::new(
                        StatusCode::SERVICE_UNAVAILABLE,
                        ErrorCode::Overloaded,
                        "server is shutting down",
                    )
                })?
            }
        };
        metrics::gauge!(IN_FLIGHT).increment(1.0);
        Ok(Slot { _permit: permit })
    }
}
