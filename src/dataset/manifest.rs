//! The corpus manifest, `DIR/manifest.json` (`schemas/manifest.schema.json`):
//! who made the corpus and how (generator, resolved recipe, seed, layout),
//! every shard with its rows and SHA-256, what it holds (rows per split and
//! task, the reward spread of selection samples, the candidate counts of
//! selection rows, the most images a row carries), what was left out and
//! why, and how long it took.
//!
//! Version 2 added `candidate_counts`, `max_images_per_task` and
//! `max_images`; a version 1 manifest still reads (they come out empty and
//! 0, and the checks that need them are skipped).
//!
//! The shards are deterministic; the manifest is too except for
//! `wall_time_s`. Pieces of a partitioned run (`--shard-index I
//! --shard-count K`) each write a manifest naming their piece; [`Manifest::merge`]
//! joins them.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::DatasetError;
use super::layout::Layout;
use super::recipe::Recipe;
use super::shards::{CorpusOutput, ShardInfo};
use super::stats::{CandidateCounts, CorpusStats, RewardSpread, SELECTION_TASKS};
use crate::reward::answer::Task;

/// File name of the manifest at the corpus root.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Manifest format version this build writes (and the newest it reads).
pub const MANIFEST_VERSION: u32 = 2;

/// The first version that records candidate counts and image maxima.
pub const IMAGES_VERSION: u32 = 2;

/// Name of the program that wrote a corpus.
pub const GENERATOR_NAME: &str = "pigeon";

/// Which program (and version) wrote a corpus.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generator {
    pub name: String,
    pub version: String,
}

