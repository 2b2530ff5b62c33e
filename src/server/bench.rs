//! `pigeon bench reward`: the reward server's speed, measured on loopback.
//!
//! 1. throughput of `POST /v1/rewards` with 2,560-item batches;
//! 2. latency percentiles of one such batch with 8 concurrent clients;
//! 3. the ratio to the pure-Python reference scorer scoring the same items
//!    in-process, measured in the same run.
//!
//! With `--load` it instead holds many connections for a while and counts
//! failures (the load test's scenario, at a chosen size).

use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use axum::body::Bytes;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::load::{self, Shot};
use super::workload::{self, GOLDEN_PATH};
use super::{ServerConfig, serve};

/// Settings of the reward benchmark.
#[derive(Debug, Clone, Args)]
pub struct RewardBenchArgs {
    /// Golden vectors whose ground truths the generated items use.
    #[arg(long, default_value = GOLDEN_PATH)]
    pub golden: PathBuf,
    /// Items per batch (EasyR1 sends rollout_batch_size x n = 512 x 5).
    #[arg(long, default_value_t = 2560)]
    pub batch: usize,
    /// Words of reasoning per response (230 words ~ 300 tokens).
    #[arg(long, default_value_t = 230)]
    pub reasoning_words: usize,
    /// Distinct batches generated (cycled through by the clients).
    #[arg(long, default_value_t = 4)]
    pub distinct_batches: usize,
    /// Seconds of the throughput phase.
    #[arg(long, default_value_t = 6.0)]
    pub seconds: f64,
    /// Concurrent clients in the throughput phase.
    #[arg(long, default_value_t = 2)]
    pub throughput_clients: usize,
    /// Concurrent clients in the latency phase.
    #[arg(long, default_value_t = 8)]
    pub latency_clients: usize,
    /// Batches each latency client sends and times.
    #[arg(long, default_value_t = 50)]
    pub latency_rounds: usize,
    /// Batches each latency client sends first, untimed: opening its
    /// connection and letting the clients fall into their steady rotation
    /// (they all start at the same instant).
    #[arg(long, default_value_t = 2)]
    pub warmup_rounds: usize,
    /// The pure-Python reference scorer to compare with.
    #[arg(long, default_value = "integrations/reference/pigeon_reference.py")]
    pub reference: PathBuf,
    /// Python interpreter for the reference scorer.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Skip the Python comparison.
    #[arg(long)]
    pub no_python: bool,
    /// Benchmark a running server at this base URL instead of starting one in-process.
    #[arg(long)]
    pub url: Option<String>,
    /// Async worker threads of the in-process server [default: one per core].
    #[arg(long)]
    pub server_threads: Option<usize>,
    /// Run the sustained-load scenario instead of the speed figures.
    #[arg(long)]
    pub load: bool,
    /// Connections held open in --load.
    #[arg(long, default_value_t = 200)]
    pub connections: usize,
    /// Seconds of --load.
    #[arg(long, default_value_t = 30.0)]
    pub load_seconds: f64,
    /// Run the soak instead: mixed traffic (the --load mix and 2,560-item
    /// batches) at --connections connections for --soak-seconds against a
    /// `pigeon serve` child process with its default deadlines and a token,
    /// --misbehaving of the clients misbehaving; the server's RSS at start
    /// and end. Not for CI (10 minutes by default).
    #[arg(long)]
    pub soak: bool,
    /// Seconds of --soak.
    #[arg(long, default_value_t = 600.0)]
    pub soak_seconds: f64,
    /// Share of the --soak clients that misbehave (slow, hanging up mid-body, garbage).
    #[arg(long, default_value_t = 0.05)]
    pub misbehaving: f64,
    /// Bearer token for --url, read from this environment variable.
    #[arg(long, value_name = "VAR")]
    pub token_env: Option<String>,
    /// Seed of the generated responses.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Also print the figures as one JSON line on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The figures a run produces.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RewardBenchReport {
    pub batch: usize,
    pub mean_response_bytes: f64,
    pub throughput_items_per_s: f64,
    pub throughput_batches: u64,
    pub single_client_p50_ms: f64,
    pub single_client_p99_ms: f64,
    pub latency_clients: usize,
    pub latency_p50_ms: f64,
    pub latency_p90_ms: f64,
    pub latency_p99_ms: f64,
    pub latency_max_ms: f64,
    pub latency_samples: usize,
    pub python_items_per_s: Option<f64>,
    pub speedup_vs_python: Option<f64>,
    /// Largest |server - reference| over the overall scores of the first batch.
    pub parity_max_abs_diff: Option<f64>,
}

