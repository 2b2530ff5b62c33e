//! Corpus recipes: a TOML file (`datasets/recipes/*.toml`,
//! `schemas/recipe.schema.json`) that says everything a collection run
//! needs: which scenes, how many episodes and how they are sampled, the
//! validation split, which tasks to keep, image size and encoding, the shard
//! layout and sizes, and the seed. The manifest stores the resolved recipe
//! (defaults filled in, paths resolved), so a corpus records how it was made.
//!
//! Unknown keys are errors, and every error names the file and the field.
//! Relative paths inside a recipe (scene files and folders, the asset
//! database) are relative to the recipe file, so a recipe works from any
//! working directory.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::images::{DEFAULT_JPEG_QUALITY, ImageEncoding, ImageOptions};
use super::layout::Layout;
use super::sample::Split;
use super::shards::{DEFAULT_NAME_PREFIX, DEFAULT_ROW_GROUP_ROWS, DEFAULT_ROWS_PER_SHARD, WriterOptions};
use crate::reward::answer::Task;
use crate::sim::sampler::SamplerConfig;

/// Default share of scenes held out for validation.
pub const DEFAULT_VAL_FRACTION: f64 = 0.1;

/// A recipe that failed to load: the file, the field and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct RecipeError {
    /// The recipe file as given (or a label for recipes not read from a file).
    pub file: String,
    /// Dotted path of the field at fault (`images.jpeg_quality`,
    /// `scenes[2]`); empty when the file as a whole is at fault.
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for RecipeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.field.is_empty() {
            write!(f, "recipe {}: {}", self.file, self.message)
        } else {
            write!(f, "recipe {}: field `{}`: {}", self.file, self.field, self.message)
        }
    }
}

/// Everything a collection run needs; see the module docs and `docs/dataset.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// Short name of the corpus (`smoke`, `pigeon-30k`).
    pub name: String,
    /// Free text for people.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Run seed: episodes, the split and the policy's draws derive from it.
    pub seed: u64,
    /// Scene sources, in order: `procedural:SEED`, `procedural:A..B` (B
    /// exclusive), native scene JSON files or folders of them, ProcTHOR
    /// `*.jsonl(.gz)` files (or `procthor:FILE` for a single-house `.json`).
    pub scenes: Vec<String>,
    /// Settings for the ProcTHOR sources.
    #[serde(default, skip_serializing_if = "ProcthorOptions::is_default")]
    pub procthor: ProcthorOptions,
    pub episodes: EpisodePlan,
    /// Optional sample targets: the most rows of each split, shared out over
    /// its scenes (each scene's job stops at its share).
    #[serde(default, skip_serializing_if = "SplitTargets::is_empty")]
    pub target_samples: SplitTargets,
    /// Share of scenes (not samples) held out for validation, in [0, 1).
    #[serde(default = "default_val_fraction")]
    pub val_fraction: f64,
    #[serde(default)]
    pub tasks: TaskPlan,
    #[serde(default)]
    pub images: ImageSettings,
    #[serde(default)]
    pub layout: Layout,
    #[serde(default = "default_rows_per_shard")]
    pub rows_per_shard: usize,
    #[serde(default = "default_row_group_rows")]
    pub row_group_rows: usize,
    /// Leave out confirmations whose pixel count falls between the absent
    /// and present thresholds (every answer would score 0.5; docs/rewards.md).
    #[serde(default = "yes")]
    pub drop_ambiguous_confirmations: bool,
    /// Leave out selections whose candidates all earn the same reward (one
    /// candidate, all unreachable, all at one distance): GRPO learns nothing
    /// from a group whose rewards cannot differ.
    #[serde(default = "yes")]
    pub drop_uniform_selections: bool,
}

