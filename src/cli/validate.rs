//! `pigeon validate DIR`: check a corpus before training on it.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use crate::dataset::validate_corpus;

/// Arguments of `pigeon validate`.
#[derive(Debug, Args)]
#[command(after_help = "\
Checks: the manifest (schemas/manifest.schema.json) and its counts; the split folders hold only \
the manifest's finished shards; every shard's SHA-256, size, row count, row groups and Arrow \
schema (with the Hugging Face features); every row's answer parses and is valid for its task, \
every image decodes, the prompt has one image slot per image, meta is a JSON object, \
sample_id is unique, a selection marked meta.greedy chose a candidate at the row's minimum label \
distance, and no scene is in both splits. Problems go to stderr as \
`FILE row N field `F`: message`; the exit code is 1 if there is any. With --limit-images N, rows \
carrying more than N images are reported per task as warnings (stderr, exit code unchanged), with \
the limit the corpus needs (the manifest's max_images).")]
pub struct ValidateArgs {
    /// The corpus directory (holding manifest.json).
    pub dir: PathBuf,
    /// Print at most this many problems (all are counted).
    #[arg(long, default_value_t = 100)]
    pub max_problems: usize,
    /// The trainer's `limit_images` (vLLM's images per prompt): warn about
    /// every task with rows carrying more images than this, which vLLM
    /// would refuse.
    #[arg(long, value_name = "N")]
    pub limit_images: Option<usize>,
}

/// Run the checks and report.
pub fn run(args: &ValidateArgs) -> Result<()> {
    let report = validate_corpus(&args.dir);
    if let Some(limit) = args.limit_images {
        for line in report.image_limit_warnings(limit) {
            eprintln!("{}: warning: --limit-images {limit}: {line}", args.dir.display());
        }
    }
    for problem in report.problems.iter().take(args.max_problems) {
        eprintln!("{}: {problem}", args.dir.display());
    }
    if report.problems.len() > args.max_problems {
        eprintln!("... and {} more problems", report.problems.len() - args.max_problems);
    }
    if !report.is_ok() {
        bail!(
            "{}: {} problems in {} shards ({} rows checked)",
            args.dir.display(),
            report.problems.len(),
            report.shards_checked,
            report.rows_checked
        );
    }
    let layout = report.manifest.as_ref().map_or("?", |m| m.layout.as_str());
    println!(
        "{}: ok ({layout} layout, {} shards, {} rows, {} images, at most {} in a row)",
        args.dir.display(),
        report.shards_checked,
        report.rows_checked,
        report.images_checked,
        report.needed_image_limit()
    );
    Ok(())
}
