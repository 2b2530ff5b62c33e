//! The resume point of an interrupted collection: `DIR/.collect-progress.json`.
//!
//! Written (temporary file, sync, rename) each time a shard is finished, it
//! records the finished shards with their statistics, what was dropped so
//! far, and the cursor: the position in the run's deterministic stream of
//! decisions just after the last row those shards hold. `--resume` checks
//! the shards against it, then starts the stream at the cursor, so no
//! finished shard is written again and the result is the same bytes as an
//! uninterrupted run. The file starts with `.` and sits at the corpus root,
//! outside the split folders trainers read; it is removed when the run
//! finishes.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::dataset::stats::CandidateCounts;
use crate::dataset::{CorpusOutput, CorpusStats, Recipe, RewardSpread, ShardInfo, Split};

/// File name of the checkpoint at the corpus root.
pub const CHECKPOINT_FILE: &str = ".collect-progress.json";

/// A position in the stream of decisions: job `job` (index into the plan's
/// jobs), its episode `episode`, that episode's decision `decision`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cursor {
    pub job: usize,
    pub episode: usize,
    pub decision: usize,
}

/// Everything a resumed run needs to go on where the last shard ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// The resolved recipe of the run (a resume with another recipe is refused).
    pub recipe: Recipe,
    pub partition_index: u32,
    pub partition_count: u32,
    pub shards: Vec<ShardInfo>,
    pub counts: BTreeMap<Split, BTreeMap<String, u64>>,
    pub reward_spread: BTreeMap<Split, RewardSpread>,
    /// Selection task -> candidates a row offers -> rows (for the manifest).
    pub candidate_counts: CandidateCounts,
    /// Task -> the most images a row of it carries (for the manifest).
    pub max_images: BTreeMap<String, u64>,
    pub dropped: BTreeMap<String, u64>,
    pub cursor: Cursor,
    /// Seconds spent before the interruption.
    pub wall_time_s: f64,
}

impl Checkpoint {
    /// The finished shards and their statistics, as the writer resumes from them.
    pub fn output(&self) -> CorpusOutput {
        CorpusOutput {
            shards: self.shards.clone(),
            stats: CorpusStats {
                counts: self.counts.clone(),
                reward_spread: self.reward_spread.clone(),
                candidate_counts: self.candidate_counts.clone(),
                max_images: self.max_images.clone(),
            },
        }
    }

    /// The checkpoint file of a corpus directory.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(CHECKPOINT_FILE)
    }

    /// Read the checkpoint of `dir`, if there is one.
    pub fn read(dir: &Path) -> Result<Option<Checkpoint>> {
        let path = Self::path(dir);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        let checkpoint =
            serde_json::from_str(&text).with_context(|| format!("{}: not a collection checkpoint", path.display()))?;
        Ok(Some(checkpoint))
    }

    /// Write atomically: a reader sees the old checkpoint or the new one.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = Self::path(dir);
        let tmp = dir.join(format!("{CHECKPOINT_FILE}.tmp"));
        let text = serde_json::to_vec_pretty(self).context("serialising the checkpoint")?;
        let mut file = std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
        file.write_all(&text)
            .and_then(|()| file.sync_all())
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
        Ok(())
    }

    /// Refuse to resume under other settings, and check that every finished
    /// shard is on disk as recorded (size and SHA-256).
    pub fn check(&self, dir: &Path, recipe: &Recipe, index: u32, count: u32) -> Result<()> {
        let path = Self::path(dir);
        if self.recipe != *recipe {
            bail!(
                "{}: the interrupted run used another recipe (or another version of it); \
                 resume with the same recipe, or start again in an empty directory",
                path.display()
            );
        }
        if (self.partition_index, self.partition_count) != (index, count) {
            bail!(
                "{}: the interrupted run was piece {} of {}, not {index} of {count}",
                path.display(),
                self.partition_index,
                self.partition_count
            );
        }
        for shard in &self.shards {
            let file = dir.join(&shard.file);
            let (sha, bytes) = crate::dataset::shards::file_sha256(&file)
                .with_context(|| format!("{}: finished shard {} is missing", path.display(), shard.file))?;
            if sha != shard.sha256 || bytes != shard.bytes {
                bail!(
                    "{}: shard {} changed since it was written (SHA-256 or size differ); \
                     start again in an empty directory",
                    path.display(),
                    shard.file
                );
            }
        }
        Ok(())
    }
}
