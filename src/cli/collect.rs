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
    /// How progress is shown: `bar` (a progress bar on stderr), `jsonl`
    /// (after each scene job one JSON object per line on stderr,
    /// schemas/collect-progress.schema.json, for launchers such as
    /// integrations/ray), or `none`.
    #[arg(long, value_enum, default_value_t = ProgressMode::Bar)]
    pub progress: ProgressMode,
}

/// How `pigeon collect` reports progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressMode {
    Bar,
    Jsonl,
    None,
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
    let bar = if args.progress == ProgressMode::Bar {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} rows {msg} ({elapsed}, eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let piece = (args.shard_index, args.shard_count);
    let report = |p: Progress| match args.progress {
        ProgressMode::Bar => {
            bar.set_prefix(p.split.as_str());
            bar.set_length(p.target.unwrap_or(p.rows.max(1)));
            bar.set_position(p.rows);
            let seconds = started.elapsed().as_secs_f64().max(1e-3);
            bar.set_message(format!(
                "{:.1} rows/s, scene {}/{}, {} episodes",
                p.rows as f64 / seconds,
                p.jobs_done,
                p.jobs,
                p.episodes_done
            ));
        }
        ProgressMode::Jsonl => eprintln!("{}", progress_line(&p, piece, started)),
        ProgressMode::None => {}
    };
    let manifest = collect(&recipe, &out, &options, &report)?;
    bar.finish_and_clear();
    if args.progress == ProgressMode::Jsonl {
        eprintln!("{}", done_line(&manifest, piece));
    }
    print_summary(&manifest, &out);
    Ok(())
}

/// One line of `--progress jsonl` (schemas/collect-progress.schema.json).
fn progress_line(p: &Progress, (index, count): (u32, u32), started: Instant) -> serde_json::Value {
    serde_json::json!({
        "event": "progress",
        "shard_index": index,
        "shard_count": count,
        "split": p.split.as_str(),
        "rows": p.rows,
        "target": p.target,
        "jobs_done": p.jobs_done,
        "jobs": p.jobs,
        "episodes_done": p.episodes_done,
        "elapsed_s": started.elapsed().as_secs_f64(),
    })
}

/// The last line of `--progress jsonl`: the piece is whole.
fn done_line(manifest: &Manifest, (index, count): (u32, u32)) -> serde_json::Value {
    let rows = |split: Split| -> u64 { manifest.counts.get(&split).map_or(0, |t| t.values().sum()) };
    serde_json::json!({
        "event": "done",
        "shard_index": index,
        "shard_count": count,
        "rows": {"train": rows(Split::Train), "val": rows(Split::Val)},
        "shards": manifest.shards.len(),
        "wall_time_s": manifest.wall_time_s,
    })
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
    for split in Split::ALL {
        if let Some(target) = manifest.recipe.target(split)
            && manifest.is_complete()
            && rows(split) < target
        {
            eprintln!(
                "note: {split} has {} of its {target} target rows: some scenes gave fewer rows than \
                 their share within their episodes; raise [episodes] {split} (an upper bound: a scene \
                 stops at its share)",
                rows(split),
                split = split.as_str()
            );
        }
    }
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
