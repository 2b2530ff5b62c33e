//! `pigeon agent run`: drive the PIGEON agent through episodes with a
//! built-in policy and report how it did.
//!
//! Output directory:
//! - `episodes.jsonl`: one record per episode, in input order
//!   (schemas/agent-episode.schema.json);
//! - `summary.json`: success rate, SPL, SoftSPL, distance to goal, decisions
//!   per task, overall, per goal category and by floor kind
//!   (schemas/agent-summary.schema.json); its `timing` is the only part of
//!   the output that is not the same for the same seed;
//! - with `--pictures K`: `pictures/EPISODE/` holds, for the first K
//!   decisions of the first episodes, the images as the policy saw them, the
//!   prompt and reply, and the agent's map beside the true BEV map.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::agent::prompts::Prompts;
use crate::agent::{AgentConfig, Decision, Reply};
use crate::cli::scene_input::single_scene;
use crate::policy::PolicyKind;
use crate::policy::vlm::{VlmClient, VlmConfig};
use crate::rollout::{
    EpisodeRecord, EpisodeSummary, LoadedScene, NoObserver, Observer, RunTiming, episode_scene, load_scenes,
    run_episode, seeded,
};
use crate::sim::episode::{Episode, read_episodes, write_jsonl_atomically};
use crate::sim::render::picture;
use crate::sim::{Env, EnvConfig};

#[derive(Debug, Subcommand)]
pub enum AgentCommand {
    /// Run episodes with a policy (oracle, epsilon, random, or a served VLM)
    /// and write per-episode records and a summary.
    ///
    /// The agent sees only RGB, depth, pose and the simulated detector's
    /// output; the policy (oracle and epsilon) answers from ground truth, or
    /// (vlm) a model behind an OpenAI-compatible endpoint answers from the
    /// images and prompt alone. Episodes run in parallel; the output does
    /// not depend on the thread count (for vlm: with a deterministic server).
    Run(RunArgs),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Episodes file (JSONL, from `pigeon episodes sample`); each episode's
    /// `scene_path` names its scene (a native scene JSON or `procedural:SEED`).
    #[arg(long)]
    pub episodes: PathBuf,
    /// Which policy answers the agent's decisions.
    #[arg(long, value_enum)]
    pub policy: PolicyKind,
    /// Mixed into every episode's seed, so one episodes file gives other
    /// runs for other seeds; the same seed gives the same output.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Agent parameters as TOML (docs/agent.md; schemas/agent-config.schema.json).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Simulator settings as TOML (camera, motion, detector, success_distance).
    #[arg(long)]
    pub env: Option<PathBuf>,
    /// Worker threads (default: all cores; with --policy vlm, the requests
    /// in flight, since episodes then mostly wait for the model).
    #[arg(long)]
    pub threads: Option<usize>,
    /// vlm: base URL of the OpenAI-compatible server (e.g. http://localhost:8000).
    #[arg(long)]
    pub endpoint: Option<String>,
    /// vlm: the served model name.
    #[arg(long)]
    pub model: Option<String>,
    /// vlm: a TOML file with a `[vlm]` table (temperature, max_tokens,
    /// timeout_s, retries, backoff_ms, max_in_flight, api_key_env,
    /// jpeg_quality, ca_file; docs/eval.md); --endpoint, --model and
    /// --vlm-ca-file override it.
    #[arg(long)]
    pub vlm_config: Option<PathBuf>,
    /// vlm: a PEM file of CA certificates trusted for an https endpoint
    /// besides the public roots (a private CA, a self-signed server);
    /// overrides `[vlm] ca_file`.
    #[arg(long, value_name = "PEM")]
    pub vlm_ca_file: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Write pictures of the first K decisions of each of the first
    /// --picture-episodes episodes.
    #[arg(long, default_value_t = 0)]
    pub pictures: usize,
    /// How many episodes (from the start of the file) get pictures.
    #[arg(long, default_value_t = 3)]
    pub picture_episodes: usize,
    /// Write, for every failed episode, the agent's map at its last step
    /// beside the true map as `failures/EPISODE-CAUSE.png` (the cause as in
    /// the record's `failure`).
    #[arg(long)]
    pub failure_pictures: bool,
}

pub fn run(command: AgentCommand) -> Result<()> {
    match command {
        AgentCommand::Run(args) => run_agent(&args),
    }
}