impl Generator {
    /// This build.
    pub fn current() -> Generator {
        Generator {
            name: GENERATOR_NAME.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

/// The manifest document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format_version: u32,
    pub generator: Generator,
    /// The resolved recipe (defaults filled in, paths resolved).
    pub recipe: Recipe,
    /// The run seed (the recipe's).
    pub seed: u64,
    /// The shard layout (the recipe's).
    pub layout: Layout,
    /// Into how many pieces the run's episodes were partitioned (1: whole).
    pub partition_count: u32,
    /// Which pieces this corpus holds, ascending (`[0]` for a whole run).
    pub partitions: Vec<u32>,
    /// Every shard, train's first, each split in order.
    pub shards: Vec<ShardInfo>,
    /// Split -> task -> rows.
    pub counts: BTreeMap<super::sample::Split, BTreeMap<String, u64>>,
    /// Split -> variance histogram of the selection samples' soft rewards.
    pub reward_spread: BTreeMap<super::sample::Split, RewardSpread>,
    /// Selection task -> candidates a row offers -> rows, both splits
    /// together (version 2 on).
    #[serde(default)]
    pub candidate_counts: CandidateCounts,
    /// Task -> the most images one row of it carries, both splits together
    /// (version 2 on).
    #[serde(default)]
    pub max_images_per_task: BTreeMap<String, u64>,
    /// The most images any row carries: the least `limit_images` a trainer
    /// can set (version 2 on; 0 in older manifests).
    #[serde(default)]
    pub max_images: u64,
    /// Reason -> decisions not written (ambiguous confirmations, task caps, ...).
    pub dropped: BTreeMap<String, u64>,
    /// Seconds the run took (for merged pieces, the sum of theirs).
    pub wall_time_s: f64,
}

impl Manifest {
    /// The manifest of a whole (unpartitioned) run.
    pub fn new(recipe: Recipe, output: CorpusOutput, dropped: BTreeMap<String, u64>, wall_time_s: f64) -> Manifest {
        Manifest::for_partition(recipe, output, dropped, wall_time_s, 0, 1)
    }

    /// The manifest of piece `index` of a run partitioned into `count` pieces.
    pub fn for_partition(
        recipe: Recipe,
        output: CorpusOutput,
        dropped: BTreeMap<String, u64>,
        wall_time_s: f64,
        index: u32,
        count: u32,
    ) -> Manifest {
        Manifest {
            format_version: MANIFEST_VERSION,
            generator: Generator::current(),
            seed: recipe.seed,
            layout: recipe.layout,
            recipe,
            partition_count: count.max(1),
            partitions: vec![index],
            shards: output.shards,
            max_images: output.stats.corpus_max_images(),
            counts: output.stats.counts,
            reward_spread: output.stats.reward_spread,
            candidate_counts: output.stats.candidate_counts,
            max_images_per_task: output.stats.max_images,
            dropped,
            wall_time_s,
        }
    }

    /// The statistics part, as the writer computes it.
    pub fn stats(&self) -> CorpusStats {
        CorpusStats {
            counts: self.counts.clone(),
            reward_spread: self.reward_spread.clone(),
            candidate_counts: self.candidate_counts.clone(),
            max_images: self.max_images_per_task.clone(),
        }
    }

    /// Whether the manifest records candidate counts and image maxima
    /// (version 2 on).
    pub fn has_image_stats(&self) -> bool {
        self.format_version >= IMAGES_VERSION
    }

    /// Whether every piece of a partitioned run is here.
    pub fn is_complete(&self) -> bool {
        self.partitions.len() as u32 == self.partition_count
    }

    /// Check, then write `DIR/manifest.json` atomically (temporary file,
    /// sync, rename), so an inconsistent manifest is never written.
    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let path = dir.join(MANIFEST_FILE);
        self.check().map_err(|message| DatasetError::Manifest {
            path: path.clone(),
            message,
        })?;
        let tmp = dir.join(format!(".{MANIFEST_FILE}.tmp"));
        let mut text = serde_json::to_string_pretty(self).expect("a manifest always serialises");
        text.push('\n');
        let result = (|| {
            use std::io::Write;
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, &path)
        })();
        result.map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            DatasetError::io(&path, "writing the manifest", e)
        })
    }

    /// Read and check `DIR/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest, DatasetError> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::io(&path, "reading the manifest", e))?;
        Manifest::from_json(&text).map_err(|message| DatasetError::Manifest { path, message })
    }

    /// Parse and check manifest text; the error names the field at fault.
    pub fn from_json(text: &str) -> Result<Manifest, String> {
        let mut de = serde_json::Deserializer::from_str(text);
        let manifest: Manifest = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            format!("field `{path}`: {}", e.inner())
        })?;
        manifest.check()?;
        Ok(manifest)
    }

    /// The rules a manifest meets beyond its shape: a version this build
    /// reads, a valid recipe that agrees with `seed` and `layout`, sane
    /// partitions, unique shard files inside their split folder, counts that
    /// add up to the shards' rows, and (version 2 on) candidate histograms
    /// that add up to their task's rows and image maxima that agree.
    pub fn check(&self) -> Result<(), String> {
        if self.format_version == 0 || self.format_version > MANIFEST_VERSION {
            return Err(format!(
                "field `format_version`: {} is not a version this build reads (1 to {MANIFEST_VERSION})",
                self.format_version
            ));
        }
        self.recipe
            .validate()
            .map_err(|(field, message)| format!("field `recipe.{field}`: {message}"))?;
        if self.seed != self.recipe.seed {
            return Err(format!(
                "field `seed`: {} differs from the recipe's {}",
                self.seed, self.recipe.seed
            ));
        }
        if self.layout != self.recipe.layout {
            return Err(format!(
                "field `layout`: {} differs from the recipe's {}",
                self.layout, self.recipe.layout
            ));
        }
        if self.partition_count == 0 {
            return Err("field `partition_count`: must be at least 1".into());
        }
        if self.partitions.is_empty()
            || self.partitions.windows(2).any(|w| w[0] >= w[1])
            || self.partitions.iter().any(|&p| p >= self.partition_count)
        {
            return Err(format!(
                "field `partitions`: must be distinct ascending pieces below partition_count ({})",
                self.partition_count
            ));
        }
        let mut files = BTreeSet::new();
        for (i, shard) in self.shards.iter().enumerate() {
            let at = |m: String| format!("field `shards[{i}]`: {m}");
            let Some((folder, name)) = shard.file.split_once('/') else {
                return Err(at(format!("file `{}` is not inside a split folder", shard.file)));
            };
            if folder != shard.split.as_str()
                || name.contains('/')
                || name.starts_with('.')
                || !name.ends_with(".parquet")
            {
                return Err(at(format!(
                    "file `{}` must be a visible .parquet file directly in {}/",
                    shard.file, shard.split
                )));
            }
            if !files.insert(shard.file.as_str()) {
                return Err(at(format!("file `{}` is listed twice", shard.file)));
            }
            if shard.sha256.len() != 64
                || !shard
                    .sha256
                    .bytes()
                    .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
            {
                return Err(at("sha256 must be 64 lowercase hex digits".into()));
            }
            if shard.rows == 0 {
                return Err(at("a shard holds at least one row".into()));
            }
        }
        for split in super::sample::Split::ALL {
            let rows: u64 = self.shards.iter().filter(|s| s.split == split).map(|s| s.rows).sum();
            let counted: u64 = self.counts.get(&split).map_or(0, |c| c.values().sum());
            if rows != counted {
                return Err(format!(
                    "field `counts.{split}`: adds up to {counted} rows but the {split} shards hold {rows}"
                ));
            }
        }
        for (split, counts) in &self.counts {
            if let Some(task) = counts.keys().find(|t| Task::from_name(t).is_none()) {
                return Err(format!("field `counts.{split}.{task}`: not a task"));
            }
        }
        for (split, spread) in &self.reward_spread {
            if spread.counts.iter().sum::<u64>() != spread.selection_samples
                || spread.all_alike > spread.selection_samples
            {
                return Err(format!("field `reward_spread.{split}`: counts do not add up"));
            }
        }
        if self.has_image_stats() {
            self.check_image_stats()?;
        }
        if !(self.wall_time_s.is_finite() && self.wall_time_s >= 0.0) {
            return Err("field `wall_time_s`: must be a non-negative number of seconds".into());
        }
        Ok(())
    }

    /// Candidate histograms add up to their task's rows (both splits), and
    /// the image maxima are a task's at least one exactly when it has rows,
    /// with `max_images` the largest.
    fn check_image_stats(&self) -> Result<(), String> {
        let stats = self.stats();
        for (task, histogram) in &self.candidate_counts {
            let Some(t) = Task::from_name(task).filter(|t| SELECTION_TASKS.contains(t)) else {
                return Err(format!("field `candidate_counts.{task}`: not a selection task"));
            };
            if histogram.contains_key(&0) {
                return Err(format!(
                    "field `candidate_counts.{task}.0`: a selection row offers candidates"
                ));
            }
            let (sum, rows) = (histogram.values().sum::<u64>(), stats.task_rows_all(t));
            if sum != rows {
                return Err(format!(
                    "field `candidate_counts.{task}`: adds up to {sum} rows but counts say {task} has {rows}"
                ));
            }
        }
        for t in SELECTION_TASKS {
            let rows = stats.task_rows_all(t);
            if rows > 0 && !self.candidate_counts.contains_key(t.as_str()) {
                return Err(format!(
                    "field `candidate_counts`: {t} has {rows} rows but no histogram"
                ));
            }
        }
        for (task, &most) in &self.max_images_per_task {
            let Some(t) = Task::from_name(task) else {
                return Err(format!("field `max_images_per_task.{task}`: not a task"));
            };
            let rows = stats.task_rows_all(t);
            if (rows > 0) != (most > 0) {
                return Err(format!(
                    "field `max_images_per_task.{task}`: is {most} but {task} has {rows} rows \
                     (a row carries at least one image)"
                ));
            }
        }
        for t in Task::ALL {
            let rows = stats.task_rows_all(t);
            if rows > 0 && !self.max_images_per_task.contains_key(t.as_str()) {
                return Err(format!(
                    "field `max_images_per_task`: {t} has {rows} rows but no maximum"
                ));
            }
        }
        let most = stats.corpus_max_images();
        if self.max_images != most {
            return Err(format!(
                "field `max_images`: is {} but the largest of max_images_per_task is {most}",
                self.max_images
            ));
        }
        Ok(())
    }

    /// Join the manifests of pieces of one partitioned run: same generator,
    /// recipe (seed and layout included) and partition count, no piece or
    /// shard file twice. Shards, counts, spreads, candidate histograms and
    /// drops add up, image maxima take the largest; wall times are summed
    /// (machine-seconds).
    pub fn merge(manifests: &[Manifest]) -> Result<Manifest, DatasetError> {
        let merr = |m: String| DatasetError::Merge(m);
        let (first, rest) = manifests
            .split_first()
            .ok_or_else(|| merr("no manifests given".into()))?;
        let mut merged = first.clone();
        for (i, m) in rest.iter().enumerate() {
            let which = i + 2;
            if m.generator != first.generator {
                return Err(merr(format!(
                    "manifest {which} was written by {} {}, manifest 1 by {} {}",
                    m.generator.name, m.generator.version, first.generator.name, first.generator.version
                )));
            }
            if m.format_version != first.format_version {
                return Err(merr(format!(
                    "manifest {which} has format version {}, manifest 1 has {}",
                    m.format_version, first.format_version
                )));
            }
            if m.layout != first.layout {
                return Err(merr(format!(
                    "manifest {which} has layout {}, manifest 1 has {}",
                    m.layout, first.layout
                )));
            }
            if m.recipe != first.recipe {
                return Err(merr(format!(
                    "manifest {which} was made from a different recipe (`{}`, seed {}) than manifest 1 (`{}`, seed {})",
                    m.recipe.name, m.recipe.seed, first.recipe.name, first.recipe.seed
                )));
            }
            if m.partition_count != first.partition_count {
                return Err(merr(format!(
                    "manifest {which} is a piece of {} partitions, manifest 1 of {}",
                    m.partition_count, first.partition_count
                )));
            }
            if let Some(p) = m.partitions.iter().find(|p| merged.partitions.contains(p)) {
                return Err(merr(format!("partition {p} appears twice (manifest {which})")));
            }
            if let Some(s) = m.shards.iter().find(|s| merged.shards.iter().any(|t| t.file == s.file)) {
                return Err(merr(format!(
                    "shard file {} appears twice (manifest {which}); pieces need distinct shard name prefixes",
                    s.file
                )));
            }
            merged.partitions.extend(&m.partitions);
            merged.shards.extend(m.shards.iter().cloned());
            let mut stats = merged.stats();
            stats.merge(&m.stats());
            merged.max_images = stats.corpus_max_images();
            merged.counts = stats.counts;
            merged.reward_spread = stats.reward_spread;
            merged.candidate_counts = stats.candidate_counts;
            merged.max_images_per_task = stats.max_images;
            for (reason, n) in &m.dropped {
                *merged.dropped.entry(reason.clone()).or_insert(0) += n;
            }
            merged.wall_time_s += m.wall_time_s;
        }
        merged.partitions.sort_unstable();
        merged
            .shards
            .sort_by(|a, b| (a.split, &a.file).cmp(&(b.split, &b.file)));
        Ok(merged)
    }
}
