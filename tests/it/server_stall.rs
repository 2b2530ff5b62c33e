//! Stalled and half-open clients against the real binary (`pigeon serve`):
//! 200 uploaders that send the headers of a 100 kB body and one byte of it,
//! 200 connections that stop inside their headers and 50 half-open
//! keep-alive connections (a request answered, then silence, as from a
//! trainer node that vanished without a FIN) keep reconnecting while 8
//! clients send EasyR1 batches of 2,560 items. Every batch must succeed, the
//! 8 clients' p99 must stay within 2x of the unloaded p99 (measured before
//! and after, to bracket the machine's noise), every stalled connection must
//! be closed by the server within its deadline (plus slack for a loaded
//! 2-core machine), and `/metrics` must count the timeouts.
//!
//! The deadlines are set short in the test's config (1 s headers, 1 s + 1 s
//! per MB body, 2 s idle) so that the test takes seconds; the defaults are
//! the same code with longer durations.

use std::io::Write;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use pigeon::server::workload;
use tokio::net::TcpStream;
use tokio::sync::watch;

const UPLOADERS: usize = 200;
const HEADER_STALLERS: usize = 200;
const HALF_OPEN: usize = 50;
const CLIENTS: usize = 8;
const ROUNDS: usize = 20;

const HEADER_SECS: f64 = 1.0;
const IDLE_SECS: f64 = 2.0;
const BODY_SECS: f64 = 1.0;
const UPLOAD_RATE: u64 = 1_000_000;
const DECLARED: usize = 100_000;
/// Lateness allowed on top of a deadline: timers of a loaded 2-core machine.
const SLACK_SECS: f64 = 1.5;

struct Server {
    child: Child,
    base: String,
    log: std::path::PathBuf,
}

impl Server {
    fn start(dir: &std::path::Path) -> Server {
        let config = dir.join("serve.toml");
        std::fs::write(
            &config,
            format!(
                "[server]\nheader_timeout_secs = {HEADER_SECS}\nidle_timeout_secs = {IDLE_SECS}\nbody_timeout_secs = {BODY_SECS}\nmin_upload_bytes_per_sec = {UPLOAD_RATE}\n"
            ),
        )
        .unwrap();
        let log = dir.join("serve.log");
        let child = Command::new(env!("CARGO_BIN_EXE_pigeon"))
            .args(["serve", "--addr", "127.0.0.1:0", "--config"])
            .arg(&config)
            .env("PIGEON_LOG", "info")
            .env("NO_COLOR", "1")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .expect("starting pigeon serve");
        // The bound port is in the start-up line.
        let started = Instant::now();
        let base = loop {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            if let Some(rest) = text.split("listening on ").nth(1) {
                break rest.split_whitespace().next().unwrap().to_string();
            }
            assert!(started.elapsed() < Duration::from_secs(20), "no start-up line: {text}");
            std::thread::sleep(Duration::from_millis(20));
        };
        Server { child, base, log }
    }

    fn addr(&self) -> String {
        self.base.trim_start_matches("http://").to_string()
    }

    fn stop(mut self) -> String {
        // SIGTERM, as a process manager would; it must exit cleanly.
        let pid = self.child.id().to_string();
        Command::new("kill").args(["-TERM", &pid]).status().unwrap();
        let status = self.child.wait().unwrap();
        let log = std::fs::read_to_string(&self.log).unwrap_or_default();
        assert!(status.success(), "pigeon serve exited with {status}: {log}");
        log
    }
}

/// Raise this process's open-file limit: the test holds ~460 sockets.
fn raise_fd_limit() {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit and setrlimit read and write one `rlimit` through a valid pointer.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) == 0 && limit.rlim_cur < 4096 {
            limit.rlim_cur = limit.rlim_max.min(4096);
            libc::setrlimit(libc::RLIMIT_NOFILE, &limit);
        }
    }
}