/// The bearer token of `--token-env`, if given.
fn token(args: &RewardBenchArgs) -> anyhow::Result<Option<String>> {
    args.token_env
        .as_ref()
        .map(|var| std::env::var(var).with_context(|| format!("--token-env {var}: the variable is not set")))
        .transpose()
}

/// Run the benchmark (or the load scenario, or the soak) and print its figures.
pub fn run(args: &RewardBenchArgs) -> anyhow::Result<RewardBenchReport> {
    let targets = workload::load_targets(&args.golden)?;
    if args.soak {
        let small = load_shots(&targets, args.reasoning_words, args.seed)?;
        let items = workload::items(&targets, args.batch.max(1) * 2, args.reasoning_words, args.seed);
        let large = super::soak::easyr1_shots(&items)?;
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .context("starting the client runtime")?;
        let report = rt.block_on(super::soak::run(
            args.soak_seconds,
            args.connections,
            args.misbehaving.clamp(0.0, 0.5),
            small,
            large,
        ))?;
        if args.json {
            println!("{}", serde_json::to_string(&report)?);
        }
        return Ok(RewardBenchReport::default());
    }
    let server = match &args.url {
        Some(url) => Running::External(url.trim_end_matches('/').to_string()),
        None => Running::start(args.server_threads)?,
    };
    let client_rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the client runtime")?;
    let base = server.base_url();
    let result = if args.load {
        client_rt
            .block_on(run_load(args, &targets, &base))
            .map(|()| RewardBenchReport::default())
    } else {
        client_rt.block_on(run_speed(args, &targets, &base))
    };
    drop(client_rt);
    server.stop();
    let report = result?;
    if args.json && !args.load {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(report)
}

async fn run_speed(
    args: &RewardBenchArgs,
    targets: &[workload::Target],
    base: &str,
) -> anyhow::Result<RewardBenchReport> {
    anyhow::ensure!(
        args.batch > 0 && args.distinct_batches > 0,
        "--batch and --distinct-batches must be positive"
    );
    let n_items = args.batch * args.distinct_batches;
    let items = workload::items(targets, n_items, args.reasoning_words, args.seed);
    let mean_response_bytes = items
        .iter()
        .map(|i| i["response"].as_str().map_or(0, str::len))
        .sum::<usize>() as f64
        / n_items as f64;
    let bodies: Vec<Bytes> = items
        .chunks(args.batch)
        .map(|chunk| serde_json::to_vec(&serde_json::json!({ "items": chunk })).map(Bytes::from))
        .collect::<Result<_, _>>()?;
    println!(
        "pigeon bench reward: {} items/batch, {:.0} bytes/response on average, {} distinct batches, server {}",
        args.batch, mean_response_bytes, args.distinct_batches, base
    );
    let mut headers = reqwest::header::HeaderMap::new();
    if let Some(token) = token(args)? {
        headers.insert(reqwest::header::AUTHORIZATION, format!("Bearer {token}").parse()?);
    }
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(120))
        .default_headers(headers)
        .build()?;
    let url = format!("{base}/v1/rewards");

    // Warm-up, and the first batch's scores for the parity check.
    let first = post_batch(&client, &url, &bodies[0]).await?;
    for body in bodies.iter().skip(1) {
        post_batch(&client, &url, body).await?;
    }

    // (1) Throughput.
    let seconds = Duration::from_secs_f64(args.seconds.max(0.5));
    let bar = progress(seconds.as_secs(), "throughput (s)");
    let started = Instant::now();
    let mut tasks = Vec::new();
    for c in 0..args.throughput_clients.max(1) {
        let (client, url, bodies) = (client.clone(), url.clone(), bodies.clone());
        tasks.push(tokio::spawn(async move {
            let mut done = 0u64;
            let mut i = c;
            while started.elapsed() < seconds {
                post_batch(&client, &url, &bodies[i % bodies.len()]).await?;
                i += 1;
                done += 1;
            }
            anyhow::Ok(done)
        }));
    }
    let ticker = tokio::spawn({
        let bar = bar.clone();
        async move {
            while started.elapsed() < seconds {
                bar.set_position(started.elapsed().as_secs());
                tokio::time::sleep(Duration::from_millis(250)).await;
            }
        }
    });
    let mut batches = 0;
    for t in tasks {
        batches += t.await??;
    }
    let elapsed = started.elapsed().as_secs_f64();
    ticker.abort();
    bar.finish_and_clear();
    let throughput = (batches as usize * args.batch) as f64 / elapsed;
    println!(
        "throughput : {throughput:>10.0} items/s  ({batches} batches of {} in {elapsed:.2} s, {} clients)",
        args.batch,
        args.throughput_clients.max(1)
    );

    // (2a) Service time: one client, one batch at a time.
    let mut alone = Vec::with_capacity(args.latency_rounds);
    for r in 0..args.latency_rounds.max(1) {
        let t = Instant::now();
        post_batch(&client, &url, &bodies[r % bodies.len()]).await?;
        alone.push(t.elapsed().as_secs_f64() * 1e3);
    }
    alone.sort_by(f64::total_cmp);
    println!(
        "latency 1  : p50 {:.1} ms, p99 {:.1} ms  ({} batches of {}, one client)",
        percentile(&alone, 0.50),
        percentile(&alone, 0.99),
        alone.len(),
        args.batch
    );

    // (2b) Latency with concurrent clients.
    let clients = args.latency_clients.max(1);
    let bar = progress((clients * args.latency_rounds) as u64, "latency (batches)");
    let mut tasks = Vec::new();
    for c in 0..clients {
        let (client, url, bodies, rounds, bar) = (
            client.clone(),
            url.clone(),
            bodies.clone(),
            args.latency_rounds,
            bar.clone(),
        );
        let warmup = args.warmup_rounds;
        tasks.push(tokio::spawn(async move {
            for r in 0..warmup {
                post_batch(&client, &url, &bodies[(c + r) % bodies.len()]).await?;
            }
            let mut samples = Vec::with_capacity(rounds);
            for r in 0..rounds {
                let t = Instant::now();
                post_batch(&client, &url, &bodies[(c + r) % bodies.len()]).await?;
                samples.push(t.elapsed().as_secs_f64() * 1e3);
                bar.inc(1);
            }
            anyhow::Ok(samples)
        }));
    }
    let mut latencies = Vec::new();
    for t in tasks {
        latencies.extend(t.await??);
    }
    bar.finish_and_clear();
    latencies.sort_by(f64::total_cmp);
    let pct = |p: f64| percentile(&latencies, p);
    println!(
        "latency {clients:<3}: p50 {:.1} ms, p90 {:.1} ms, p99 {:.1} ms, max {:.1} ms  ({} batches of {}, {clients} concurrent clients)",
        pct(0.50),
        pct(0.90),
        pct(0.99),
        latencies.last().copied().unwrap_or(0.0),
        latencies.len(),
        args.batch
    );

    let mut report = RewardBenchReport {
        batch: args.batch,
        mean_response_bytes,
        throughput_items_per_s: throughput,
        throughput_batches: batches,
        single_client_p50_ms: percentile(&alone, 0.50),
        single_client_p99_ms: percentile(&alone, 0.99),
        latency_clients: clients,
        latency_p50_ms: pct(0.50),
        latency_p90_ms: pct(0.90),
        latency_p99_ms: pct(0.99),
        latency_max_ms: latencies.last().copied().unwrap_or(0.0),
        latency_samples: latencies.len(),
        ..Default::default()
    };

    // (3) The pure-Python reference on the same items.
    if !args.no_python {
        let baseline = python_baseline(args, &items)?;
        let ratio = throughput / baseline.items_per_s;
        let parity = first
            .iter()
            .zip(&baseline.first_overall)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        println!(
            "python ref : {:>10.0} items/s  ({} items in {:.2} s, in-process, {})",
            baseline.items_per_s,
            baseline.items,
            baseline.seconds,
            args.reference.display()
        );
        println!("speed-up   : {ratio:.1}x the pure-Python reference (server over HTTP vs Python in-process)");
        println!("parity     : max |server - reference| over the first batch's overall = {parity:.2e}");
        report.python_items_per_s = Some(baseline.items_per_s);
        report.speedup_vs_python = Some(ratio);
        report.parity_max_abs_diff = Some(parity);
    }
    Ok(report)
}