/// ProcTHOR import settings.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProcthorOptions {
    /// ProcTHOR's `asset-database.json`; default: found as `pigeon scene
    /// import-procthor` finds it ($PIGEON_PROCTHOR_ASSET_DB, the `procthor`
    /// Python package).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asset_db: Option<PathBuf>,
    /// Use only the first N houses of each ProcTHOR file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit: Option<usize>,
}

impl ProcthorOptions {
    fn is_default(&self) -> bool {
        *self == ProcthorOptions::default()
    }
}

/// How many episodes to run over each split's scenes, and how to sample them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodePlan {
    /// Episodes over the train scenes (at most this many when a target is set).
    pub train: u64,
    /// Episodes over the validation scenes.
    #[serde(default)]
    pub val: u64,
    /// Start/goal sampling (`crate::sim::sampler::SamplerConfig`).
    #[serde(default)]
    pub sampler: SamplerConfig,
}

/// Rows a split stops at; `None`: run all its episodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SplitTargets {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub val: Option<u64>,
}

impl SplitTargets {
    fn is_empty(&self) -> bool {
        self.train.is_none() && self.val.is_none()
    }

    /// The target of one split.
    pub fn of(&self, split: Split) -> Option<u64> {
        match split {
            Split::Train => self.train,
            Split::Val => self.val,
        }
    }
}

/// Which decision tasks are written, and caps per task.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskPlan {
    /// Task names to keep (default: all six).
    pub keep: Vec<String>,
    /// Task name -> most rows of that task per split; others are dropped
    /// (counted in the manifest).
    pub max: BTreeMap<String, u64>,
}

impl Default for TaskPlan {
    fn default() -> Self {
        TaskPlan {
            keep: Task::ALL.iter().map(|t| t.as_str().to_string()).collect(),
            max: BTreeMap::new(),
        }
    }
}

/// Size and encoding of the views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageSettings {
    pub width: u32,
    pub height: u32,
    pub encoding: ImageEncoding,
    /// 1-100, used for JPEG.
    pub jpeg_quality: u8,
}

impl Default for ImageSettings {
    fn default() -> Self {
        ImageSettings {
            width: 640,
            height: 480,
            encoding: ImageEncoding::Jpeg,
            jpeg_quality: DEFAULT_JPEG_QUALITY,
        }
    }
}

fn default_val_fraction() -> f64 {
    DEFAULT_VAL_FRACTION
}
fn default_rows_per_shard() -> usize {
    DEFAULT_ROWS_PER_SHARD
}
fn default_row_group_rows() -> usize {
    DEFAULT_ROW_GROUP_ROWS
}
fn yes() -> bool {
    true
}

/// One entry of `scenes`, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneSource {
    /// Procedural houses with seeds `start..end` (end exclusive).
    Procedural { start: u64, end: u64 },
    /// A native scene JSON file, or a folder of them (sorted by name).
    Native(PathBuf),
    /// A ProcTHOR file: one house `.json`, or `.jsonl` / `.jsonl.gz`.
    Procthor(PathBuf),
}

/// Most seeds one `procedural:A..B` entry may name.
const MAX_SEEDS: u64 = 1_000_000;

