//! `pigeon bench eval`: what checkpoint validation costs besides the model.
//!
//! - `decision_overhead_640x480_4img` (target 20 ms): the agent's own work
//!   in a step that asks a decision with 4 images, at 640 x 480: maps, PoIs,
//!   choosing and drawing the views with their markers, the prompt, the
//!   JPEG + base64 request body, sending it and reading the answer, as CPU
//!   time of the episode's thread (`CLOCK_THREAD_CPUTIME_ID`: what one core
//!   spends, whatever else the machine runs; the server runs on its own
//!   thread and waiting for it costs none). The real simulator and agent
//!   (procedural houses, one thread), the real `vlm` policy and client, a
//!   local server that answers at once. `_wall` is the same step's wall
//!   time with the HTTP round trip taken out; `_all` every decision,
//!   whatever its image count; `decision_agent_640x480_4img` without the
//!   request encoding; `encode_640x480_4img` the request body alone;
//!   `plain_step_640x480` a step without a decision, for scale.
//! - `in_flight_200ms_K`: the real `pigeon eval` runner against a local
//!   server that answers after 200 ms (`--delay-ms`), with `max_in_flight`
//!   K (`--in-flight`): the requests
//!   in flight sampled every 50 ms from the first request on while every
//!   worker still had an episode (the run's tail, when fewer episodes than
//!   workers remain, is left out),
//!   as a share of K: 100 % means the endpoint, not the agent, sets the pace.
//!
//! The test server is axum on a loopback port, speaking the chat-completions
//! wire format (`GET /v1/models`, `POST /v1/chat/completions` answering
//! `<answer>1</answer>` with `usage`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;

use super::bench_agent::Figure;
use crate::agent::prompts::Prompts;
use crate::agent::{Agent, AgentConfig, Decision, Policy, Reply};
use crate::cli::scene_input::single_scene;
use crate::codec::ImageEncoding;
use crate::eval::{EvalConfig, EvalRequest};
use crate::policy::vlm::{VlmClient, VlmConfig, VlmPolicy, chat_body};
use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::sim::episode::{Episode, write_episodes};
use crate::sim::motion::{MotionConfig, MotionModel};
use crate::sim::render::SceneMesh;
use crate::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use crate::sim::{Env, EnvConfig};
use crate::truth::{GroundTruth, TruthConfig};

/// Arguments of `pigeon bench eval`.
#[derive(Debug, Args)]
pub struct EvalBenchArgs {
    /// Decisions with 4 images to time (episodes are played until there are
    /// this many, or --max-episodes).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..))]
    pub decisions: u64,
    /// Most episodes the overhead benchmark plays.
    #[arg(long, default_value_t = 120)]
    pub max_episodes: usize,
    /// The slow server's time to answer, milliseconds.
    #[arg(long, default_value_t = 200)]
    pub delay_ms: u64,
    /// `max_in_flight` values of the concurrency runs.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    pub in_flight: Vec<usize>,
    /// Episodes of each concurrency run.
    #[arg(long, default_value_t = 24)]
    pub episodes: usize,
    /// Image encodings of the request to time, side by side in one run (the
    /// first is the `[vlm]` default, PNG; the others get their name as a
    /// suffix).
    #[arg(long, value_delimiter = ',', default_value = "png,jpeg")]
    pub encodings: Vec<ImageEncoding>,
    /// Run only the figures whose name contains this text.
    #[arg(long)]
    pub only: Option<String>,
}

/// Procedural houses the episodes come from.
const SCENE_SEEDS: [u64; 3] = [3, 20, 21];

