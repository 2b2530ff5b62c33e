//! The accept loop: caps on open connections (in all, and per client
//! address), a 503 for a connection over a cap, and the shutdown drain.
//!
//! A cap is checked when a connection is accepted: one over it is answered
//! `503 overloaded` with `Retry-After` and closed, so a client sees why
//! (every pigeon adapter retries a 503), and a log line says which cap was
//! reached, at most every ten seconds per cap with the count refused since.

use std::collections::HashMap;
use std::future::Future;
use std::net::IpAddr;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch};

use super::config::Limits;
use super::connection::serve_connection;
use super::error::ApiError;

/// Connections open now (a gauge).
pub const CONNECTIONS_OPEN: &str = "pigeon_connections_open";
/// Connections refused at accept, by the cap reached (`limit` = `total` or `per_client`).
pub const CONNECTIONS_REFUSED: &str = "pigeon_connections_refused_total";

/// Refused connections lingering to deliver their 503 at once, at most;
/// beyond it a refused connection is closed without an answer.
const MAX_LINGERING: usize = 256;
/// How long a refused connection may linger.
const LINGER: Duration = Duration::from_millis(500);
/// The least time between two log lines about one cap.
const LOG_EVERY: Duration = Duration::from_secs(10);

/// Which cap a refused connection hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cap {
    Total,
    PerClient,
}

impl Cap {
    fn label(self) -> &'static str {
        match self {
            Cap::Total => "total",
            Cap::PerClient => "per_client",
        }
    }
}

/// The open connections, counted in all and per client address.
#[derive(Debug)]
struct Counts {
    max_total: usize,
    max_per_client: usize,
    open: AtomicUsize,
    per_client: Mutex<HashMap<IpAddr, usize>>,
    logs: [RefusalLog; 2],
    lingering: AtomicUsize,
}

/// One open connection's place in the counts, given back when dropped.
struct Ticket {
    counts: Arc<Counts>,
    client: IpAddr,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        self.counts.open.fetch_sub(1, Ordering::AcqRel);
        metrics::gauge!(CONNECTIONS_OPEN).decrement(1.0);
        if let Ok(mut map) = self.counts.per_client.lock()
            && let Some(n) = map.get_mut(&self.client)
        {
            *n -= 1;
            if *n == 0 {
                map.remove(&self.client);
            }
        }
    }
}

impl Counts {
    fn new(limits: &Limits) -> Self {
        metrics::gauge!(CONNECTIONS_OPEN).set(0.0);
        for cap in [Cap::Total, Cap::PerClient] {
            metrics::counter!(CONNECTIONS_REFUSED, "limit" => cap.label()).increment(0);
        }
        Counts {
            max_total: limits.max_connections,
            max_per_client: limits.max_connections_per_client,
            open: AtomicUsize::new(0),
            per_client: Mutex::new(HashMap::new()),
            logs: [RefusalLog::default(), RefusalLog::default()],
            lingering: AtomicUsize::new(0),
        }
    }

    /// A place for a new connection from `client`, or the cap it would exceed
    /// (with the count open).
    fn admit(self: &Arc<Self>, client: IpAddr) -> Result<Ticket, (Cap, usize)> {
        let open = self.open.fetch_add(1, Ordering::AcqRel);
        if open >= self.max_total {
            self.open.fetch_sub(1, Ordering::AcqRel);
            return Err((Cap::Total, open));
        }
        let mut map = match self.per_client.lock() {
            Ok(map) => map,
            Err(poisoned) => poisoned.into_inner(),
        };
        let n = map.entry(client).or_insert(0);
        if *n >= self.max_per_client {
            let held = *n;
            drop(map);
            self.open.fetch_sub(1, Ordering::AcqRel);
            return Err((Cap::PerClient, held));
        }
        *n += 1;
        drop(map);
        metrics::gauge!(CONNECTIONS_OPEN).increment(1.0);
        Ok(Ticket {
            counts: self.clone(),
            client,
        })
    }