impl SceneSource {
    /// Parse a `scenes` entry.
    pub fn parse(entry: &str) -> Result<SceneSource, String> {
        if let Some(spec) = entry.strip_prefix("procedural:") {
            let seed = |s: &str| -> Result<u64, String> {
                s.trim()
                    .parse()
                    .map_err(|_| format!("`{entry}`: `{s}` is not a seed (an integer)"))
            };
            return match spec.split_once("..") {
                Some((a, b)) => {
                    let (start, end) = (seed(a)?, seed(b)?);
                    if start >= end {
                        return Err(format!(
                            "`{entry}`: empty seed range (END is exclusive: procedural:0..10 is seeds 0 to 9)"
                        ));
                    }
                    if end - start > MAX_SEEDS {
                        return Err(format!("`{entry}`: more than {MAX_SEEDS} seeds"));
                    }
                    Ok(SceneSource::Procedural { start, end })
                }
                None => {
                    let s = seed(spec)?;
                    Ok(SceneSource::Procedural {
                        start: s,
                        end: s.checked_add(1).ok_or_else(|| format!("`{entry}`: seed too large"))?,
                    })
                }
            };
        }
        if let Some(path) = entry.strip_prefix("procthor:") {
            if path.is_empty() {
                return Err("`procthor:` needs a file".into());
            }
            return Ok(SceneSource::Procthor(PathBuf::from(path)));
        }
        if entry.trim().is_empty() {
            return Err("must name a scene source".into());
        }
        if entry.contains(':') && !Path::new(entry).exists() && entry.split(':').next().is_some_and(|p| p.len() > 1) {
            return Err(format!(
                "`{entry}`: unknown source kind (expected procedural:..., procthor:FILE or a path)"
            ));
        }
        if entry.ends_with(".jsonl") || entry.ends_with(".jsonl.gz") {
            return Ok(SceneSource::Procthor(PathBuf::from(entry)));
        }
        Ok(SceneSource::Native(PathBuf::from(entry)))
    }

    /// The entry again, as a recipe spells it.
    pub fn to_entry(&self) -> String {
        match self {
            SceneSource::Procedural { start, end } if *end == start + 1 => format!("procedural:{start}"),
            SceneSource::Procedural { start, end } => format!("procedural:{start}..{end}"),
            SceneSource::Native(p) => p.display().to_string(),
            SceneSource::Procthor(p) => {
                let s = p.display().to_string();
                if s.ends_with(".jsonl") || s.ends_with(".jsonl.gz") {
                    s
                } else {
                    format!("procthor:{s}")
                }
            }
        }
    }

    fn resolved(self, base: &Path) -> SceneSource {
        let join = |p: PathBuf| if p.is_relative() { base.join(p) } else { p };
        match self {
            SceneSource::Native(p) => SceneSource::Native(join(p)),
            SceneSource::Procthor(p) => SceneSource::Procthor(join(p)),
            other => other,
        }
    }
}

