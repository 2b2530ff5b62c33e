//! Episode specs (docs/eval.md): which scene, where the agent starts, which
//! category it must find, and the seed its randomness derives from. Stored as
//! JSONL, one episode a line, described by `schemas/episode.schema.json`.
//!
//! Modelled on Habitat's ObjectNav episodes (`episode_id`, `scene_id`,
//! `info.geodesic_distance`), in our frame: a plan
//! position, a floor index and a yaw instead of a y-up position and a
//! quaternion. `info.geodesic_distance` is `d0` of SPL, so evaluation never
//! has to recompute it.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::scene::{Category, RoomType};

/// Version written in every episode's `format_version`; readers refuse newer.
pub const EPISODE_FORMAT_VERSION: u32 = 1;

/// One ObjectNav episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    pub format_version: u32,
    /// Unique within the file: `<scene_id>_<index within the scene>`.
    pub episode_id: String,
    /// The scene's `id`.
    pub scene_id: String,
    /// How to load the scene: a native scene JSON path as given to the
    /// sampler, or `procedural:SEED`. Absent when the caller supplies scenes
    /// by id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene_path: Option<String>,
    pub start: StartPose,
    /// The category to find; any instance of it in the scene is a goal.
    pub goal_category: Category,
    /// Seed for everything random downstream of this episode (agent, policy
    /// sampling); below 2^53 so every JSON reader keeps it exact.
    pub seed: u64,
    pub info: EpisodeInfo,
}

/// The start pose. The camera starts level (pitch 0); z follows from the
/// floor (starts are never on stairs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    pub x: f32,
    pub y: f32,
    pub floor: usize,
    /// Radians, counter-clockwise from +x.
    pub yaw: f32,
}

/// Facts about the episode computed once when it was sampled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeInfo {
    /// Geodesic distance from the start to the goal category's goal region
    /// (the category's distance field at the start), metres: SPL's `d0`.
    pub geodesic_distance: f32,
    /// Straight-line 3D distance from the start to the nearest footprint of a
    /// goal instance (at its floor's elevation), metres. Unlike Habitat's
    /// `euclidean_distance` (to the nearest view point) it measures to the
    /// object itself, so it can exceed `geodesic_distance`, which stops at
    /// the goal region 1 m short of the object.
    pub object_euclidean_distance: f32,
    /// Ids of every instance of the goal category in the scene.
    pub goal_object_ids: Vec<String>,
    /// Type of the room the start lies in, when it lies in one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_room_type: Option<RoomType>,
}

impl Episode {
    /// Check what serde cannot: version, finite numbers, non-empty ids.
    pub fn validate(&self) -> Result<(), String> {
        if self.format_version > EPISODE_FORMAT_VERSION {
            return Err(format!(
                "format_version {} is newer than this pigeon reads ({EPISODE_FORMAT_VERSION})",
                self.format_version
            ));
        }
        if self.episode_id.is_empty() {
            return Err("episode_id is empty".into());
        }
        if self.scene_id.is_empty() {
            return Err("scene_id is empty".into());
        }
        let numbers = [
            ("start.x", self.start.x),
            ("start.y", self.start.y),
            ("start.yaw", self.start.yaw),
            ("info.geodesic_distance", self.info.geodesic_distance),
            ("info.object_euclidean_distance", self.info.object_euclidean_distance),
        ];
        for (field, v) in numbers {
            if !v.is_finite() {
                return Err(format!("{field} is not a finite number"));
            }
        }
        if self.info.geodesic_distance < 0.0 {
            return Err("info.geodesic_distance is negative".into());
        }
        Ok(())
    }
}

/// Read a JSONL episodes file; an error names the file, the line and the field.
pub fn read_episodes(path: &Path) -> Result<Vec<Episode>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening episodes file {}", path.display()))?;
    let mut episodes = Vec::new();
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("{} line {}: reading", path.display(), i + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let episode: Episode =
            serde_json::from_str(&line).with_context(|| format!("{} line {}: bad episode", path.display(), i + 1))?;
        if let Err(reason) = episode.validate() {
            bail!(
                "{} line {} (episode {}): {reason}",
                path.display(),
                i + 1,
                episode.episode_id
            );
        }
        episodes.push(episode);
    }
    Ok(episodes)
}

/// Write episodes as JSONL through a temporary file renamed into place, so a
/// reader never sees half a file.
pub fn write_episodes(path: &Path, episodes: &[Episode]) -> Result<()> {
    write_jsonl_atomically(path, episodes.iter())
}

/// Write one JSON value a line to `path` via `<path>.tmp` and a rename.
pub fn write_jsonl_atomically<T: Serialize>(path: &Path, items: impl Iterator<Item = T>) -> Result<()> {
    let tmp = tmp_path(path);
    let result = (|| -> Result<()> {
        let mut out = std::io::BufWriter::new(
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?,
        );
        for item in items {
            serde_json::to_writer(&mut out, &item)?;
            out.write_all(b"\n")?;
        }
        out.flush()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.context(format!("writing {}", path.display())));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

fn tmp_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}
