//! `pigeon bench reward --soak`: a long run of mixed traffic against a
//! `pigeon serve` child process with its default deadlines and a token,
//! while a share of the clients misbehave, to show that no well-formed
//! request fails and that the server's memory stays flat.
//!
//! Well-formed clients: most send the load scenario's mix (single items,
//! 8-item batches, OpenRLHF queries), two send EasyR1 batches of 2,560
//! items. Misbehaving clients take turns at: uploading a body far below the
//! minimum rate (cut by the body deadline, 408), hanging up half-way through
//! a body, stalling inside the headers (cut by the header deadline), sending
//! bytes that are not HTTP, malformed JSON, and a wrong token.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use axum::body::Bytes;
use serde::Serialize;
use tokio::net::TcpStream;

use super::load::{self, Shot};

/// What a soak run measured.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SoakReport {
    pub seconds: f64,
    pub connections: usize,
    pub misbehaving_connections: usize,
    pub well_formed_ok: u64,
    pub well_formed_failed: u64,
    pub misbehaving_attempts: u64,
    pub server_rss_start_mib: Option<f64>,
    pub server_rss_end_mib: Option<f64>,
    pub server_rss_max_mib: Option<f64>,
    pub timeouts_header: f64,
    pub timeouts_body: f64,
    pub timeouts_idle: f64,
    pub bodies_incomplete: f64,
}

/// The server child process, with its token.
struct Child2 {
    child: Child,
    base: String,
    token: String,
    log: PathBuf,
}

impl Drop for Child2 {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.log);
    }
}

fn start_server() -> anyhow::Result<Child2> {
    let log = std::env::temp_dir().join(format!("pigeon-soak-{}.log", std::process::id()));
    let token = format!("soak-{:016x}", rand::random::<u64>());
    let exe = std::env::current_exe().context("finding the pigeon binary")?;
    let child = Command::new(exe)
        .args(["serve", "--addr", "127.0.0.1:0", "--token-env", "PIGEON_SOAK_TOKEN"])
        .env("PIGEON_SOAK_TOKEN", &token)
        .env("PIGEON_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log)?)
        .spawn()
        .context("starting pigeon serve")?;
    let started = Instant::now();
    let base = loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        if let Some(rest) = text.split("listening on ").nth(1) {
            break rest.split_whitespace().next().unwrap_or_default().to_string();
        }
        anyhow::ensure!(
            started.elapsed() < Duration::from_secs(30),
            "pigeon serve did not start: {text}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    Ok(Child2 {
        child,
        base,
        token,
        log,
    })
}

/// The resident set of process `pid`, in MiB (Linux `/proc`; `None` elsewhere).
fn rss_mib(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(PathBuf::from(format!("/proc/{pid}/status"))).ok()?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb / 1024.0)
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

/// Read and drop what the server sends until it closes (or `limit` passes).
async fn drain(stream: &TcpStream, limit: Duration) {
    let _ = tokio::time::timeout(limit, async {
        let mut buf = [0u8; 4096];
        loop {
            if stream.readable().await.is_err() {
                return;
            }
            match stream.try_read(&mut buf) {
                Ok(0) => return,
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(_) => return,
            }
        }
    })
    .await;
}