impl Recipe {
    /// Read, parse, resolve and check a recipe file.
    pub fn load(path: &Path) -> Result<Recipe, RecipeError> {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| RecipeError {
            file: label.clone(),
            field: String::new(),
            message: format!("cannot read: {e}"),
        })?;
        let mut recipe = Recipe::parse(&text, &label)?;
        let base = path.parent().unwrap_or(Path::new(""));
        recipe.resolve_paths(base);
        Ok(recipe)
    }

    /// Parse and check recipe text; `file` labels the errors. Paths stay as written.
    pub fn parse(text: &str, file: &str) -> Result<Recipe, RecipeError> {
        let de = toml::Deserializer::parse(text).map_err(|e| RecipeError {
            file: file.to_string(),
            field: String::new(),
            message: toml_message(&e, text),
        })?;
        let recipe: Recipe = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            RecipeError {
                file: file.to_string(),
                field: if field == "." { String::new() } else { field },
                message: toml_message(e.inner(), text),
            }
        })?;
        recipe.validate().map_err(|(field, message)| RecipeError {
            file: file.to_string(),
            field,
            message,
        })?;
        Ok(recipe)
    }

    /// Check the values, returning the dotted field at fault and why.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |field: &str, message: String| Err((field.to_string(), message));
        if self.name.trim().is_empty() || self.name.chars().any(char::is_control) {
            return fail("name", "must be a non-empty name without control characters".into());
        }
        if self.scenes.is_empty() {
            return fail("scenes", "must list at least one scene source".into());
        }
        for (i, entry) in self.scenes.iter().enumerate() {
            SceneSource::parse(entry).map_err(|m| (format!("scenes[{i}]"), m))?;
        }
        if self.procthor.limit == Some(0) {
            return fail("procthor.limit", "must be at least 1".into());
        }
        if self.episodes.train == 0 {
            return fail("episodes.train", "must be at least 1".into());
        }
        self.episodes
            .sampler
            .validate()
            .or_else(|m| fail("episodes.sampler", m))?;
        if !(self.val_fraction.is_finite() && (0.0..1.0).contains(&self.val_fraction)) {
            return fail("val_fraction", "must be a share of the scenes in [0, 1)".into());
        }
        if self.val_fraction > 0.0 && self.episodes.val == 0 {
            return fail(
                "episodes.val",
                "must be at least 1 when val_fraction holds scenes out".into(),
            );
        }
        if self.val_fraction == 0.0 && self.episodes.val > 0 {
            return fail(
                "episodes.val",
                "needs validation scenes: set val_fraction above 0".into(),
            );
        }
        for (split, target) in [("train", self.target_samples.train), ("val", self.target_samples.val)] {
            if target == Some(0) {
                return fail(&format!("target_samples.{split}"), "must be at least 1".into());
            }
        }
        if self.target_samples.val.is_some() && self.val_fraction == 0.0 {
            return fail(
                "target_samples.val",
                "there is no validation split (val_fraction is 0)".into(),
            );
        }
        self.validate_tasks()?;
        let img = &self.images;
        for (field, v) in [("images.width", img.width), ("images.height", img.height)] {
            if !(16..=4096).contains(&v) {
                return fail(field, format!("is {v}; must be 16 to 4096 pixels"));
            }
        }
        if !(1..=100).contains(&img.jpeg_quality) {
            return fail(
                "images.jpeg_quality",
                format!("is {}; must be 1 to 100", img.jpeg_quality),
            );
        }
        if self.rows_per_shard == 0 {
            return fail("rows_per_shard", "must be at least 1".into());
        }
        if self.row_group_rows == 0 || self.row_group_rows > self.rows_per_shard {
            return fail(
                "row_group_rows",
                format!("must be 1 to rows_per_shard ({})", self.rows_per_shard),
            );
        }
        Ok(())
    }

    fn validate_tasks(&self) -> Result<(), (String, String)> {
        let names = Task::ALL.map(Task::as_str).join(", ");
        if self.tasks.keep.is_empty() {
            return Err(("tasks.keep".into(), format!("must keep at least one of {names}")));
        }
        let mut seen = BTreeSet::new();
        for (i, name) in self.tasks.keep.iter().enumerate() {
            if Task::from_name(name).is_none() {
                return Err((
                    format!("tasks.keep[{i}]"),
                    format!("unknown task `{name}` (expected one of {names})"),
                ));
            }
            if !seen.insert(name) {
                return Err((format!("tasks.keep[{i}]"), format!("repeats `{name}`")));
            }
        }
        for (name, &cap) in &self.tasks.max {
            let field = format!("tasks.max.{name}");
            if Task::from_name(name).is_none() {
                return Err((field, format!("unknown task (expected one of {names})")));
            }
            if !seen.contains(name) {
                return Err((field, "caps a task that tasks.keep leaves out".into()));
            }
            if cap == 0 {
                return Err((
                    field,
                    "must be at least 1 (leave the task out of tasks.keep instead)".into(),
                ));
            }
        }
        Ok(())
    }

    fn resolve_paths(&mut self, base: &Path) {
        self.scenes = self
            .scenes
            .iter()
            .map(|entry| match SceneSource::parse(entry) {
                Ok(source) => source.resolved(base).to_entry(),
                Err(_) => entry.clone(),
            })
            .collect();
        if let Some(db) = &self.procthor.asset_db
            && db.is_relative()
        {
            self.procthor.asset_db = Some(base.join(db));
        }
    }

    /// The parsed scene sources, in order (the recipe is validated, so
    /// every entry parses).
    pub fn scene_sources(&self) -> Vec<SceneSource> {
        self.scenes
            .iter()
            .filter_map(|entry| SceneSource::parse(entry).ok())
            .collect()
    }

    /// Whether rows of `task` are written at all.
    pub fn keeps(&self, task: Task) -> bool {
        self.tasks.keep.iter().any(|t| t == task.as_str())
    }

    /// The most rows of a split, if the recipe sets a target: shared out
    /// over the split's scene jobs (the collector's `SceneJob::quota`).
    pub fn target(&self, split: Split) -> Option<u64> {
        match split {
            Split::Train => self.target_samples.train,
            Split::Val => self.target_samples.val,
        }
    }

    /// How images are encoded.
    pub fn image_options(&self) -> ImageOptions {
        ImageOptions {
            encoding: self.images.encoding,
            jpeg_quality: self.images.jpeg_quality,
        }
    }

    /// Writer options for a whole run (piece 0 of 1).
    pub fn writer_options(&self) -> WriterOptions {
        WriterOptions {
            layout: self.layout,
            images: self.image_options(),
            rows_per_shard: self.rows_per_shard,
            row_group_rows: self.row_group_rows,
            name_prefix: DEFAULT_NAME_PREFIX.to_string(),
        }
    }

    /// The split of each scene, by key (see [`assign_splits`]).
    pub fn assign_splits(&self, scene_keys: &[String]) -> Vec<Split> {
        assign_splits(scene_keys, self.val_fraction, self.seed)
    }

    /// The recipe as JSON, as the manifest stores it.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a recipe always serialises")
    }
}

