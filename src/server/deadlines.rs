//! How long a client may take: to send a request's headers, to send its
//! body, and to sit idle between requests. A trainer killed mid-upload or a
//! half-open TCP connection after a node failure must not hold anything for
//! ever: a connection that is not sending is closed within its deadline,
//! and a request takes its admission slot only once its body is in.
//!
//! The header and idle deadlines are kept per connection (`connection.rs`);
//! the body deadline is kept while the body is read (`body.rs`).

use std::time::Duration;

/// Timeouts, by kind (a counter; `kind` = `header`, `body` or `idle`).
pub const TIMEOUTS_TOTAL: &str = "pigeon_timeouts_total";
/// Request bodies whose client went away before sending all of it (a counter).
pub const BODIES_INCOMPLETE: &str = "pigeon_request_bodies_incomplete_total";

/// The deadlines of `[server]`, as durations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadlines {
    /// Request line and headers: from accepting the connection (first
    /// request) or from the request's first byte (later requests).
    pub header: Duration,
    /// Between requests on a keep-alive connection, and while the client
    /// reads an answer.
    pub idle: Duration,
    /// The floor of every body's allowance, and the longest gap between two
    /// of its pieces.
    pub body: Duration,
    /// The slowest upload allowed for, beyond the floor.
    pub min_upload_bytes_per_sec: u64,
}

impl Deadlines {
    /// How long a body of `bytes` (its declared length, or what arrived so
    /// far when it has none) may take in all: the floor plus its length at
    /// the minimum rate.
    pub fn body_allowance(&self, bytes: usize) -> Duration {
        let rate = self.min_upload_bytes_per_sec.max(1) as f64;
        self.body + Duration::from_secs_f64(bytes as f64 / rate)
    }
}

/// Register the counters at zero so that `/metrics` lists them from the start.
pub fn register_metrics() {
    for kind in ["header", "body", "idle"] {
        metrics::counter!(TIMEOUTS_TOTAL, "kind" => kind).increment(0);
    }
    metrics::counter!(BODIES_INCOMPLETE).increment(0);
}

/// Count one timeout of `kind`.
pub fn count_timeout(kind: &'static str) {
    metrics::counter!(TIMEOUTS_TOTAL, "kind" => kind).increment(1);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_allowance_grows_with_the_length_from_the_floor() {
        let d = Deadlines {
            header: Duration::from_secs(10),
            idle: Duration::from_secs(60),
            body: Duration::from_secs(10),
            min_upload_bytes_per_sec: 65_536,
        };
        assert_eq!(d.body_allowance(0), Duration::from_secs(10));
        assert_eq!(d.body_allowance(655_360), Duration::from_secs(20));
        // A 2,560-item EasyR1 batch (3.6 MB) at the defaults.
        let batch = d.body_allowance(3_600_000).as_secs_f64();
        assert!((64.0..66.0).contains(&batch), "{batch}");
    }
}
