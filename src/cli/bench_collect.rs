//! `pigeon bench collect`: collection speed (rows per second), bytes per
//! row and peak memory, at all cores and, side by side, at one thread (the
//! two corpora must be the same bytes).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::collect::{RunOptions, collect};
use crate::dataset::{Manifest, Recipe};

/// The benchmark's corpus: procedural houses, training rows only.
const BENCH_RECIPE: &str = r#"
name = "bench-collect"
seed = 7
scenes = ["procedural:100..160"]
val_fraction = 0.0
rows_per_shard = 1000
[episodes]
train = 240
[episodes.sampler]
min_distance = 1.5
categories = ["chair", "bed", "plant", "toilet", "tv_monitor", "sofa"]
[target_samples]
train = 400
"#;

#[derive(Debug, Args)]
pub struct CollectBenchArgs {
    /// Recipe to collect (default: a built-in one of 60 procedural houses).
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    /// Training rows to collect (overrides the recipe's train target).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Threads of the main run (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Skip the one-thread run (and the byte-identity check).
    #[arg(long)]
    pub no_single: bool,
    /// Where the corpora go (default: a fresh folder in the temp dir, removed after).
    #[arg(long)]
    pub work_dir: Option<PathBuf>,
}

struct Figures {
    seconds: f64,
    rows: u64,
    bytes: u64,
    images: u64,
    manifest: Manifest,
}

pub fn run(args: &CollectBenchArgs) -> Result<()> {
    let mut recipe = match &args.recipe {
        Some(p) => Recipe::load(p)?,
        None => Recipe::parse(BENCH_RECIPE, "built-in bench recipe")?,
    };
    if let Some(n) = args.samples {
        recipe.target_samples.train = Some(n);
    }
    let temp = args.work_dir.is_none();
    let work = args
        .work_dir
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("pigeon-bench-collect-{}", std::process::id())));
    if work.exists() && std::fs::read_dir(&work)?.next().is_some() {
        bail!("{}: the work folder must be empty", work.display());
    }
    let threads = if args.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.threads
    };
    let result = (|| -> Result<()> {
        let main = one_run(&recipe, &work.join(format!("t{threads}")), threads)?;
        print("collect", threads, &main);
        if !args.no_single && threads > 1 {
            let single = one_run(&recipe, &work.join("t1"), 1)?;
            print("collect", 1, &single);
            let same = shard_hashes(&main.manifest) == shard_hashes(&single.manifest);
            println!(
                "collect: speed-up {threads} threads / 1 thread = {:.2}x; shards byte-identical: {same}",
                single.seconds / main.seconds
            );
            if !same {
                bail!("the corpora at {threads} threads and 1 thread differ");
            }
        }
        let rate = main.rows as f64 / main.seconds;
        println!(
            "collect: 30,000 rows at this rate take {:.1} min; peak memory (VmHWM) {:.0} MB",
            30_000.0 / rate / 60.0,
            peak_rss_mb().unwrap_or(f64::NAN)
        );
        Ok(())
    })();
    if temp {
        let _ = std::fs::remove_dir_all(&work);
    }
    result
}

fn one_run(recipe: &Recipe, out: &Path, threads: usize) -> Result<Figures> {
    let started = Instant::now();
    let options = RunOptions {
        threads,
        ..RunOptions::default()
    };
    let manifest =
        collect(recipe, out, &options, &|_| {}).with_context(|| format!("collecting into {}", out.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    let rows: u64 = manifest.shards.iter().map(|s| s.rows).sum();
    let bytes: u64 = manifest.shards.iter().map(|s| s.bytes).sum();
    let mut images = 0u64;
    for shard in &manifest.shards {
        let reader = crate::dataset::ShardReader::open(&out.join(&shard.file), manifest.layout)?;
        reader.for_each_row(|_, row| images += row.images.map_or(0, |v| v.len()) as u64)?;
    }
    Ok(Figures {
        seconds,
        rows,
        bytes,
        images,
        manifest,
    })
}

fn print(name: &str, threads: usize, f: &Figures) {
    let dropped: u64 = f.manifest.dropped.values().sum();
    println!(
        "{name}: {threads} threads: {} rows in {:.1} s = {:.1} rows/s; {:.1} KB per row ({:.2} images per row, {:.1} KB per image); {dropped} decisions left out",
        f.rows,
        f.seconds,
        f.rows as f64 / f.seconds,
        f.bytes as f64 / f.rows.max(1) as f64 / 1e3,
        f.images as f64 / f.rows.max(1) as f64,
        f.bytes as f64 / f.images.max(1) as f64 / 1e3,
    );
}

fn shard_hashes(m: &Manifest) -> Vec<(String, String)> {
    m.shards.iter().map(|s| (s.file.clone(), s.sha256.clone())).collect()
}

/// The process's peak resident memory, from Linux's /proc.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