/// Hold out `round(val_fraction * n)` of the distinct scene keys for
/// validation (at least one and at most n - 1 when val_fraction > 0 and
/// there are two or more scenes): those whose SHA-256 of (seed, key) is
/// smallest. The choice depends only on the set of keys and the seed, not
/// on their order, and a key always gets the same split.
pub fn assign_splits(scene_keys: &[String], val_fraction: f64, seed: u64) -> Vec<Split> {
    let distinct: BTreeSet<&str> = scene_keys.iter().map(String::as_str).collect();
    let n = distinct.len();
    let mut k = (val_fraction * n as f64).round() as usize;
    if val_fraction > 0.0 && n >= 2 {
        k = k.clamp(1, n - 1);
    } else if n < 2 {
        k = 0;
    }
    let mut ranked: Vec<([u8; 32], &str)> = distinct
        .into_iter()
        .map(|key| {
            let mut h = Sha256::new();
            h.update(seed.to_le_bytes());
            h.update(key.as_bytes());
            (h.finalize().into(), key)
        })
        .collect();
    ranked.sort();
    let val: BTreeSet<&str> = ranked.iter().take(k).map(|(_, key)| *key).collect();
    scene_keys
        .iter()
        .map(|key| {
            if val.contains(key.as_str()) {
                Split::Val
            } else {
                Split::Train
            }
        })
        .collect()
}

fn toml_message(err: &toml::de::Error, text: &str) -> String {
    let message = err.message().trim().to_string();
    match err.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("{message} (line {line})")
        }
        None => message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "tiny"
