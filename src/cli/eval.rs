//! `pigeon eval`: validate a checkpoint served behind an OpenAI-compatible
//! endpoint on held-out episodes (docs/eval.md), compare runs side by side, and
//! (with `offline`) score a corpus's validation rows.
//!
//! Output directory of a run:
//! - `run.json`: what the run is (episodes file and its SHA-256, model,
//!   endpoint, seed; schemas/eval-run.schema.json), checked by `--resume`;
//! - `episodes.jsonl`: one record per finished episode
//!   (schemas/eval-episode.schema.json), appended as episodes end, in the
//!   episodes file's order once the run completes;
//! - `report.json` (schemas/eval-report.schema.json), `report.md`,
//!   `report.png`: written when every episode is finished;
//! - with `--record`: `recordings/EPISODE.mcap`, one per episode.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use crate::agent::AgentConfig;
use crate::agent::prompts::Prompts;
use crate::cli::scene_input::single_scene;
use crate::eval::{EvalConfig, EvalRequest, compare};
use crate::policy::PolicyKind;
use crate::sim::EnvConfig;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct EvalArgs {
    #[command(subcommand)]
    pub command: Option<EvalCommand>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// Print a side-by-side Markdown table of runs: `pigeon eval` output
    /// directories (report.json) and `pigeon agent run` ones (summary.json
    /// and episodes.jsonl), e.g. base model, checkpoint, oracle, random.
    Compare(CompareArgs),
    /// The fast check between training steps: send a corpus's validation
    /// rows (their stored images and prompt) to the served model and score
    /// each reply with the reward engine against the row's target; prints
    /// mean overall, accuracy and format per task (--out: JSON,
    /// schemas/eval-offline.schema.json).
    Offline(OfflineArgs),
}

#[derive(Debug, Args)]
pub struct OfflineArgs {
    /// A corpus directory (its manifest.json names the shards and layout).
    #[arg(long)]
    pub corpus: PathBuf,
    /// Which split's rows to send.
    #[arg(long, default_value = "val", value_parser = ["train", "val"])]
    pub split: String,
    /// Base URL of the OpenAI-compatible server; overrides `[vlm] endpoint`.
    #[arg(long)]
    pub endpoint: Option<String>,
    /// The served model name; overrides `[vlm] model`.
    #[arg(long)]
    pub model: Option<String>,
    /// Rows to send, spread evenly over the split (default: all).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub samples: Option<u64>,
    /// TOML with a `[vlm]` table (as `pigeon eval --config`; other tables are ignored here).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A PEM file of CA certificates trusted for an https endpoint besides
    /// the public roots; overrides `[vlm] ca_file`.
    #[arg(long, value_name = "PEM")]
    pub vlm_ca_file: Option<PathBuf>,
    /// Also write the figures as JSON to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of a run (`pigeon eval --episodes ... --out ...`).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Held-out episodes (JSONL, from `pigeon episodes sample`), each naming
    /// its scene by `scene_path`.
    #[arg(long, required_unless_present = "sample", conflicts_with = "sample")]
    pub episodes: Option<PathBuf>,
    /// Draw the episodes instead: scenes as `pigeon episodes sample` takes
    /// them (scene files, directories, `procedural:START..END`); the drawn
    /// file is OUT/sampled-episodes.jsonl.
    #[arg(long, num_args = 1..)]
    pub sample: Vec<String>,
    /// With --sample: how many episodes to draw.
    #[arg(long, default_value_t = 200)]
    pub count: usize,
    /// With --sample: the sampler's seed.
    #[arg(long, default_value_t = 0)]
    pub sample_seed: u64,
    /// With --sample: `any`, `same` or `cross` (goal only on other floors),
    /// as `pigeon episodes sample --floors`.
    #[arg(long, value_enum)]
    pub sample_floors: Option<crate::sim::sampler::FloorKind>,
    /// Who answers the agent's decisions: `vlm`, the served model, or a
    /// built-in policy (`oracle`, `epsilon`, `random`: the upper bound and the
    /// floor a checkpoint is read against). A built-in policy's run writes
    /// what `pigeon agent run` writes (episodes.jsonl, summary.json with SR,
    /// SPL and failures by cause) and needs no endpoint.
    #[arg(long, value_enum, default_value = "vlm")]
    pub policy: PolicyKind,
    /// Built-in policies: write the maps of every failed episode to
    /// OUT/failures/ (as `pigeon agent run --failure-pictures`).
    #[arg(long)]
    pub failure_pictures: bool,
    /// Base URL of the OpenAI-compatible server (vLLM, SGLang), e.g.
    /// http://localhost:8000; overrides `[vlm] endpoint`.
    #[arg(long)]
    pub endpoint: Option<String>,
    /// The served model name; overrides `[vlm] model`.
    #[arg(long)]
    pub model: Option<String>,
    /// TOML with `[vlm]` (endpoint, model, temperature, max_tokens,
    /// timeout_s, retries, backoff_ms, max_in_flight, api_key_env,
    /// jpeg_quality, ca_file), `[eval]` (episodes_in_flight, bootstrap_resamples,
    /// bootstrap_seed) and `[record]` (camera_every, depth, jpeg_quality,
    /// map_size, step_ms) tables; docs/eval.md.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A PEM file of CA certificates trusted for an https endpoint besides
    /// the public roots (a private CA, a self-signed server); overrides
    /// `[vlm] ca_file`.
    #[arg(long, value_name = "PEM")]
    pub vlm_ca_file: Option<PathBuf>,
    /// Agent parameters as TOML (as `pigeon agent run --config`).
    #[arg(long)]
    pub agent_config: Option<PathBuf>,
    /// Simulator settings as TOML (as `pigeon agent run --env`).
    #[arg(long)]
    pub env: Option<PathBuf>,
    /// Mixed into every episode's seed, as `pigeon agent run --seed`.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory (created if missing); it must not hold another run.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Write one MCAP recording per episode into OUT/recordings/ (open in
    /// Foxglove; read back with `pigeon replay`).
    #[arg(long)]
    pub record: bool,
    /// Finish the run in OUT: skip the episodes its episodes.jsonl already
    /// holds (the same episodes file, model and seed are required).
    #[arg(long)]
    pub resume: bool,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run directories, one column each, in this order.
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
}