pub(crate) fn run_agent(args: &RunArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let episodes = read_episodes(&args.episodes)?;
    if episodes.is_empty() {
        bail!("{}: holds no episodes", args.episodes.display());
    }
    let config = match &args.config {
        Some(p) => AgentConfig::from_toml_file(p)?,
        None => AgentConfig::default(),
    };
    let prompts = Prompts::for_config(&config)?;
    let env_config = match &args.env {
        Some(p) => EnvConfig::from_toml_file(p)?,
        None => EnvConfig::default(),
    };
    let vlm = vlm_client(args)?;
    let threads = match (&vlm, args.threads) {
        (_, Some(n)) => n,
        (Some(client), None) => client.config().max_in_flight,
        (None, None) => 0,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let scenes = pool.install(|| load_scenes(&episodes, &args.episodes, &|p| single_scene(p)?.load()))?;

    let bar = progress(episodes.len() as u64);
    let successes = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let timed: Vec<(EpisodeRecord, f64)> = pool.install(|| {
        episodes
            .par_iter()
            .enumerate()
            .map(|(i, episode)| {
                let loaded = &scenes[episode_scene(episode)?];
                let episode_started = std::time::Instant::now();
                let record = run_one(args, &config, &prompts, &env_config, loaded, episode, i, vlm.as_ref())?;
                let seconds = episode_started.elapsed().as_secs_f64();
                let ok = successes.fetch_add(usize::from(record.metrics.success), Ordering::Relaxed)
                    + usize::from(record.metrics.success);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                bar.set_message(format!("SR {:.2}", ok as f32 / n as f32));
                bar.inc(1);
                Ok((record, seconds))
            })
            .collect::<Result<Vec<_>>>()
    })?;
    bar.finish_and_clear();
    let episode_seconds: f64 = timed.iter().map(|(_, s)| s).sum();
    let records: Vec<EpisodeRecord> = timed.into_iter().map(|(r, _)| r).collect();

    write_jsonl_atomically(&args.out.join("episodes.jsonl"), records.iter())?;
    let steps: u64 = records.iter().map(|r| u64::from(r.metrics.steps)).sum();
    let timing = RunTiming {
        threads: pool.current_num_threads(),
        wall_seconds: started.elapsed().as_secs_f64(),
        episode_seconds,
        steps_per_second: if episode_seconds > 0.0 {
            steps as f64 / episode_seconds
        } else {
            0.0
        },
    };
    let summary = EpisodeSummary::of(args.policy.name(), args.seed, &records, timing);
    let path = args.out.join("summary.json");
    let tmp = args.out.join(".summary.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    if let Some(client) = &vlm {
        let s = client.stats();
        let per = |x: u64, n: u64| if n > 0 { x as f64 / n as f64 } else { 0.0 };
        let answered = s.calls - s.failed;
        eprintln!(
            "vlm: {} calls, {} unreadable ({} without an answer after retries), {} retries; mean answer {:.0} chars, {:.0} tokens, {:.0} ms",
            s.calls,
            s.unreadable,
            s.failed,
            s.retries,
            per(s.answer_chars, answered),
            per(s.completion_tokens, s.answers_with_usage),
            per(s.latency_ms, answered),
        );
    }
    let o = &summary.overall;
    eprintln!(
        "{} episodes, policy {}: success {:.3}, SPL {:.3}, SoftSPL {:.3}, {:.1} policy calls per episode -> {}",
        o.episodes,
        summary.policy,
        o.success_rate,
        o.spl,
        o.soft_spl,
        o.policy_calls_per_episode,
        args.out.display()
    );
    Ok(())
}

/// The run's shared VLM client, for `--policy vlm`; `None` otherwise.
fn vlm_client(args: &RunArgs) -> Result<Option<Arc<VlmClient>>> {
    if args.policy != PolicyKind::Vlm {
        if args.endpoint.is_some() || args.model.is_some() || args.vlm_config.is_some() || args.vlm_ca_file.is_some() {
            bail!("--endpoint, --model, --vlm-config and --vlm-ca-file are for --policy vlm");
        }
        return Ok(None);
    }
    let mut config = match &args.vlm_config {
        Some(p) => VlmConfig::from_toml_file(p)?,
        None => VlmConfig::default(),
    };
    if let Some(e) = &args.endpoint {
        config.endpoint = e.clone();
    }
    if let Some(m) = &args.model {
        config.model = m.clone();
    }
    if let Some(ca) = &args.vlm_ca_file {
        config.ca_file = Some(ca.clone());
    }
    Ok(Some(Arc::new(VlmClient::new(config)?)))
}

#[allow(clippy::too_many_arguments)]
fn run_one(
    args: &RunArgs,
    config: &AgentConfig,
    prompts: &Prompts,
    env_config: &EnvConfig,
    loaded: &LoadedScene,
    episode: &Episode,
    index: usize,
    vlm: Option<&Arc<VlmClient>>,
) -> Result<EpisodeRecord> {
    let episode = seeded(episode, args.seed);
    let mut env = Env::new(
        loaded.scene.clone(),
        loaded.truth.clone(),
        loaded.mesh.clone(),
        env_config,
    )
    .with_context(|| format!("episode {}", episode.episode_id))?;
    let judge = env.judge();
    let mut policy = args.policy.build(Box::new(judge), episode.seed, vlm)?;
    let max_steps = env_config.motion.max_steps;
    let mut pictures = (args.pictures > 0 && index < args.picture_episodes)
        .then(|| {
            let dir = args.out.join("pictures").join(&episode.episode_id);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            anyhow::Ok(Pictures {
                dir,
                limit: args.pictures,
                saved: 0,
                loaded,
                pending: None,
                error: None,
                max_steps,
            })
        })
        .transpose()?;
    let mut no_pictures = NoObserver;
    let inner: &mut dyn Observer = match pictures.as_mut() {
        Some(p) => p,
        None => &mut no_pictures,
    };
    let mut end_map = EndMap {
        inner,
        loaded,
        max_steps,
        wanted: args.failure_pictures,
        sheet: None,
    };
    let record = run_episode(&mut env, &episode, config, prompts, policy.as_mut(), &mut end_map)?;
    let end_sheet = end_map.sheet;
    if let Some(e) = pictures.and_then(|p| p.error) {
        return Err(e);
    }
    if let (Some(cause), Some(sheet)) = (record.failure, end_sheet) {
        let dir = args.out.join("failures");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        picture::save_png(
            &sheet?,
            &dir.join(format!("{}-{}.png", episode.episode_id, cause.as_str())),
        )?;
    }
    Ok(record)
}

/// The agent's map beside the true map, as the pictures show them.
fn map_sheet(agent: &crate::agent::Agent, loaded: &LoadedScene) -> Result<image::RgbImage> {
    let mine = agent.map_picture(600);
    let truth = crate::truth::bev::render(
        &loaded.scene,
        &loaded.truth,
        &crate::truth::bev::BevOptions {
            category: Some(agent.goal()),
            pixels_per_metre: None,
        },
    );
    picture::contact_sheet(
        &[
            (mine, "agent's map".to_string()),
            (truth, "ground truth (not seen by the agent)".to_string()),
        ],
        2,
        600,
    )
}

/// Passes everything to `inner` and, when `wanted`, keeps the map sheet of
/// the episode's last step (written only if the episode fails).
struct EndMap<'a> {
    inner: &'a mut dyn Observer,
    loaded: &'a LoadedScene,
    max_steps: u32,
    wanted: bool,
    sheet: Option<Result<image::RgbImage>>,
}