/// One misbehaving client: a different kind of trouble each turn until `until`.
async fn misbehave(addr: String, token: String, index: usize, until: Instant, attempts: Arc<AtomicU64>) {
    // The slow and half-sent bodies carry the token, so that they reach the body deadline.
    let auth = format!("Authorization: Bearer {token}\r\n");
    let mut turn = index;
    while Instant::now() < until {
        turn += 1;
        attempts.fetch_add(1, Ordering::Relaxed);
        let Ok(stream) = TcpStream::connect(&addr).await else {
            tokio::time::sleep(Duration::from_millis(200)).await;
            continue;
        };
        let left = until.saturating_duration_since(Instant::now());
        let _ = match turn % 6 {
            // Far below the minimum upload rate: a byte every 2 s of 200 kB.
            0 => async {
                let head = format!("POST /v1/rewards HTTP/1.1\r\nHost: x\r\n{auth}Content-Type: application/json\r\nContent-Length: 200000\r\n\r\n{{");
                write_all(&stream, head.as_bytes()).await?;
                let stop = Instant::now() + Duration::from_secs(40).min(left);
                while Instant::now() < stop {
                    tokio::time::sleep(Duration::from_secs(2)).await;
                    if write_all(&stream, b" ").await.is_err() {
                        break;
                    }
                }
                Ok::<(), std::io::Error>(())
            }
            .await,
            // Half a body, then hang up.
            1 => {
                let body = vec![b' '; 50_000];
                let head = format!("POST /v1/rewards HTTP/1.1\r\nHost: x\r\n{auth}Content-Type: application/json\r\nContent-Length: 100000\r\n\r\n");
                let r = write_all(&stream, head.as_bytes()).await.and(write_all(&stream, &body).await);
                // Give the server the half body before hanging up.
                tokio::time::sleep(Duration::from_millis(200)).await;
                r
            }
            // Stall inside the headers.
            2 => {
                let r = write_all(&stream, b"POST /v1/reward HTTP/1.1\r\nHost: x\r\nConte").await;
                drain(&stream, Duration::from_secs(30).min(left)).await;
                r
            }
            // Not HTTP at all.
            3 => {
                let junk: Vec<u8> = (0..2000).map(|i| ((i * 7919 + turn) % 251) as u8).collect();
                let r = write_all(&stream, &junk).await;
                drain(&stream, Duration::from_secs(5).min(left)).await;
                r
            }
            // Malformed JSON, with the right framing.
            4 => {
                let body = b"{\"items\": [{\"response\": \"<answer>1</answer>\", \"ground_truth\": {\"v\":";
                let head = format!(
                    "POST /v1/rewards HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
                    body.len()
                );
                let r = write_all(&stream, &[head.as_bytes(), body].concat()).await;
                drain(&stream, Duration::from_secs(5).min(left)).await;
                r
            }
            // A wrong token.
            _ => {
                let body = b"{\"response\": \"x\", \"ground_truth\": \"{}\"}";
                let head = format!(
                    "POST /v1/reward HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer not-the-token\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
                    body.len()
                );
                let r = write_all(&stream, &[head.as_bytes(), body].concat()).await;
                drain(&stream, Duration::from_secs(5).min(left)).await;
                r
            }
        };
    }
}

/// Run the soak for `seconds` with `connections` clients, `misbehaving` of
/// them (a fraction) misbehaving; `small` and `large` are the well-formed
/// requests (the load mix, and 2,560-item batches).
pub async fn run(
    seconds: f64,
    connections: usize,
    misbehaving: f64,
    small: Vec<Shot>,
    large: Vec<Shot>,
) -> anyhow::Result<SoakReport> {
    let mut server = start_server()?;
    let pid = server.child.id();
    let result = soak(&server, pid, seconds, connections, misbehaving, small, large).await;
    // SIGTERM, then wait: the server must exit on its own.
    let _ = Command::new("kill").args(["-TERM", &pid.to_string()]).status();
    let status = server.child.wait()?;
    let report = result?;
    anyhow::ensure!(status.success(), "pigeon serve exited with {status}");
    Ok(report)
}

