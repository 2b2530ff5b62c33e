//! One HTTP/1.1 connection, served by hyper, with the header and idle
//! deadlines kept beside it.
//!
//! hyper's own `header_read_timeout` runs from the moment it starts waiting
//! for a request, so it cannot tell a keep-alive connection resting between
//! GRPO steps (which may rest a minute) from a client stalled half-way
//! through its headers (which should be cut in seconds). So the connection
//! keeps a [`Clock`]: its phase (waiting for headers, busy with a request,
//! idle between requests) and when that phase began. The socket wrapper
//! moves an idle connection to "headers" on its first byte; the service
//! moves it to "busy" when hyper hands over a complete request head and to
//! "idle" when the answer is ready. A watchdog in the connection's task
//! closes the connection when its phase's deadline passes. A busy request
//! has no connection deadline: its body has its own (`body.rs`), and once
//! the body is in, scoring takes what it takes.

use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::task::{Context, Poll};
use std::time::Instant;

use axum::Router;
use axum::body::Body;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio::sync::{Notify, watch};
use tower::Service;

use super::deadlines::{Deadlines, count_timeout};

/// Where a connection is in its request cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Phase {
    /// Receiving a request line and headers (or nothing yet, on a new connection).
    Head = 0,
    /// A request is being served (body, queue, scoring).
    Busy = 1,
    /// Between requests, or the answer is being written.
    Idle = 2,
}

/// A connection's phase and when it began, shared by the socket wrapper, the
/// service and the watchdog (all in the connection's task).
#[derive(Debug)]
struct Clock {
    start: Instant,
    phase: AtomicU8,
    /// Milliseconds from `start` to the start of the phase.
    since_ms: AtomicU64,
    changed: Notify,
}

impl Clock {
    fn new() -> Self {
        Clock {
            start: Instant::now(),
            phase: AtomicU8::new(Phase::Head as u8),
            since_ms: AtomicU64::new(0),
            changed: Notify::new(),
        }
    }

    fn phase(&self) -> Phase {
        match self.phase.load(Ordering::Acquire) {
            0 => Phase::Head,
            1 => Phase::Busy,
            _ => Phase::Idle,
        }
    }

    fn enter(&self, phase: Phase) {
        let now = self.start.elapsed().as_millis() as u64;
        self.since_ms.store(now, Ordering::Release);
        self.phase.store(phase as u8, Ordering::Release);
        self.changed.notify_one();
    }

    /// Bytes arrived: an idle connection is receiving its next request.
    fn on_read(&self) {
        if self.phase() == Phase::Idle {
            self.enter(Phase::Head);
        }
    }

    /// When the current phase times out, and as what; `None` while busy.
    fn deadline(&self, deadlines: &Deadlines) -> Option<(Instant, &'static str)> {
        let since = self.start + std::time::Duration::from_millis(self.since_ms.load(Ordering::Acquire));
        match self.phase() {
            Phase::Head => Some((since + deadlines.header, "header")),
            Phase::Idle => Some((since + deadlines.idle, "idle")),
            Phase::Busy => None,
        }
    }
}

/// The socket, telling the clock when bytes arrive.
struct Watched {
    stream: TcpStream,
    clock: Arc<Clock>,
}

impl AsyncRead for Watched {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let polled = Pin::new(&mut self.stream).poll_read(cx, buf);
        if matches!(polled, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.clock.on_read();
        }
        polled
    }
}

impl AsyncWrite for Watched {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write(cx, buf)
    }
    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write_vectored(cx, bufs)
    }
    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }
    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }
}

/// Serve `stream` with `router` until the client closes it, a deadline
/// passes, or (after `shutdown` changes) the request in progress is done.
pub async fn serve_connection(
    stream: TcpStream,
    router: Router,
    deadlines: Deadlines,
    mut shutdown: watch::Receiver<bool>,
) {
    let clock = Arc::new(Clock::new());
    let io = TokioIo::new(Watched {
        stream,
        clock: clock.clone(),
    });
    let service_clock = clock.clone();
    let service = hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
        let mut router = router.clone();
        let clock = service_clock.clone();
        async move {
            clock.enter(Phase::Busy);
            let response = router.call(request.map(Body::new)).await;
            clock.enter(Phase::Idle);
            response
        }
    });
    let mut http = hyper::server::conn::http1::Builder::new();
    // The header deadline is the clock's; hyper's own would also cut idle
    // keep-alive connections at the same, short, limit.
    http.timer(TokioTimer::new()).header_read_timeout(None);
    let conn = http.serve_connection(io, service);
    tokio::pin!(conn);
    let far = Instant::now() + std::time::Duration::from_secs(86_400 * 365);
    let sleep = tokio::time::sleep_until(far.into());
    tokio::pin!(sleep);
    let mut draining = *shutdown.borrow();
    if draining {
        conn.as_mut().graceful_shutdown();
    }
    loop {
        let deadline = clock.deadline(&deadlines);
        sleep.as_mut().reset(deadline.map_or(far, |(at, _)| at).into());
        tokio::select! {
            result = conn.as_mut() => {
                if let Err(e) = result {
                    tracing::debug!("connection ended: {e}");
                }
                return;
            }
            () = clock.changed.notified() => {}
            () = &mut sleep => {
                // The phase may have moved on since the deadline was read.
                if let Some((at, kind)) = clock.deadline(&deadlines)
                    && Instant::now() >= at
                {
                    count_timeout(kind);
                    tracing::debug!("closing a connection: {kind} timeout");
                    return;
                }
            }
            _ = shutdown.changed(), if !draining => {
                // Changed, or the server is gone: either way, finish up.
                draining = true;
                conn.as_mut().graceful_shutdown();
            }
        }
    }
}