impl Observer for EndMap<'_> {
    fn decision(&mut self, decision: &Decision, reply: &Reply) {
        self.inner.decision(decision, reply);
    }

    fn observation(&mut self, step: u32, observation: &crate::agent::Observation) {
        self.inner.observation(step, observation);
    }

    fn after_step(&mut self, agent: &crate::agent::Agent, step: u32, command: crate::agent::Command, decided: bool) {
        self.inner.after_step(agent, step, command, decided);
        if self.wanted && (command == crate::agent::Command::Stop || step + 1 >= self.max_steps) {
            self.sheet = Some(map_sheet(agent, self.loaded));
        }
    }
}

/// Saves the first decisions of an episode as pictures.
struct Pictures<'a> {
    dir: PathBuf,
    limit: usize,
    saved: usize,
    loaded: &'a LoadedScene,
    /// The decision just answered, waiting for the agent's map after the step.
    pending: Option<(String, Decision, Reply)>,
    error: Option<anyhow::Error>,
    /// The episode's step limit: the map is also drawn at the last step.
    max_steps: u32,
}

impl Observer for Pictures<'_> {
    fn decision(&mut self, decision: &Decision, reply: &Reply) {
        if self.saved >= self.limit || self.error.is_some() {
            return;
        }
        self.saved += 1;
        let stem = format!("d{:02}_step{:03}_{}", self.saved, decision.step, decision.task.as_str());
        if let Err(e) = self.save_decision(&stem, decision, reply) {
            self.error = Some(e);
        }
        self.pending = Some((stem, decision.clone(), reply.clone()));
    }

    fn after_step(&mut self, agent: &crate::agent::Agent, step: u32, command: crate::agent::Command, _decided: bool) {
        let last = command == crate::agent::Command::Stop || step + 1 >= self.max_steps;
        let stem = match self.pending.take() {
            Some((stem, _, _)) => stem,
            None if last => format!("end_step{step:03}"),
            None => return,
        };
        if self.error.is_some() {
            return;
        }
        let result = map_sheet(agent, self.loaded)
            .and_then(|sheet| picture::save_png(&sheet, &self.dir.join(format!("{stem}_map.png"))));
        if let Err(e) = result {
            self.error = Some(e);
        }
    }
}

impl Pictures<'_> {
    fn save_decision(&self, stem: &str, decision: &Decision, reply: &Reply) -> Result<()> {
        for (k, img) in decision.images.iter().enumerate() {
            picture::save_png(img, &self.dir.join(format!("{stem}_image{}.png", k + 1)))?;
        }
        let text = format!(
            "task: {}\ngoal: {}\nstep: {}\ncandidates: {}\nreply: {}\n\n{}\n",
            decision.task.as_str(),
            decision.goal.name(),
            decision.step,
            serde_json::to_string(&decision.candidates)?,
            serde_json::to_string(reply)?,
            decision.prompt
        );
        let path = self.dir.join(format!("{stem}.txt"));
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    }
}

fn progress(len: u64) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("episodes [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})") {
        bar.set_style(style);
    }
    bar
}