async fn soak(
    server: &Child2,
    pid: u32,
    seconds: f64,
    connections: usize,
    misbehaving: f64,
    small: Vec<Shot>,
    large: Vec<Shot>,
) -> anyhow::Result<SoakReport> {
    let bad = ((connections as f64 * misbehaving).round() as usize).min(connections.saturating_sub(3));
    let large_conns = 2;
    let small_conns = connections - bad - large_conns;
    let duration = Duration::from_secs_f64(seconds.max(5.0));
    let started = Instant::now();
    let until = started + duration;
    println!(
        "pigeon bench reward --soak: {connections} connections for {:.0} s against {} ({small_conns} mixed, {large_conns} sending 2,560-item batches, {bad} misbehaving)",
        duration.as_secs_f64(),
        server.base
    );
    let rss = Arc::new(std::sync::Mutex::new(Vec::<(f64, f64)>::new()));
    let sampler = tokio::spawn({
        let rss = rss.clone();
        async move {
            let bar = indicatif::ProgressBar::new(duration.as_secs());
            while Instant::now() < until {
                if let Some(mib) = rss_mib(pid)
                    && let Ok(mut samples) = rss.lock()
                {
                    samples.push((started.elapsed().as_secs_f64(), mib));
                }
                bar.set_position(started.elapsed().as_secs());
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
            bar.finish_and_clear();
        }
    });
    let attempts = Arc::new(AtomicU64::new(0));
    let addr = server.base.trim_start_matches("http://").to_string();
    let mut troublemakers = Vec::new();
    for i in 0..bad {
        troublemakers.push(tokio::spawn(misbehave(
            addr.clone(),
            server.token.clone(),
            i,
            until,
            attempts.clone(),
        )));
    }
    let token = Some(server.token.clone());
    let (small_report, large_report) = tokio::join!(
        load::hold(
            &server.base,
            Arc::new(small),
            small_conns,
            duration,
            u64::MAX,
            token.clone()
        ),
        load::hold(
            &server.base,
            Arc::new(large),
            large_conns,
            duration,
            u64::MAX,
            token.clone()
        ),
    );
    let (small_report, large_report) = (small_report?, large_report?);
    for t in troublemakers {
        let _ = t.await;
    }
    let _ = sampler.await;
    let metrics = reqwest::Client::new()
        .get(format!("{}/metrics", server.base))
        .bearer_auth(&server.token)
        .send()
        .await?
        .text()
        .await?;
    let metric = |name: &str| {
        metrics
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let samples = rss.lock().map(|s| s.clone()).unwrap_or_default();
    // "Start" is after the first 10 s: buffers and pools filled once.
    let start = samples
        .iter()
        .find(|(t, _)| *t >= 10.0)
        .or(samples.first())
        .map(|s| s.1);
    let report = SoakReport {
        seconds: started.elapsed().as_secs_f64(),
        connections,
        misbehaving_connections: bad,
        well_formed_ok: small_report.ok + large_report.ok,
        well_formed_failed: small_report.failures() + large_report.failures(),
        misbehaving_attempts: attempts.load(Ordering::Relaxed),
        server_rss_start_mib: start,
        server_rss_end_mib: samples.last().map(|s| s.1),
        server_rss_max_mib: samples.iter().map(|s| s.1).reduce(f64::max),
        timeouts_header: metric("pigeon_timeouts_total{kind=\"header\"}"),
        timeouts_body: metric("pigeon_timeouts_total{kind=\"body\"}"),
        timeouts_idle: metric("pigeon_timeouts_total{kind=\"idle\"}"),
        bodies_incomplete: metric("pigeon_request_bodies_incomplete_total"),
    };
    let fmt = |m: Option<f64>| m.map_or_else(|| "n/a".to_string(), |m| format!("{m:.1} MiB"));
    println!(
        "well-formed: {} ok, {} failed {:?} {:?}",
        report.well_formed_ok, report.well_formed_failed, small_report.failed, large_report.failed
    );
    println!(
        "misbehaving: {} attempts; server timeouts: header {}, body {}, idle {}; bodies cut off: {}",
        report.misbehaving_attempts,
        report.timeouts_header,
        report.timeouts_body,
        report.timeouts_idle,
        report.bodies_incomplete
    );
    println!(
        "server RSS: {} after 10 s, {} at the end, {} at most",
        fmt(report.server_rss_start_mib),
        fmt(report.server_rss_end_mib),
        fmt(report.server_rss_max_mib)
    );
    println!(
        "server RSS over the run: {}",
        rss_by_tenth(&samples, duration.as_secs_f64())
    );
    if let Some(first) = small_report.first_failure.or(large_report.first_failure) {
        anyhow::bail!(
            "{} well-formed requests failed; first: {first}",
            report.well_formed_failed
        );
    }
    Ok(report)
}

/// The server's RSS at each tenth of the run ("60 s 98.1 MiB, ..."): flat
/// after the pools fill, or growing, which the start and end alone do not tell.
fn rss_by_tenth(samples: &[(f64, f64)], seconds: f64) -> String {
    (1..=10)
        .filter_map(|k| {
            let at = seconds * f64::from(k) / 10.0;
            samples
                .iter()
                .rev()
                .find(|(t, _)| *t <= at)
                .map(|(t, mib)| format!("{t:.0} s {mib:.1} MiB"))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The 2,560-item batches the EasyR1-like soak clients send.
pub fn easyr1_shots(items: &[serde_json::Value]) -> anyhow::Result<Vec<Shot>> {
    items
        .chunks(2560)
        .map(|chunk| {
            Ok(Shot {
                path: "/v1/rewards",
                body: Bytes::from(serde_json::to_vec(&serde_json::json!({ "items": chunk }))?),
            })
        })
        .collect()
}
