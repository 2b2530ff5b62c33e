//! Load smoke test: 200 concurrent keep-alive connections for 3 s against the
//! real server on loopback, mixing the three scoring protocols; not one
//! request may fail. Bounded in time (3 s, PIGEON_LOAD_SECS to change) and in
//! count (2,000,000 requests). The long run (30 s) is a benchmark,
//! `pigeon bench reward --load`, with its figures in docs/benchmarks.md: 30 s
//! in every `cargo test` cost more than they found.

use std::sync::Arc;
use std::time::Duration;

use pigeon::server::bench::load_shots;
use pigeon::server::{self, ServerConfig, load, workload};

#[test]
fn server_two_hundred_connections_without_a_failure() {
    let seconds: f64 = std::env::var("PIGEON_LOAD_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(workload::GOLDEN_PATH);
    let targets = workload::load_targets(&golden).unwrap();
    let shots = Arc::new(load_shots(&targets, 230, 11).unwrap());

    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server_thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            server::serve(listener, &ServerConfig::default(), async move {
                let _ = stopped.await;
            })
            .await
        })
    });

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let report = rt
        .block_on(load::hold(
            &base,
            shots,
            200,
            Duration::from_secs_f64(seconds),
            2_000_000,
            None,
        ))
        .unwrap();
    stop.send(()).unwrap();
    server_thread.join().unwrap().unwrap();

    let total = report.ok + report.failures();
    eprintln!(
        "load: {total} requests over {} connections in {:.1} s ({:.0}/s), failures {:?}",
        report.connections,
        report.elapsed.as_secs_f64(),
        total as f64 / report.elapsed.as_secs_f64(),
        report.failed
    );
    assert_eq!(
        report.failures(),
        0,
        "failed requests {:?}; first: {:?}",
        report.failed,
        report.first_failure
    );
    assert!(report.ok >= 200, "only {} requests completed", report.ok);
    assert!(
        report.elapsed >= Duration::from_secs_f64(seconds),
        "stopped early after {:?}",
        report.elapsed
    );
}