async fn run_load(args: &RewardBenchArgs, targets: &[workload::Target], base: &str) -> anyhow::Result<()> {
    let shots = Arc::new(load_shots(targets, args.reasoning_words, args.seed)?);
    println!(
        "pigeon bench reward --load: {} connections for {:.0} s against {base}",
        args.connections, args.load_seconds
    );
    let report = load::hold(
        base,
        shots,
        args.connections,
        Duration::from_secs_f64(args.load_seconds),
        u64::MAX,
        token(args)?,
    )
    .await?;
    let total = report.ok + report.failures();
    println!(
        "load       : {} requests in {:.1} s ({:.0}/s), {} failed {:?}",
        total,
        report.elapsed.as_secs_f64(),
        total as f64 / report.elapsed.as_secs_f64(),
        report.failures(),
        report.failed
    );
    if let Some(first) = &report.first_failure {
        anyhow::bail!("{} requests failed; first: {first}", report.failures());
    }
    Ok(())
}

/// The request mix of the load scenario: single items (verl), 8-item
/// batches (TRL ranks) and length-1 OpenRLHF queries.
pub fn load_shots(targets: &[workload::Target], reasoning_words: usize, seed: u64) -> anyhow::Result<Vec<Shot>> {
    let items = workload::items(targets, 240, reasoning_words, seed);
    let mut shots = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let shot = match i % 3 {
            0 => Shot {
                path: "/v1/reward",
                body: Bytes::from(serde_json::to_vec(item)?),
            },
            1 => {
                let batch: Vec<_> = items.iter().cycle().skip(i).take(8).collect();
                Shot {
                    path: "/v1/rewards",
                    body: Bytes::from(serde_json::to_vec(&serde_json::json!({ "items": batch }))?),
                }
            }
            _ => {
                let query = format!(
                    "<|im_start|>user\n<|vision_start|>{}<|vision_end|>Pick a marker.<|im_end|>\n<|im_start|>assistant\n{}<|im_end|>",
                    "<|image_pad|>".repeat(64),
                    item["response"].as_str().unwrap_or("")
                );
                let body = serde_json::json!({"query": [query], "prompts": ["Pick a marker."], "labels": [item["ground_truth"]]});
                Shot {
                    path: "/get_reward",
                    body: Bytes::from(serde_json::to_vec(&body)?),
                }
            }
        };
        shots.push(shot);
    }
    Ok(shots)
}

