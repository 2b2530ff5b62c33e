//! What a collection run will do, decided before any episode runs: the
//! scenes a recipe names (each with a key that says where it came from),
//! the split of each scene, and the ordered list of scene jobs (one scene,
//! so many episodes) of this piece of the run.
//!
//! Everything here depends only on the recipe and the piece (`--shard-index
//! I --shard-count K`), never on the thread count or the clock, so the same
//! recipe always gives the same jobs in the same order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use sha2::{Digest, Sha256};

use crate::agent::Task;
use crate::dataset::{Recipe, SceneSource, Split};
use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::scene::procthor::{self, AssetDb, HouseReader, HouseText};
use crate::scene::{Scene, native};

/// Where one scene comes from.
#[derive(Debug, Clone)]
pub enum SceneOrigin {
    Procedural(u64),
    Native(PathBuf),
    /// One house of a ProcTHOR file, kept as its text until a job loads it.
    Procthor {
        file: Arc<str>,
        single: bool,
        house: Arc<HouseText>,
        assets: Arc<AssetDb>,
    },
}

/// One scene of the recipe.
#[derive(Debug, Clone)]
pub struct SceneEntry {
    /// Stable name of the scene's source: `procedural:7`, the scene file's
    /// path, or `FILE#INDEX` for a ProcTHOR house. Splits are drawn on it.
    pub key: String,
    pub origin: SceneOrigin,
}

impl SceneEntry {
    /// Load (or generate, or convert) the scene.
    pub fn load(&self) -> Result<Scene> {
        match &self.origin {
            SceneOrigin::Procedural(seed) => {
                try_generate(*seed, &ProceduralConfig::default()).with_context(|| format!("generating {}", self.key))
            }
            SceneOrigin::Native(path) => native::load(path).with_context(|| format!("scene {}", self.key)),
            SceneOrigin::Procthor {
                file,
                single,
                house,
                assets,
            } => procthor::import_house_text(file, *single, house, assets)
                .with_context(|| format!("importing ProcTHOR house {}", self.key)),
        }
    }
}

/// One unit of work: up to `episodes` episodes in one scene, until the job
/// has its `quota` of rows.
///
/// A job's rows depend only on the recipe and the job, never on another
/// job: the split's target and task caps are shared out over its jobs in
/// advance instead of being counted across them as rows arrive. That is
/// what lets any partition of the jobs (`--shard-count K`, scheduled and
/// retried in any order) add up to exactly the rows of a single run.
#[derive(Debug, Clone)]
pub struct SceneJob {
    /// Position in the run's (unpartitioned) job list; seeds and the
    /// partition are drawn from it.
    pub index: usize,
    pub scene: Arc<SceneEntry>,
    pub split: Split,
    pub episodes: u64,
    /// Rows the job writes at most (its share of the split's
    /// `target_samples`), if the recipe sets a target.
    pub quota: Option<u64>,
    /// Rows of a task the job writes at most (its share of `tasks.max`).
    pub task_caps: BTreeMap<String, u64>,
}

impl SceneJob {
    /// The job's cap on `task`, if the recipe caps it.
    pub fn task_cap(&self, task: Task) -> Option<u64> {
        self.task_caps.get(task.as_str()).copied()
    }
}

/// The jobs of one piece of a run, train's first, each split in its order.
#[derive(Debug, Clone)]
pub struct Plan {
    pub jobs: Vec<SceneJob>,
    /// Rows each split of this piece writes at most (the sum of its jobs'
    /// quotas), if the recipe sets a target.
    pub targets: [Option<u64>; 2],
    /// Scenes per split in the whole run (train, val).
    pub scenes: [usize; 2],
}

