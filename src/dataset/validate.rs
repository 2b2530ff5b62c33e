//! `pigeon validate DIR`: check a corpus as a trainer would find it.
//!
//! The manifest must parse and be consistent; the split folders must hold
//! exactly the manifest's shards (nothing half-written, nothing extra); every
//! shard must match its SHA-256, size and row count, have its layout's exact
//! Arrow schema with the Hugging Face features, and row groups no larger
//! than the recipe's; every row must have a parsing, valid answer of its
//! task, images that decode, as many prompt image slots as images, a JSON
//! object `meta`, a unique `sample_id`; a selection row whose `meta.greedy`
//! is true must have chosen a candidate at exactly the row's minimum label
//! distance ([`crate::policy::rules::is_greedy`], the definition the
//! collection policy wrote it with); no scene may appear in both splits;
//! and the counts the manifest claims (rows, reward spread, candidate
//! histograms, image maxima) must be what the rows hold. Each problem names
//! the file, row and field.
//!
//! The report also keeps how many images the rows of each task carry, so
//! `pigeon validate --limit-images N` can warn about the rows a trainer
//! whose `limit_images` is N would refuse ([`ValidationReport::image_limit_warnings`]).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use rayon::prelude::*;

use super::images::decode_size;
use super::layout::HF_METADATA_KEY;
use super::manifest::{MANIFEST_FILE, Manifest};
use super::read::{ShardReader, ShardRow};
use super::sample::Split;
use super::shards::{ShardInfo, file_sha256};
use super::stats::CorpusStats;
use crate::policy::rules::is_greedy;
use crate::reward::answer::{Selection, Target, parse_answer};

/// Task name -> images a row carries -> rows.
pub type ImageCounts = BTreeMap<String, BTreeMap<usize, u64>>;