async fn post_batch(client: &reqwest::Client, url: &str, body: &Bytes) -> anyhow::Result<Vec<f64>> {
    let response = client
        .post(url)
        .header("content-type", "application/json")
        .body(body.clone())
        .send()
        .await
        .with_context(|| format!("POST {url}"))?;
    let status = response.status();
    let bytes = response.bytes().await?;
    anyhow::ensure!(
        status.is_success(),
        "POST {url}: {status} {}",
        String::from_utf8_lossy(&bytes)
    );
    #[derive(serde::Deserialize)]
    struct Overall {
        overall: f64,
    }
    #[derive(serde::Deserialize)]
    struct Results {
        results: Vec<Overall>,
    }
    let parsed: Results = serde_json::from_slice(&bytes)?;
    Ok(parsed.results.into_iter().map(|r| r.overall).collect())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg:>18} [{bar:30}] {pos}/{len}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// The Python baseline's figures.
struct Baseline {
    items: usize,
    seconds: f64,
    items_per_s: f64,
    first_overall: Vec<f64>,
}

/// Time the reference scorer on `items`, in one Python process, on one core
/// (it is single-threaded), after one warm-up pass.
fn python_baseline(args: &RewardBenchArgs, items: &[serde_json::Value]) -> anyhow::Result<Baseline> {
    anyhow::ensure!(
        args.reference.is_file(),
        "reference scorer {} not found (run from the repository root, or pass --reference / --no-python)",
        args.reference.display()
    );
    let path = std::env::temp_dir().join(format!("pigeon-bench-{}.jsonl", std::process::id()));
    let mut text = String::with_capacity(items.len() * 1600);
    for item in items {
        text.push_str(&serde_json::to_string(item)?);
        text.push('\n');
    }
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    let output = Command::new(&args.python)
        .arg("-c")
        .arg(PYTHON_BASELINE)
        .arg(&args.reference)
        .arg(&path)
        .arg(args.batch.to_string())
        .output()
        .with_context(|| format!("running {}", args.python));
    let _ = std::fs::remove_file(&path);
    let output = output?;
    anyhow::ensure!(
        output.status.success(),
        "reference scorer failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    #[derive(serde::Deserialize)]
    struct Out {
        items: usize,
        seconds: f64,
        first_overall: Vec<f64>,
    }
    let out: Out = serde_json::from_slice(&output.stdout).context("reading the reference scorer's figures")?;
    Ok(Baseline {
        items: out.items,
        seconds: out.seconds,
        items_per_s: out.items as f64 / out.seconds,
        first_overall: out.first_overall,
    })
}

/// Loads the reference module by path, scores every item once to warm up,
/// then times a second pass and prints {items, seconds, first_overall}.
const PYTHON_BASELINE: &str = r#"
import importlib.util, json, sys, time
spec = importlib.util.spec_from_file_location("pigeon_reference", sys.argv[1])
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
items = [json.loads(line) for line in open(sys.argv[2], encoding="utf-8")]
batch = int(sys.argv[3])
def gt_text(gt):
    return gt if isinstance(gt, str) else json.dumps(gt)
pairs = [(it["response"], gt_text(it["ground_truth"])) for it in items]
score = ref.score
def run():
    return [score(r, g)["overall"] for r, g in pairs]
first = run()[:batch]
t = time.perf_counter()
run()
seconds = time.perf_counter() - t
print(json.dumps({"items": len(pairs), "seconds": seconds, "first_overall": first}))
"#;

/// The server the benchmark talks to.
enum Running {
    InProcess {
        base: String,
        stop: tokio::sync::oneshot::Sender<()>,
        thread: std::thread::JoinHandle<anyhow::Result<()>>,
    },
    External(String),
}

impl Running {
    fn start(threads: Option<usize>) -> anyhow::Result<Self> {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").context("binding a loopback port")?;
        listener.set_nonblocking(true)?;
        let base = format!("http://{}", listener.local_addr()?);
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new().name("bench-server".into()).spawn(move || {
            let mut builder = tokio::runtime::Builder::new_multi_thread();
            builder.enable_all();
            if let Some(n) = threads {
                builder.worker_threads(n.max(1));
            }
            let rt = builder.build()?;
            rt.block_on(async move {
                let listener = tokio::net::TcpListener::from_std(listener)?;
                let config = ServerConfig::default();
                serve(listener, &config, async move {
                    let _ = stopped.await;
                })
                .await
            })
        })?;
        Ok(Running::InProcess { base, stop, thread })
    }

    fn base_url(&self) -> String {
        match self {
            Running::InProcess { base, .. } | Running::External(base) => base.clone(),
        }
    }

    fn stop(self) {
        if let Running::InProcess { stop, thread, .. } = self {
            let _ = stop.send(());
            match thread.join() {
                Ok(Err(e)) => tracing::warn!("bench server: {e:#}"),
                Err(_) => tracing::warn!("bench server thread panicked"),
                Ok(Ok(())) => {}
            }
        }
    }
}