impl Plan {
    /// The plan of piece `index` of `count` (`0` of `1` for a whole run).
    /// Errors name the recipe entry at fault: a missing file, an empty
    /// folder, a ProcTHOR file that cannot be read or a missing asset database.
    pub fn build(recipe: &Recipe, index: u32, count: u32) -> Result<Plan> {
        if count == 0 || index >= count {
            bail!("--shard-index {index} is not below --shard-count {count}");
        }
        let entries = catalogue(recipe)?;
        let keys: Vec<String> = entries.iter().map(|e| e.key.clone()).collect();
        let splits = recipe.assign_splits(&keys);
        let mut jobs = Vec::new();
        let mut scenes = [0usize; 2];
        for (slot, split) in Split::ALL.into_iter().enumerate() {
            let mut mine: Vec<(&SceneEntry, [u8; 32])> = entries
                .iter()
                .zip(&splits)
                .filter(|(_, s)| **s == split)
                .map(|(e, _)| (e, order_key(recipe.seed, &e.key)))
                .collect();
            // A seeded shuffle: a run that stops at its target early still
            // draws on scenes from the whole list, not only the first ones.
            mine.sort_by(|a, b| a.1.cmp(&b.1).then_with(|| a.0.key.cmp(&b.0.key)));
            scenes[slot] = mine.len();
            let total = match split {
                Split::Train => recipe.episodes.train,
                Split::Val => recipe.episodes.val,
            };
            if mine.is_empty() {
                continue;
            }
            let n = mine.len() as u64;
            let with_episodes: Vec<(&SceneEntry, u64)> = mine
                .into_iter()
                .enumerate()
                .map(|(i, (entry, _))| (entry, share(total, n, i as u64)))
                .filter(|&(_, episodes)| episodes > 0)
                .collect();
            let jobs_here = with_episodes.len() as u64;
            let target = recipe.target(split);
            for (p, (entry, episodes)) in with_episodes.into_iter().enumerate() {
                let p = p as u64;
                let quota = target.map(|t| share(t, jobs_here, p));
                if quota == Some(0) {
                    continue;
                }
                let task_caps = recipe
                    .tasks
                    .max
                    .iter()
                    .map(|(task, &cap)| (task.clone(), share(cap, jobs_here, p)))
                    .collect();
                jobs.push(SceneJob {
                    index: jobs.len(),
                    scene: Arc::new(entry.clone()),
                    split,
                    episodes,
                    quota,
                    task_caps,
                });
            }
        }
        jobs.retain(|j| j.index % count as usize == index as usize);
        let target_of = |split: Split| {
            recipe
                .target(split)
                .map(|_| jobs.iter().filter(|j| j.split == split).filter_map(|j| j.quota).sum())
        };
        let targets = [target_of(Split::Train), target_of(Split::Val)];
        Ok(Plan { jobs, targets, scenes })
    }

    /// The target of one split, if any.
    pub fn target(&self, split: Split) -> Option<u64> {
        self.targets[split as usize]
    }

    /// Episodes this piece runs at most.
    pub fn episodes(&self) -> u64 {
        self.jobs.iter().map(|j| j.episodes).sum()
    }
}

/// Position `p`'s part of `total` shared out over `n` (the first
/// `total mod n` positions get one more).
fn share(total: u64, n: u64, p: u64) -> u64 {
    total / n + u64::from(p < total % n)
}

fn order_key(seed: u64, key: &str) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(b"collect-order");
    h.update(seed.to_le_bytes());
    h.update(key.as_bytes());
    h.finalize().into()
}

/// Every scene the recipe names, in recipe order.
fn catalogue(recipe: &Recipe) -> Result<Vec<SceneEntry>> {
    let mut entries = Vec::new();
    let mut assets: Option<Arc<AssetDb>> = None;
    for (i, source) in recipe.scene_sources().into_iter().enumerate() {
        let at = || format!("recipe scenes[{i}] (`{}`)", recipe.scenes[i]);
        match source {
            SceneSource::Procedural { start, end } => entries.extend((start..end).map(|seed| SceneEntry {
                key: format!("procedural:{seed}"),
                origin: SceneOrigin::Procedural(seed),
            })),
            SceneSource::Native(path) => {
                let files = native_files(&path).with_context(at)?;
                entries.extend(files.into_iter().map(|p| SceneEntry {
                    key: p.display().to_string(),
                    origin: SceneOrigin::Native(p),
                }));
            }
            SceneSource::Procthor(path) => {
                let db = match &assets {
                    Some(db) => db.clone(),
                    None => {
                        let located =
                            procthor::locate_asset_db(recipe.procthor.asset_db.as_deref()).with_context(at)?;
                        let db = Arc::new(AssetDb::load(&located).with_context(at)?);
                        assets = Some(db.clone());
                        db
                    }
                };
                entries.extend(procthor_houses(&path, recipe.procthor.limit, &db).with_context(at)?);
            }
        }
    }
    if entries.is_empty() {
        bail!("the recipe's scenes name no scene");
    }
    Ok(entries)
}

fn native_files(path: &Path) -> Result<Vec<PathBuf>> {
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .with_context(|| format!("reading scene folder {}", path.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        if files.is_empty() {
            bail!("scene folder {} holds no *.json files", path.display());
        }
        return Ok(files);
    }
    if !path.is_file() {
        bail!("scene file {} does not exist", path.display());
    }
    Ok(vec![path.to_path_buf()])
}

fn procthor_houses(path: &Path, limit: Option<usize>, assets: &Arc<AssetDb>) -> Result<Vec<SceneEntry>> {
    let reader = HouseReader::open(path)?;
    let file: Arc<str> = Arc::from(reader.file());
    let single = reader.is_single_house();
    let mut out = Vec::new();
    for house in reader.take(limit.unwrap_or(usize::MAX)) {
        let house = house?;
        out.push(SceneEntry {
            key: format!("{}#{}", path.display(), house.index),
            origin: SceneOrigin::Procthor {
                file: file.clone(),
                single,
                house: Arc::new(house),
                assets: assets.clone(),
            },
        });
    }
    if out.is_empty() {
        bail!("ProcTHOR file {} holds no house", path.display());
    }
    Ok(out)
}
