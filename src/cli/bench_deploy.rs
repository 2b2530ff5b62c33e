//! `pigeon bench deploy`: the step API's latency for a step without a
//! decision, over real HTTP to an in-process deploy server. The frames are a
//! simulated robot's (a procedural house at 640 x 480, colour as JPEG q90,
//! depth as a 16-bit PNG in millimetres at the same size, the simulated
//! detector's detections sent by the "robot"), so each step pays what a
//! robot's would: body parsing, base64, image decoding, the agent's maps,
//! PoIs and planning. One session posting back to back, then 8 sessions at
//! once, each paced as a robot is (it has to move between steps). A
//! session's first step, which allocates its maps, is not counted.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use base64::Engine;
use clap::Args;
use serde_json::{Value, json};

use crate::agent::prompts::Prompts;
use crate::agent::{Agent, AgentConfig, Intrinsics, Label};
use crate::deploy::{DeployConfig, DeployState};
use crate::policy::RandomPolicy;

#[derive(Debug, Args)]
pub struct DeployBenchArgs {
    /// Frames of the simulated walk each session posts.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(20..))]
    pub steps: u64,
    /// Sessions at once in the concurrent run.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub sessions: u64,
    /// Steps per second each robot of the concurrent run posts (a robot
    /// moves between two observations).
    #[arg(long, default_value_t = 5.0)]
    pub rate_hz: f64,
    /// Depth image size is the colour size divided by this (1: 640 x 480).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub depth_downscale: u32,
    /// Server async worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

/// One timed step.
#[derive(Debug, Clone, Copy)]
struct Sample {
    round_trip_ms: f64,
    decode_ms: f64,
    act_ms: f64,
}

fn camera(k: &Intrinsics) -> Value {
    json!({"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy})
}

/// A simulated walk's step bodies and the session's opening.
fn frames(steps: usize, depth_downscale: u32) -> Result<(Value, Vec<Vec<u8>>)> {
    use crate::scene::procedural::{ProceduralConfig, try_generate};
    use crate::sim::motion::{MotionConfig, MotionModel};
    use crate::sim::render::SceneMesh;
    use crate::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
    use crate::sim::{Env, EnvConfig};
    use crate::truth::{GroundTruth, TruthConfig};

    let seed = 11;
    let scene = try_generate(seed, &ProceduralConfig::default())?;
    let truth = GroundTruth::build(&scene, &TruthConfig::default())?;
    let motion = MotionModel::new(&scene, MotionConfig::default())?;
    let sampler = SamplerConfig::default();
    let mut balance = CategoryBalance::new(&sampler.categories, seed);
    let episodes = SceneSampler {
        scene: &scene,
        scene_path: None,
        world: &truth,
        motion: &motion,
    }
    .sample(4, &sampler, seed, &mut balance, || {})
    .episodes;
    anyhow::ensure!(!episodes.is_empty(), "procedural:{seed} gave no episodes");
    let mesh = Arc::new(SceneMesh::build(&scene));
    let mut env_config = EnvConfig::default();
    env_config.camera.sensor_downscale = depth_downscale;
    let mut env = Env::new(Arc::new(scene), Arc::new(truth), mesh, &env_config)?;
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut bodies = Vec::new();
    let mut open = Value::Null;
    for (e, episode) in episodes.iter().cycle().enumerate() {
        if bodies.len() >= steps {
            break;
        }
        let mut agent = Agent::new(
            AgentConfig::default(),
            env.body(),
            episode.goal_category,
            Prompts::builtin(),
        );
        let mut policy = RandomPolicy::new(e as u64);
        env.reset(episode).context("bench episode")?;
        while bodies.len() < steps {
            let obs = env.observation();
            let (dk, ck) = (obs.intrinsics, obs.rgb.intrinsics());
            if open.is_null() {
                let b = env.body();
                open = json!({
                    "goal": episode.goal_category.name(),
                    "depth_camera": camera(&dk),
                    "rgb_camera": camera(&ck),
                    "depth_range": {"min_m": dk.depth_min, "max_m": dk.depth_max},
                    "mount": {"height_m": b.camera_height},
                    "steps": {"forward_m": b.forward_step, "turn_deg": b.turn_angle_deg, "tilt_deg": b.tilt_angle_deg},
                    "label": "bench",
                });
            }
            let rgb =
                image::RgbImage::from_raw(ck.width, ck.height, obs.rgb.pixels(&obs.pose)).context("colour size")?;
            let jpeg = crate::codec::jpeg(&rgb, 90)?;
            let mm: Vec<u16> = obs.depth.iter().map(|d| (d * 1000.0).round() as u16).collect();
            let grey =
                image::ImageBuffer::<image::Luma<u16>, _>::from_raw(dk.width, dk.height, mm).context("depth size")?;
            let mut png = Vec::new();
            grey.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
            let detections: Vec<Value> = obs
                .detections
                .iter()
                .map(|d| {
                    json!({
                        "category": match d.label { Label::Stairs => "stairs", Label::Object(c) => c.name() },
                        "confidence": d.confidence,
                        "box": [d.mask.x0, d.mask.y0, d.mask.width, d.mask.height],
                        "rle": crate::deploy::decode::bits_rle(&d.mask.bits),
                    })
                })
                .collect();
            let p = obs.pose;
            let body = json!({
                "timestamp": bodies.len() as f64 * 0.2,
                "rgb": {"format": "jpeg", "data": b64.encode(jpeg)},
                "depth": {"format": "png16_mm", "data": b64.encode(png)},
                "pose": {"x": p.position[0], "y": p.position[1], "z": p.position[2], "yaw": p.yaw, "pitch": p.pitch},
                "detections": detections,
            });
            bodies.push(serde_json::to_vec(&body)?);
            let command = agent.act(&obs, &mut policy);
            if command == crate::agent::Command::Stop {
                break;
            }
            env.step(command)?;
            if env.ended().is_some() {
                break;
            }
        }
    }
    Ok((open, bodies))
}

/// One robot: open a session, post every frame (again while "wait"),
/// `period` apart; the timed steps that took a fresh observation and asked
/// no decision.
async fn robot(
    http: reqwest::Client,
    base: String,
    open: Value,
    bodies: Arc<Vec<Vec<u8>>>,
    period: Option<Duration>,
    offset: Duration,
) -> Result<Vec<Sample>> {
    let open_session = || async {
        let opened: Value = http
            .post(format!("{base}/v1/sessions"))
            .json(&open)
            .send()
            .await?
            .error_for_status()?
            .json()
            .await?;
        let id = opened["session"].as_str().context("no session id")?.to_string();
        anyhow::Ok(id)
    };
    let mut id = open_session().await?;
    let mut url = format!("{base}/v1/sessions/{id}/step");
    let mut first = 0;
    let mut samples = Vec::new();
    tokio::time::sleep(offset).await;
    let start = tokio::time::Instant::now();
    for (k, body) in bodies.iter().enumerate() {
        if let Some(p) = period {
            tokio::time::sleep_until(start + p * k as u32).await;
        }
        loop {
            let t = Instant::now();
            let response = http
                .post(&url)
                .header("content-type", "application/json")
                .body(body.clone())
                .send()
                .await?;
            let status = response.status();
            let answer: Value = response.json().await?;
            let round_trip_ms = t.elapsed().as_secs_f64() * 1e3;
            anyhow::ensure!(status.is_success(), "step {k}: HTTP {status}: {answer}");
            match answer["command"]["kind"].as_str() {
                Some("wait") => tokio::time::sleep(Duration::from_millis(1)).await,
                Some("stop") => {
                    // the walk's episode ended here: the next frames are
                    // the next episode's, for a new session
                    http.delete(format!("{base}/v1/sessions/{id}")).send().await?;
                    id = open_session().await?;
                    url = format!("{base}/v1/sessions/{id}/step");
                    first = k + 1;
                    break;
                }
                _ => {
                    // the first step allocates the session's maps (tens of
                    // milliseconds, once): not a step of the walk
                    let plain = k > first
                        && answer["observation_used"] == true
                        && answer["decisions"].as_array().is_some_and(Vec::is_empty);
                    if plain {
                        samples.push(Sample {
                            round_trip_ms,
                            decode_ms: answer["decode_ms"].as_f64().unwrap_or(f64::NAN),
                            act_ms: answer["act_ms"].as_f64().unwrap_or(f64::NAN),
                        });
                    }
                    break;
                }
            }
        }
    }
    http.delete(format!("{base}/v1/sessions/{id}")).send().await?;
    Ok(samples)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn sorted(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = samples.iter().map(f).collect();
    v.sort_by(f64::total_cmp);
    v
}

fn report(name: &str, samples: &[Sample], target_ms: f64) {
    let rt = sorted(samples, |s| s.round_trip_ms);
    let decode = sorted(samples, |s| s.decode_ms);
    let act = sorted(samples, |s| s.act_ms);
    let p50 = percentile(&rt, 0.5);
    println!(
        "{name:<26} {:>5} steps  round trip p50 {p50:.2} ms  p90 {:.2}  p99 {:.2}  |  decode p50 {:.2} ms  p90 {:.2}  |  agent p50 {:.2} ms  p90 {:.2}  (target: round trip p50 <= {target_ms} ms: {})",
        samples.len(),
        percentile(&rt, 0.9),
        percentile(&rt, 0.99),
        percentile(&decode, 0.5),
        percentile(&decode, 0.9),
        percentile(&act, 0.5),
        percentile(&act, 0.9),
        if p50 <= target_ms { "met" } else { "NOT met" }
    );
}

pub fn run(args: &DeployBenchArgs) -> Result<()> {
    let t = Instant::now();
    let (open, bodies) = frames(args.steps as usize, args.depth_downscale)?;
    let bytes: usize = bodies.iter().map(Vec::len).sum();
    let d = &open["depth_camera"];
    let c = &open["rgb_camera"];
    println!(
        "frames: {} steps of a procedural house, colour {}x{} JPEG q90, depth {}x{} 16-bit PNG, {:.0} KB a step on average (made in {:.1} s)",
        bodies.len(),
        c["width"],
        c["height"],
        d["width"],
        d["height"],
        bytes as f64 / bodies.len() as f64 / 1024.0,
        t.elapsed().as_secs_f64()
    );
    let bodies = Arc::new(bodies);
    let mut config = DeployConfig::from_toml("[deploy]\npolicy = \"random\"\nmax_sessions = 64\n")?;
    config.server.addr = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let state = Arc::new(DeployState::new(config)?);
    let server = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(args.threads.max(1))
        .enable_all()
        .build()?;
    let listener = server.block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))?;
    let base = format!("http://{}", listener.local_addr()?);
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let serving = server.spawn(crate::deploy::serve(listener, state.clone(), async {
        let _ = stopped.await;
    }));
    let client = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let http = reqwest::Client::builder().timeout(Duration::from_secs(60)).build()?;

    let one = client.block_on(robot(
        http.clone(),
        base.clone(),
        open.clone(),
        bodies.clone(),
        None,
        Duration::ZERO,
    ))?;
    report("1 session, back to back", &one, 10.0);

    let n = args.sessions as usize;
    let period = Duration::from_secs_f64(1.0 / args.rate_hz.max(0.1));
    let many: Vec<Sample> = client.block_on(async {
        let mut tasks = Vec::new();
        for i in 0..n {
            let offset = period.mul_f64(i as f64 / n as f64);
            tasks.push(tokio::spawn(robot(
                http.clone(),
                base.clone(),
                open.clone(),
                bodies.clone(),
                Some(period),
                offset,
            )));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.extend(t.await??);
        }
        anyhow::Ok(all)
    })?;
    report(&format!("{n} sessions at {} Hz each", args.rate_hz), &many, 20.0);

    let _ = stop.send(());
    server.block_on(serving)??;
    drop(server);
    state.close_all();
    Ok(())
}