pub fn run(args: &EvalBenchArgs) -> Result<()> {
    let wanted = |name: &str| args.only.as_deref().is_none_or(|o| name.contains(o));
    let mut figures = Vec::new();
    if wanted("decision_overhead") || wanted("encode") || wanted("plain_step") {
        let server = TestServer::start(Duration::ZERO)?;
        for (k, &encoding) in args.encodings.iter().enumerate() {
            let suffix = if k == 0 {
                String::new()
            } else {
                format!("_{}", encoding.foxglove_format())
            };
            figures.extend(decision_overhead(
                &server.url,
                encoding,
                &suffix,
                args.decisions as usize,
                args.max_episodes,
            )?);
        }
    }
    for &k in &args.in_flight {
        let name = format!("in_flight_{}ms_{k}", args.delay_ms);
        if wanted(&name) {
            let server = TestServer::start(Duration::from_millis(args.delay_ms))?;
            figures.push(in_flight(&server.url, name, k, args.episodes, args.delay_ms)?);
        }
    }
    for f in &figures {
        let verdict = match f.target_ms {
            Some(t) if f.median_ms <= t => format!("target {t} ms ok"),
            Some(t) => format!("target {t} ms OVER TARGET"),
            None => String::new(),
        };
        eprintln!(
            "{:<32} median {:>8.3}  p90 {:>8.3}  max {:>8.3}  ({} samples)  {verdict}  [{}]",
            f.name, f.median_ms, f.p90_ms, f.max_ms, f.samples, f.detail
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

/// Episodes from the procedural houses, with their `scene_path`.
fn sample_episodes(per_scene: usize) -> Result<Vec<Episode>> {
    let mut all = Vec::new();
    for seed in SCENE_SEEDS {
        let scene = try_generate(seed, &ProceduralConfig::default())?;
        let truth = GroundTruth::build(&scene, &TruthConfig::default())?;
        let motion = MotionModel::new(&scene, MotionConfig::default())?;
        let config = SamplerConfig::default();
        let mut balance = CategoryBalance::new(&config.categories, seed);
        let episodes = SceneSampler {
            scene: &scene,
            scene_path: Some(format!("procedural:{seed}")),
            world: &truth,
            motion: &motion,
        }
        .sample(per_scene, &config, seed, &mut balance, || {})
        .episodes;
        all.extend(episodes);
    }
    anyhow::ensure!(!all.is_empty(), "the benchmark houses gave no episodes");
    Ok(all)
}

/// CPU time the calling thread has used.
#[cfg(unix)]
fn thread_cpu() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
    if ok {
        Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
    } else {
        Duration::ZERO
    }
}

#[cfg(not(unix))]
fn thread_cpu() -> Duration {
    Duration::ZERO
}

/// The `vlm` policy with the time of each request taken out.
struct Timed {
    inner: VlmPolicy,
    config: VlmConfig,
    /// This step's HTTP round trips and extra body encodings (wall), and
    /// the extra encodings' CPU time.
    step_outside: Duration,
    step_extra_cpu: Duration,
    step_images: Option<usize>,
    encode_4img_ms: Vec<f64>,
}

impl Policy for Timed {
    fn decide(&mut self, decision: &Decision) -> Reply {
        // the body once more, timed on its own (and taken out again below)
        let (t, c) = (Instant::now(), thread_cpu());
        let body = chat_body(&self.config, decision);
        let (encode, encode_cpu) = (t.elapsed(), thread_cpu().saturating_sub(c));
        drop(body);
        if decision.images.len() == 4 {
            self.encode_4img_ms.push(encode_cpu.as_secs_f64() * 1e3);
        }
        let (reply, outcome) = self.inner.decide_traced(decision);
        self.step_outside += encode + outcome.latency.unwrap_or_default();
        self.step_extra_cpu += encode_cpu;
        self.step_images = Some(decision.images.len());
        reply
    }
}

fn decision_overhead(
    url: &str,
    encoding: ImageEncoding,
    suffix: &str,
    wanted: usize,
    max_episodes: usize,
) -> Result<Vec<Figure>> {
    let episodes = sample_episodes(max_episodes.div_ceil(SCENE_SEEDS.len()).max(1))?;
    let config = VlmConfig {
        endpoint: url.to_string(),
        model: TestServer::MODEL.to_string(),
        image_encoding: encoding,
        ..VlmConfig::default()
    };
    let client = Arc::new(VlmClient::new(config.clone())?);
    let env_config = EnvConfig::default();
    let (w, h) = (env_config.camera.width, env_config.camera.height);
    let prompts = Prompts::builtin();
    let mut by_images: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
    let (mut plain, mut encode_4img, mut agent_4img, mut wall_4img) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut played = 0;
    let mut loaded: Option<(String, Env)> = None;
    for episode in episodes.iter().take(max_episodes) {
        if by_images.get(&4).map_or(0, Vec::len) >= wanted {
            break;
        }
        let path = episode.scene_path.clone().unwrap_or_default();
        if loaded.as_ref().is_none_or(|(p, _)| *p != path) {
            let scene = single_scene(&path)?.load()?;
            let truth = GroundTruth::build(&scene, &TruthConfig::default())?;
            let mesh = Arc::new(SceneMesh::build(&scene));
            loaded = Some((
                path.clone(),
                Env::new(Arc::new(scene), Arc::new(truth), mesh, &env_config)?,
            ));
        }
        let env = &mut loaded.as_mut().expect("loaded above").1;
        played += 1;
        let mut agent = Agent::new(
            AgentConfig::default(),
            env.body(),
            episode.goal_category,
            prompts.clone(),
        );
        let mut policy = Timed {
            inner: VlmPolicy::new(client.clone()),
            config: config.clone(),
            step_outside: Duration::ZERO,
            step_extra_cpu: Duration::ZERO,
            step_images: None,
            encode_4img_ms: Vec::new(),
        };
        env.reset(episode)
            .with_context(|| format!("episode {}", episode.episode_id))?;
        loop {
            policy.step_outside = Duration::ZERO;
            policy.step_extra_cpu = Duration::ZERO;
            policy.step_images = None;
            let encoded_before = policy.encode_4img_ms.len();
            let (t, c) = (Instant::now(), thread_cpu());
            let command = agent.act(&env.observation(), &mut policy);
            let cpu = thread_cpu().saturating_sub(c).saturating_sub(policy.step_extra_cpu);
            let wall = t.elapsed().saturating_sub(policy.step_outside);
            let ms = |d: Duration| d.as_secs_f64() * 1e3;
            match policy.step_images {
                Some(n) => {
                    by_images.entry(n).or_default().push(ms(cpu));
                    if n == 4 {
                        wall_4img.push(ms(wall));
                        // the policy encoded its body as long as the timed copy did
                        let encode: f64 = policy.encode_4img_ms[encoded_before..].iter().sum();
                        agent_4img.push(ms(cpu) - encode);
                    }
                }
                None => plain.push(ms(cpu)),
            }
            env.step(command)?;
            if env.ended().is_some() {
                break;
            }
        }
        encode_4img.extend(policy.encode_4img_ms);
    }
    let four = by_images.get(&4).cloned().unwrap_or_default();
    anyhow::ensure!(
        !four.is_empty(),
        "no decision with 4 images in {played} episodes; raise --max-episodes"
    );
    let all: Vec<f64> = by_images.values().flatten().copied().collect();
    let counts: Vec<String> = by_images
        .iter()
        .map(|(k, v)| format!("{k} image(s): {}", v.len()))
        .collect();
    let context = format!(
        "{played} episodes of procedural:{:?}, one thread, a local server answering at once",
        SCENE_SEEDS
    );
    Ok(vec![
        Figure::from_ms(
            format!("decision_overhead_{w}x{h}_4img{suffix}"),
            four,
            Some(20.0),
            format!(
                "CPU time of Agent::act of a step asking a 4-image decision, request encoding and sending included; {context}"
            ),
        ),
        Figure::from_ms(
            format!("decision_overhead_{w}x{h}_4img_wall{suffix}"),
            wall_4img,
            None,
            "the same step's wall time, the HTTP round trip taken out (the machine's load shows here)".into(),
        ),
        Figure::from_ms(
            format!("decision_overhead_{w}x{h}_all{suffix}"),
            all,
            None,
            format!("CPU time of every decision step; {}", counts.join(", ")),
        ),
        Figure::from_ms(
            format!("decision_agent_{w}x{h}_4img{suffix}"),
            agent_4img,
            None,
            "CPU time of the 4-image step without the request encoding: maps, PoIs, views drawn, markers, prompt"
                .into(),
        ),
        Figure::from_ms(
            format!("encode_{w}x{h}_4img{suffix}"),
            encode_4img,
            None,
            format!("CPU time of chat_body alone: 4 images ({encoding:?}), base64, the JSON body"),
        ),
        Figure::from_ms(
            format!("plain_step_{w}x{h}{suffix}"),
            plain,
            None,
            "CPU time of Agent::act of a step without a decision, for scale".into(),
        ),
    ])
}

fn in_flight(url: &str, name: String, k: usize, episodes: usize, delay_ms: u64) -> Result<Figure> {
    let dir = std::env::temp_dir().join(format!("pigeon-bench-eval-{}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)?;
    let mut sampled = sample_episodes(episodes.div_ceil(SCENE_SEEDS.len()))?;
    sampled.truncate(episodes);
    let file = dir.join("episodes.jsonl");
    write_episodes(&file, &sampled)?;
    let mut config = EvalConfig::default();
    config.vlm.endpoint = url.to_string();
    config.vlm.model = TestServer::MODEL.to_string();
    config.vlm.max_in_flight = k;
    let started = Instant::now();
    let outcome = crate::eval::run(EvalRequest {
        episodes_path: file,
        out: dir.join("out"),
        agent: AgentConfig::default(),
        prompts: Prompts::builtin(),
        env: EnvConfig::default(),
        seed: 0,
        record: false,
        resume: false,
        load_scene: &|p| single_scene(p)?.load(),
        config: config.clone(),
    })?;
    let wall = started.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    // from the first request (scenes load and episodes start before it) to
    // the tail (fewer episodes left than workers)
    let first = outcome.in_flight_samples.iter().position(|&(n, _)| n > 0).unwrap_or(0);
    let steady: Vec<f64> = outcome.in_flight_samples[first..]
        .iter()
        .filter(|(_, tail)| !*tail)
        .map(|&(n, _)| 100.0 * n as f64 / k as f64)
        .collect();
    anyhow::ensure!(!steady.is_empty(), "{name}: the run was too short to sample");
    let mean = steady.iter().sum::<f64>() / steady.len() as f64;
    let full = steady.iter().filter(|&&p| p >= 100.0).count() as f64 / steady.len() as f64;
    let calls = outcome.report.calls.as_ref().map_or(0, |c| c.calls);
    let mut figure = Figure::from_ms(
        name,
        steady,
        None,
        format!(
            "requests in flight as % of max_in_flight {k} ({} episodes at once), sampled from the first request while every worker had an episode: \
             mean {mean:.0} %, at {k} {:.0} % of the time; {} episodes, {calls} calls in {wall:.1} s = {:.1} calls/s \
             (the server's ceiling {:.1}/s)",
            config.episodes_in_flight(),
            100.0 * full,
            outcome.played,
            calls as f64 / wall,
            k as f64 * 1e3 / delay_ms.max(1) as f64,
        ),
    );
    figure.target_ms = None;
    Ok(figure)
}

/// A chat-completions server on a loopback port, answering after `delay`.
struct TestServer {
    url: String,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl TestServer {
    const MODEL: &'static str = "bench-model";

    fn start(delay: Duration) -> Result<TestServer> {
        use axum::Router;
        use axum::routing::{get, post};

        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()?;
        let listener = runtime.block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))?;
        let url = format!("http://{}", listener.local_addr()?);
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let app = Router::new()
            .route(
                "/v1/models",
                get(|| async { axum::Json(serde_json::json!({"object": "list", "data": [{"id": TestServer::MODEL}]})) }),
            )
            .route(
                "/v1/chat/completions",
                post(move |_body: axum::body::Bytes| async move {
                    tokio::time::sleep(delay).await;
                    axum::Json(serde_json::json!({
                        "id": "bench", "object": "chat.completion", "model": TestServer::MODEL,
                        "choices": [{"index": 0, "finish_reason": "stop",
                                     "message": {"role": "assistant", "content": "<think>bench</think><answer>1</answer>"}}],
                        "usage": {"prompt_tokens": 1000, "completion_tokens": 8, "total_tokens": 1008},
                    }))
                })
                .layer(axum::extract::DefaultBodyLimit::max(64 << 20)),
            );
        let thread = std::thread::spawn(move || {
            runtime.block_on(async move {
                let _ = axum::serve(listener, app)
                    .with_graceful_shutdown(async {
                        let _ = rx.await;
                    })
                    .await;
            });
        });
        Ok(TestServer {
            url,
            shutdown: Some(tx),
            thread: Some(thread),
        })
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