/// One thing wrong with a corpus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// File relative to the corpus root (`train/part-00000.parquet`, `manifest.json`).
    pub file: String,
    /// Row index within the shard.
    pub row: Option<u64>,
    /// Column or field (`answer`, `images[1]`, `counts.train.floor_switch`).
    pub field: Option<String>,
    pub message: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.file)?;
        if let Some(row) = self.row {
            write!(f, " row {row}")?;
        }
        if let Some(field) = &self.field {
            write!(f, " field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// What `validate_corpus` found.
#[derive(Debug, Clone, Default)]
pub struct ValidationReport {
    /// The manifest, when it could be read.
    pub manifest: Option<Manifest>,
    pub shards_checked: usize,
    pub rows_checked: u64,
    pub images_checked: u64,
    /// Task -> images a row carries -> rows, over every row read whose
    /// answer parses.
    pub image_counts: ImageCounts,
    pub problems: Vec<Problem>,
}

impl ValidationReport {
    /// True when nothing is wrong.
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// Task -> rows carrying more than `limit` images, for the tasks that
    /// have any.
    pub fn rows_over_image_limit(&self, limit: usize) -> BTreeMap<String, u64> {
        self.image_counts
            .iter()
            .map(|(task, h)| (task.clone(), h.range(limit + 1..).map(|(_, n)| n).sum::<u64>()))
            .filter(|&(_, n)| n > 0)
            .collect()
    }

    /// The least `limit_images` that admits every row: the manifest's
    /// `max_images` when it records one (version 2 on), else the most
    /// images the rows read carry.
    pub fn needed_image_limit(&self) -> u64 {
        let rows = self
            .image_counts
            .values()
            .filter_map(|h| h.keys().next_back())
            .max()
            .map_or(0, |&n| n as u64);
        match &self.manifest {
            Some(m) if m.has_image_stats() => m.max_images,
            _ => rows,
        }
    }

    /// One line per task with rows carrying more than `limit` images, then
    /// the limit that would admit them all; empty when every row fits.
    /// vLLM (which EasyR1 and verl roll out with) refuses a prompt with more
    /// images than its `limit_mm_per_prompt`, so those rows would fail in
    /// training, not here.
    pub fn image_limit_warnings(&self, limit: usize) -> Vec<String> {
        let over = self.rows_over_image_limit(limit);
        if over.is_empty() {
            return Vec::new();
        }
        let mut lines: Vec<String> = over
            .iter()
            .map(|(task, n)| {
                let rows: u64 = self.image_counts[task].values().sum();
                let most = self.image_counts[task].keys().next_back().copied().unwrap_or(0);
                format!(
                    "{n} of {rows} {task} rows carry more than {limit} images (up to {most}); \
                     a trainer with limit_images={limit} refuses their prompts"
                )
            })
            .collect();
        let from = match &self.manifest {
            Some(m) if m.has_image_stats() => "manifest.json `max_images`",
            _ => "the rows; this manifest predates `max_images`",
        };
        lines.push(format!(
            "set limit_images to at least {} ({from})",
            self.needed_image_limit()
        ));
        lines
    }
}

/// What one shard's rows contribute to the corpus-wide checks.
#[derive(Default)]
struct ShardFindings {
    problems: Vec<Problem>,
    rows: u64,
    images: u64,
    /// (sample_id, row) of every row.
    ids: Vec<(String, u64)>,
    scenes: BTreeSet<String>,
    stats: CorpusStats,
    image_counts: ImageCounts,
}

/// Check the corpus in `dir`.
pub fn validate_corpus(dir: &Path) -> ValidationReport {
    let mut report = ValidationReport::default();
    let manifest = match Manifest::read(dir) {
        Ok(m) => m,
        Err(e) => {
            report.problems.push(Problem {
                file: MANIFEST_FILE.into(),
                row: None,
                field: None,
                message: e.to_string(),
            });
            return report;
        }
    };
    check_split_folders(dir, &manifest, &mut report.problems);
    let findings: Vec<ShardFindings> = manifest
        .shards
        .par_iter()
        .map(|shard| {
            // A damaged file must not take the whole check down with it.
            std::panic::catch_unwind(|| check_shard(dir, &manifest, shard)).unwrap_or_else(|_| ShardFindings {
                problems: vec![Problem {
                    file: shard.file.clone(),
                    row: None,
                    field: None,
                    message: "the reader crashed on this shard (it is damaged)".into(),
                }],
                ..ShardFindings::default()
            })
        })
        .collect();

    let mut ids: HashMap<String, (String, u64)> = HashMap::new();
    let mut scene_split: BTreeMap<String, (Split, String)> = BTreeMap::new();
    let mut stats = CorpusStats::default();
    for (shard, found) in manifest.shards.iter().zip(findings) {
        report.shards_checked += 1;
        report.rows_checked += found.rows;
        report.images_checked += found.images;
        report.problems.extend(found.problems);
        stats.merge(&found.stats);
        for (task, h) in found.image_counts {
            let mine = report.image_counts.entry(task).or_default();
            for (images, n) in h {
                *mine.entry(images).or_insert(0) += n;
            }
        }
        for (id, row) in found.ids {
            if let Some((file, first)) = ids.get(&id) {
                report.problems.push(Problem {
                    file: shard.file.clone(),
                    row: Some(row),
                    field: Some("sample_id".into()),
                    message: format!("`{id}` repeats {file} row {first}"),
                });
            } else {
                ids.insert(id, (shard.file.clone(), row));
            }
        }
        for scene in found.scenes {
            match scene_split.get(&scene) {
                Some((split, file)) if *split != shard.split => report.problems.push(Problem {
                    file: shard.file.clone(),
                    row: None,
                    field: Some("scene_id".into()),
                    message: format!("scene `{scene}` is in both splits (also {file})"),
                }),
                Some(_) => {}
                None => {
                    scene_split.insert(scene, (shard.split, shard.file.clone()));
                }
            }
        }
    }
    check_counts(&manifest, &stats, &mut report.problems);
    report.manifest = Some(manifest);
    report
}

fn check_split_folders(dir: &Path, manifest: &Manifest, problems: &mut Vec<Problem>) {
    for split in Split::ALL {
        let folder = dir.join(split.as_str());
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        let listed: BTreeSet<&str> = manifest
            .shards
            .iter()
            .filter(|s| s.split == split)
            .map(|s| s.file.as_str())
            .collect();
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        for name in names {
            let file = format!("{split}/{name}");
            if !listed.contains(file.as_str()) {
                problems.push(Problem {
                    file,
                    row: None,
                    field: None,
                    message: "is not a finished shard listed in the manifest; split folders must hold only shards \
                              (datasets and EasyR1 read every entry)"
                        .into(),
                });
            }
        }
    }
}

fn check_shard(dir: &Path, manifest: &Manifest, shard: &ShardInfo) -> ShardFindings {
    let mut found = ShardFindings::default();
    let file = shard.file.clone();
    let problem = |row: Option<u64>, field: Option<&str>, message: String| Problem {
        file: file.clone(),
        row,
        field: field.map(str::to_string),
        message,
    };
    let path = dir.join(&shard.file);
    match file_sha256(&path) {
        Err(e) => {
            found.problems.push(problem(None, None, e.to_string()));
            return found;
        }
        Ok((sha, bytes)) => {
            if bytes != shard.bytes {
                found.problems.push(problem(
                    None,
                    None,
                    format!("is {bytes} bytes but the manifest says {}", shard.bytes),
                ));
            }
            if sha != shard.sha256 {
                found.problems.push(problem(
                    None,
                    None,
                    format!("SHA-256 is {sha} but the manifest says {}", shard.sha256),
                ));
            }
        }
    }
    let reader = match ShardReader::open(&path, manifest.layout) {
        Ok(r) => r,
        Err(e) => {
            found.problems.push(problem(None, None, format!("cannot be read: {e}")));
            return found;
        }
    };
    let expected = manifest.layout.schema();
    if reader.schema.fields() != expected.fields() {
        found.problems.push(problem(
            None,
            None,
            format!("the Arrow schema is not the {} layout's", manifest.layout),
        ));
        return found;
    }
    if reader.schema.metadata().get(HF_METADATA_KEY) != expected.metadata().get(HF_METADATA_KEY) {
        found.problems.push(problem(
            None,
            None,
            format!("the `{HF_METADATA_KEY}` schema metadata (the features datasets reads) is missing or wrong"),
        ));
    }
    if reader.num_rows != shard.rows as i64 {
        found.problems.push(problem(
            None,
            None,
            format!("holds {} rows but the manifest says {}", reader.num_rows, shard.rows),
        ));
    }
    let max_group = manifest.recipe.row_group_rows as i64;
    if let Some(g) = reader.row_groups.iter().position(|&n| n > max_group) {
        found.problems.push(problem(
            None,
            None,
            format!(
                "row group {g} has {} rows, more than row_group_rows ({max_group})",
                reader.row_groups[g]
            ),
        ));
    }
    let split = shard.split;
    let mut row_problems = Vec::new();
    let result = reader.for_each_row(|i, row| {
        found.rows += 1;
        found.images += row.images.as_ref().map_or(0, |v| v.len() as u64);
        check_row(i, &row, split, &mut found, &mut row_problems);
    });
    found.problems.extend(
        row_problems
            .into_iter()
            .map(|(row, field, message)| problem(Some(row), Some(&field), message)),
    );
    if let Err(e) = result {
        found.problems.push(problem(
            Some(found.rows),
            None,
            format!("cannot be decoded from here on: {e}"),
        ));
    }
    found
}

fn check_row(i: u64, row: &ShardRow, split: Split, found: &mut ShardFindings, out: &mut Vec<(u64, String, String)>) {
    let mut bad = |field: &str, message: String| out.push((i, field.to_string(), message));
    for (field, message) in &row.layout_problems {
        bad(field, message.clone());
    }
    match &row.sample_id {
        Some(id) if !id.is_empty() => found.ids.push((id.clone(), i)),
        _ => bad("sample_id", "is missing".into()),
    }
    match &row.scene_id {
        Some(s) if !s.is_empty() => {
            found.scenes.insert(s.clone());
        }
        _ => bad("scene_id", "is missing".into()),
    }
    for (field, value) in [("episode_id", &row.episode_id), ("goal", &row.goal)] {
        if value.as_deref().is_none_or(str::is_empty) {
            bad(field, "is missing".into());
        }
    }
    if row.step.is_none_or(|s| s < 0) {
        bad("step", "must be a non-negative integer".into());
    }
    let meta = match row.meta.as_deref().map(serde_json::from_str::<serde_json::Value>) {
        Some(Ok(v)) if v.is_object() => Some(v),
        _ => {
            bad("meta", "must be a JSON object".into());
            None
        }
    };
    let images = row.images.as_ref().map_or(0, Vec::len);
    match row.answer.as_deref().map(parse_answer) {
        None => bad("answer", "is missing".into()),
        Some(Err(e)) => bad("answer", e.to_string()),
        Some(Ok(answer)) => {
            if row.task.as_deref() != Some(answer.task().as_str()) {
                bad(
                    "task",
                    format!("is {:?} but the answer is a {} target", row.task, answer.task()),
                );
            }
            if let (Some(goal), Some(row_goal)) = (&answer.goal, &row.goal)
                && goal != row_goal
            {
                bad("goal", format!("is `{row_goal}` but the answer names `{goal}`"));
            }
            found.stats.record(split, &answer, images);
            let task = answer.task().as_str().to_string();
            *found.image_counts.entry(task).or_default().entry(images).or_insert(0) += 1;
            if let (Target::FrontierSelect(s) | Target::StairSelect(s), Some(meta)) = (&answer.target, &meta) {
                check_greedy(s, meta, &mut bad);
            }
        }
    }
    match &row.images {
        None => bad("images", "is null".into()),
        Some(images) => {
            if images.is_empty() {
                bad("images", "a decision sample shows at least one view".into());
            }
            if row.prompt_images != Some(images.len()) {
                bad(
                    "prompt",
                    format!(
                        "has {} image slots but the row has {} images",
                        row.prompt_images.map_or("no".to_string(), |n| n.to_string()),
                        images.len()
                    ),
                );
            }
            for (k, bytes) in images.iter().enumerate() {
                match bytes.as_deref().map(decode_size) {
                    None => bad(&format!("images[{k}]"), "has no bytes".into()),
                    Some(Err(e)) => bad(&format!("images[{k}]"), format!("does not decode: {e}")),
                    Some(Ok(_)) => {}
                }
            }
        }
    }
}

/// A selection row marked `meta.greedy: true` must have chosen (`meta.chosen`,
/// a marker) a candidate whose label distance is exactly the row's minimum:
/// the policy decided "greedy" from the same distances with the same rule.
fn check_greedy(selection: &Selection, meta: &serde_json::Value, bad: &mut impl FnMut(&str, String)) {
    if meta.get("greedy") != Some(&serde_json::Value::Bool(true)) {
        return;
    }
    let chosen = meta.get("chosen");
    let Some(pick) = chosen
        .and_then(serde_json::Value::as_u64)
        .and_then(|m| selection.candidates.iter().position(|&c| u64::from(c) == m))
    else {
        bad(
            "meta.chosen",
            format!(
                "is {} but a greedy selection names one of the candidates {:?}",
                chosen.map_or("missing".to_string(), |c| c.to_string()),
                selection.candidates
            ),
        );
        return;
    };
    if !is_greedy(&selection.distances, pick) {
        let show = |d: Option<f64>| d.map_or("unreachable".to_string(), |d| format!("{d} m"));
        let best = selection.distances.iter().flatten().copied().reduce(f64::min);
        bad(
            "meta.greedy",
            format!(
                "is true but marker {} is at {} while the row's minimum label distance is {}",
                selection.candidates[pick],
                show(selection.distances[pick]),
                show(best)
            ),
        );
    }
}

fn check_counts(manifest: &Manifest, stats: &CorpusStats, problems: &mut Vec<Problem>) {
    let mut bad = |field: String, message: String| {
        problems.push(Problem {
            file: MANIFEST_FILE.into(),
            row: None,
            field: Some(field),
            message,
        })
    };
    for split in Split::ALL {
        let (claimed, found) = (manifest.counts.get(&split), stats.counts.get(&split));
        let tasks: BTreeSet<&String> = claimed.iter().chain(found.iter()).flat_map(|m| m.keys()).collect();
        for task in tasks {
            let c = claimed.and_then(|m| m.get(task)).copied().unwrap_or(0);
            let f = found.and_then(|m| m.get(task)).copied().unwrap_or(0);
            if c != f {
                bad(
                    format!("counts.{split}.{task}"),
                    format!("says {c} rows but the shards hold {f}"),
                );
            }
        }
        let (claimed, found) = (manifest.reward_spread.get(&split), stats.reward_spread.get(&split));
        let (c_counts, f_counts) = (claimed.map(|s| &s.counts), found.map(|s| &s.counts));
        let zero = |s: Option<&Vec<u64>>| s.is_none_or(|c| c.iter().all(|&n| n == 0));
        let same = match (c_counts, f_counts) {
            (Some(a), Some(b)) => a == b && claimed.map(|s| s.all_alike) == found.map(|s| s.all_alike),
            _ => zero(c_counts) && zero(f_counts),
        };
        if !same {
            bad(
                format!("reward_spread.{split}"),
                "differs from the spread of the shards' selection answers".into(),
            );
        }
    }
    if !manifest.has_image_stats() {
        return;
    }
    let tasks: BTreeSet<&String> = manifest
        .candidate_counts
        .keys()
        .chain(stats.candidate_counts.keys())
        .collect();
    for task in tasks {
        let empty = BTreeMap::new();
        let claimed = manifest.candidate_counts.get(task).unwrap_or(&empty);
        let found = stats.candidate_counts.get(task).unwrap_or(&empty);
        if claimed != found {
            bad(
                format!("candidate_counts.{task}"),
                format!("says {claimed:?} (candidates: rows) but the shards hold {found:?}"),
            );
        }
    }
    let tasks: BTreeSet<&String> = manifest
        .max_images_per_task
        .keys()
        .chain(stats.max_images.keys())
        .collect();
    for task in tasks {
        let c = manifest.max_images_per_task.get(task).copied().unwrap_or(0);
        let f = stats.max_images.get(task).copied().unwrap_or(0);
        if c != f {
            bad(
                format!("max_images_per_task.{task}"),
                format!("says {c} but the most images a {task} row carries is {f}"),
            );
        }
    }
    if manifest.max_images != stats.corpus_max_images() {
        bad(
            "max_images".into(),
            format!(
                "says {} but the most images a row carries is {}",
                manifest.max_images,
                stats.corpus_max_images()
            ),
        );
    }
}
