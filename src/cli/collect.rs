//! `pigeon collect`: the main job, a GRPO training corpus from a recipe;
//! `pigeon collect merge`: join the pieces of a partitioned run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::collect::{Progress, RunOptions, collect};
use crate::dataset::{MANIFEST_FILE, Manifest, Recipe, Split};

/// Arguments of `pigeon collect`.
#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "\
The agent explores each episode with the distance-aware epsilon-greedy policy (the best \
candidate with probability min(0.6, 3 / d_goal), else another one at random); every decision \
it asks becomes one row: the views with numbered markers, the prompt, and the verifiable \
target labelled from ground truth (schemas/answer.schema.json). Shards appear in OUT/train/ \
and OUT/val/ only when whole; OUT/manifest.json is written last (schemas/manifest.schema.json). \
The same recipe gives the same bytes at any --threads. An interrupted run goes on with \
--resume. See docs/dataset.md."
)]
pub struct CollectArgs {
    #[command(subcommand)]
    pub command: Option<CollectCommand>,
    /// The recipe (TOML; schemas/recipe.schema.json), e.g. datasets/recipes/smoke.toml.
    #[arg(long, required = true)]
    pub recipe: Option<PathBuf>,
    /// Output directory: empty or missing (or, with --resume, an interrupted run's).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// This machine's piece of a partitioned run, 0-based (with --shard-count).
    #[arg(long, default_value_t = 0, requires = "shard_count")]
    pub shard_index: u32,
    /// Into how many pieces the run's scene jobs are partitioned (job j goes
    /// to piece j mod K); each piece writes its own directory, joined by
    /// `pigeon collect merge`. Targets are shared out over the pieces.
    #[arg(long, default_value_t = 1)]
    pub shard_count: u32,
    /// Go on with an interrupted run in --out from its last finished shard.
    #[arg(long)]
    pub resume: bool,
}

#[derive(Debug, Subcommand)]
pub enum CollectCommand {
    /// Join the pieces of a partitioned run (each written by `collect
    /// --shard-index I --shard-count K`) into one corpus: shards are
    /// hard-linked (or copied) into --out after their checksums are checked,
    /// and the manifests are merged.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The pieces' output directories.
    #[arg(required = true)]
    pub pieces: Vec<PathBuf>,
    /// The merged corpus (empty or missing).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: CollectArgs) -> Result<()> {
    if let Some(CollectCommand::Merge(m)) = args.command {
        return merge(&m);
    }
    let (Some(recipe_path), Some(out)) = (args.recipe, args.out) else {
        bail!("collect needs --recipe and --out");
    };
    let recipe = Recipe::load(&recipe_path)?;
    let options = RunOptions {
        threads: args.threads,
        shard_index: args.shard_index,
        shard_count: args.shard_count,
        resume: args.resume,
    };
    let started = Instant::now();
    let bar = ProgressBar::new(0);
    if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} rows {msg} ({elapsed}, eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let report = |p: Progress| {
        bar.set_prefix(p.split.as_str());
        bar.set_length(p.target.unwrap_or(p.rows.max(1)));
        bar.set_position(p.rows);
        let seconds = started.elapsed().as_secs_f64().max(1e-3);
        bar.set_message(format!(
            "{:.1} rows/s, episode {}/{}",
            p.rows as f64 / seconds,
            p.episodes_done,
            p.episodes
        ));
    };
    let manifest = collect(&recipe, &out, &options, &report)?;
    bar.finish_and_clear();
    print_summary(&manifest, &out);
    Ok(())
}

fn print_summary(manifest: &Manifest, out: &Path) {
    let rows = |split: Split| -> u64 { manifest.counts.get(&split).map_or(0, |t| t.values().sum()) };
    let bytes: u64 = manifest.shards.iter().map(|s| s.bytes).sum();
    let dropped: u64 = manifest.dropped.values().sum();
    eprintln!(
        "{}: {} train rows, {} val rows in {} shards ({:.1} MB), {dropped} decisions left out, {:.0} s",
        out.display(),
        rows(Split::Train),
        rows(Split::Val),
        manifest.shards.len(),
        bytes as f64 / 1e6,
        manifest.wall_time_s
    );
}

fn merge(args: &MergeArgs) -> Result<()> {
    let manifests: Vec<Manifest> = args
        .pieces
        .iter()
        .map(|dir| Manifest::read(dir).with_context(|| format!("piece {}", dir.display())))
        .collect::<Result<_>>()?;
    let merged = Manifest::merge(&manifests)?;
    if args.out.join(MANIFEST_FILE).exists() {
        bail!(
            "{}: already holds a corpus; choose an empty directory",
            args.out.display()
        );
    }
    for (dir, manifest) in args.pieces.iter().zip(&manifests) {
        for shard in &manifest.shards {
            let from = dir.join(&shard.file);
            let (sha, bytes) = crate::dataset::shards::file_sha256(&from)?;
            if sha != shard.sha256 || bytes != shard.bytes {
                bail!(
                    "{}: does not match its manifest (SHA-256 or size); nothing merged",
                    from.display()
                );
            }
        }
    }
    for (dir, manifest) in args.pieces.iter().zip(&manifests) {
        for shard in &manifest.shards {
            let to = args.out.join(&shard.file);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
            }
            let from = dir.join(&shard.file);
            if std::fs::hard_link(&from, &to).is_err() {
                let tmp = args.out.join(format!(".{}.partial", shard.file.replace('/', "-")));
                std::fs::copy(&from, &tmp)
                    .with_context(|| format!("copying {} to {}", from.display(), tmp.display()))?;
                std::fs::rename(&tmp, &to).with_context(|| format!("writing {}", to.display()))?;
            }
        }
    }
    merged.write(&args.out)?;
    print_summary(&merged, &args.out);
    if !merged.is_complete() {
        eprintln!(
            "note: pieces {:?} of {} are here; merge the others too for the whole corpus",
            merged.partitions, merged.partition_count
        );
    }
    Ok(())
}