    /// Count and log a refusal.
    fn refused(&self, cap: Cap, client: IpAddr, open: usize) {
        metrics::counter!(CONNECTIONS_REFUSED, "limit" => cap.label()).increment(1);
        let log = &self.logs[cap as usize];
        if let Some(refused) = log.due() {
            match cap {
                Cap::Total => tracing::warn!(
                    "connection limit reached: {open} connections open (max_connections = {}); new connections get 503 ({refused} refused since the last line)",
                    self.max_total
                ),
                Cap::PerClient => tracing::warn!(
                    "connection limit reached for client {client}: {open} connections open from it (max_connections_per_client = {}); its new connections get 503 ({refused} refused since the last line)",
                    self.max_per_client
                ),
            }
        }
    }
}

/// Rate-limits the log lines of one cap.
#[derive(Debug, Default)]
struct RefusalLog {
    last: Mutex<Option<Instant>>,
    refused: AtomicU64,
}

impl RefusalLog {
    /// Count a refusal; `Some(refusals since the last line)` when a line is due.
    fn due(&self) -> Option<u64> {
        self.refused.fetch_add(1, Ordering::Relaxed);
        let mut last = self.last.lock().ok()?;
        if last.is_some_and(|at| at.elapsed() < LOG_EVERY) {
            return None;
        }
        *last = Some(Instant::now());
        Some(self.refused.swap(0, Ordering::Relaxed))
    }
}

/// Accept connections on `listener` and serve each with `router` until
/// `shutdown` resolves; then stop accepting, tell every connection to finish
/// its request in progress, and return when all are closed.
pub async fn run(listener: TcpListener, router: Router, limits: &Limits, shutdown: impl Future<Output = ()>) {
    let counts = Arc::new(Counts::new(limits));
    let deadlines = limits.deadlines();
    let retry_after = limits.retry_after_secs;
    let (stop, stopping) = watch::channel(false);
    // Every connection task holds a sender; `recv` ends when all are gone.
    let (open, mut all_closed) = mpsc::channel::<()>(1);
    tokio::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            () = &mut shutdown => break,
            accepted = listener.accept() => accepted,
        };
        let (stream, peer) = match accepted {
            Ok(accepted) => accepted,
            Err(e) => {
                accept_failed(e).await;
                continue;
            }
        };
        match counts.admit(peer.ip()) {
            Ok(ticket) => {
                let (router, stopping, open) = (router.clone(), stopping.clone(), open.clone());
                tokio::spawn(async move {
                    serve_connection(stream, router, deadlines, stopping).await;
                    drop(ticket);
                    drop(open);
                });
            }
            Err((cap, held)) => {
                counts.refused(cap, peer.ip(), held);
                refuse(stream, cap, retry_after, &counts);
            }
        }
    }
    drop(listener);
    let _ = stop.send(true);
    drop(open);
    let _ = all_closed.recv().await;
}

/// Answer a connection over a cap with 503 and close it, lingering a moment
/// (reading what the client sends) so that the answer is not lost to a reset.
fn refuse(stream: TcpStream, cap: Cap, retry_after: u64, counts: &Arc<Counts>) {
    let message = match cap {
        Cap::Total => format!(
            "the server has {} connections open (max_connections); retry after the Retry-After delay",
            counts.max_total
        ),
        Cap::PerClient => format!(
            "this client has {} connections open (max_connections_per_client); retry after the Retry-After delay",
            counts.max_per_client
        ),
    };
    let mut error = ApiError::overloaded(retry_after);
    error.message = message;
    let body = serde_json::to_vec(&error).unwrap_or_default();
    let mut answer = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\nretry-after: {retry_after}\r\nconnection: close\r\ncontent-length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    answer.extend_from_slice(&body);
    if counts.lingering.fetch_add(1, Ordering::AcqRel) >= MAX_LINGERING {
        counts.lingering.fetch_sub(1, Ordering::AcqRel);
        let _ = stream.try_write(&answer);
        return;
    }
    let counts = counts.clone();
    tokio::spawn(async move {
        let _ = tokio::time::timeout(LINGER, linger(&stream, &answer)).await;
        counts.lingering.fetch_sub(1, Ordering::AcqRel);
    });
}