seed = 3
scenes = ["procedural:0..10"]
[episodes]
train = 20
val = 4
"#;

    #[test]
    fn dataset_recipe_defaults_fill_in() {
        let r = Recipe::parse(MINIMAL, "tiny.toml").unwrap();
        assert_eq!(r.layout, Layout::EasyR1);
        assert_eq!((r.images.width, r.images.height, r.images.jpeg_quality), (640, 480, 90));
        assert_eq!((r.rows_per_shard, r.row_group_rows), (1000, 100));
        assert!(r.drop_ambiguous_confirmations);
        assert_eq!(r.val_fraction, 0.1);
        assert!(Task::ALL.iter().all(|&t| r.keeps(t)));
        assert_eq!(r.scene_sources(), vec![SceneSource::Procedural { start: 0, end: 10 }]);
        // The resolved recipe survives JSON (the manifest) unchanged.
        let back: Recipe = serde_json::from_value(r.to_json()).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn dataset_recipe_errors_name_file_and_field() {
        let cases = [
            (
                format!("{MINIMAL}\n[images]\njpeg_quality = 0\n"),
                "images.jpeg_quality",
            ),
            (format!("{MINIMAL}\n[images]\ncolour = true\n"), "images.colour"),
            (
                format!("rows_per_shard = 10\nrow_group_rows = 20\n{MINIMAL}"),
                "row_group_rows",
            ),
            (
                format!("{MINIMAL}\n[tasks]\nkeep = [\"frontier_select\", \"jump\"]\n"),
                "tasks.keep[1]",
            ),
            (
                format!("{MINIMAL}\n[tasks]\nkeep = [\"frontier_select\"]\nmax = {{ stair_select = 3 }}\n"),
                "tasks.max.stair_select",
            ),
            (MINIMAL.replace("procedural:0..10", "procedural:5..5"), "scenes[0]"),
            (MINIMAL.replace("val = 4", "val = 0"), "episodes.val"),
            (format!("layout = \"megatron\"\n{MINIMAL}"), "layout"),
            (
                MINIMAL.replace("val = 4", "val = 4\n[episodes.sampler]\nmin_distance = -1.0"),
                "episodes.sampler",
            ),
        ];
        for (text, field) in cases {
            let err = Recipe::parse(&text, "bad.toml").unwrap_err();
            assert_eq!(err.field, field, "{err}");
            assert!(err.to_string().starts_with("recipe bad.toml: field `"), "{err}");
        }
        let err = Recipe::parse("name = ", "broken.toml").unwrap_err();
        assert_eq!(err.field, "");
        assert!(err.to_string().contains("line 1"), "{err}");
    }

    #[test]
    fn dataset_recipe_scene_sources_parse_and_resolve() {
        assert_eq!(
            SceneSource::parse("procedural:7").unwrap(),
            SceneSource::Procedural { start: 7, end: 8 }
        );
        assert_eq!(
            SceneSource::parse("houses/train.jsonl.gz").unwrap(),
            SceneSource::Procthor("houses/train.jsonl.gz".into())
        );
        assert_eq!(
            SceneSource::parse("procthor:h.json").unwrap(),
            SceneSource::Procthor("h.json".into())
        );
        assert_eq!(
            SceneSource::parse("scenes/").unwrap(),
            SceneSource::Native("scenes/".into())
        );
        assert!(SceneSource::parse("habitat:foo").is_err());
        assert!(SceneSource::parse("procedural:x").is_err());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.toml");
        let text = MINIMAL.replace(
            "\"procedural:0..10\"",
            "\"procedural:0..10\", \"../scenes\", \"p/train.jsonl.gz\"",
        );
        std::fs::write(&path, format!("{text}\n[procthor]\nasset_db = \"db.json\"\n")).unwrap();
        let r = Recipe::load(&path).unwrap();
        assert_eq!(r.scenes[1], dir.path().join("../scenes").display().to_string());
        assert_eq!(r.scenes[2], dir.path().join("p/train.jsonl.gz").display().to_string());
        assert_eq!(r.procthor.asset_db, Some(dir.path().join("db.json")));
    }

    #[test]
    fn dataset_recipe_shipped_recipes_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/recipes");
        for (name, train) in [("smoke", 200), ("pigeon-30k", 30_000), ("pigeon-paper", 30_000)] {
            let r = Recipe::load(&dir.join(format!("{name}.toml"))).unwrap();
            assert_eq!(r.name, name);
            assert_eq!(r.target_samples.train, Some(train));
            assert!(r.target_samples.val.is_some() && r.val_fraction > 0.0);
            assert!(
                r.scene_sources()
                    .iter()
                    .all(|s| matches!(s, SceneSource::Procedural { .. }))
            );
            let keys: Vec<String> = r
                .scene_sources()
                .iter()
                .flat_map(|s| match s {
                    SceneSource::Procedural { start, end } => {
                        (*start..*end).map(|k| format!("procedural:{k}")).collect()
                    }
                    _ => Vec::new(),
                })
                .collect();
            let val = r.assign_splits(&keys).iter().filter(|s| **s == Split::Val).count();
            let expected = (r.val_fraction * keys.len() as f64).round() as usize;
            assert_eq!(val, expected, "{name}: {val} validation scenes of {}", keys.len());
        }
        // the paper's corpus: selections and confirmations only
        let paper = Recipe::load(&dir.join("pigeon-paper.toml")).unwrap();
        let kept: Vec<Task> = Task::ALL.into_iter().filter(|&t| paper.keeps(t)).collect();
        assert_eq!(kept, [Task::FrontierSelect, Task::StairSelect, Task::ObjectConfirm]);
    }

    #[test]
    fn dataset_recipe_naming_stair_type_collects_stair_type_rows() {
        use crate::collect::{RunOptions, collect};
        use crate::dataset::{ShardReader, validate_corpus};
        use crate::reward::answer::{Target, parse_answer};

        let text = r#"
name = "stair-types"
seed = 5
scenes = ["procedural:0..12"]
val_fraction = 0.0
rows_per_shard = 50
row_group_rows = 10
[episodes]
train = 16
[images]
width = 320
height = 240
[tasks]
keep = ["stair_type"]
"#;
        let r = Recipe::parse(text, "stair-types.toml").unwrap();
        assert!(r.keeps(Task::StairType) && !r.keeps(Task::FrontierSelect));
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("corpus");
        let options = RunOptions {
            threads: 2,
            ..RunOptions::default()
        };
        let m = collect(&r, &out, &options, &|_| {}).expect("collection runs");
        let counts = &m.counts[&Split::Train];
        let rows = counts["stair_type"];
        assert!(rows > 0, "no stair_type row in {counts:?}");
        assert_eq!(counts.values().sum::<u64>(), rows, "only the kept task: {counts:?}");
        assert_eq!(m.max_images_per_task["stair_type"], 1);
        let report = validate_corpus(&out);
        assert!(report.is_ok(), "{:?}", report.problems);
        let mut read = 0;
        for shard in &m.shards {
            let reader = ShardReader::open(&out.join(&shard.file), m.layout).unwrap();
            reader
                .for_each_row(|_, row| {
                    assert_eq!(row.task.as_deref(), Some("stair_type"));
                    let answer = parse_answer(&row.answer.expect("answer")).unwrap();
                    assert!(matches!(answer.target, Target::StairType { .. }), "{answer:?}");
                    assert_eq!(row.images.unwrap_or_default().len(), 1);
                    read += 1;
                })
                .unwrap();
        }
        assert_eq!(read, rows);
    }

    #[test]
    fn dataset_recipe_splits_by_scene_deterministically() {
        let keys: Vec<String> = (0..20).map(|i| format!("procedural:{i}")).collect();
        let a = assign_splits(&keys, 0.1, 7);
        assert_eq!(a.iter().filter(|s| **s == Split::Val).count(), 2);
        let mut reversed = keys.clone();
        reversed.reverse();
        let b = assign_splits(&reversed, 0.1, 7);
        for (i, key) in keys.iter().enumerate() {
            let j = reversed.iter().position(|k| k == key).unwrap();
            assert_eq!(a[i], b[j], "order-independent");
        }
        assert_ne!(a, assign_splits(&keys, 0.1, 8), "the seed picks the scenes");
        assert_eq!(
            assign_splits(&keys[..3], 0.01, 1)
                .iter()
                .filter(|s| **s == Split::Val)
                .count(),
            1
        );
        assert!(assign_splits(&keys[..1], 0.5, 1).iter().all(|s| *s == Split::Train));
        assert!(assign_splits(&keys, 0.0, 1).iter().all(|s| *s == Split::Train));
    }
}
