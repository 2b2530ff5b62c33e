//! `pigeon episodes ...`: make ObjectNav episode files.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::scene_input::expand_all;
use crate::scene::Category;
use crate::sim::episode::write_episodes;
use crate::sim::motion::{MotionConfig, MotionModel};
use crate::sim::sampler::{CategoryBalance, FloorKind, SamplerConfig, SceneSampler};
use crate::truth::{GroundTruth, TruthConfig};

/// Episode commands.
#[derive(Debug, Subcommand)]
pub enum EpisodesCommand {
    /// Sample ObjectNav episodes (start pose, goal category, seed) over scenes
    /// and write them as JSONL (schemas/episode.schema.json).
    ///
    /// Starts lie on navigable floor (eroded by the agent radius, never on a
    /// stair); goal categories are present in the scene and reachable from
    /// the start; the start-goal geodesic distance is at least
    /// --min-distance. Episodes are spread evenly over the scenes and
    /// balanced over categories; the same arguments and seed give the same
    /// file.
    Sample(SampleArgs),
}

/// Arguments of `pigeon episodes sample`.
#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Scenes: native scene JSON files, directories of them, or
    /// `procedural:SEED` / `procedural:START..END` (END exclusive).
    #[arg(required = true)]
    pub scenes: Vec<String>,
    /// Number of episodes to write.
    #[arg(long)]
    pub count: usize,
    /// Output JSONL file (written whole or not at all).
    #[arg(long)]
    pub out: PathBuf,
    /// Run seed; every episode's own seed derives from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Smallest start-goal geodesic distance, metres (default 1.0).
    #[arg(long)]
    pub min_distance: Option<f32>,
    /// Largest start-goal geodesic distance, metres (default: none).
    #[arg(long)]
    pub max_distance: Option<f32>,
    /// Goal categories, comma-separated (default: the HM3D six).
    #[arg(long, value_delimiter = ',')]
    pub categories: Option<Vec<Category>>,
    /// Sampler settings as TOML (min_distance, max_distance, categories,
    /// attempts, floors); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where the goal is: `any` floor, the start's floor only (`same`), or
    /// only on other floors (`cross`: the agent must change floors).
    #[arg(long, value_enum)]
    pub floors: Option<FloorKind>,
}

/// Run an episodes command.
pub fn run(command: EpisodesCommand) -> Result<()> {
    match command {
        EpisodesCommand::Sample(args) => sample(&args),
    }
}

fn sampler_config(args: &SampleArgs) -> Result<SamplerConfig> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("parsing sampler config {}", path.display()))?
        }
        None => SamplerConfig::default(),
    };
    if let Some(m) = args.min_distance {
        config.min_distance = m;
    }
    if args.max_distance.is_some() {
        config.max_distance = args.max_distance;
    }
    if let Some(c) = &args.categories {
        config.categories = c.clone();
    }
    if let Some(f) = args.floors {
        config.floors = f;
    }
    config.validate().map_err(|e| anyhow::anyhow!("sampler config: {e}"))?;
    Ok(config)
}

pub(crate) fn sample(args: &SampleArgs) -> Result<()> {
    let config = sampler_config(args)?;
    if args.count == 0 {
        bail!("--count must be at least 1");
    }
    let scenes = expand_all(&args.scenes)?;
    let bar = ProgressBar::new(args.count as u64).with_style(
        ProgressStyle::with_template("{spinner} sampling [{bar:40}] {pos}/{len} episodes {msg} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut balance = CategoryBalance::new(&config.categories, args.seed);
    let mut episodes = Vec::with_capacity(args.count);
    let mut barren = Vec::new();
    for (i, scene_ref) in scenes.iter().enumerate() {
        // Spread what is still to do evenly over the scenes still to come,
        // so a scene that yields nothing passes its share on.
        let left = scenes.len() - i;
        let quota = (args.count - episodes.len()).div_ceil(left);
        if quota == 0 {
            break;
        }
        let scene = scene_ref.load()?;
        bar.set_message(scene.id.clone());
        let truth = GroundTruth::build(&scene, &TruthConfig::default())
            .map_err(|e| anyhow::anyhow!("ground truth of {}: {e}", scene_ref.label()))?;
        let motion = MotionModel::new(&scene, MotionConfig::default())
            .map_err(|e| anyhow::anyhow!("{}: {e}", scene_ref.label()))?;
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: Some(scene_ref.label()),
            world: &truth,
            motion: &motion,
        };
        let got = sampler.sample(quota, &config, args.seed, &mut balance, || bar.inc(1));
        for c in &got.dropped {
            tracing::warn!(
                "{}: no start found for category {c} (unreachable or outside the distance limits)",
                scene.id
            );
        }
        if got.episodes.is_empty() {
            barren.push(scene.id.clone());
        }
        episodes.extend(got.episodes);
    }
    bar.finish_and_clear();
    if episodes.len() < args.count {
        bail!(
            "only {} of {} episodes could be sampled; scenes without usable goals: {} \
             (nothing written to {})",
            episodes.len(),
            args.count,
            if barren.is_empty() {
                "none".to_string()
            } else {
                barren.join(", ")
            },
            args.out.display()
        );
    }
    write_episodes(&args.out, &episodes)?;
    let per_category: Vec<String> = balance
        .counts()
        .filter(|(_, n)| *n > 0)
        .map(|(c, n)| format!("{c} {n}"))
        .collect();
    eprintln!(
        "wrote {} episodes from {} scenes to {} ({})",
        episodes.len(),
        episodes
            .iter()
            .map(|e| e.scene_id.as_str())
            .collect::<std::collections::HashSet<_>>()
            .len(),
        args.out.display(),
        per_category.join(", ")
    );
    Ok(())
}