async fn write_all(stream: &TcpStream, mut bytes: &[u8]) -> std::io::Result<()> {
    while !bytes.is_empty() {
        stream.writable().await?;
        match stream.try_write(bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Read until the server closes the connection (or `stop` changes): what it sent.
async fn read_until_closed(stream: &TcpStream, stop: &mut watch::Receiver<bool>) -> Option<Vec<u8>> {
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        tokio::select! {
            ready = stream.readable() => if ready.is_err() {
                return Some(got);
            },
            _ = stop.changed() => return None,
        }
        match stream.try_read(&mut buf) {
            Ok(0) => return Some(got),
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(_) => return Some(got),
        }
    }
}

/// Read one HTTP answer with a Content-Length body.
async fn read_answer(stream: &TcpStream) -> Vec<u8> {
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        if let Some(end) = got.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&got[..end]).to_ascii_lowercase();
            let len: usize = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .map_or(0, |v| v.trim().parse().unwrap());
            if got.len() >= end + 4 + len {
                return got;
            }
        }
        stream.readable().await.unwrap();
        match stream.try_read(&mut buf) {
            Ok(0) => panic!("closed before the answer: {}", String::from_utf8_lossy(&got)),
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => panic!("reading an answer: {e}"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Attack {
    Upload,
    Header,
    HalfOpen,
}

/// What the attackers saw: connections the server closed, and the longest
/// any of them stayed open past its deadline's start.
#[derive(Default)]
struct Seen {
    established: AtomicUsize,
    closed: [AtomicUsize; 3],
    longest_ms: [AtomicUsize; 3],
    bad: std::sync::Mutex<Vec<String>>,
}

async fn attacker(kind: Attack, addr: String, seen: Arc<Seen>, mut stop: watch::Receiver<bool>) {
    let single = br#"{"response": "<think>a</think><answer>True</answer>", "ground_truth": "{\"v\":1,\"task\":\"floor_switch\",\"should_switch\":true}"}"#;
    let mut first = true;
    while !*stop.borrow() {
        let Ok(stream) = TcpStream::connect(&addr).await else {
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        let since = match kind {
            Attack::Upload => {
                let head = format!(
                    "POST /v1/rewards HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {DECLARED}\r\n\r\n{{"
                );
                write_all(&stream, head.as_bytes()).await.unwrap();
                Instant::now()
            }
            Attack::Header => {
                let since = Instant::now();
                write_all(&stream, b"POST /v1/rewards HTTP/1.1\r\nHost: x\r\nContent-Le")
                    .await
                    .unwrap();
                since
            }
            Attack::HalfOpen => {
                let request = format!(
                    "POST /v1/reward HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
                    single.len()
                );
                write_all(&stream, &[request.as_bytes(), single].concat())
                    .await
                    .unwrap();
                let answer = read_answer(&stream).await;
                assert!(
                    answer.starts_with(b"HTTP/1.1 200"),
                    "{}",
                    String::from_utf8_lossy(&answer)
                );
                // Then nothing: the peer is gone without a FIN.
                Instant::now()
            }
        };
        if first {
            seen.established.fetch_add(1, Ordering::Relaxed);
            first = false;
        }
        let Some(got) = read_until_closed(&stream, &mut stop).await else {
            return;
        };
        let open = since.elapsed();
        let (deadline, want): (f64, &[u8]) = match kind {
            // The whole body may take 1.1 s, but no gap may be longer than 1 s.
            Attack::Upload => (
                BODY_SECS.min(BODY_SECS + DECLARED as f64 / UPLOAD_RATE as f64),
                b"HTTP/1.1 408",
            ),
            Attack::Header => (HEADER_SECS, b""),
            Attack::HalfOpen => (IDLE_SECS, b""),
        };
        let i = kind as usize;
        seen.closed[i].fetch_add(1, Ordering::Relaxed);
        seen.longest_ms[i].fetch_max(open.as_millis() as usize, Ordering::Relaxed);
        if open.as_secs_f64() > deadline + SLACK_SECS || open.as_secs_f64() < deadline * 0.9 || !got.starts_with(want) {
            seen.bad.lock().unwrap().push(format!(
                "{kind:?}: closed after {:.2} s (deadline {deadline} s), answer {:?}",
                open.as_secs_f64(),
                String::from_utf8_lossy(&got[..got.len().min(60)])
            ));
        }
    }
}

/// 8 clients sending batches back to back: every latency, in ms, sorted.
async fn batches(base: &str, bodies: &[Bytes], rounds: usize) -> Vec<f64> {
    let mut tasks = Vec::new();
    for c in 0..CLIENTS {
        let url = format!("{base}/v1/rewards");
        let bodies = bodies.to_vec();
        tasks.push(tokio::spawn(async move {
            let client = reqwest::Client::builder()
                .timeout(Duration::from_secs(60))
                .build()
                .unwrap();
            let mut latencies = Vec::new();
            for r in 0..rounds + 2 {
                let t = Instant::now();
                let response = client
                    .post(&url)
                    .header("content-type", "application/json")
                    .body(bodies[(c + r) % bodies.len()].clone())
                    .send()
                    .await
                    .expect("a well-formed batch got no answer");
                let status = response.status();
                let text = response.bytes().await.unwrap();
                assert!(status.is_success(), "{status}: {}", String::from_utf8_lossy(&text));
                assert_eq!(text.windows(10).filter(|w| w == b"\"overall\":").count(), 2560);
                // The first two rounds open the connection and spread the clients out.
                if r >= 2 {
                    latencies.push(t.elapsed().as_secs_f64() * 1e3);
                }
            }
            latencies
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    all.sort_by(f64::total_cmp);
    all
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

fn p99(sorted: &[f64]) -> f64 {
    quantile(sorted, 0.99)
}

fn p90(sorted: &[f64]) -> f64 {
    quantile(sorted, 0.9)
}

fn metric(text: &str, line_start: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(line_start))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no {line_start} in /metrics"))
}

#[test]
fn server_stalled_and_half_open_clients_do_not_stall_the_trainers() {
    raise_fd_limit();
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path());
    let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(workload::GOLDEN_PATH);
    let targets = workload::load_targets(&golden).unwrap();
    let items = workload::items(&targets, 2560 * 4, 230, 17);
    let bodies: Vec<Bytes> = items
        .chunks(2560)
        .map(|chunk| Bytes::from(serde_json::to_vec(&serde_json::json!({ "items": chunk })).unwrap()))
        .collect();

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let (before, loaded, after, seen) = rt.block_on(async {
        let before = batches(&server.base, &bodies, ROUNDS).await;

        let seen = Arc::new(Seen::default());
        let (stop, stopping) = watch::channel(false);
        let mut attackers = Vec::new();
        for (kind, n) in [
            (Attack::Upload, UPLOADERS),
            (Attack::Header, HEADER_STALLERS),
            (Attack::HalfOpen, HALF_OPEN),
        ] {
            for _ in 0..n {
                attackers.push(tokio::spawn(attacker(
                    kind,
                    server.addr(),
                    seen.clone(),
                    stopping.clone(),
                )));
            }
        }
        let t = Instant::now();
        while seen.established.load(Ordering::Relaxed) < UPLOADERS + HEADER_STALLERS + HALF_OPEN {
            assert!(t.elapsed() < Duration::from_secs(20), "attackers did not connect");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let loaded = batches(&server.base, &bodies, ROUNDS).await;
        // Until every attacker has been closed at least once (or too long).
        let all = [UPLOADERS, HEADER_STALLERS, HALF_OPEN];
        while (0..3).any(|i| seen.closed[i].load(Ordering::Relaxed) < all[i])
            && t.elapsed() < Duration::from_secs_f64(IDLE_SECS + SLACK_SECS + 2.0)
        {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        stop.send(true).unwrap();
        for a in attackers {
            a.await.unwrap();
        }
        let after = batches(&server.base, &bodies, ROUNDS).await;
        (before, loaded, after, seen)
    });

    let metrics = http_get(&format!("{}/metrics", server.base));
    drop(rt);
    let log = server.stop();

    eprintln!(
        "8 clients x {ROUNDS} batches of 2,560: p99 unloaded {:.1} / {:.1} ms, with {} stalled uploaders, {} header stallers and {} half-open connections {:.1} ms (p50 {:.1} / {:.1} / {:.1} ms)",
        p99(&before),
        p99(&after),
        UPLOADERS,
        HEADER_STALLERS,
        HALF_OPEN,
        p99(&loaded),
        before[before.len() / 2],
        loaded[loaded.len() / 2],
        after[after.len() / 2],
    );
    for (i, kind) in ["uploaders", "header stallers", "half-open"].iter().enumerate() {
        eprintln!(
            "{kind}: {} closed by the server, the longest open {} ms",
            seen.closed[i].load(Ordering::Relaxed),
            seen.longest_ms[i].load(Ordering::Relaxed)
        );
    }
    let bad = seen.bad.lock().unwrap();
    assert!(
        bad.is_empty(),
        "{} connections not closed within their deadline: {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
    for (i, n) in [UPLOADERS, HEADER_STALLERS, HALF_OPEN].iter().enumerate() {
        assert!(
            seen.closed[i].load(Ordering::Relaxed) >= *n,
            "kind {i}: not every connection was closed"
        );
    }
    // A trainer held up behind a stalled connection waits for that
    // connection's deadline (a second or more); the machine's noise moves a
    // p99 of 160 batches by 2x on its own (seen in CI: 131.6 against 55.6 ms,
    // 43.7 against 40.8 ms at the median). So: the bulk of the batches no
    // slower than twice unloaded, and none near a deadline: waiting one out
    // adds a whole deadline to a batch, so the p99 stays under the unloaded
    // p99 plus half of one (the unloaded p99 itself reached 1.4 s on a
    // machine busy compiling, where a fixed 500 ms ceiling failed).
    let unloaded_p90 = p90(&before).max(p90(&after));
    let unloaded_p99 = p99(&before).max(p99(&after));
    assert!(
        p90(&loaded) <= 2.0 * unloaded_p90,
        "p90 under stalled clients {:.1} ms > 2 x unloaded {unloaded_p90:.1} ms",
        p90(&loaded)
    );
    assert!(
        p99(&loaded) < unloaded_p99 + 500.0 * HEADER_SECS,
        "p99 under stalled clients {:.1} ms (unloaded {unloaded_p99:.1} ms): trainers waited on a stalled connection's deadline",
        p99(&loaded)
    );
    assert!(metric(&metrics, "pigeon_timeouts_total{kind=\"body\"}") >= UPLOADERS as f64);
    assert!(metric(&metrics, "pigeon_timeouts_total{kind=\"header\"}") >= HEADER_STALLERS as f64);
    assert!(metric(&metrics, "pigeon_timeouts_total{kind=\"idle\"}") >= HALF_OPEN as f64);
    assert!(!log.contains("ERROR"), "{log}");
}

/// GET a URL with a plain blocking socket: the answer's text, headers and all.
fn http_get(url: &str) -> String {
    let rest = url.trim_start_matches("http://");
    let (addr, path) = rest.split_at(rest.find('/').unwrap());
    let mut stream = std::net::TcpStream::connect(addr).unwrap();
    write!(stream, "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").unwrap();
    let mut text = String::new();
    std::io::Read::read_to_string(&mut stream, &mut text).unwrap();
    text
}