pub fn run(args: EvalArgs) -> Result<()> {
    match args.command {
        Some(EvalCommand::Compare(c)) => run_compare(&c),
        Some(EvalCommand::Offline(o)) => run_offline(o),
        None => run_eval(args.run),
    }
}

fn run_eval(args: RunArgs) -> Result<()> {
    let Some(out) = args.out.clone() else {
        bail!("pigeon eval needs --out");
    };
    let episodes = match (&args.episodes, args.sample.is_empty()) {
        (Some(e), true) => e.clone(),
        (None, false) => draw_sample(&args, &out)?,
        _ => bail!("pigeon eval needs --episodes FILE or --sample SCENES..."),
    };
    if args.policy != PolicyKind::Vlm {
        return run_builtin(&args, episodes, out);
    }
    let mut config = match &args.config {
        Some(p) => EvalConfig::from_toml_file(p)?,
        None => EvalConfig::default(),
    };
    if let Some(e) = args.endpoint {
        config.vlm.endpoint = e;
    }
    if let Some(m) = args.model {
        config.vlm.model = m;
    }
    if let Some(ca) = args.vlm_ca_file {
        config.vlm.ca_file = Some(ca);
    }
    config.vlm.validate()?;
    let agent = match &args.agent_config {
        Some(p) => AgentConfig::from_toml_file(p)?,
        None => AgentConfig::default(),
    };
    let prompts = Prompts::for_config(&agent)?;
    let env = match &args.env {
        Some(p) => EnvConfig::from_toml_file(p)?,
        None => EnvConfig::default(),
    };
    let outcome = crate::eval::run(EvalRequest {
        episodes_path: episodes,
        out: out.clone(),
        config,
        agent,
        prompts,
        env,
        seed: args.seed,
        record: args.record,
        resume: args.resume,
        load_scene: &|p| single_scene(p)?.load(),
    })?;
    let r = &outcome.report;
    let o = &r.overall;
    eprintln!(
        "{} episodes ({} played now): SR {:.3} [{:.3}, {:.3}], SPL {:.3} [{:.3}, {:.3}], SoftSPL {:.3}, {:.1} calls per episode -> {}",
        o.episodes,
        outcome.played,
        o.success_rate.value,
        o.success_rate.low,
        o.success_rate.high,
        o.spl.value,
        o.spl.low,
        o.spl.high,
        o.soft_spl.value,
        o.calls_per_episode,
        out.join("report.md").display()
    );
    if let Some(c) = &r.calls {
        eprintln!(
            "vlm: {} calls, {} unreadable ({} without an answer), {} retries, #Out=0 {}, #Unconf. {}",
            c.calls, c.unreadable, c.failed, c.retries, c.answered_zero, c.answered_unconfirmed
        );
    }
    Ok(())
}