/// Write `answer`, then read and drop what the client sends until it closes
/// (it will, after reading an answer with `Connection: close`).
async fn linger(stream: &TcpStream, mut answer: &[u8]) -> std::io::Result<()> {
    while !answer.is_empty() {
        stream.writable().await?;
        match stream.try_write(answer) {
            Ok(n) => answer = &answer[n..],
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(e),
        }
    }
    let mut sink = [0u8; 4096];
    loop {
        stream.readable().await?;
        match stream.try_read(&mut sink) {
            Ok(0) => return Ok(()),
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(e),
        }
    }
}

/// A failed `accept`: a connection that died in the backlog is skipped; any
/// other error (out of file descriptors) is logged and retried after a pause.
async fn accept_failed(e: std::io::Error) {
    use std::io::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::ConnectionRefused | ErrorKind::ConnectionAborted | ErrorKind::ConnectionReset
    ) {
        return;
    }
    tracing::error!(
        "accepting a connection failed: {e}; retrying in 1 s (raise the open-file limit, `ulimit -n`, if it says too many open files)"
    );
    tokio::time::sleep(Duration::from_secs(1)).await;
}

/// Raise this process's open-file limit so that `max_connections` fit, up to
/// the hard limit; a warning if they still do not.
pub fn ensure_fd_limit(max_connections: usize) {
    // Descriptors besides the connections: listener, runtime, logs, files.
    let wanted = (max_connections + 64) as u64;
    match fd_limit::raise_to(wanted) {
        Ok(have) if have >= wanted => {}
        Ok(have) => tracing::warn!(
            "the open-file limit is {have}, below max_connections ({max_connections}) + 64: connections beyond it will fail to be accepted; raise `ulimit -n` or lower max_connections"
        ),
        Err(e) => tracing::debug!("could not read the open-file limit: {e}"),
    }
}

#[cfg(unix)]
mod fd_limit {
    /// Raise the soft `RLIMIT_NOFILE` towards `wanted` (never above the hard
    /// limit, never lowering it); the soft limit in force after.
    // `rlim_t` is u64 on Linux but not on every unix: the casts stay.
    #[allow(clippy::unnecessary_cast)]
    pub fn raise_to(wanted: u64) -> std::io::Result<u64> {
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes one `rlimit` through a valid pointer.
        if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let current = limit.rlim_cur as u64;
        if current >= wanted {
            return Ok(current);
        }
        let target = wanted.min(limit.rlim_max as u64);
        if target <= current {
            return Ok(current);
        }
        limit.rlim_cur = target as libc::rlim_t;
        // SAFETY: setrlimit reads one `rlimit` through a valid pointer.
        if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &limit) } != 0 {
            return Ok(current);
        }
        Ok(target)
    }
}

#[cfg(not(unix))]
mod fd_limit {
    pub fn raise_to(wanted: u64) -> std::io::Result<u64> {
        Ok(wanted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn caps_count_in_all_and_per_client_and_give_back_on_drop() {
        let limits = Limits {
            max_connections: 3,
            max_connections_per_client: 2,
            ..Limits::default()
        };
        let counts = Arc::new(Counts::new(&limits));
        let a: IpAddr = "10.0.0.1".parse().unwrap();
        let b: IpAddr = "10.0.0.2".parse().unwrap();
        let a1 = counts.admit(a).unwrap();
        let _a2 = counts.admit(a).unwrap();
        assert_eq!(counts.admit(a).err(), Some((Cap::PerClient, 2)));
        let _b1 = counts.admit(b).unwrap();
        assert_eq!(counts.admit(b).err(), Some((Cap::Total, 3)));
        drop(a1);
        let _b2 = counts.admit(b).unwrap();
        assert_eq!(counts.open.load(Ordering::Relaxed), 3);
        assert_eq!(counts.per_client.lock().unwrap().get(&a), Some(&1));
    }

    #[test]
    fn refusals_are_logged_at_most_every_ten_seconds_with_the_count() {
        let log = RefusalLog::default();
        assert_eq!(log.due(), Some(1));
        assert_eq!(log.due(), None);
        assert_eq!(log.due(), None);
        *log.last.lock().unwrap() = Some(Instant::now() - LOG_EVERY);
        assert_eq!(log.due(), Some(3));
    }
}
