//! The scenes a run's episodes name, each loaded once with what all its
//! episodes share (ground truth, render mesh); and the run seed mixed into an
//! episode's own. `pigeon agent run` and `pigeon eval` load and seed
//! episodes the same way, so the same episodes file is the same episodes.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;

use crate::scene::Scene;
use crate::sim::episode::Episode;
use crate::sim::render::SceneMesh;
use crate::truth::{GroundTruth, TruthConfig};

/// A scene with what every episode in it shares.
pub struct LoadedScene {
    pub scene: Arc<Scene>,
    pub truth: Arc<GroundTruth>,
    pub mesh: Arc<SceneMesh>,
}

/// The episode's `scene_path`, or an error naming the episode.
pub fn episode_scene(episode: &Episode) -> Result<&str> {
    episode.scene_path.as_deref().with_context(|| {
        format!(
            "episode {} has no scene_path: this command loads scenes by path",
            episode.episode_id
        )
    })
}

/// Load every scene the episodes name, once each (in parallel on the
/// current rayon pool), keyed by `scene_path`; `load` turns a `scene_path`
/// into a scene (the command line's scene argument parser). `file` names
/// the episodes file in errors.
pub fn load_scenes(
    episodes: &[Episode],
    file: &Path,
    load: &(dyn Fn(&str) -> Result<Scene> + Sync),
) -> Result<HashMap<String, LoadedScene>> {
    let mut paths: Vec<(&str, &Episode)> = Vec::new();
    for e in episodes {
        let p = episode_scene(e)?;
        if !paths.iter().any(|(q, _)| *q == p) {
            paths.push((p, e));
        }
    }
    let loaded: Vec<(String, LoadedScene)> = paths
        .par_iter()
        .map(|&(path, first)| {
            let what = || format!("{}: episode {} names scene '{path}'", file.display(), first.episode_id);
            let scene = load(path).with_context(what)?;
            if scene.id != first.scene_id {
                bail!(
                    "{}: but that file holds scene {}, not {}",
                    what(),
                    scene.id,
                    first.scene_id
                );
            }
            let truth = GroundTruth::build(&scene, &TruthConfig::default()).with_context(what)?;
            let mesh = SceneMesh::build(&scene);
            Ok((
                path.to_string(),
                LoadedScene {
                    scene: Arc::new(scene),
                    truth: Arc::new(truth),
                    mesh: Arc::new(mesh),
                },
            ))
        })
        .collect::<Result<_>>()?;
    Ok(loaded.into_iter().collect())
}

/// The episode as a run with `run_seed` plays it: the run seed mixed into
/// the episode's own, so one episodes file gives other runs for other seeds
/// (run seed 0 leaves the episode as it is).
pub fn seeded(episode: &Episode, run_seed: u64) -> Episode {
    let mut episode = episode.clone();
    episode.seed ^= run_seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    episode
}