/// Draw `--count` episodes over the `--sample` scenes into OUT.
fn draw_sample(args: &RunArgs, out: &std::path::Path) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("sampled-episodes.jsonl");
    crate::cli::episodes::sample(&crate::cli::episodes::SampleArgs {
        scenes: args.sample.clone(),
        count: args.count,
        out: path.clone(),
        seed: args.sample_seed,
        min_distance: None,
        max_distance: None,
        categories: None,
        config: None,
        floors: args.sample_floors,
    })?;
    Ok(path)
}

/// A built-in policy: the episodes run as `pigeon agent run` runs them,
/// then the failures are printed by cause.
fn run_builtin(args: &RunArgs, episodes: PathBuf, out: PathBuf) -> Result<()> {
    if args.endpoint.is_some()
        || args.model.is_some()
        || args.config.is_some()
        || args.vlm_ca_file.is_some()
        || args.record
        || args.resume
    {
        bail!("--endpoint, --model, --config, --vlm-ca-file, --record and --resume are for --policy vlm");
    }
    crate::cli::agent::run_agent(&crate::cli::agent::RunArgs {
        episodes,
        policy: args.policy,
        seed: args.seed,
        config: args.agent_config.clone(),
        env: args.env.clone(),
        threads: None,
        endpoint: None,
        model: None,
        vlm_config: None,
        vlm_ca_file: None,
        out: out.clone(),
        pictures: 0,
        picture_episodes: 0,
        failure_pictures: args.failure_pictures,
    })?;
    let text = std::fs::read_to_string(out.join("summary.json"))?;
    let summary: crate::rollout::SummaryFile = serde_json::from_str(&text)?;
    eprint!("{}", crate::rollout::failure_table(&summary));
    Ok(())
}

fn run_compare(args: &CompareArgs) -> Result<()> {
    let defaults = crate::eval::EvalSettings::default();
    let mut runs = Vec::new();
    for dir in &args.dirs {
        let report = compare::load(dir, defaults.bootstrap_resamples, defaults.bootstrap_seed)?;
        let name = dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
        runs.push((name, report));
    }
    print!("{}", compare::table(&runs));
    Ok(())
}

fn run_offline(args: OfflineArgs) -> Result<()> {
    let mut config = match &args.config {
        Some(p) => EvalConfig::from_toml_file(p)?,
        None => EvalConfig::default(),
    };
    if let Some(e) = args.endpoint {
        config.vlm.endpoint = e;
    }
    if let Some(m) = args.model {
        config.vlm.model = m;
    }
    if let Some(ca) = args.vlm_ca_file {
        config.vlm.ca_file = Some(ca);
    }
    config.vlm.validate()?;
    let split = crate::dataset::Split::from_name(&args.split).expect("clap checks the split");
    let report = crate::eval::offline::run(&crate::eval::offline::OfflineRequest {
        corpus: args.corpus,
        split,
        vlm: config.vlm,
        samples: args.samples.map(|n| n as usize),
    })?;
    print!("{}", crate::eval::offline::markdown(&report));
    if let Some(out) = &args.out {
        crate::eval::write_atomically(out, (serde_json::to_string_pretty(&report)? + "\n").as_bytes())?;
    }
    Ok(())
}
